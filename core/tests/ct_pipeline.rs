//! The whole CT path on synthetic scans of known shapes, through TIFF files on disk.

mod ct_common;

use ct_common::{rotation, scan, tempdir, watertight};
use fdem_core::ct::{
    process_data, read_tiff_stack, synthetic, write_intermediates, write_tiff_slices, CtOptions,
    Median, VoxelData,
};
use std::f64::consts::PI;

/// Sphere of radius 0.5 mm through the whole path: TIFF slices on disk, median filter,
/// Otsu, labelling, void filling, surface, SH fit (degree-0 radius).
///
/// The brief asks for 3.3 um voxels, a 320^3 scan. In the dev profile that case took 28 s
/// wall here (phantom, 2 x 320 slice files written with fsync, 2.6 M triangles), too slow
/// for the suite, so it runs as `cargo run --release -p fdem-core --example ct_pipeline --
/// sphere` (volume error -0.001 %, closed manifold). The
/// suite uses 10 um voxels (R = 50 voxels, a 112^3 scan), which is the harder case: the
/// volume error of a voxelised surface comes from the boundary voxels, a shell of relative
/// volume ~ 3 h / R, and the residual bias per boundary voxel is a fixed fraction of a
/// voxel, so the relative error scales like h / R. Passing at R = 50 voxels with the 0.5 %
/// bound implies at least the same margin at R = 152 voxels.
#[test]
fn sphere_volume_within_half_a_percent() {
    let r: f64 = 0.5e-3;
    let h: f64 = 10e-6;
    let n = (2.0 * r / h).ceil() as usize + 12;
    let c = [0.5 * n as f64 * h; 3];
    let (g, l) = synthetic::ellipsoid(c, [r; 3], rotation(0.0, 0.0));
    let vol = scan([n; 3], h, g, l, 7);
    let dir = tempdir();
    write_tiff_slices(&vol, &dir.path().join("slices"), "sphere").unwrap();
    let data = read_tiff_stack(&dir.path().join("slices"), [h; 3]).unwrap();
    assert!(matches!(&data, VoxelData::U8(v) if v.data == vol.data));

    let scan = process_data(&data, &CtOptions::default()).unwrap();
    // Otsu on a two-level image with noise lands between the two grey levels.
    assert!(
        scan.threshold > 80.0 && scan.threshold < 160.0,
        "{}",
        scan.threshold
    );
    // The median removed every impulse: one component (the grain), the background intact.
    assert_eq!(
        scan.labels.len(),
        1,
        "spurious components survive the median"
    );
    assert!(scan.warnings.is_empty());
    let grain = &scan.grains[0];
    let exact = 4.0 / 3.0 * PI * r.powi(3);
    let ev = grain.voxel_volume() / exact - 1.0;
    let s = grain.surface_moments();
    let es = s.volume / exact - 1.0;
    // The 0.5 % bound of the brief, for both measures.
    assert!(ev.abs() < 5e-3, "voxel volume error {ev}");
    assert!(es.abs() < 5e-3, "surface volume error {es}");
    // Centroid within a tenth of a voxel of the centre: noise is symmetric.
    for (k, ck) in c.iter().enumerate() {
        assert!((grain.centroid()[k] - ck).abs() < 0.1 * h);
        assert!((s.centroid[k] - ck).abs() < 0.1 * h);
    }
    assert!(watertight(&grain.surface));
    // One sphere-like surface: Euler characteristic V - E + F = 2 (E = 3F/2 when closed).
    let (nv, nf) = (
        grain.surface.points.len() as i64,
        grain.surface.triangles.len() as i64,
    );
    assert_eq!(nv - 3 * nf / 2 + nf, 2);
    // Sub-voxel placement: the vertices scatter about the sphere by a fraction of a voxel.
    // Contouring the raw mask (a staircase, sigma = 0) gives an RMS deviation of 0.29 h on
    // this scan, the blurred indicator 0.085 h; the bound 0.15 h separates the two. No
    // vertex is a voxel off (noise moves single boundary voxels; the blur halves that).
    let dev: Vec<f64> = grain
        .surface
        .points
        .iter()
        .map(|p| (0..3).map(|k| (p[k] - c[k]).powi(2)).sum::<f64>().sqrt() - r)
        .collect();
    let rms = (dev.iter().map(|d| d * d).sum::<f64>() / dev.len() as f64).sqrt();
    let worst = dev.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    assert!(rms < 0.15 * h, "RMS vertex deviation {} voxels", rms / h);
    assert!(
        worst < h,
        "worst vertex {} voxels off the sphere",
        worst / h
    );

    // SH fit about the mass centre (degree 4): the degree-0 radius a_0^0 / sqrt(4 pi) is the
    // mean radius, within the brief's 0.5 % of R; the fit's residual is the sub-voxel
    // scatter of the vertices (below one voxel, as above) and no ray crosses twice.
    let fit = fdem_core::geometry::radial::fit_surface_sh(
        &grain.surface,
        fdem_core::model::grain_source::surface_centre(&grain.surface),
        4,
        fdem_core::geometry::radial::default_quadrature(4),
    )
    .unwrap();
    let er = fit.mean_radius / r - 1.0;
    assert!(er.abs() < 5e-3, "degree-0 radius error {er}");
    assert!(fit.max_abs < h, "fit max error {} voxels", fit.max_abs / h);
    assert_eq!(fit.folded_directions, 0);

    // The intermediate results for `fdem ct`.
    let out = dir.path().join("out");
    let written = write_intermediates(&scan, &out).unwrap();
    assert_eq!(written.len(), 2 * n + 2);
    let labels = read_tiff_stack(&out.join("labels"), [h; 3]).unwrap();
    let VoxelData::U16(lv) = labels else {
        panic!("labels must be 16-bit")
    };
    assert_eq!(
        lv.data.iter().filter(|&&l| l == 1).count() as u64,
        grain.voxels
    );
    let stl = std::fs::read(out.join("grain_001.stl")).unwrap();
    assert_eq!(stl.len(), 84 + 50 * grain.surface.triangles.len());
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("grains.json")).unwrap()).unwrap();
    assert_eq!(json["grains"][0]["voxels"].as_u64(), Some(grain.voxels));
}

/// Without the median the 1 % impulses leave specks of "grain" in the background; the
/// median removes them (a 3x3 median needs 5 impulses of one sign among 9 voxels).
#[test]
fn median_removes_impulse_noise() {
    let (h, n) = (10e-6, 40);
    let c = [0.5 * n as f64 * h; 3];
    let (g, l) = synthetic::ellipsoid(c, [0.12e-3; 3], rotation(0.0, 0.0));
    let vol = scan([n; 3], h, g, l, 3);
    let raw = VoxelData::U8(vol);
    let mut opts = CtOptions {
        median: Median::None,
        threshold: fdem_core::ct::Threshold::Value(120.0),
        ..CtOptions::default()
    };
    let noisy = process_data(&raw, &opts).unwrap();
    // ~0.5 % of ~60k background voxels are salt: hundreds of one-voxel components.
    assert!(noisy.labels.len() > 100, "{}", noisy.labels.len());
    opts.median = Median::Slice { radius: 1 };
    assert_eq!(process_data(&raw, &opts).unwrap().labels.len(), 1);
    opts.median = Median::Volume { radius: 1 };
    assert_eq!(process_data(&raw, &opts).unwrap().labels.len(), 1);
}

/// Ellipsoid 2.6 x 1.3 x 0.65 mm, rotated off the image axes, at 10 um voxels (65 voxels
/// across the thinnest axis): principal dimensions from the inertia tensor within 1 %.
#[test]
fn ellipsoid_principal_dimensions_within_one_percent() {
    let a = [1.3e-3, 0.65e-3, 0.325e-3];
    let h = 10e-6;
    let axes = rotation(0.5, 0.35);
    // Half-extent of the rotated ellipsoid along image axis k: sqrt(Σ a_i^2 axes[i][k]^2).
    let half: [f64; 3] = std::array::from_fn(|k| {
        (0..3)
            .map(|i| (a[i] * axes[i][k]).powi(2))
            .sum::<f64>()
            .sqrt()
    });
    let dims: [usize; 3] = std::array::from_fn(|k| (2.0 * half[k] / h).ceil() as usize + 10);
    let c: [f64; 3] = std::array::from_fn(|k| 0.5 * dims[k] as f64 * h);
    let (g, l) = synthetic::ellipsoid(c, a, axes);
    let vol = scan(dims, h, g, l, 11);
    let scan = process_data(&VoxelData::U8(vol), &CtOptions::default()).unwrap();
    let grain = &scan.grains[0];
    assert!(watertight(&grain.surface));
    let (nv, nf) = (
        grain.surface.points.len() as i64,
        grain.surface.triangles.len() as i64,
    );
    assert_eq!(nv - 3 * nf / 2 + nf, 2, "genus 0 expected");
    let exact = [2.0 * a[0], 2.0 * a[1], 2.0 * a[2]];
    for (name, m) in [
        ("voxels", grain.moments),
        ("surface", grain.surface_moments()),
    ] {
        let (d, ax) = m.principal_dimensions();
        for i in 0..3 {
            let e = d[i] / exact[i] - 1.0;
            assert!(
                e.abs() < 0.01,
                "{name}: dimension {i} = {} m, error {e}",
                d[i]
            );
            // The axes come back too (up to sign): |cos| within 1e-3 of 1 (the
            // axes are well separated, a factor 2 apart).
            let cos: f64 = (0..3).map(|k| ax[i][k] * axes[i][k]).sum();
            assert!(cos.abs() > 1.0 - 1e-3, "{name}: axis {i} cos {cos}");
        }
        let ve = m.volume / (4.0 / 3.0 * PI * a[0] * a[1] * a[2]) - 1.0;
        assert!(ve.abs() < 5e-3, "{name}: volume error {ve}");
    }
}

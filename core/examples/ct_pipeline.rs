//! The CT path on a synthetic scan, timing each stage.
//!
//! ```text
//! cargo run --release -p fdem-core --example ct_pipeline             # 400^3 grain, timings
//! cargo run --release -p fdem-core --example ct_pipeline -- 300      # other size
//! cargo run --release -p fdem-core --example ct_pipeline -- sphere   # 0.5 mm ball, 3.3 um voxels
//! ```
//!
//! After the surface, the grain is SH-fitted to degree 15 about its mass centre and meshed
//! by the built-in mesher (the path of a `[grain.ct]` config).
//! Measured (dev profile, opt-level 2, 2 shared cores, 20:02 UTC 2026-12-13), `sphere`:
//! 320^3 voxels, 2.59 M surface triangles, volume error -0.0011 % (voxels) / -0.0012 %
//! (surface), degree-0 radius 0.500001 mm (+0.0003 %), fit RMS 0.047 % / max 0.25 % of
//! the radius (0.38 voxel), SH fit 1.6 s, mesher 0.24 s (7,760 tets, min dihedral 36.7 deg).
//!
//! The scan is written as TIFF slices to a temporary folder and read back, so the timings
//! include the file path a real scan takes. Generating the phantom is not part of the path
//! and is timed separately.

use fdem_core::ct::{self, synthetic, CtOptions, Volume, VoxelData};
use fdem_core::mesh::Point;
use std::f64::consts::PI;
use std::time::Instant;

fn noisy_scan<G: Fn(Point) -> f64 + Sync>(dims: [usize; 3], h: f64, g: G, l: f64) -> Volume<u8> {
    let mut v = synthetic::phantom(dims, h, g, l, 4, 40.0, 200.0);
    ct::gaussian_blur(&mut v, [0.6; 3]);
    synthetic::add_gaussian_noise(&mut v, 6.0, 7);
    synthetic::add_impulse_noise(&mut v, 0.01, 0.0, 255.0, 8);
    synthetic::quantise(&v)
}

struct Clock(Instant, f64);
impl Clock {
    fn lap(&mut self, name: &str) -> f64 {
        let t = self.0.elapsed().as_secs_f64();
        self.0 = Instant::now();
        self.1 += t;
        println!("  {name:<28} {t:8.3} s");
        t
    }
}

fn main() -> fdem_core::Result<()> {
    let arg = std::env::args().nth(1).unwrap_or_default();
    let sphere = arg == "sphere";
    let tmp = std::env::temp_dir().join(format!("fdem-ct-example-{}", std::process::id()));
    let slices = tmp.join("slices");
    println!("rayon threads: {}", rayon::current_num_threads());

    let mut clock = Clock(Instant::now(), 0.0);
    let (vol, h, exact_volume, exact_dims) = if sphere {
        let (r, h): (f64, f64) = (0.5e-3, 3.3e-6);
        let n = (2.0 * r / h).ceil() as usize + 16;
        let c = [0.5 * n as f64 * h; 3];
        let (g, l) = synthetic::ellipsoid(
            c,
            [r; 3],
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        );
        println!("sphere R = 0.5 mm, h = 3.3 um: {n}^3 voxels");
        (
            noisy_scan([n; 3], h, g, l),
            h,
            4.0 / 3.0 * PI * r.powi(3),
            [2.0 * r; 3],
        )
    } else {
        let n: usize = arg.parse().unwrap_or(400);
        let h = 5e-6;
        // A rotated ellipsoid filling most of the scan, with an internal pore.
        let a = [0.42 * n as f64 * h, 0.3 * n as f64 * h, 0.22 * n as f64 * h];
        let c = [0.5 * n as f64 * h; 3];
        let (cz, sz) = (0.4f64.cos(), 0.4f64.sin());
        let axes = [[cz, sz, 0.0], [-sz, cz, 0.0], [0.0, 0.0, 1.0]];
        let (ge, l) = synthetic::ellipsoid(c, a, axes);
        let pore = 0.05 * n as f64 * h;
        let (gp, _) = synthetic::ellipsoid(c, [pore; 3], axes);
        // Solid = inside the ellipsoid and outside the pore; scaling the pore's level by
        // pore * l gives both parts the Lipschitz bound l.
        let g = move |p: Point| ge(p).max(-gp(p) * pore * l);
        let v = 4.0 / 3.0 * PI * a[0] * a[1] * a[2];
        println!("ellipsoid grain with a pore, h = 5 um: {n}^3 voxels");
        (
            noisy_scan([n; 3], h, g, l),
            h,
            v,
            [2.0 * a[0], 2.0 * a[1], 2.0 * a[2]],
        )
    };
    clock.lap("make phantom (not timed)");
    clock.1 = 0.0;
    ct::write_tiff_slices(&vol, &slices, "scan")?;
    clock.lap("write TIFF slices (setup)");
    clock.1 = 0.0;
    drop(vol);

    println!("the path:");
    let data = ct::read_tiff_stack(&slices, [h; 3])?;
    clock.lap("read TIFF slices");
    let VoxelData::U8(vol) = data else {
        unreachable!("the example writes u8")
    };
    let opts = CtOptions::default();
    let filtered = ct::median_filter(&vol, opts.median);
    clock.lap("median 3x3 per slice");
    let t = ct::otsu_threshold(&filtered)?;
    let (mask, _) = ct::binarise(&filtered, t)?;
    clock.lap("Otsu + binarise");
    let labels = ct::label_components(&mask);
    drop(mask);
    clock.lap("label (6-connected)");
    let chosen = ct::select_grains(&labels, &opts.selection)?;
    let mut m = labels.mask(chosen[0], 1).expect("label 1 exists");
    let filled = ct::fill_voids(&mut m);
    clock.lap("crop + fill voids");
    let moments = ct::voxel_moments(&m);
    clock.lap("voxel moments");
    let surface = ct::mask_surface(&m, &opts.surface);
    clock.lap("surface (blur + MT + level)");
    let centre = fdem_core::model::grain_source::surface_centre(&surface);
    let fit = fdem_core::geometry::radial::fit_surface_sh(
        &surface,
        centre,
        15,
        fdem_core::geometry::radial::default_quadrature(15),
    )?;
    clock.lap("SH fit, degree 15");
    let sh_file = tmp.join("grain.sh");
    fit.sh.write(&sh_file)?;
    let opts_mesh = fdem_core::mesh::mesher::MesherOptions::new(0.08 * exact_dims[2]);
    let (tets, q) = fdem_core::model::grain_source::mesh_fitted(
        &fit,
        4,
        fdem_core::scene::MesherKind::Builtin,
        &opts_mesh,
    )?;
    clock.lap("mesh (built-in mesher)");
    let path_total = clock.1;
    fdem_core::io::write_stl(&tmp.join("grain.stl"), &surface)?;
    clock.lap("write STL");
    println!("  {:<28} {path_total:8.3} s (read to surface)", "total");

    let sm = ct::surface_moments(&surface);
    let closed = fdem_core::io::surface_report(&surface).is_watertight();
    println!(
        "threshold {t}, {} components, {filled} void voxels filled, {} vertices, {} triangles, closed manifold: {}",
        labels.len(),
        surface.points.len(),
        surface.triangles.len(),
        closed
    );
    println!(
        "volume error: voxels {:+.4} %, surface {:+.4} %",
        100.0 * (moments.volume / exact_volume - 1.0),
        100.0 * (sm.volume / exact_volume - 1.0)
    );
    println!(
        "SH degree 15 about the mass centre: degree-0 radius {:.6} mm (error vs the \
         equivalent-volume radius {:+.4} %), fit error RMS {:.4} % max {:.4} % of the mean \
         radius ({:.3} voxels), {} of {} rays folded",
        fit.mean_radius * 1e3,
        100.0 * (fit.mean_radius / (3.0 * exact_volume / (4.0 * PI)).cbrt() - 1.0),
        100.0 * fit.rms_rel(),
        100.0 * fit.max_rel(),
        fit.max_abs / h,
        fit.folded_directions,
        fit.directions
    );
    println!("mesh: {} tets, {q}", tets.tets.len());
    let (d, _) = moments.principal_dimensions();
    println!(
        "principal dimensions [mm]: {:.4} {:.4} {:.4} (exact {:.4} {:.4} {:.4})",
        d[0] * 1e3,
        d[1] * 1e3,
        d[2] * 1e3,
        exact_dims[0] * 1e3,
        exact_dims[1] * 1e3,
        exact_dims[2] * 1e3
    );
    std::fs::remove_dir_all(&tmp).map_err(|e| fdem_core::Error::io(&tmp, e))?;
    Ok(())
}

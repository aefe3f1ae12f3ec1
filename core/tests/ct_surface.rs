//! Surface extraction: closed-form volumes, manifoldness on hard masks, voids, border cuts.

mod ct_common;

use ct_common::watertight;

use fdem_core::ct::{
    fill_voids, label_components, mask_surface, process, surface_moments, synthetic, CtOptions,
    GrainSelection, Median, SurfaceOptions, Threshold, Volume,
};
use std::f64::consts::PI;

fn raw_mask() -> SurfaceOptions {
    SurfaceOptions {
        sigma: 0.0,
        step: 1,
        preserve_volume: false,
    }
}

/// One voxel, contoured unblurred at 0.5: the surface joins the midpoints of the 14 grid
/// edges at that vertex in the Kuhn triangulation, so it is the star of the vertex (24 tets
/// of volume h^3/6) scaled by 1/2: volume 24/6/8 h^3 = h^3/2, 24 triangles, 14 vertices.
#[test]
fn single_voxel_closed_form() {
    let h = 1e-4;
    let mut m = Volume::filled([1, 1, 1], [h; 3], true);
    m.origin = [0.3, -0.2, 0.1];
    let s = mask_surface(&m, &raw_mask());
    assert_eq!(s.triangles.len(), 24);
    assert_eq!(s.points.len(), 14);
    assert!(watertight(&s));
    let mo = surface_moments(&s);
    // Round-off only: coordinates ~0.3 m, h = 1e-4 m.
    assert!(
        (mo.volume / (0.5 * h * h * h) - 1.0).abs() < 1e-6,
        "{}",
        mo.volume
    );
    let centre = [0.3 + 0.5 * h, -0.2 + 0.5 * h, 0.1 + 0.5 * h];
    for (got, want) in mo.centroid.iter().zip(centre) {
        assert!((got - want).abs() < 1e-6 * h);
    }
}

struct Rng(u64);
impl Rng {
    fn bit(&mut self, p: f64) -> bool {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 <= p
    }
}

/// Volume inside the 0.5 level of the piecewise-linear interpolant of a 0/1 field on the
/// Kuhn triangulation, counted tet by tet: with k corners inside, the fraction of the tet
/// is 0, 1/8, 1/2, 7/8, 1 for k = 0..4 (a corner region scaled by 1/2; two pairs by symmetry).
fn kuhn_volume(m: &Volume<bool>) -> f64 {
    // Pad by one so the outside counts.
    let [nx, ny, nz] = m.dims;
    let get = |x: isize, y: isize, z: isize| {
        x >= 0
            && y >= 0
            && z >= 0
            && (x as usize) < nx
            && (y as usize) < ny
            && (z as usize) < nz
            && m.get(x as usize, y as usize, z as usize)
    };
    let chains = [
        [0, 1, 3, 7],
        [0, 1, 5, 7],
        [0, 2, 3, 7],
        [0, 2, 6, 7],
        [0, 4, 5, 7],
        [0, 4, 6, 7],
    ];
    let frac = [0.0, 0.125, 0.5, 0.875, 1.0];
    let mut v = 0.0;
    for z in -1..nz as isize {
        for y in -1..ny as isize {
            for x in -1..nx as isize {
                for ch in &chains {
                    let k = ch
                        .iter()
                        .filter(|&&c| get(x + (c & 1), y + (c >> 1 & 1), z + (c >> 2 & 1)))
                        .count();
                    v += frac[k] / 6.0;
                }
            }
        }
    }
    v * m.voxel_volume()
}

/// Random masks (half the voxels set, many edge- and corner-only contacts, the cases where
/// marching cubes and surface nets go non-manifold): every edge in exactly two triangles,
/// orientation consistent, volume equal to the tet-by-tet count.
#[test]
fn random_masks_give_closed_manifolds() {
    let mut rng = Rng(0x9E3779B97F4A7C15);
    for trial in 0..6 {
        let dims = [7 + trial, 6, 5 + trial % 3];
        let mut m = Volume::filled(dims, [1e-3, 2e-3, 1.5e-3], false);
        for b in &mut m.data {
            *b = rng.bit(0.5);
        }
        let s = mask_surface(&m, &raw_mask());
        assert!(watertight(&s), "trial {trial}");
        let v = surface_moments(&s).volume;
        let exact = kuhn_volume(&m);
        // Same quantity summed two ways: round-off only.
        assert!(
            (v / exact - 1.0).abs() < 1e-9,
            "trial {trial}: {v} vs {exact}"
        );
        // Blurred, the surface is still a closed manifold.
        let b = mask_surface(
            &m,
            &SurfaceOptions {
                sigma: 0.8,
                ..Default::default()
            },
        );
        assert!(watertight(&b), "trial {trial} blurred");
        assert!(surface_moments(&b).volume > 0.0);
    }
}

fn sphere_mask(n: usize, h: f64, c: [f64; 3], r: f64, r_in: f64) -> Volume<bool> {
    let mut m = Volume::filled([n; 3], [h; 3], false);
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = m.voxel_centre(x, y, z);
                let d = (0..3).map(|k| (p[k] - c[k]).powi(2)).sum::<f64>().sqrt();
                let i = m.index(x, y, z);
                m.data[i] = d <= r && d > r_in;
            }
        }
    }
    m
}

/// A hollow ball: unfilled, the cavity's surface faces into the cavity, so the enclosed
/// volume is the shell's; filling the void gives the full ball and a single surface.
#[test]
fn internal_void_orientation_and_filling() {
    let (n, h) = (40, 1e-5);
    let c = [20.0 * h; 3];
    let (r, r_in) = (15.0 * h, 8.0 * h);
    let mut m = sphere_mask(n, h, c, r, r_in);
    let shell_voxels = m.data.iter().filter(|&&b| b).count() as f64;
    let full = sphere_mask(n, h, c, r, -1.0);
    let full_voxels = full.data.iter().filter(|&&b| b).count() as f64;
    let opts = SurfaceOptions {
        sigma: 1.0,
        step: 1,
        preserve_volume: false,
    };
    let s = mask_surface(&m, &opts);
    assert!(watertight(&s));
    let shell = 4.0 / 3.0 * PI * (r.powi(3) - r_in.powi(3));
    let v = surface_moments(&s).volume;
    // Voxelised shell vs exact: boundary error ~ (area x h / 4) / volume, about 2 %; the
    // surface follows the voxels, so compare with the voxel count within 2 %.
    assert!(
        (v / (shell_voxels * h * h * h) - 1.0).abs() < 0.02,
        "{v} vs {shell}"
    );
    let filled = fill_voids(&mut m) as f64;
    assert_eq!(filled, full_voxels - shell_voxels);
    assert_eq!(m.data, full.data);
    let sf = mask_surface(&m, &opts);
    let vf = surface_moments(&sf).volume;
    assert!((vf / (full_voxels * h * h * h) - 1.0).abs() < 0.02);
    // The surface of the filled ball has fewer triangles: the cavity surface is gone.
    assert!(sf.triangles.len() < s.triangles.len());
}

/// A ball cut by the image border: a warning, and the surface is closed by a flat cap.
#[test]
fn grain_touching_the_border_is_warned_and_closed() {
    let (n, h) = (30, 1e-5);
    // Centre on the x = 0 face: half a ball inside the image.
    let (g, l) = synthetic::ellipsoid(
        [0.0, 15.0 * h, 15.0 * h],
        [12.0 * h; 3],
        ct_common::rotation(0.0, 0.0),
    );
    let v: Volume<u8> = synthetic::quantise(&synthetic::phantom([n; 3], h, g, l, 4, 40.0, 200.0));
    let opts = CtOptions {
        median: Median::None,
        threshold: Threshold::Value(120.0),
        ..CtOptions::default()
    };
    let s = process(&v, &opts).unwrap();
    assert_eq!(s.warnings.len(), 1);
    assert!(
        s.warnings[0].contains("touches the image border"),
        "{}",
        s.warnings[0]
    );
    let grain = &s.grains[0];
    assert!(grain.touches_border);
    assert!(watertight(&grain.surface));
    // Half ball of radius 12 voxels; the surface follows the voxels within 3 % (partial
    // volume at the cut face: the cap sits half a voxel outside the last voxel centre).
    let half = 2.0 / 3.0 * PI * (12.0 * h).powi(3);
    assert!((grain.voxel_volume() / half - 1.0).abs() < 0.03);
    assert!((grain.surface_moments().volume / grain.voxel_volume() - 1.0).abs() < 0.03);
}

/// Several grains: each its own closed surface, sorted by size; the STL faces outward.
#[test]
fn all_grains_and_outward_stl() {
    let (n, h) = (50, 1e-5);
    let mut m = sphere_mask(n, h, [15.0 * h; 3], 10.0 * h, -1.0);
    let small = sphere_mask(n, h, [38.0 * h; 3], 6.0 * h, -1.0);
    for (a, b) in m.data.iter_mut().zip(&small.data) {
        *a |= *b;
    }
    let img: Volume<u8> = m.map(|b| if b { 200 } else { 40 });
    let opts = CtOptions {
        median: Median::None,
        selection: GrainSelection::All { min_voxels: 10 },
        ..CtOptions::default()
    };
    let s = process(&img, &opts).unwrap();
    assert_eq!(label_components(&m).len(), 2);
    assert_eq!(s.grains.len(), 2);
    assert!(s.grains[0].voxels > s.grains[1].voxels);
    for (g, (c, r)) in s
        .grains
        .iter()
        .zip([(15.0 * h, 10.0 * h), (38.0 * h, 6.0 * h)])
    {
        assert!(watertight(&g.surface));
        let v = g.surface_moments().volume / (4.0 / 3.0 * PI * r * r * r);
        // Binary voxelisation of a small ball (6 voxels): within 5 % of the exact volume.
        assert!((v - 1.0).abs() < 0.05, "{v}");
        // Every STL facet normal points away from the ball's centre.
        let dir = ct_common::tempdir();
        let p = dir.path().join("g.stl");
        fdem_core::io::write_stl(&p, &g.surface).unwrap();
        let b = std::fs::read(&p).unwrap();
        let count = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize;
        assert_eq!(count, g.surface.triangles.len());
        let f = |o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]) as f64;
        for t in 0..count {
            let o = 84 + 50 * t;
            let nrm = [f(o), f(o + 4), f(o + 8)];
            let p0 = [f(o + 12), f(o + 16), f(o + 20)];
            let out: f64 = (0..3).map(|k| nrm[k] * (p0[k] - c)).sum();
            assert!(out > 0.0, "facet {t} faces inward");
        }
    }
}

/// Contouring every second sample keeps the surface closed and cuts the triangle count by
/// about 4; the volume moves by less than 1 % (the blur of 1.5 voxels spans the step).
#[test]
fn coarser_step_keeps_a_closed_surface() {
    let (n, h) = (44, 1e-5);
    let m = sphere_mask(n, h, [22.0 * h; 3], 18.0 * h, -1.0);
    let fine = mask_surface(
        &m,
        &SurfaceOptions {
            sigma: 1.5,
            step: 1,
            preserve_volume: false,
        },
    );
    let coarse = mask_surface(
        &m,
        &SurfaceOptions {
            sigma: 1.5,
            step: 2,
            preserve_volume: false,
        },
    );
    assert!(watertight(&coarse));
    let ratio = fine.triangles.len() as f64 / coarse.triangles.len() as f64;
    assert!(ratio > 3.0 && ratio < 5.0, "{ratio}");
    let (vf, vc) = (
        surface_moments(&fine).volume,
        surface_moments(&coarse).volume,
    );
    assert!((vc / vf - 1.0).abs() < 0.01, "{vf} {vc}");
}

/// Blurring by sigma pulls the 0.5 level of a ball of radius R inward by about sigma^2 / R
/// (mean-curvature shift of a Gaussian-blurred step), a relative volume change of
/// -3 sigma^2 / R^2; the volume-preserving level removes it.
#[test]
fn blur_shrinkage_matches_theory_and_is_removed() {
    let (n, h) = (56, 1e-5);
    let r = 20.0;
    let m = sphere_mask(n, h, [28.0 * h; 3], r * h, -1.0);
    let voxels = m.data.iter().filter(|&&b| b).count() as f64 * h * h * h;
    let sigma = 1.5;
    let plain = mask_surface(
        &m,
        &SurfaceOptions {
            sigma,
            step: 1,
            preserve_volume: false,
        },
    );
    let shrink = surface_moments(&plain).volume / voxels - 1.0;
    let theory = -3.0 * sigma * sigma / (r * r);
    // Leading-order theory; higher orders and the voxel staircase are O((sigma/R)^4) and
    // O(h/R) smaller effects: within 25 % of the prediction.
    assert!((shrink / theory - 1.0).abs() < 0.25, "{shrink} vs {theory}");
    let kept = mask_surface(
        &m,
        &SurfaceOptions {
            sigma,
            step: 1,
            preserve_volume: true,
        },
    );
    assert!(watertight(&kept));
    let v = surface_moments(&kept).volume;
    // The secant stops at 1e-5; the mesh volume is the same sum as contour_volume.
    assert!((v / voxels - 1.0).abs() < 2e-5, "{}", v / voxels - 1.0);
}

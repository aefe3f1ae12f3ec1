//! Synthetic scans shared by the CT tests.
#![allow(dead_code)]

use fdem_core::ct::{synthetic, Volume};
use fdem_core::mesh::Point;

/// Grey levels of the synthetic scans: background, grain, impulse noise.
pub const GREY_OUT: f32 = 40.0;
pub const GREY_IN: f32 = 200.0;

/// A u8 scan of the shape `g` (Lipschitz `l`): partial-volume grey levels (4^3 sub-samples),
/// a scanner blur of 0.6 voxel, Gaussian noise of 6 grey levels and 1 % salt-and-pepper
/// impulses (0 or 255), all seeded.
pub fn scan<G: Fn(Point) -> f64 + Sync>(
    dims: [usize; 3],
    h: f64,
    g: G,
    l: f64,
    seed: u64,
) -> Volume<u8> {
    let mut v = synthetic::phantom(dims, h, g, l, 4, GREY_OUT, GREY_IN);
    fdem_core::ct::gaussian_blur(&mut v, [0.6; 3]);
    synthetic::add_gaussian_noise(&mut v, 6.0, seed);
    synthetic::add_impulse_noise(&mut v, 0.01, 0.0, 255.0, seed + 1);
    synthetic::quantise(&v)
}

/// A temporary folder removed on drop.
pub fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

/// Axis directions (rows) rotated by `rz` about z, then `rx` about x \[rad\].
pub fn rotation(rz: f64, rx: f64) -> [[f64; 3]; 3] {
    let (cz, sz) = (rz.cos(), rz.sin());
    let (cx, sx) = (rx.cos(), rx.sin());
    let z = [[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]];
    let x = [[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]];
    // R = X Z; the body axes are the columns of R, returned as rows.
    let r: [[f64; 3]; 3] =
        std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| x[i][k] * z[k][j]).sum()));
    std::array::from_fn(|i| std::array::from_fn(|j| r[j][i]))
}

/// Closed, consistently oriented 2-manifold without degenerate triangles, by the io module's
/// independent edge check; prints the offending edges otherwise.
pub fn watertight(s: &fdem_core::mesh::SurfaceMesh) -> bool {
    let r = fdem_core::io::surface_report(s);
    if !r.is_watertight() {
        eprintln!(
            "open {:?}, non-manifold {:?}, misoriented {:?}, degenerate {:?}",
            &r.open_edges[..r.open_edges.len().min(5)],
            &r.nonmanifold_edges[..r.nonmanifold_edges.len().min(5)],
            &r.misoriented_edges[..r.misoriented_edges.len().min(5)],
            &r.degenerate_triangles[..r.degenerate_triangles.len().min(5)]
        );
    }
    r.is_watertight()
}

//! Surface extraction: marching tetrahedra on a lightly blurred grain indicator.
//!
//! The binary grain mask becomes a float indicator (1 inside, 0 outside), padded with zeros and
//! blurred by a Gaussian of `sigma` voxels; its 0.5 level set is the surface. On a flat face
//! the 0.5 level of the blurred step lies exactly on the voxel faces, and along each grid edge
//! the crossing is placed by linear interpolation, so vertices sit at sub-voxel positions.
//!
//! Every grid cube is split into the six tetrahedra of the Kuhn (Freudenthal) triangulation,
//! which fits across neighbouring cubes. The level set of the piecewise-linear interpolant on
//! a triangulation has no ambiguous cases (unlike marching cubes): with "inside" meaning
//! `value >= iso` and a field below `iso` on the outer layer, the result is a closed
//! 2-manifold, every edge shared by exactly two triangles. Triangles are oriented
//! combinatorially (from the tet orientation and which corners are inside), so their normals
//! point out of the grain whatever their shape.
//!
//! The blur pulls the 0.5 level of curved parts inward; by default the level is moved so
//! that the enclosed volume equals the voxel volume ([`SurfaceOptions::preserve_volume`]).
//! The mesh is dense: about 9 triangles per voxel face of surface area (2.6 M triangles for
//! a ball of radius 150 voxels); `step = 2` gives a quarter of that.

use super::blur::gaussian_blur;
use super::volume::Volume;
use crate::mesh::{Point, SurfaceMesh};

/// How to turn a binary mask into a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceOptions {
    /// Gaussian blur of the indicator before contouring \[voxels\]; 0 contours the raw mask
    /// (staircase surface). 0.7 to 1.5 gives a smooth surface.
    pub sigma: f64,
    /// Contour every `step`-th sample (1 = full resolution). With `step = s` the triangle
    /// count drops by about `s^2`; keep `sigma >= s / 2` so the sampled field stays smooth.
    pub step: usize,
    /// Move the contour level off 0.5 so that the enclosed volume equals the voxel volume
    /// (to 1e-5). Blurring pulls the 0.5 level of a convex grain inward by about
    /// `sigma^2 / R` (R the radius of curvature), a relative volume loss of about
    /// `3 sigma^2 / R^2` (0.1 % at R = 50 voxels, 8 % at R = 6 voxels); the voxel count is
    /// the unbiased volume estimate, so matching it removes that loss.
    pub preserve_volume: bool,
}

impl Default for SurfaceOptions {
    fn default() -> Self {
        SurfaceOptions {
            sigma: 1.0,
            step: 1,
            preserve_volume: true,
        }
    }
}

/// Cube corner `c` (bits x, y, z) as a grid offset.
#[inline]
fn corner(c: usize) -> [usize; 3] {
    [c & 1, (c >> 1) & 1, (c >> 2) & 1]
}

/// The six Kuhn tetrahedra of the unit cube as corner indices, each positively oriented.
fn kuhn_tets() -> [[usize; 4]; 6] {
    let mut tets = [
        [0, 1, 3, 7],
        [0, 1, 5, 7],
        [0, 2, 3, 7],
        [0, 2, 6, 7],
        [0, 4, 5, 7],
        [0, 4, 6, 7],
    ];
    for t in &mut tets {
        let p: Vec<Point> = t.iter().map(|&c| corner(c).map(|v| v as f64)).collect();
        if crate::mesh::tet_volume(&p[0], &p[1], &p[2], &p[3]) < 0.0 {
            t.swap(2, 3);
        }
    }
    tets
}

/// Parity of a permutation of 0..4 (true = odd).
fn odd(p: [usize; 4]) -> bool {
    let mut inv = 0;
    for i in 0..4 {
        for j in i + 1..4 {
            if p[i] > p[j] {
                inv += 1;
            }
        }
    }
    inv % 2 == 1
}

/// A triangle as three tet edges, each a pair of local tet vertices (0..4).
type TriEdges = [[usize; 2]; 3];

/// For each inside pattern of the four tet vertices (bit `i` = vertex `i` inside), the
/// outward-oriented triangles.
fn tet_cases() -> [Vec<TriEdges>; 16] {
    std::array::from_fn(|m| {
        let inside: Vec<usize> = (0..4).filter(|&i| m >> i & 1 == 1).collect();
        let outside: Vec<usize> = (0..4).filter(|&i| m >> i & 1 == 0).collect();
        match inside.len() {
            1 | 3 => {
                // The lone vertex v first, then the others in an even permutation.
                let (v, rest, lone_inside) = if inside.len() == 1 {
                    (inside[0], outside, true)
                } else {
                    (outside[0], inside, false)
                };
                let mut p = [v, rest[0], rest[1], rest[2]];
                if odd(p) {
                    p.swap(2, 3);
                }
                // (e_va, e_vb, e_vc) of a positive tet (v, a, b, c) faces away from v.
                let tri = [[p[0], p[1]], [p[0], p[2]], [p[0], p[3]]];
                if lone_inside {
                    vec![tri]
                } else {
                    vec![[tri[0], tri[2], tri[1]]]
                }
            }
            2 => {
                let mut p = [inside[0], inside[1], outside[0], outside[1]];
                if odd(p) {
                    p.swap(2, 3);
                }
                let [a, b, c, d] = p;
                // Quad (ac, ad, bd, bc) faces from {a, b} towards {c, d} for a positive tet.
                vec![[[a, c], [a, d], [b, d]], [[a, c], [b, d], [b, c]]]
            }
            _ => Vec::new(),
        }
    })
}

/// Vertex cache for the edges whose lower grid vertex lies in one z layer.
struct Layer {
    ids: Vec<u32>,
    touched: Vec<usize>,
}

impl Layer {
    fn new(n: usize) -> Self {
        Layer {
            ids: vec![u32::MAX; n],
            touched: Vec::new(),
        }
    }
    fn clear(&mut self) {
        for &i in &self.touched {
            self.ids[i] = u32::MAX;
        }
        self.touched.clear();
    }
}

/// One corner of an emitted triangle: the grid edge from sample `lo` along the Kuhn
/// direction `d` (bits x, y, z), with the field values at both ends.
#[derive(Clone, Copy)]
struct EdgeHit {
    lo: [usize; 3],
    d: usize,
    fa: f32,
    fb: f32,
}

/// The precomputed triangulation tables.
struct Tables {
    tets: [[usize; 4]; 6],
    cases: [Vec<TriEdges>; 16],
}

impl Tables {
    fn new() -> Self {
        Tables {
            tets: kuhn_tets(),
            cases: tet_cases(),
        }
    }
}

/// Call `emit` with the three edge hits of every outward triangle in cube layer `k`
/// (between sample layers `k` and `k + 1`).
fn layer_triangles(
    field: &Volume<f32>,
    iso: f32,
    tables: &Tables,
    k: usize,
    mut emit: impl FnMut([EdgeHit; 3]),
) {
    let [nx, ny, _] = field.dims;
    let offs: [usize; 8] = std::array::from_fn(|c| {
        let o = corner(c);
        o[0] + nx * (o[1] + ny * o[2])
    });
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let base = i + nx * (j + ny * k);
            let vals: [f32; 8] = std::array::from_fn(|c| field.data[base + offs[c]]);
            let mut cube = 0usize;
            for (c, v) in vals.iter().enumerate() {
                if *v >= iso {
                    cube |= 1 << c;
                }
            }
            if cube == 0 || cube == 255 {
                continue;
            }
            for t in &tables.tets {
                let m = (0..4).fold(0usize, |acc, q| acc | ((cube >> t[q] & 1) << q));
                for tri in &tables.cases[m] {
                    emit(tri.map(|e| {
                        // Along a Kuhn chain the smaller corner is a bit subset of the larger.
                        let (ca, cb) = (t[e[0]].min(t[e[1]]), t[e[0]].max(t[e[1]]));
                        let oa = corner(ca);
                        EdgeHit {
                            lo: [i + oa[0], j + oa[1], k + oa[2]],
                            d: cb - ca,
                            fa: vals[ca],
                            fb: vals[cb],
                        }
                    }));
                }
            }
        }
    }
}

/// Position \[m\] of the crossing on edge `e`; the interpolation parameter is kept in
/// `[1e-3, 1 - 1e-3]` so that no two vertices coincide.
#[inline]
fn hit_position(field: &Volume<f32>, iso: f32, e: &EdgeHit) -> Point {
    let t = ((iso - e.fa) / (e.fb - e.fa)).clamp(1e-3, 1.0 - 1e-3) as f64;
    let h = field.voxel_size;
    let ob = corner(e.d);
    std::array::from_fn(|q| field.origin[q] + (e.lo[q] as f64 + 0.5 + t * ob[q] as f64) * h[q])
}

/// Contour `field` at `iso`: a closed surface around the samples `>= iso`, in metres
/// (sample `(i, j, k)` sits at the voxel centre `origin + (i + 0.5) h`), normals outward.
/// The field must be below `iso` on its outer layer for the surface to be closed.
pub fn marching_tetrahedra(field: &Volume<f32>, iso: f32) -> SurfaceMesh {
    let [nx, ny, nz] = field.dims;
    let mut mesh = SurfaceMesh::default();
    if nx < 2 || ny < 2 || nz < 2 {
        return mesh;
    }
    let tables = Tables::new();
    let s = nx * ny;
    let mut lo = Layer::new(s * 8);
    let mut hi = Layer::new(s * 8);
    for k in 0..nz - 1 {
        layer_triangles(field, iso, &tables, k, |hits| {
            let ids = hits.map(|e| {
                let layer = if e.lo[2] > k { &mut hi } else { &mut lo };
                let slot = (e.lo[0] + nx * e.lo[1]) * 8 + e.d;
                if layer.ids[slot] == u32::MAX {
                    layer.ids[slot] = mesh.points.len() as u32;
                    layer.touched.push(slot);
                    mesh.points.push(hit_position(field, iso, &e));
                }
                layer.ids[slot] as usize
            });
            mesh.triangles.push(ids);
        });
        // Layer k+1 becomes the lower layer of the next cube layer.
        std::mem::swap(&mut lo, &mut hi);
        hi.clear();
    }
    mesh
}

/// Volume [m^3] enclosed by the `iso` contour of `field` (the volume of
/// [`marching_tetrahedra`]'s surface), without building the mesh; parallel over layers.
pub fn contour_volume(field: &Volume<f32>, iso: f32) -> f64 {
    use rayon::prelude::*;
    let [nx, ny, nz] = field.dims;
    if nx < 2 || ny < 2 || nz < 2 {
        return 0.0;
    }
    let tables = Tables::new();
    // Reference point at the field's centre keeps the signed tet volumes small.
    let o: Point =
        std::array::from_fn(|q| field.origin[q] + 0.5 * field.dims[q] as f64 * field.voxel_size[q]);
    (0..nz - 1)
        .into_par_iter()
        .map(|k| {
            let mut v = 0.0;
            layer_triangles(field, iso, &tables, k, |hits| {
                let [a, b, c] = hits.map(|e| crate::mesh::sub(&hit_position(field, iso, &e), &o));
                v += crate::mesh::dot(&a, &crate::mesh::cross(&b, &c)) / 6.0;
            });
            v
        })
        .sum()
}

/// The surface of a binary mask \[m\]: pad, blur by `opts.sigma` voxels, sample every
/// `opts.step` voxels, contour at 0.5 or at the volume-preserving level (see
/// [`SurfaceOptions::preserve_volume`] and the module doc).
pub fn mask_surface(mask: &Volume<bool>, opts: &SurfaceOptions) -> SurfaceMesh {
    let step = opts.step.max(1);
    let sigma = if opts.sigma.is_finite() {
        opts.sigma.max(0.0)
    } else {
        0.0
    };
    let radius = (3.0 * sigma).ceil() as usize;
    let pad = radius + step + 1;
    let [nx, ny, nz] = mask.dims;
    let dims = [nx + 2 * pad, ny + 2 * pad, nz + 2 * pad];
    let mut f = Volume::filled(dims, mask.voxel_size, 0.0f32);
    f.origin = std::array::from_fn(|k| mask.origin[k] - pad as f64 * mask.voxel_size[k]);
    for z in 0..nz {
        for y in 0..ny {
            let src = &mask.data[nx * (y + ny * z)..nx * (y + 1 + ny * z)];
            let o = pad + dims[0] * (y + pad + dims[1] * (z + pad));
            for (d, &b) in f.data[o..o + nx].iter_mut().zip(src) {
                *d = if b { 1.0 } else { 0.0 };
            }
        }
    }
    if sigma > 0.0 {
        gaussian_blur(&mut f, [sigma; 3]);
    }
    if step > 1 {
        f = decimate(&f, step);
    }
    let iso = if opts.preserve_volume {
        let target = mask.data.iter().filter(|&&b| b).count() as f64 * mask.voxel_volume();
        volume_preserving_level(&f, target)
    } else {
        0.5
    };
    marching_tetrahedra(&f, iso)
}

/// The contour level in `[0.02, 0.98]` whose enclosed volume is `target` [m^3] (secant
/// iterations from 0.5; the volume falls smoothly as the level rises). Returns the best
/// level found within 12 contour passes.
fn volume_preserving_level(f: &Volume<f32>, target: f64) -> f32 {
    if target <= 0.0 {
        return 0.5;
    }
    let tol = 1e-5 * target;
    let r = |iso: f64| contour_volume(f, iso as f32) - target;
    let (mut x0, mut r0) = (0.5, r(0.5));
    if r0.abs() <= tol {
        return 0.5;
    }
    let mut x1 = if r0 < 0.0 { 0.45 } else { 0.55 };
    let mut r1 = r(x1);
    let mut best = if r1.abs() < r0.abs() {
        (x1, r1)
    } else {
        (x0, r0)
    };
    for _ in 0..10 {
        if best.1.abs() <= tol || r1 == r0 {
            break;
        }
        let x2 = (x1 - r1 * (x1 - x0) / (r1 - r0)).clamp(0.02, 0.98);
        (x0, r0) = (x1, r1);
        x1 = x2;
        r1 = r(x1);
        if r1.abs() < best.1.abs() {
            best = (x1, r1);
        }
    }
    best.0 as f32
}

/// Every `step`-th sample of `f` (samples `0, step, 2 step, ...` along each axis), keeping
/// each sample at the position it had \[m\].
fn decimate(f: &Volume<f32>, step: usize) -> Volume<f32> {
    let d: [usize; 3] = std::array::from_fn(|k| (f.dims[k] - 1) / step + 1);
    let mut out = Volume::filled(d, f.voxel_size.map(|h| h * step as f64), 0.0f32);
    // Sample i sat at origin + (i step + 0.5) h = origin' + (i + 0.5) step h.
    out.origin = std::array::from_fn(|k| {
        f.origin[k] + 0.5 * f.voxel_size[k] - 0.5 * step as f64 * f.voxel_size[k]
    });
    for z in 0..d[2] {
        for y in 0..d[1] {
            for x in 0..d[0] {
                out.data[x + d[0] * (y + d[1] * z)] = f.get(x * step, y * step, z * step);
            }
        }
    }
    out
}

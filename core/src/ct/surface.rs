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

use super::blur::gaussian_blur;
use super::volume::Volume;
use crate::mesh::{Point, SurfaceMesh};

/// How to turn a binary mask into a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceOptions {
    /// Gaussian blur of the indicator before contouring [voxels]; 0 contours the raw mask
    /// (staircase surface). 0.7 to 1.5 gives a smooth surface without visible shrinkage.
    pub sigma: f64,
    /// Contour every `step`-th sample (1 = full resolution). With `step = s` the triangle
    /// count drops by about `s^2`; keep `sigma >= s / 2` so the sampled field stays smooth.
    pub step: usize,
}

impl Default for SurfaceOptions {
    fn default() -> Self {
        SurfaceOptions {
            sigma: 1.0,
            step: 1,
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
        let p: Vec<Point> = t
            .iter()
            .map(|&c| corner(c).map(|v| v as f64))
            .collect();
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

/// Contour `field` at `iso`: a closed surface around the samples `>= iso`, in metres
/// (sample `(i, j, k)` sits at the voxel centre `origin + (i + 0.5) h`), normals outward.
/// The field must be below `iso` on its outer layer for the surface to be closed.
pub fn marching_tetrahedra(field: &Volume<f32>, iso: f32) -> SurfaceMesh {
    let [nx, ny, nz] = field.dims;
    let mut mesh = SurfaceMesh::default();
    if nx < 2 || ny < 2 || nz < 2 {
        return mesh;
    }
    let tets = kuhn_tets();
    let cases = tet_cases();
    let s = nx * ny;
    let offs: [usize; 8] = std::array::from_fn(|c| {
        let o = corner(c);
        o[0] + nx * (o[1] + ny * o[2])
    });
    let mut lo = Layer::new(s * 8);
    let mut hi = Layer::new(s * 8);
    let h = field.voxel_size;
    let pos = |g: [usize; 3]| -> Point {
        std::array::from_fn(|k| field.origin[k] + (g[k] as f64 + 0.5) * h[k])
    };
    for k in 0..nz - 1 {
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let base = i + nx * (j + ny * k);
                let vals: [f32; 8] = std::array::from_fn(|c| field.data[base + offs[c]]);
                let mut cube = 0u32;
                for (c, v) in vals.iter().enumerate() {
                    if *v >= iso {
                        cube |= 1 << c;
                    }
                }
                if cube == 0 || cube == 255 {
                    continue;
                }
                for t in &tets {
                    let m = (0..4).fold(0usize, |acc, q| acc | ((cube as usize >> t[q] & 1) << q));
                    for tri in &cases[m] {
                        let mut ids = [0u32; 3];
                        for (e, id) in tri.iter().zip(ids.iter_mut()) {
                            let (ca, cb) = (t[e[0]].min(t[e[1]]), t[e[0]].max(t[e[1]]));
                            let d = cb - ca; // ca is a bit subset of cb along a Kuhn chain
                            let oa = corner(ca);
                            let layer = if oa[2] == 1 { &mut hi } else { &mut lo };
                            let slot = (i + oa[0] + nx * (j + oa[1])) * 8 + d;
                            if layer.ids[slot] == u32::MAX {
                                let (fa, fb) = (vals[ca], vals[cb]);
                                let t = ((iso - fa) / (fb - fa)).clamp(1e-3, 1.0 - 1e-3) as f64;
                                let ob = corner(cb);
                                let pa = pos([i + oa[0], j + oa[1], k + oa[2]]);
                                let pb = pos([i + ob[0], j + ob[1], k + ob[2]]);
                                layer.ids[slot] = mesh.points.len() as u32;
                                layer.touched.push(slot);
                                mesh.points.push(std::array::from_fn(|q| {
                                    pa[q] + t * (pb[q] - pa[q])
                                }));
                            }
                            *id = layer.ids[slot];
                        }
                        mesh.triangles
                            .push([ids[0] as usize, ids[1] as usize, ids[2] as usize]);
                    }
                }
            }
        }
        // Layer k+1 becomes the lower layer of the next cube layer.
        std::mem::swap(&mut lo, &mut hi);
        hi.clear();
    }
    mesh
}

/// The surface of a binary mask [m]: pad, blur by `opts.sigma` voxels, sample every
/// `opts.step` voxels, contour at 0.5 (see the module doc).
pub fn mask_surface(mask: &Volume<bool>, opts: &SurfaceOptions) -> SurfaceMesh {
    let step = opts.step.max(1);
    let sigma = if opts.sigma.is_finite() { opts.sigma.max(0.0) } else { 0.0 };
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
    marching_tetrahedra(&f, 0.5)
}

/// Every `step`-th sample of `f` (samples `0, step, 2 step, ...` along each axis), keeping
/// each sample at the position it had [m].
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

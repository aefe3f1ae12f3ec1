//! Radial view of a closed surface about a centre, and its least-squares SH fit.
//!
//! [`RadialIndex`] casts rays from a centre against a triangle surface in about constant time
//! per ray: triangles are binned on the six faces of a cube around the centre by their
//! gnomonic (central) projection, which maps the radial image of every straight edge to a
//! straight segment, so a triangle's bounding box on a face is exact. A ray is tested only
//! against the triangles of its bin.
//!
//! [`fit_surface_sh`] samples the radius on a Gauss-Legendre (`nq` nodes in `cos θ`) ×
//! uniform (`2 nq` azimuths) grid and projects it on the real orthonormal SH basis
//! ([`super::sh`]). The rule integrates products of harmonics up to degree `2 nq - 1`
//! exactly, so for `nq > degree` the discrete Gram matrix of the basis is the identity and the
//! projection *is* the weighted least-squares solution over the grid (the weights are the
//! solid angles of the nodes). Every ray also counts its crossings of the surface: a surface
//! star-shaped about the centre is crossed exactly once in every direction; more crossings
//! are folds an SH radius cannot represent (reported as [`SurfaceShFit::fold_depth`]).

use super::icosphere::normalize;
use super::sh::{coefficient_count, gauss_legendre, real_basis, ShSurface};
use crate::error::{Error, Result};
use crate::mesh::{cross, dot, sub, Point, SurfaceMesh};
use rayon::prelude::*;
use std::f64::consts::PI;

/// Triangles of a surface binned by direction about a centre, for fast ray casting.
#[derive(Debug, Clone)]
pub struct RadialIndex<'a> {
    surface: &'a SurfaceMesh,
    centre: Point,
    /// Bins per cube-face edge.
    n: usize,
    /// CSR over the `6 n^2` bins: triangles of bin `b` are `tris[start[b]..start[b+1]]`.
    start: Vec<usize>,
    tris: Vec<u32>,
}

/// Cube face of direction `d` (0..6: +x, -x, +y, -y, +z, -z) and its face coordinates in
/// [-1, 1]^2.
#[inline]
fn face_coords(d: &Point) -> (usize, f64, f64) {
    let a = [d[0].abs(), d[1].abs(), d[2].abs()];
    let (axis, s) = if a[0] >= a[1] && a[0] >= a[2] {
        (0, d[0])
    } else if a[1] >= a[2] {
        (1, d[1])
    } else {
        (2, d[2])
    };
    let f = 2 * axis + usize::from(s < 0.0);
    let (u, v) = project(f, d);
    (f, u, v)
}

/// Gnomonic coordinates of `d` on face `f` (valid when `d` points into the face's
/// hemisphere).
#[inline]
fn project(f: usize, d: &Point) -> (f64, f64) {
    let axis = f / 2;
    let s = if f % 2 == 0 { 1.0 } else { -1.0 };
    let w = s * d[axis];
    let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
    (d[i] / w, d[j] / w)
}

/// One ray from the centre: its crossings of the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHits {
    /// Distinct crossings (hits closer than `1e-9` of the farthest one merged).
    pub crossings: usize,
    /// Nearest crossing \[m\] (NaN if none).
    pub near: f64,
    /// Farthest crossing \[m\] (NaN if none).
    pub far: f64,
}

impl<'a> RadialIndex<'a> {
    /// Bin the triangles of `surface` by direction from `centre` \[m\] (about 4 triangles per
    /// bin).
    pub fn new(surface: &'a SurfaceMesh, centre: Point) -> RadialIndex<'a> {
        let nt = surface.triangles.len();
        let n = (((nt as f64) / 24.0).sqrt().ceil() as usize).clamp(1, 1024);
        let nb = 6 * n * n;
        let dir = |p: &Point| sub(p, &centre);
        // Bin ranges per triangle and face: (face, i0, i1, j0, j1), inclusive.
        let ranges = |t: &[usize; 3], out: &mut Vec<(usize, usize, usize, usize, usize)>| {
            out.clear();
            let d = t.map(|v| dir(&surface.points[v]));
            for f in 0..6 {
                let axis = f / 2;
                let s = if f % 2 == 0 { 1.0 } else { -1.0 };
                let w = d.map(|x| s * x[axis]);
                if w.iter().all(|&x| x <= 0.0) {
                    continue;
                }
                let (i0, i1, j0, j1) = if w.iter().all(|&x| x > 0.0) {
                    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                    for x in &d {
                        let (u, v) = project(f, x);
                        lo = [lo[0].min(u), lo[1].min(v)];
                        hi = [hi[0].max(u), hi[1].max(v)];
                    }
                    // Widen by a rounding margin: a ray through a vertex on a bin edge must
                    // find the triangle whichever side it rounds to.
                    let e = 1e-9;
                    let (lo, hi) = ([lo[0] - e, lo[1] - e], [hi[0] + e, hi[1] + e]);
                    if lo[0] > 1.0 || lo[1] > 1.0 || hi[0] < -1.0 || hi[1] < -1.0 {
                        continue;
                    }
                    let b = |x: f64| {
                        (((x + 1.0) * 0.5 * n as f64).floor().max(0.0) as usize).min(n - 1)
                    };
                    (b(lo[0]), b(hi[0]), b(lo[1]), b(hi[1]))
                } else {
                    // Straddles the face's horizon plane. Its radial image lies in the
                    // spherical cap about its centroid direction through its vertices; the
                    // face square reaches at most acos(1/sqrt 3) from the face axis. Skip
                    // the triangle when the cap cannot reach the square, else (only for
                    // triangles spanning tens of degrees) take every bin of the face.
                    let g = normalize(&[
                        d[0][0] + d[1][0] + d[2][0],
                        d[0][1] + d[1][1] + d[2][1],
                        d[0][2] + d[1][2] + d[2][2],
                    ]);
                    let cap = d
                        .iter()
                        .map(|x| dot(&g, &normalize(x)).clamp(-1.0, 1.0).acos())
                        .fold(0.0, f64::max);
                    let from_axis = (s * g[axis]).clamp(-1.0, 1.0).acos();
                    if from_axis - cap > (1.0f64 / 3f64.sqrt()).acos() + 1e-9 {
                        continue;
                    }
                    (0, n - 1, 0, n - 1)
                };
                out.push((f, i0, i1, j0, j1));
            }
        };
        let mut count = vec![0usize; nb + 1];
        let mut buf = Vec::new();
        for t in &surface.triangles {
            ranges(t, &mut buf);
            for &(f, i0, i1, j0, j1) in &buf {
                for j in j0..=j1 {
                    for i in i0..=i1 {
                        count[f * n * n + j * n + i + 1] += 1;
                    }
                }
            }
        }
        for b in 0..nb {
            count[b + 1] += count[b];
        }
        let mut fill = count.clone();
        let mut tris = vec![0u32; count[nb]];
        for (k, t) in surface.triangles.iter().enumerate() {
            ranges(t, &mut buf);
            for &(f, i0, i1, j0, j1) in &buf {
                for j in j0..=j1 {
                    for i in i0..=i1 {
                        let b = f * n * n + j * n + i;
                        tris[fill[b]] = k as u32;
                        fill[b] += 1;
                    }
                }
            }
        }
        RadialIndex {
            surface,
            centre,
            n,
            start: count,
            tris,
        }
    }

    /// The centre rays start from \[m\].
    pub fn centre(&self) -> Point {
        self.centre
    }

    /// Crossings of the ray from the centre along the unit direction `u`, distances \[m\].
    /// `scratch` is reused between calls.
    pub fn hits_with(&self, u: &Point, scratch: &mut Vec<f64>) -> RayHits {
        let n = self.n;
        let (f, a, b) = face_coords(u);
        let bi = |x: f64| (((x + 1.0) * 0.5 * n as f64).floor().max(0.0) as usize).min(n - 1);
        let bin = f * n * n + bi(b) * n + bi(a);
        scratch.clear();
        let o = &self.centre;
        for &k in &self.tris[self.start[bin]..self.start[bin + 1]] {
            let t = &self.surface.triangles[k as usize];
            let (p0, p1, p2) = (
                &self.surface.points[t[0]],
                &self.surface.points[t[1]],
                &self.surface.points[t[2]],
            );
            let e1 = sub(p1, p0);
            let e2 = sub(p2, p0);
            let pv = cross(u, &e2);
            let det = dot(&e1, &pv);
            if det == 0.0 || !det.is_finite() {
                continue;
            }
            let inv = 1.0 / det;
            let tv = sub(o, p0);
            let bu = dot(&tv, &pv) * inv;
            let tol = 1e-12;
            if !(-tol..=1.0 + tol).contains(&bu) {
                continue;
            }
            let qv = cross(&tv, &e1);
            let bv = dot(u, &qv) * inv;
            if bv < -tol || bu + bv > 1.0 + tol {
                continue;
            }
            let t = dot(&e2, &qv) * inv;
            if t > 0.0 {
                scratch.push(t);
            }
        }
        if scratch.is_empty() {
            return RayHits {
                crossings: 0,
                near: f64::NAN,
                far: f64::NAN,
            };
        }
        scratch.sort_by(|a, b| a.total_cmp(b));
        let far = scratch[scratch.len() - 1];
        let merge = 1e-9 * far;
        let mut crossings = 1;
        for w in scratch.windows(2) {
            if w[1] - w[0] > merge {
                crossings += 1;
            }
        }
        RayHits {
            crossings,
            near: scratch[0],
            far,
        }
    }

    /// Distance \[m\] to the farthest crossing along the unit direction `u` (NaN if none).
    pub fn radius(&self, u: &Point) -> f64 {
        self.hits_with(u, &mut Vec::new()).far
    }
}

/// The result of [`fit_surface_sh`].
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceShFit {
    /// The fitted surface (centre = the fit centre) \[m\].
    pub sh: ShSurface,
    /// Mean radius `a_0^0 / sqrt(4π)` \[m\] (the degree-0 radius).
    pub mean_radius: f64,
    /// Solid-angle weighted RMS of `r_fit - r_surface` over the sampling grid \[m\].
    pub rms: f64,
    /// Largest `|r_fit - r_surface|` over the sampling grid \[m\].
    pub max_abs: f64,
    /// Direction (unit) of the largest residual.
    pub max_direction: Point,
    /// Rays cast (`nq x 2 nq`).
    pub directions: usize,
    /// Rays crossing the surface more than once (folds, overhangs).
    pub folded_directions: usize,
    /// Largest `far - near` crossing distance over the folded rays \[m\] (0 when star-shaped).
    pub fold_depth: f64,
    /// A folded direction with the deepest fold (unit), if any.
    pub fold_direction: Option<Point>,
}

impl SurfaceShFit {
    /// RMS residual relative to the mean radius.
    pub fn rms_rel(&self) -> f64 {
        self.rms / self.mean_radius
    }

    /// Largest residual relative to the mean radius.
    pub fn max_rel(&self) -> f64 {
        self.max_abs / self.mean_radius
    }

    /// Fold depth relative to the mean radius.
    pub fn fold_rel(&self) -> f64 {
        self.fold_depth / self.mean_radius
    }

    /// Check the fit against `max_error` (relative to the mean radius): fails, naming the
    /// values, when the surface is folded deeper than that about the centre (not star-shaped:
    /// rays cross it more than once) or the largest radial fit error exceeds it. `what` names
    /// the surface in the message.
    pub fn check(&self, max_error: f64, what: &str) -> Result<()> {
        self.check_folds(max_error, what)?;
        if self.max_rel() > max_error {
            let d = self.max_direction;
            return Err(Error::Model(format!(
                "{what}: the degree-{} SH fit misses the surface by up to {:.3e} m = {:.2} % of the \
                 mean radius {:.3e} m (direction [{:.3}, {:.3}, {:.3}]; RMS {:.2} %), above \
                 sh_fit.max_error = {} ({:.2} %): raise sh_fit.degree or max_error, or the \
                 surface is not star-shaped about its mass centre",
                self.sh.degree,
                self.max_abs,
                100.0 * self.max_rel(),
                self.mean_radius,
                d[0],
                d[1],
                d[2],
                100.0 * self.rms_rel(),
                crate::error::Num(max_error),
                100.0 * max_error
            )));
        }
        Ok(())
    }

    /// The fold part of [`check`](Self::check): fails when rays cross the surface more than
    /// once with crossings further apart than `max_fold` times the mean radius.
    pub fn check_folds(&self, max_fold: f64, what: &str) -> Result<()> {
        if self.fold_rel() > max_fold {
            let d = self.fold_direction.unwrap_or([0.0; 3]);
            return Err(Error::Model(format!(
                "{what}: not star-shaped about its mass centre: {} of {} rays cross the surface \
                 more than once, the deepest fold ({:.3e} m = {:.2} % of the mean radius {:.3e} m, \
                 direction [{:.3}, {:.3}, {:.3}]) exceeds the limit {} ({:.2} %, sh_fit.max_error); an SH \
                 radius cannot represent it (mesh the surface with mesher = \"gmsh\" instead); \
                 fit error RMS {:.2} %, max {:.2} %",
                self.folded_directions,
                self.directions,
                self.fold_depth,
                100.0 * self.fold_rel(),
                self.mean_radius,
                d[0],
                d[1],
                d[2],
                max_fold,
                100.0 * max_fold,
                100.0 * self.rms_rel(),
                100.0 * self.max_rel()
            )));
        }
        Ok(())
    }
}

/// Default number of Gauss-Legendre nodes for a fit to `degree`: `2 degree + 16`, enough
/// that the aliasing of the surface's detail above the fitted degree stays small.
pub fn default_quadrature(degree: usize) -> usize {
    2 * degree + 16
}

/// Largest accepted fit degree.
pub const MAX_FIT_DEGREE: usize = 60;

/// Least-squares SH fit of the closed surface `surface` \[m\] about `centre` \[m\] to `degree`,
/// sampled by `nq x 2 nq` rays (`nq > degree`; see the module docs). Each ray takes the
/// farthest crossing as the radius. Fails when a ray misses the surface (the centre is
/// outside it or the surface is open); folds are reported, not rejected (see
/// [`SurfaceShFit::check`]).
pub fn fit_surface_sh(
    surface: &SurfaceMesh,
    centre: Point,
    degree: usize,
    nq: usize,
) -> Result<SurfaceShFit> {
    if degree > MAX_FIT_DEGREE {
        return Err(Error::Model(format!(
            "sh_fit.degree = {degree}: at most {MAX_FIT_DEGREE} is supported"
        )));
    }
    if surface.triangles.is_empty() {
        return Err(Error::Model("SH fit: the surface has no triangles".into()));
    }
    let nq = nq.max(degree + 1);
    let index = RadialIndex::new(surface, centre);
    let (x, w) = gauss_legendre(nq);
    let nphi = 2 * nq;
    let dphi = 2.0 * PI / nphi as f64;
    let nodes: Vec<(Point, f64)> = x
        .iter()
        .zip(&w)
        .flat_map(|(xi, wi)| {
            let st = (1.0 - xi * xi).max(0.0).sqrt();
            (0..nphi).map(move |k| {
                let phi = dphi * k as f64;
                ([st * phi.cos(), st * phi.sin(), *xi], wi * dphi)
            })
        })
        .collect();
    let hits: Vec<RayHits> = nodes
        .par_iter()
        .map_init(Vec::new, |s, (u, _)| index.hits_with(u, s))
        .collect();
    if let Some(k) = hits.iter().position(|h| h.crossings == 0) {
        let u = nodes[k].0;
        return Err(Error::Model(format!(
            "SH fit: the ray from the centre [{:.4e}, {:.4e}, {:.4e}] m along [{:.3}, {:.3}, {:.3}] \
             misses the surface: the centre lies outside it or the surface is open",
            centre[0], centre[1], centre[2], u[0], u[1], u[2]
        )));
    }
    let nc = coefficient_count(degree);
    let coeffs = nodes
        .par_iter()
        .zip(&hits)
        .fold(
            || (vec![0.0; nc], Vec::new(), Vec::new()),
            |(mut c, mut s, mut b), ((u, wt), h)| {
                real_basis(degree, u, &mut s, &mut b);
                for (ci, y) in c.iter_mut().zip(&b) {
                    *ci += wt * h.far * y;
                }
                (c, s, b)
            },
        )
        .map(|(c, _, _)| c)
        .reduce(
            || vec![0.0; nc],
            |mut a, b| {
                a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                a
            },
        );
    let sh = ShSurface {
        centre,
        degree,
        coeffs,
    };
    let res: Vec<f64> = nodes
        .par_iter()
        .zip(&hits)
        .map_init(
            || (Vec::new(), Vec::new()),
            |(s, b), ((u, _), h)| sh.radius_with(u, s, b) - h.far,
        )
        .collect();
    let wsum: f64 = nodes.iter().map(|n| n.1).sum();
    let rms = (nodes
        .iter()
        .zip(&res)
        .map(|(n, r)| n.1 * r * r)
        .sum::<f64>()
        / wsum)
        .sqrt();
    let (kmax, max_abs) =
        res.iter().enumerate().fold(
            (0, 0.0f64),
            |(k, m), (i, r)| {
                if r.abs() > m {
                    (i, r.abs())
                } else {
                    (k, m)
                }
            },
        );
    let mut folded = 0;
    let mut fold_depth = 0.0;
    let mut fold_direction = None;
    for (n, h) in nodes.iter().zip(&hits) {
        if h.crossings > 1 {
            folded += 1;
            if h.far - h.near >= fold_depth {
                fold_depth = h.far - h.near;
                fold_direction = Some(n.0);
            }
        }
    }
    let mean_radius = sh.coeffs[0] / (4.0 * PI).sqrt();
    Ok(SurfaceShFit {
        sh,
        mean_radius,
        rms,
        max_abs,
        max_direction: normalize(&nodes[kmax].0),
        directions: nodes.len(),
        folded_directions: folded,
        fold_depth,
        fold_direction,
    })
}

//! Built-in tetrahedral mesher for star-shaped grains (no external program).
//!
//! # Layout
//! A star-shaped body is `{c + s R(u) u : 0 <= s <= 1}` for a centre `c` and a radius function
//! `R(u) > 0` of the unit direction `u`. The mesher places nodes on nested *shells*
//! `s = s_j` (scaled copies of the surface about the centre) along the directions of a
//! hierarchy of icospheres (level `k` has `20·4^k` triangles; the directions of level `k` are
//! the first `10·4^k + 2` of level `k+1`):
//!
//! * the surface shell uses level `K`, chosen so the surface edge is about `h`;
//! * between two shells of the same level, each triangle sweeps a prism split into three tets
//!   with the quad diagonals through the lowest global node id of each quad, which makes shared
//!   faces match (Dompierre, Labbé, Vallet and Camarero 1999, "How to subdivide pyramids,
//!   prisms and hexahedra into tetrahedra");
//! * where the tangential edge becomes smaller than the local target size, a *transition*
//!   layer joins a level-`k` shell (outside) to a level-`k-1` shell (inside): each coarse
//!   triangle and its four children bound three corner tets and an octahedron (split in four
//!   around its shortest diagonal); the side faces are triangulated from their edge alone, so
//!   neighbouring cells conform;
//! * the innermost shell is an icosahedron (level 0) joined to the centre by 20 cone tets,
//!   which are nearly regular (lateral edges `1`, base edges `1.05`).
//!
//! Tets are oriented on a reference sphere (`R ≡ const`), where every cell is convex, and the
//! mapped mesh is then checked: a non-positive tet is an error, never silently flipped.
//! Element size grows inwards by `grading` (size at the centre / size at the surface).
//!
//! # Directions for elongated bodies
//! Icosphere directions mapped radially onto an elongated body give stretched surface
//! triangles and lose volume at its sharp ends. The mesher therefore uses the directions
//! `normalize(A u)` of the icosphere directions `u`, with `A = Q diag(a, b, c)^γ Qᵀ` built
//! from the body's equivalent ellipsoid (same second moment about the centre, computed by
//! quadrature of the radius function) normalised to unit determinant; `γ = stretch`
//! (default 0.75). For an ellipsoid, `γ = 1` reproduces the affine image of the icosphere;
//! the default trades that (best volume) against triangle shape (a scan of `γ` in 0.4..0.9
//! on the 2.6 x 1.3 x 0.65 mm ellipsoid gave the largest minimum dihedral angles, 13.0-13.3°,
//! at 0.5-0.75, with the volume error falling below 1 % from 0.7 on). A sphere is unaffected.
//!
//! # Local refinement (contact poles)
//! Refinement points move nodes rather than add them (r-refinement): around each point's
//! direction `p` the angle `ψ` from `p` is remapped by `ψ -> ψ (q + (1 - q) w(ψ/ψ_1))`, with
//! `q = local_size / h`, `w` zero up to `1/3` then a smooth step to 1 at `1`, and `ψ_1` three
//! times the angular radius `ρ/R` of the refinement region: nodes within the region are
//! spaced about `q h`, and the ring between `ρ` and `3ρ` is coarser (up to about
//! `(2 - q) h` radially) to make room. Topology and the tet count are unchanged.
//! The map is applied to every shell with a strength fading inwards, and the mesh is
//! re-checked; `q` below 0.25 is rejected (quality would collapse).
//!
//! With `refinement_mode = "split"` the points refine by adding nodes instead (graded
//! h-refinement, [`super::bisect`]): after the layout and smoothing, every tet whose
//! longest edge exceeds the local target `size + refinement_growth (distance - radius)`
//! (the smallest over the points; `size` inside the radius) is split by longest-edge
//! bisection, new surface nodes are put on the true surface, and the mesh stays
//! conforming. Any `size` in (0, h] is accepted (tet count capped at 5 million); this is
//! how a Hertz contact zone gets several elements across its radius (tests
//! `physics_hertz.rs`).
//!
//! # Measured quality (see tests `geo_mesher.rs`)
//! | body | h | tets | min dihedral | min radius ratio | volume error |
//! | --- | --- | --- | --- | --- | --- |
//! | 1 mm sphere | 0.075 mm | 7,760 | 36.7° | 0.46 | -0.86 % |
//! | 1 mm sphere, both poles refined to h/3 (0.1 mm) | 0.075 mm | 7,760 | 18.6° | 0.36 | -0.95 % |
//! | ellipsoid 2.6 x 1.3 x 0.65 mm | 0.075 mm | 15,440 | 15.1° | 0.14 | -0.94 % |
//! | 5 synthetic grains (default spectrum, seeds 1-5) | 0.045 mm | 29,200 | 17.0-20.2° | 0.15-0.21 | -0.26..-0.29 % |
//!
//! After the layout, a quality-guarded smoothing moves only nodes next to poor tets (smallest
//! dihedral sine or twice the radius ratio below sin 35°) and only when the worst of their
//! tets improves: Laplacian targets for interior nodes and for surface nodes (which slide on
//! the surface), then a small pattern search for interior nodes; nodes inside refinement
//! cones stay put. Release build on a shared 2-core machine: the 7,760-tet sphere takes
//! about 8 ms, a 60,000-tet sphere about 0.1 s; the ellipsoid (15,440 tets) and the 29,200-tet
//! grains 0.3-0.7 s, most of it smoothing (nearly every node of the anisotropic ellipsoid
//! mesh is next to a tet below 35°).
//! The volume error is that of the polyhedral surface (nodes lie on the true surface).
//! The regular layout may bias crack paths (cracks prefer the radial prism faces); compare
//! with an unstructured (e.g. gmsh) mesh when crack patterns matter.

#![allow(clippy::needless_range_loop)]

use super::{cross, dot, norm, sub, tet_volume, Point, SurfaceMesh, TetMesh};
use crate::error::{Error, Num, Result};
use crate::geometry::icosphere::{icosphere, normalize};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A refinement region around a surface point (a contact pole).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefinementPoint {
    /// A point \[m\]; its direction from the centre is what matters.
    pub point: Point,
    /// Target element size at the point \[m\] (at least h/4).
    pub size: f64,
    /// Radius of the refined region on the surface \[m\].
    pub radius: f64,
}

/// Options of [`mesh_star_shaped`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MesherOptions {
    /// Target element size at the surface \[m\]: at most 0.78 of the body's mean radius
    /// (above it the surface would be the 20-triangle icosahedron) and at most its
    /// thinnest extent through the centre.
    pub h: f64,
    /// Element size at the centre divided by `h` (>= 1; 1 = uniform). The default 1.5 gives
    /// 7,760 tets for a 1 mm sphere at h = 0.075 mm (gmsh: 6,041); 1.0 gives 12,560.
    #[serde(default = "default_grading")]
    pub grading: f64,
    /// Local refinement around contact poles.
    #[serde(default)]
    pub refinement: Vec<RefinementPoint>,
    /// How the `refinement` points refine: `"move"` (default: r-refinement, sizes down to
    /// h/4, topology unchanged) or `"split"` (graded h-refinement by longest-edge
    /// bisection, any size > 0; see the module docs).
    #[serde(default)]
    pub refinement_mode: RefinementMode,
    /// For `"split"`: growth of the target size with the distance beyond a point's radius
    /// [-] (size + growth (distance - radius)); 0.5 doubles the size every two sizes.
    #[serde(default = "default_growth")]
    pub refinement_growth: f64,
    /// Exponent `γ` of the direction stretch (0 = icosphere directions, 1 = directions of the
    /// equivalent ellipsoid's affine map; see the module docs).
    #[serde(default = "default_stretch")]
    pub stretch: f64,
}

/// How refinement points refine (see [`MesherOptions::refinement_mode`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RefinementMode {
    /// Move nodes towards the points (r-refinement).
    #[default]
    Move,
    /// Split tets near the points (graded h-refinement).
    Split,
}

fn default_growth() -> f64 {
    0.5
}

fn default_grading() -> f64 {
    1.5
}

fn default_stretch() -> f64 {
    0.75
}

impl MesherOptions {
    /// Options with element size `h` \[m\] and the default grading.
    pub fn new(h: f64) -> Self {
        MesherOptions {
            h,
            grading: default_grading(),
            refinement: Vec::new(),
            refinement_mode: RefinementMode::Move,
            refinement_growth: default_growth(),
            stretch: default_stretch(),
        }
    }
}

/// Quality of a tet mesh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeshQuality {
    /// Number of nodes.
    pub nodes: usize,
    /// Number of tets.
    pub tets: usize,
    /// Number of boundary triangles.
    pub surface_triangles: usize,
    /// Smallest dihedral angle over all tets \[deg\].
    pub min_dihedral_deg: f64,
    /// Largest dihedral angle \[deg\].
    pub max_dihedral_deg: f64,
    /// Smallest radius ratio `3 r_in / r_circ` (1 for a regular tet).
    pub min_radius_ratio: f64,
    /// Mean radius ratio.
    pub mean_radius_ratio: f64,
    /// Smallest tet volume [m^3] (> 0 for a valid mesh).
    pub min_volume: f64,
    /// Mesh volume [m^3].
    pub volume: f64,
    /// Volume enclosed by the input surface [m^3].
    pub reference_volume: f64,
    /// `(volume - reference_volume) / reference_volume`.
    pub volume_error: f64,
}

/// Dihedral angles (6, radians) and radius ratio of the tet `x`.
pub fn tet_shape(x: &[Point; 4]) -> ([f64; 6], f64) {
    const FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];
    let mut n = [[0.0; 3]; 4];
    let mut area = [0.0; 4];
    for (k, f) in FACES.iter().enumerate() {
        let c = cross(&sub(&x[f[1]], &x[f[0]]), &sub(&x[f[2]], &x[f[0]]));
        let a = norm(&c);
        area[k] = 0.5 * a;
        n[k] = if a > 0.0 {
            [c[0] / a, c[1] / a, c[2] / a]
        } else {
            c
        };
    }
    let mut dih = [0.0; 6];
    let mut e = 0;
    for i in 0..4 {
        for j in (i + 1)..4 {
            // Faces opposite i and j share the edge between the two other vertices.
            dih[e] = std::f64::consts::PI - dot(&n[i], &n[j]).clamp(-1.0, 1.0).acos();
            e += 1;
        }
    }
    let v = tet_volume(&x[0], &x[1], &x[2], &x[3]);
    let r_in = 3.0 * v / area.iter().sum::<f64>();
    let l = |i: usize, j: usize| norm(&sub(&x[i], &x[j]));
    let (p, q, r) = (l(0, 1) * l(2, 3), l(0, 2) * l(1, 3), l(0, 3) * l(1, 2));
    let prod = (p + q + r) * (p + q - r) * (p - q + r) * (-p + q + r);
    let r_circ = prod.max(0.0).sqrt() / (24.0 * v.abs().max(f64::MIN_POSITIVE));
    (dih, 3.0 * r_in / r_circ)
}

/// Quality figures of `mesh` against the volume `reference_volume` [m^3] of its intended
/// shape.
pub fn mesh_quality(mesh: &TetMesh, reference_volume: f64) -> MeshQuality {
    let mut q = MeshQuality {
        nodes: mesh.points.len(),
        tets: mesh.tets.len(),
        surface_triangles: mesh.triangles.len(),
        min_dihedral_deg: 180.0,
        max_dihedral_deg: 0.0,
        min_radius_ratio: f64::INFINITY,
        mean_radius_ratio: 0.0,
        min_volume: f64::INFINITY,
        volume: 0.0,
        reference_volume,
        volume_error: 0.0,
    };
    for t in &mesh.tets {
        let x = [
            mesh.points[t[0]],
            mesh.points[t[1]],
            mesh.points[t[2]],
            mesh.points[t[3]],
        ];
        let (dih, rr) = tet_shape(&x);
        for d in dih {
            q.min_dihedral_deg = q.min_dihedral_deg.min(d.to_degrees());
            q.max_dihedral_deg = q.max_dihedral_deg.max(d.to_degrees());
        }
        q.min_radius_ratio = q.min_radius_ratio.min(rr);
        q.mean_radius_ratio += rr;
        let v = tet_volume(&x[0], &x[1], &x[2], &x[3]);
        q.min_volume = q.min_volume.min(v);
        q.volume += v;
    }
    q.mean_radius_ratio /= mesh.tets.len().max(1) as f64;
    q.volume_error = (q.volume - reference_volume) / reference_volume;
    q
}

/// Icosphere levels `0..=k`: directions of level `k` and, per level, the triangles and the
/// midpoint node of each triangle edge (`t[e]`-`t[e+1]`) in the next level.
struct Hierarchy {
    dirs: Vec<Point>,
    tris: Vec<Vec<[usize; 3]>>,
    mids: Vec<Vec<[usize; 3]>>,
}

impl Hierarchy {
    fn new(k: usize) -> Hierarchy {
        let levels: Vec<SurfaceMesh> = (0..=k).map(|l| icosphere(l as u32)).collect();
        let mids = (0..k)
            .map(|l| {
                (0..levels[l].triangles.len())
                    .map(|t| levels[l + 1].triangles[4 * t + 3])
                    .collect()
            })
            .collect();
        Hierarchy {
            dirs: levels[k].points.clone(),
            tris: levels.iter().map(|m| m.triangles.clone()).collect(),
            mids,
        }
    }
    fn nverts(level: usize) -> usize {
        10 * 4usize.pow(level as u32) + 2
    }
}

/// Mean icosphere edge angle at level `k` \[rad\] (level 0: 1.107).
fn edge_angle(k: usize) -> f64 {
    1.107_148_7 / 2f64.powi(k as i32)
}

/// Icosphere level of the surface for mean radius `rbar` and size `h` \[m\] (surface edge
/// `≈ 1.1 rbar / 2^k ≈ h`).
fn surface_level(rbar: f64, h: f64) -> usize {
    (1.1 * rbar / h).log2().round().max(0.0) as usize
}

/// The largest `h` \[m\] for mean radius `rbar` at which [`surface_level`] is 1 (80
/// surface triangles), not the icosahedron of level 0: `1.1 rbar / h` rounds its log2
/// down to 0 below √2.
fn max_h(rbar: f64) -> f64 {
    // A hair inside the bound, so that the h named in the message is accepted whichever
    // way the rounding of log2 at exactly √2 goes.
    1.1 * rbar / std::f64::consts::SQRT_2 * (1.0 - 1e-9)
}

/// Largest surface level (327,680 surface triangles).
const MAX_LEVEL: usize = 7;

/// Shells `(s, level)` from the surface (s = 1) inwards; the last one is the core icosahedron.
fn plan_shells(rbar: f64, opts: &MesherOptions) -> Vec<(f64, usize)> {
    let h_at = |s: f64| opts.h * (1.0 + (opts.grading - 1.0) * (1.0 - s));
    let k_surf = surface_level(rbar, opts.h);
    let mut shells = vec![(1.0, k_surf)];
    let (mut s, mut k) = (1.0f64, k_surf);
    // Layer thickness / tangential edge, and the coarse-edge / size ratio that triggers a
    // transition (chosen for dihedral angles, see the tests).
    // (A scan over 0.5..0.8 and 1.3..1.8 on the 1 mm sphere and the 2.6 mm ellipsoid gave
    // the best minimum dihedral angles at 0.8 and 1.45.)
    const ALPHA: f64 = 0.8;
    const COARSEN: f64 = 1.45;
    loop {
        let t = s * rbar * edge_angle(k);
        let hs = h_at(s);
        if k == 0 {
            if t <= 1.6 * hs || s < 0.3 {
                break;
            }
            s -= ALPHA * t / rbar;
        } else if 2.0 * t * (1.0 - ALPHA * edge_angle(k)) <= COARSEN * h_at(s - ALPHA * t / rbar) {
            // The coarse edge on the inner shell of the would-be transition layer is small
            // enough for the local size there.
            s -= ALPHA * t / rbar;
            k -= 1;
        } else {
            s -= ALPHA * t / rbar;
        }
        shells.push((s, k));
    }
    shells
}

/// The direction map `u -> normalize(A u)`, `A = Q diag(a,b,c)^γ Qᵀ` from the equivalent
/// ellipsoid of the body (second moment `M = ∫ x xᵀ dV = V/5 Q diag(a²,b²,c²) Qᵀ`, moments
/// by the product rule of [`star_volume`]).
fn direction_warp(radius: &dyn Fn(&Point) -> f64, gamma: f64) -> Result<impl Fn(&Point) -> Point> {
    if !(gamma.is_finite() && (0.0..=1.0).contains(&gamma)) {
        return Err(Error::Model(format!(
            "mesher: `stretch` = {}: must be in [0, 1]",
            Num(gamma)
        )));
    }
    let (x, w) = crate::geometry::sh::gauss_legendre(32);
    let nphi = 64;
    let mut vol = 0.0;
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    for (xi, wi) in x.iter().zip(&w) {
        let st = (1.0 - xi * xi).max(0.0).sqrt();
        for k in 0..nphi {
            let phi = 2.0 * std::f64::consts::PI * k as f64 / nphi as f64;
            let u = [st * phi.cos(), st * phi.sin(), *xi];
            let r = radius(&u);
            if !(r.is_finite() && r > 0.0) {
                return Err(Error::Model(format!(
                    "mesher: the radius along direction {u:?} is {r}: the surface must be star-shaped about the centre"
                )));
            }
            vol += wi * r.powi(3) / 3.0;
            let f = wi * r.powi(5) / 5.0;
            for i in 0..3 {
                for j in 0..3 {
                    m[(i, j)] += f * u[i] * u[j];
                }
            }
        }
    }
    // Centroid offsets are ignored: the map is about the mesher centre.
    let eig = nalgebra::SymmetricEigen::new(m);
    let mut axes = [0.0; 3];
    for k in 0..3 {
        axes[k] = (5.0 * eig.eigenvalues[k].max(0.0) / vol).sqrt();
    }
    let gm = (axes[0] * axes[1] * axes[2]).cbrt();
    let d = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::from_fn(|k, _| {
        (axes[k] / gm).powf(gamma)
    }));
    let a = eig.eigenvectors * d * eig.eigenvectors.transpose();
    Ok(move |u: &Point| {
        let v = a * nalgebra::Vector3::new(u[0], u[1], u[2]);
        normalize(&[v[0], v[1], v[2]])
    })
}

/// Smooth step `w(x)` on [0, 1]: 0 at 0, 1 at 1, zero slope at both ends.
pub(crate) fn smooth_step(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Check the refinement point `rp` for element size `h` about `centre` (`split`: the
/// h-refinement bounds, size in (0, h]; else the r-refinement ones, size in [h/4, h]) and,
/// for r-refinement, return the angle map's (unit direction p, q = size / h, psi_1 =
/// min(3 radius / R(p), 1.5)) with `surface_radius` R along p (module docs). The error
/// names the field and its value (`.size = ...: must ...`), for the caller to prefix.
pub(crate) fn refinement_map(
    rp: &RefinementPoint,
    centre: &Point,
    h: f64,
    split: bool,
    surface_radius: impl Fn(&Point) -> f64,
) -> std::result::Result<Option<(Point, f64, f64)>, String> {
    let d = sub(&rp.point, centre);
    let dn = norm(&d);
    let q = rp.size / h;
    // Relative to h: a centre fitted to a mesh is off by rounding.
    if !(dn > 1e-9 * h && dn.is_finite()) {
        return Err(format!(".point = {:?} is at the centre", rp.point));
    }
    if split {
        if !(q.is_finite() && q > 0.0 && q <= 1.0) {
            return Err(format!(
                ".size = {} m: must be > 0 and at most h = {} m",
                Num(rp.size),
                Num(h)
            ));
        }
    } else if !(q.is_finite() && (0.25..=1.0).contains(&q)) {
        return Err(format!(
            ".size = {} m: must be between h/4 and h ({} .. {} m)",
            Num(rp.size),
            Num(h / 4.0),
            Num(h)
        ));
    }
    if !(rp.radius.is_finite() && rp.radius > 0.0) {
        return Err(format!(".radius = {}: must be > 0 [m]", Num(rp.radius)));
    }
    if split {
        return Ok(None);
    }
    let p = normalize(&d);
    Ok(Some((
        p,
        q,
        (3.0 * rp.radius / surface_radius(&p)).min(1.5),
    )))
}

/// Rotate direction `u` towards `p` by the r-refinement map (module docs), with strength
/// `str` in [0, 1] (1 at the surface).
pub(crate) fn refine_direction(u: &Point, p: &Point, q: f64, psi1: f64, strength: f64) -> Point {
    let c = dot(u, p).clamp(-1.0, 1.0);
    let psi = c.acos();
    if psi >= psi1 || psi < 1e-14 {
        return *u;
    }
    let q = 1.0 - strength * (1.0 - q);
    // Plateau of size q h out to psi1/3 (the refinement radius), then a smooth ramp back.
    let new = psi * (q + (1.0 - q) * smooth_step((3.0 * psi / psi1 - 1.0) / 2.0));
    // Tangent towards u at p.
    let t = [u[0] - c * p[0], u[1] - c * p[1], u[2] - c * p[2]];
    let tn = normalize(&t);
    let (sn, cn) = new.sin_cos();
    normalize(&[
        cn * p[0] + sn * tn[0],
        cn * p[1] + sn * tn[1],
        cn * p[2] + sn * tn[2],
    ])
}

/// Mesh the star-shaped body `{centre + s R(u) u, 0 <= s <= 1}` \[m\]; `radius` maps a unit
/// direction to `R(u)` \[m\] and must be positive and finite. The reference volume of the
/// quality report is `(1/3) ∮ R^3 dΩ` by a 64 x 128 Gauss-Legendre product rule.
/// Boundary triangles (outward CCW, tag 1) and the node set `"surface"` are filled in; every
/// tet has tag 1.
pub fn mesh_star_shaped(
    centre: Point,
    radius: &dyn Fn(&Point) -> f64,
    opts: &MesherOptions,
) -> Result<(TetMesh, MeshQuality)> {
    let reference = star_volume(radius);
    mesh_impl(centre, radius, opts, reference)
}

/// Mesh the body enclosed by a closed surface that is star-shaped about `centre` \[m\]: the
/// radius along each mesher direction is found by casting a ray from the centre against the
/// triangles (the farthest hit). The reference volume is the surface's enclosed volume.
pub fn mesh_star_surface(
    surface: &SurfaceMesh,
    centre: Point,
    opts: &MesherOptions,
) -> Result<(TetMesh, MeshQuality)> {
    let reference = crate::geometry::measures::surface_volume(surface);
    let f = |u: &Point| ray_cast(surface, &centre, u);
    mesh_impl(centre, &f, opts, reference)
}

/// Distance \[m\] from `o` along the unit `u` to the farthest triangle hit (NaN if none).
pub fn ray_cast(surface: &SurfaceMesh, o: &Point, u: &Point) -> f64 {
    let mut best = f64::NAN;
    for t in &surface.triangles {
        let (a, b, c) = (
            &surface.points[t[0]],
            &surface.points[t[1]],
            &surface.points[t[2]],
        );
        let e1 = sub(b, a);
        let e2 = sub(c, a);
        let pv = cross(u, &e2);
        let det = dot(&e1, &pv);
        if det.abs() < 1e-300 {
            continue;
        }
        let inv = 1.0 / det;
        let tv = sub(o, a);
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
        let dist = dot(&e2, &qv) * inv;
        if dist > 0.0 && (best.is_nan() || dist > best) {
            best = dist;
        }
    }
    best
}

/// `(1/3) ∮ R^3 dΩ` [m^3] by a 64 x 128 Gauss-Legendre x trapezoid product rule.
pub fn star_volume(radius: &dyn Fn(&Point) -> f64) -> f64 {
    let (x, w) = crate::geometry::sh::gauss_legendre(64);
    let nphi = 128;
    let mut acc = 0.0;
    for (xi, wi) in x.iter().zip(&w) {
        let st = (1.0 - xi * xi).max(0.0).sqrt();
        for k in 0..nphi {
            let phi = 2.0 * std::f64::consts::PI * k as f64 / nphi as f64;
            let r = radius(&[st * phi.cos(), st * phi.sin(), *xi]);
            acc += wi * r * r * r;
        }
    }
    acc * 2.0 * std::f64::consts::PI / nphi as f64 / 3.0
}

fn mesh_impl(
    centre: Point,
    radius: &dyn Fn(&Point) -> f64,
    opts: &MesherOptions,
    reference_volume: f64,
) -> Result<(TetMesh, MeshQuality)> {
    if !(opts.h.is_finite() && opts.h > 0.0) {
        return Err(Error::Model(format!(
            "mesher: `h` = {}: must be a finite length > 0 [m]",
            Num(opts.h)
        )));
    }
    if !(opts.grading.is_finite() && opts.grading >= 1.0) {
        return Err(Error::Model(format!(
            "mesher: `grading` = {}: must be a finite number >= 1",
            Num(opts.grading)
        )));
    }
    // Mean radius from a coarse sampling.
    let probe = icosphere(2);
    let mut r3 = 0.0;
    let mut radii = Vec::with_capacity(probe.points.len());
    for u in &probe.points {
        let r = radius(u);
        if !(r.is_finite() && r > 0.0) {
            return Err(Error::Model(format!(
                "mesher: the radius along direction {u:?} is {r}: the surface must be star-shaped about the centre {centre:?}"
            )));
        }
        r3 += r * r * r;
        radii.push(r);
    }
    let rbar = (r3 / probe.points.len() as f64).cbrt();
    // The thinnest extent through the centre, r(u) + r(-u) over the probe directions
    // (an icosphere holds every direction's antipode).
    let (thinnest, thin_dir) = probe
        .points
        .iter()
        .enumerate()
        .filter_map(|(i, u)| {
            let j = probe.points.iter().position(|v| dot(u, v) < -1.0 + 1e-9)?;
            Some((radii[i] + radii[j], *u))
        })
        .fold(
            (f64::INFINITY, [0.0; 3]),
            |a, b| if b.0 < a.0 { b } else { a },
        );
    // The coarsest surface is level 0, the icosahedron: 20 triangles and 20 cone tets,
    // which lose about 40 % of a sphere's volume (39.5 % inscribed; the mesher gives
    // -38.9 % on a sphere and -39.8 % on the 1.2 x 0.9 x 0.6 mm ellipsoid). That does not
    // resolve the grain, so an `h` that would give it (surface edge 1.1 rbar / 2^k ≈ h
    // rounds to k = 0 above h = 1.1 rbar / √2 ≈ 0.78 rbar, e.g. 0.39 d for a sphere of
    // diameter d) is refused. Level 1 (80 triangles, 160 tets, -12 % on a sphere) is
    // the coarsest kept: the coarse shipped studies use it (h = 0.3 mm on the 1 mm sphere).
    if surface_level(rbar, opts.h) == 0 {
        return Err(Error::Model(format!(
            "mesher: `h` = {} m is too large for a body of mean radius {rbar:.4e} m: the mesh would be an icosahedron of 20 tets, about 40 % short of the volume; h must be at most {:.4e} m (0.78 of the mean radius: 80 surface triangles)",
            Num(opts.h),
            max_h(rbar)
        )));
    }
    // An element larger than the grain's thinnest extent cannot resolve that extent:
    // the surface nodes on both sides are joined across it with no layer between, and
    // the flat side is cut off. Measured on a 2 x 2 x 0.1 mm ellipsoid: h = 0.05 and
    // 0.09 mm (below the 0.1 mm thickness) lose 2.2 % of the volume, h = 0.12 mm loses
    // 8.3 % and h = 0.25 mm 26 %. (For a sphere this bound is h <= d, never reached
    // before the one above.)
    if opts.h > thinnest {
        return Err(Error::Model(format!(
            "mesher: `h` = {} m is larger than the body's thinnest extent through its centre, {thinnest:.4e} m (along direction [{:.3}, {:.3}, {:.3}]): elements larger than that do not resolve it and cut off its flat sides; h must be at most {thinnest:.4e} m",
            Num(opts.h),
            thin_dir[0],
            thin_dir[1],
            thin_dir[2]
        )));
    }
    if surface_level(rbar, opts.h) > MAX_LEVEL {
        return Err(Error::Model(format!(
            "mesher: `h` = {} m is too small for a body of mean radius {rbar:.4e} m: it would need more than {} surface triangles",
            Num(opts.h),
            20 * 4usize.pow(MAX_LEVEL as u32)
        )));
    }
    let warp = direction_warp(radius, opts.stretch)?;
    let shells = plan_shells(rbar, opts);
    log::debug!("mesher shells (s, level): {shells:?}");
    let k_surf = shells[0].1;
    let hier = Hierarchy::new(k_surf);
    // Refinement: per point (direction, q, psi1).
    let mut refs = Vec::new();
    let split = opts.refinement_mode == RefinementMode::Split;
    if split && !(opts.refinement_growth.is_finite() && opts.refinement_growth > 0.0) {
        return Err(Error::Model(format!(
            "mesher: `refinement_growth` = {}: must be a finite number > 0",
            Num(opts.refinement_growth)
        )));
    }
    for (i, rp) in opts.refinement.iter().enumerate() {
        refs.extend(
            refinement_map(rp, &centre, opts.h, split, radius).map_err(|m| {
                // `.size = ...: must ...`: name the key in backquotes, as above.
                Error::Model(match m.split_once(" = ") {
                    Some((field, rest)) => format!("mesher: `refinement[{i}]{field}` = {rest}"),
                    None => format!("mesher: refinement[{i}]{m}"),
                })
            })?,
        );
    }
    // Node ids: centre 0, then shells from the innermost outwards.
    let ns = shells.len();
    let mut offset = vec![0usize; ns];
    let mut next = 1usize;
    for j in (0..ns).rev() {
        offset[j] = next;
        next += Hierarchy::nverts(shells[j].1);
    }
    let nnodes = next;
    // Surface radius per direction, after refinement maps (per shell strength).
    let mut points = vec![centre; nnodes];
    let mut reference = vec![[0.0; 3]; nnodes];
    let mut r_cache: Vec<Option<(Point, f64)>> = vec![None; hier.dirs.len()];
    for j in 0..ns {
        let (s, k) = shells[j];
        let strength = smooth_step((s - 0.3) / 0.7);
        for v in 0..Hierarchy::nverts(k) {
            let mut u = warp(&hier.dirs[v]);
            for &(p, q, psi1) in &refs {
                u = refine_direction(&u, &p, q, psi1, strength);
            }
            let r = if refs.is_empty() {
                if r_cache[v].is_none() {
                    r_cache[v] = Some((u, radius(&u)));
                }
                r_cache[v].map(|c| c.1).unwrap_or(f64::NAN)
            } else {
                radius(&u)
            };
            if !(r.is_finite() && r > 0.0) {
                return Err(Error::Model(format!(
                    "mesher: the radius along direction {u:?} is {r}: the surface must be star-shaped about the centre {centre:?}"
                )));
            }
            let id = offset[j] + v;
            points[id] = [
                centre[0] + s * r * u[0],
                centre[1] + s * r * u[1],
                centre[2] + s * r * u[2],
            ];
            let d0 = hier.dirs[v];
            reference[id] = [s * d0[0], s * d0[1], s * d0[2]];
        }
    }
    let mut tets: Vec<[usize; 4]> = Vec::new();
    for j in 0..ns - 1 {
        let (_, ko) = shells[j];
        let (_, ki) = shells[j + 1];
        let (oo, oi) = (offset[j], offset[j + 1]);
        if ko == ki {
            for t in &hier.tris[ko] {
                let p = [
                    oi + t[0],
                    oi + t[1],
                    oi + t[2],
                    oo + t[0],
                    oo + t[1],
                    oo + t[2],
                ];
                split_prism(&p, &mut tets);
            }
        } else {
            for (ti, t) in hier.tris[ki].iter().enumerate() {
                let m = hier.mids[ki][ti];
                let (a, b, c) = (oi + t[0], oi + t[1], oi + t[2]);
                let (a2, b2, c2) = (oo + t[0], oo + t[1], oo + t[2]);
                let (mab, mbc, mca) = (oo + m[0], oo + m[1], oo + m[2]);
                tets.push([a, a2, mab, mca]);
                tets.push([b, b2, mbc, mab]);
                tets.push([c, c2, mca, mbc]);
                // Octahedron a b c mab mbc mca, split around its shortest diagonal.
                let diag = [
                    norm(&sub(&points[a], &points[mbc])),
                    norm(&sub(&points[b], &points[mca])),
                    norm(&sub(&points[c], &points[mab])),
                ];
                let rot = (0..3)
                    .min_by(|&x, &y| diag[x].total_cmp(&diag[y]))
                    .unwrap_or(0);
                let corners = [a, b, c];
                let mids = [mab, mbc, mca];
                let x = corners[rot];
                let y = corners[(rot + 1) % 3];
                let z = corners[(rot + 2) % 3];
                let mxy = mids[rot];
                let myz = mids[(rot + 1) % 3];
                let mzx = mids[(rot + 2) % 3];
                tets.push([x, myz, y, mxy]);
                tets.push([x, myz, mxy, mzx]);
                tets.push([x, myz, mzx, z]);
                tets.push([x, myz, z, y]);
            }
        }
    }
    let core = offset[ns - 1];
    for t in &hier.tris[shells[ns - 1].1] {
        tets.push([0, core + t[0], core + t[1], core + t[2]]);
    }
    // Orient on the reference sphere, then check the mapped mesh.
    for t in &mut tets {
        let v = tet_volume(
            &reference[t[0]],
            &reference[t[1]],
            &reference[t[2]],
            &reference[t[3]],
        );
        if v < 0.0 {
            t.swap(2, 3);
        }
    }
    let bad: Vec<usize> = (0..tets.len())
        .filter(|&i| {
            let t = tets[i];
            tet_volume(&points[t[0]], &points[t[1]], &points[t[2]], &points[t[3]]) <= 0.0
        })
        .collect();
    if !bad.is_empty() {
        return Err(Error::Model(format!(
            "mesher: {} of {} tets are not positive after mapping to the surface (first: tet {}); \
             the surface is too far from star-shaped about {centre:?} for h = {} m, or the refinement is too strong",
            bad.len(),
            tets.len(),
            bad[0],
            Num(opts.h)
        )));
    }
    let o = offset[0];
    let mut on_surface = vec![false; nnodes];
    for f in on_surface.iter_mut().skip(o) {
        *f = true;
    }
    // Smoothing would undo the r-refinement: freeze every node inside a refinement cone.
    let frozen: Vec<bool> = points
        .iter()
        .map(|x| {
            let u = normalize(&sub(x, &centre));
            refs.iter()
                .any(|(p, _, psi1)| dot(&u, p).clamp(-1.0, 1.0).acos() < *psi1)
        })
        .collect();
    let project = |x: &Point| -> Option<Point> {
        let u = normalize(&sub(x, &centre));
        let r = radius(&u);
        (r.is_finite() && r > 0.0).then(|| {
            [
                centre[0] + r * u[0],
                centre[1] + r * u[1],
                centre[2] + r * u[2],
            ]
        })
    };
    smooth(
        &mut points,
        &tets,
        &on_surface,
        &frozen,
        &project,
        SMOOTHING_SWEEPS,
    );
    let triangles: Vec<[usize; 3]> = hier.tris[k_surf]
        .iter()
        .map(|t| [o + t[0], o + t[1], o + t[2]])
        .collect();
    let mut node_sets = BTreeMap::new();
    node_sets.insert(
        "surface".to_string(),
        (o..o + Hierarchy::nverts(k_surf)).collect(),
    );
    let mut mesh = TetMesh {
        points,
        tet_tags: vec![1; tets.len()],
        tets,
        triangle_tags: vec![1; triangles.len()],
        triangles,
        node_sets,
        element_sets: BTreeMap::new(),
    };
    if split && !opts.refinement.is_empty() {
        // Graded h-refinement: target size grows linearly beyond each point's radius.
        let g = opts.refinement_growth;
        let size = |x: &Point| {
            opts.refinement
                .iter()
                .map(|rp| rp.size + g * (norm(&sub(x, &rp.point)) - rp.radius).max(0.0))
                .fold(f64::INFINITY, f64::min)
        };
        super::bisect::refine_longest_edge(&mut mesh, &size, &project, MAX_SPLIT_TETS)?;
    }
    let q = mesh_quality(&mesh, reference_volume);
    Ok((mesh, q))
}

/// Largest mesh the split refinement may produce.
const MAX_SPLIT_TETS: usize = 5_000_000;

/// Sweeps of quality-guarded smoothing of the interior nodes.
const SMOOTHING_SWEEPS: usize = 6;

/// Quality of a tet for smoothing: the smaller of the smallest sine of its dihedral angles
/// (penalises both small and near-flat angles) and [`RR_WEIGHT`] times its radius ratio;
/// non-positive volume gives -1.
fn smoothing_quality(x: &[Point; 4]) -> f64 {
    if tet_volume(&x[0], &x[1], &x[2], &x[3]) <= 0.0 {
        return -1.0;
    }
    // Outward face normals; the sine of the dihedral angle between faces i and j is
    // |n_i × n_j| for unit normals (no trigonometric calls).
    const FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];
    let mut n = [[0.0; 3]; 4];
    let mut areas = [0.0; 4];
    for (k, f) in FACES.iter().enumerate() {
        let c = cross(&sub(&x[f[1]], &x[f[0]]), &sub(&x[f[2]], &x[f[0]]));
        let l = norm(&c);
        areas[k] = 0.5 * l;
        n[k] = [c[0] / l, c[1] / l, c[2] / l];
    }
    let mut q = f64::INFINITY;
    for i in 0..4 {
        for j in (i + 1)..4 {
            q = q.min(norm(&cross(&n[i], &n[j])));
        }
    }
    q.min(RR_WEIGHT * radius_ratio(x, &areas))
}

/// Weight of the radius ratio in [`smoothing_quality`]: 2 lets it act only on tets much
/// flatter or longer than their dihedral angles show (needles, spindles).
const RR_WEIGHT: f64 = 2.0;

/// Radius ratio `3 r_in / r_circ` of the tet `x` (1 for a regular tet), given its four face
/// areas.
fn radius_ratio(x: &[Point; 4], areas: &[f64; 4]) -> f64 {
    let v = tet_volume(&x[0], &x[1], &x[2], &x[3]);
    let r_in = 3.0 * v / (areas[0] + areas[1] + areas[2] + areas[3]);
    let l = |i: usize, j: usize| norm(&sub(&x[i], &x[j]));
    let (p, q, r) = (l(0, 1) * l(2, 3), l(0, 2) * l(1, 3), l(0, 3) * l(1, 2));
    let prod = (p + q + r) * (p + q - r) * (p - q + r) * (-p + q + r);
    let r_circ = prod.max(0.0).sqrt() / (24.0 * v);
    3.0 * r_in / r_circ
}

/// Nodes whose worst tet quality is above this are left alone (sin 35°).
const SMOOTHING_SKIP: f64 = 0.574;
/// Smallest gain of the worst quality for a move to count (keeps the sweeps from creeping).
const MIN_GAIN: f64 = 1e-3;

/// Nodes whose worst tet quality stays below this after the Laplacian step also get the
/// pattern search (sin 20°).
const PATTERN_BELOW: f64 = 0.342;

/// Quality-guarded Laplacian smoothing (Gauss-Seidel over nodes in id order, so it is
/// deterministic): each node next to a poor tet tries the centroid of its edge neighbours
/// and the halfway point, and moves only if the worst [`smoothing_quality`] of its tets
/// improves. Surface nodes use their surface neighbours only and are projected back onto the
/// surface radially (`project`), so they stay on it. Every accepted move keeps all tets
/// positive. `frozen` nodes never move.
fn smooth(
    points: &mut [Point],
    tets: &[[usize; 4]],
    on_surface: &[bool],
    frozen: &[bool],
    project: &dyn Fn(&Point) -> Option<Point>,
    sweeps: usize,
) {
    let n = points.len();
    // Node -> tets (CSR).
    let mut start = vec![0usize; n + 1];
    for t in tets {
        for &v in t {
            start[v + 1] += 1;
        }
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut adj = vec![0usize; start[n]];
    for (ti, t) in tets.iter().enumerate() {
        for &v in t {
            adj[fill[v]] = ti;
            fill[v] += 1;
        }
    }
    let worst = |points: &[Point], v: usize| -> f64 {
        adj[start[v]..start[v + 1]]
            .iter()
            .map(|&ti| {
                let t = tets[ti];
                smoothing_quality(&[points[t[0]], points[t[1]], points[t[2]], points[t[3]]])
            })
            .fold(f64::INFINITY, f64::min)
    };
    for _ in 0..sweeps {
        let mut moved = false;
        for v in 0..n {
            if frozen[v] || start[v] == start[v + 1] {
                continue;
            }
            let q0 = worst(points, v);
            if q0 > SMOOTHING_SKIP {
                continue;
            }
            // Centroid of the distinct edge neighbours (each tet contributes its 3 others;
            // repeats weight neighbours by shared tets, which is fine for a target point).
            let mut c = [0.0; 3];
            let mut cnt = 0.0;
            for &ti in &adj[start[v]..start[v + 1]] {
                for &w in &tets[ti] {
                    if w != v && (!on_surface[v] || on_surface[w]) {
                        for k in 0..3 {
                            c[k] += points[w][k];
                        }
                        cnt += 1.0;
                    }
                }
            }
            if cnt == 0.0 {
                continue;
            }
            let c = [c[0] / cnt, c[1] / cnt, c[2] / cnt];
            let old = points[v];
            let mut best = (q0, old);
            for f in [1.0, 0.5] {
                let mut x = [
                    old[0] + f * (c[0] - old[0]),
                    old[1] + f * (c[1] - old[1]),
                    old[2] + f * (c[2] - old[2]),
                ];
                if on_surface[v] {
                    match project(&x) {
                        Some(p) => x = p,
                        None => continue,
                    }
                }
                points[v] = x;
                let q = worst(points, v);
                if q > best.0 + MIN_GAIN {
                    best = (q, points[v]);
                }
            }
            points[v] = best.1;
            // Pattern search (interior nodes only: on the surface it would trade volume for
            // shape) where the Laplacian target left a poor tet: steps of 0.15 and 0.05
            // times the mean distance to the neighbours along
            // the coordinate axes, greedy on the worst quality.
            if best.0 < PATTERN_BELOW && !on_surface[v] {
                let mut lavg = 0.0;
                for &ti in &adj[start[v]..start[v + 1]] {
                    for &w in &tets[ti] {
                        lavg += norm(&sub(&points[w], &old));
                    }
                }
                lavg /= 3.0 * (start[v + 1] - start[v]) as f64;
                for step in [0.15, 0.05] {
                    for k in 0..6 {
                        let cur = best.1;
                        let mut x = cur;
                        x[k / 2] += if k % 2 == 0 {
                            step * lavg
                        } else {
                            -step * lavg
                        };
                        if on_surface[v] {
                            match project(&x) {
                                Some(p) => x = p,
                                None => continue,
                            }
                        }
                        points[v] = x;
                        let q = worst(points, v);
                        if q > best.0 + MIN_GAIN {
                            best = (q, x);
                        }
                        points[v] = best.1;
                    }
                }
            }
            moved |= best.1 != old;
        }
        if !moved {
            break;
        }
    }
}

/// Split the prism `p` (inner triangle `p[0..3]`, outer `p[3..6]`, `p[i+3]` above `p[i]`)
/// into three tets whose quad diagonals pass through the lowest id of each quad
/// (Dompierre et al. 1999, table 2). Orientation is fixed by the caller.
fn split_prism(p: &[usize; 6], out: &mut Vec<[usize; 4]>) {
    const ROT: [[usize; 6]; 6] = [
        [0, 1, 2, 3, 4, 5],
        [1, 2, 0, 4, 5, 3],
        [2, 0, 1, 5, 3, 4],
        [3, 5, 4, 0, 2, 1],
        [4, 3, 5, 1, 0, 2],
        [5, 4, 3, 2, 1, 0],
    ];
    let imin = (0..6).min_by_key(|&i| p[i]).unwrap_or(0);
    let v: [usize; 6] = std::array::from_fn(|i| p[ROT[imin][i]]);
    if v[1].min(v[5]) < v[2].min(v[4]) {
        out.push([v[0], v[1], v[2], v[5]]);
        out.push([v[0], v[1], v[5], v[4]]);
        out.push([v[0], v[4], v[5], v[3]]);
    } else {
        out.push([v[0], v[1], v[2], v[4]]);
        out.push([v[0], v[4], v[2], v[5]]);
        out.push([v[0], v[4], v[5], v[3]]);
    }
}

//! r-refinement of a spherical mesh read from a file, around contact poles.
//!
//! The built-in mesher refines its own meshes around `refinement` points by moving nodes
//! towards them (`mesher` module docs, "Local refinement"). This applies the same map to
//! a mesh from a file (`grain.refinement` with `grain.mesh`), so that a given mesh, for
//! instance the Gmsh reference sphere, keeps its topology and tet count and gets finer
//! where the tools touch it: every node at distance `r` from the centre in direction `u`
//! moves to `r u'`, where `u'` is `u` rotated towards each point's direction by the
//! mesher's angle map `psi -> psi (q + (1 - q) w(psi / psi_1))` (`q` = size / h, `h` the
//! mean boundary edge length of the file's mesh, `psi_1` three times the angular radius
//! of the region), with a strength fading from 1 at the surface to 0 at 30 % of the radius.
//!
//! Nodes move on spheres about the centre, so boundary nodes stay on the surface only if
//! the surface is a sphere: a mesh whose boundary nodes are not all at one distance from
//! their least-squares sphere centre (within 1e-3 relative) is rejected. A map that folds a tet
//! (sizes far below the local spacing) is an error naming the tets; the quality of the
//! result is reported.

use super::mesher::{
    mesh_quality, refine_direction, refinement_map, smooth_step, MeshQuality, RefinementPoint,
};
use super::topology::boundary_surface;
use super::{norm, sub, Point, TetMesh};
use crate::error::{Error, Result};

/// Largest spread of the boundary-node radii, relative to their mean, of a sphere.
const SPHERE_TOLERANCE: f64 = 1e-3;

/// What [`refine_sphere_mesh`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereRefinement {
    /// Centre \[m\] (the least-squares sphere through the boundary nodes).
    pub centre: Point,
    /// Mean radius of the boundary nodes \[m\].
    pub radius: f64,
    /// Mean boundary edge length of the input mesh \[m\] (the `h` of `size / h`).
    pub h: f64,
    /// Quality before and after.
    pub before: MeshQuality,
    /// Quality after the map.
    pub after: MeshQuality,
    /// Nodes the map moved (those within `psi_1` of a point and beyond 0.3 R).
    pub moved: usize,
}

/// Move the nodes of the spherical `mesh` towards the `points` (module docs).
pub fn refine_sphere_mesh(
    mesh: &mut TetMesh,
    points: &[RefinementPoint],
) -> Result<SphereRefinement> {
    let err = |m: String| Error::Model(format!("grain.refinement: {m}"));
    let surface = boundary_surface(mesh).map_err(|e| match e {
        Error::Model(m) => err(m),
        other => other,
    })?;
    let boundary = &surface.points;
    let mut edge_sum = 0.0;
    for tri in &surface.triangles {
        for k in 0..3 {
            // Each boundary edge is seen from its two faces: the mean is unchanged.
            edge_sum += norm(&sub(&boundary[tri[k]], &boundary[tri[(k + 1) % 3]]));
        }
    }
    let edges = 3 * surface.triangles.len();
    if boundary.is_empty() {
        return Err(err("the mesh has no boundary".into()));
    }
    let centre = sphere_centre(boundary).ok_or_else(|| {
        err("the boundary nodes do not determine a sphere (coplanar or too few)".into())
    })?;
    let radii: Vec<f64> = boundary.iter().map(|p| norm(&sub(p, &centre))).collect();
    let radius = radii.iter().sum::<f64>() / radii.len() as f64;
    let (rmin, rmax) = radii
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    if radius.is_nan() || radius <= 0.0 || (rmax - rmin) > SPHERE_TOLERANCE * radius {
        return Err(err(format!(
            "needs a spherical grain (nodes move on spheres about the centre): the boundary \
             nodes lie {rmin:.6e} to {rmax:.6e} m from the centre {centre:?} (spread {:.2e} of \
             the mean radius, limit {SPHERE_TOLERANCE:e}); refine a generated grain with its \
             generator's `mesh.refinement` instead",
            (rmax - rmin) / radius
        )));
    }
    let h = edge_sum / edges as f64;
    let mut refs = Vec::new();
    for (i, rp) in points.iter().enumerate() {
        refs.extend(
            refinement_map(rp, &centre, h, false, |_| radius).map_err(|m| {
                err(format!(
                    "[{i}]{m} (h = {h:.4e} m, the mesh's mean boundary edge)"
                ))
            })?,
        );
    }
    let reference_volume = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    let before = mesh_quality(mesh, reference_volume);
    let mut moved = 0;
    for x in mesh.points.iter_mut() {
        let d = sub(x, &centre);
        let r = norm(&d);
        if r == 0.0 {
            continue;
        }
        let strength = smooth_step((r / radius - 0.3) / 0.7);
        if strength == 0.0 {
            continue;
        }
        let u0 = [d[0] / r, d[1] / r, d[2] / r];
        let mut u = u0;
        for &(p, q, psi1) in &refs {
            u = refine_direction(&u, &p, q, psi1, strength);
        }
        if u != u0 {
            *x = [0, 1, 2].map(|k| centre[k] + r * u[k]);
            moved += 1;
        }
    }
    let (inverted, degenerate) = mesh.bad_tets(1e-12);
    if !degenerate.is_empty() || !inverted.is_empty() {
        let ids: Vec<usize> = inverted
            .iter()
            .chain(&degenerate)
            .copied()
            .take(20)
            .collect();
        return Err(err(format!(
            "the map folds {} tet(s) (tet indices in the file's order, 0-based, first 20: \
             {ids:?}): choose a larger `size` or `radius`",
            inverted.len() + degenerate.len()
        )));
    }
    let after = mesh_quality(mesh, reference_volume);
    Ok(SphereRefinement {
        centre,
        radius,
        h,
        before,
        after,
        moved,
    })
}

/// Centre of the least-squares sphere through `points`: |x|^2 = 2 c . x + (R^2 - |c|^2)
/// is linear in (c, R^2 - |c|^2); exact for points on a sphere. None when the normal
/// equations are singular (fewer than 4 points, or all in a plane).
fn sphere_centre(points: &[Point]) -> Option<Point> {
    // Relative to the mean and in units of the RMS distance from it, for conditioning
    // (the normal equations in metres would scale like 1/R^2).
    let n = points.len() as f64;
    let m = [0, 1, 2].map(|k| points.iter().map(|p| p[k]).sum::<f64>() / n);
    let rms = (points
        .iter()
        .map(|p| {
            let d = sub(p, &m);
            d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        })
        .sum::<f64>()
        / n)
        .sqrt();
    if !(rms > 0.0 && rms.is_finite()) {
        return None;
    }
    let mut a = nalgebra::Matrix4::<f64>::zeros();
    let mut b = nalgebra::Vector4::<f64>::zeros();
    for p in points {
        let d = sub(p, &m).map(|v| v / rms);
        let row = nalgebra::Vector4::new(2.0 * d[0], 2.0 * d[1], 2.0 * d[2], 1.0);
        a += row * row.transpose();
        b += row * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    }
    // A pivot below 1e-12 of the (order-one) matrix: the points do not fix a sphere.
    let lu = a.lu();
    let u = lu.u();
    if (0..4).any(|i| u[(i, i)].abs() < 1e-12 * a.norm()) {
        return None;
    }
    let c = lu.solve(&b)?;
    let c = [m[0] + rms * c[0], m[1] + rms * c[1], m[2] + rms * c[2]];
    c.iter().all(|v| v.is_finite()).then_some(c)
}

//! Per-vertex curvatures of a closed triangulated surface from one-ring discrete operators
//! (Meyer, Desbrun, Schröder and Barr 2003, "Discrete differential-geometry operators for
//! triangulated 2-manifolds").
//!
//! * Mixed Voronoi area `A_i` of every vertex (Voronoi region for non-obtuse triangles,
//!   half or a quarter of the triangle area for obtuse ones);
//! * mean curvature from the cotangent Laplacian,
//!   `K(x_i) = 1/(2 A_i) Σ_j (cot α_ij + cot β_ij)(x_i - x_j) = 2 H n`, signed positive where
//!   the surface is convex (a sphere of radius R has `H = 1/R`);
//! * Gaussian curvature from the angle deficit `K_g = (2π - Σ θ_j) / A_i`. Its area-weighted
//!   sum `Σ K_g A_i = 2π χ` holds exactly (discrete Gauss-Bonnet), `4π` for a closed surface
//!   of genus 0;
//! * principal curvatures `k1,2 = H ± sqrt(max(H² - K_g, 0))`, curvedness
//!   `k_C = sqrt((k1² + k2²)/2)`.
//!
//! All curvatures in 1/m, areas in m^2.

use crate::mesh::{cross, dot, norm, sub, SurfaceMesh};
use serde::{Deserialize, Serialize};

/// Curvatures at every vertex of a surface.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct VertexCurvatures {
    /// Mixed Voronoi area per vertex [m^2].
    pub area: Vec<f64>,
    /// Mean curvature `k_M = (k1 + k2)/2` [1/m], positive where convex.
    pub mean: Vec<f64>,
    /// Gaussian curvature `k_g = k1 k2` (angle deficit / area) [1/m^2].
    pub gaussian: Vec<f64>,
    /// Larger principal curvature [1/m].
    pub k1: Vec<f64>,
    /// Smaller principal curvature [1/m].
    pub k2: Vec<f64>,
    /// Curvedness `sqrt((k1^2 + k2^2)/2)` [1/m].
    pub curvedness: Vec<f64>,
}

/// One-ring curvature estimates at every vertex of a closed, consistently oriented
/// (outward CCW) surface. Vertices in no triangle get zero area and zero curvatures.
pub fn vertex_curvatures(surface: &SurfaceMesh) -> VertexCurvatures {
    let n = surface.points.len();
    let p = &surface.points;
    let mut area = vec![0.0; n];
    let mut lap = vec![[0.0f64; 3]; n];
    let mut angle_sum = vec![0.0; n];
    let mut normal = vec![[0.0f64; 3]; n];
    for t in &surface.triangles {
        let x = [p[t[0]], p[t[1]], p[t[2]]];
        let fnrm = cross(&sub(&x[1], &x[0]), &sub(&x[2], &x[0]));
        let tri_area = 0.5 * norm(&fnrm);
        if tri_area <= 0.0 {
            continue;
        }
        // Angle and cotangent at each corner.
        let mut ang = [0.0; 3];
        let mut cot = [0.0; 3];
        for k in 0..3 {
            let u = sub(&x[(k + 1) % 3], &x[k]);
            let v = sub(&x[(k + 2) % 3], &x[k]);
            let c = dot(&u, &v);
            let s = norm(&cross(&u, &v));
            ang[k] = s.atan2(c);
            cot[k] = c / s;
        }
        let obtuse = ang.iter().position(|&a| a > std::f64::consts::FRAC_PI_2);
        for k in 0..3 {
            let i = t[k];
            let j = t[(k + 1) % 3];
            let l = t[(k + 2) % 3];
            angle_sum[i] += ang[k];
            for c in 0..3 {
                normal[i][c] += fnrm[c];
            }
            // Edge (i, j) is opposite corner l, edge (i, l) opposite corner j.
            let cij = cot[(k + 2) % 3];
            let cil = cot[(k + 1) % 3];
            let eij = sub(&p[i], &p[j]);
            let eil = sub(&p[i], &p[l]);
            for c in 0..3 {
                lap[i][c] += cij * eij[c] + cil * eil[c];
            }
            area[i] += match obtuse {
                None => (dot(&eij, &eij) * cij + dot(&eil, &eil) * cil) / 8.0,
                Some(o) if o == k => tri_area / 2.0,
                Some(_) => tri_area / 4.0,
            };
        }
    }
    let mut out = VertexCurvatures {
        area: area.clone(),
        mean: vec![0.0; n],
        gaussian: vec![0.0; n],
        k1: vec![0.0; n],
        k2: vec![0.0; n],
        curvedness: vec![0.0; n],
    };
    for i in 0..n {
        if area[i] <= 0.0 {
            continue;
        }
        // lap = Σ (cot α + cot β)(x_i - x_j) = 2 A (2 H n) with n the outward normal.
        let k = [
            lap[i][0] / (2.0 * area[i]),
            lap[i][1] / (2.0 * area[i]),
            lap[i][2] / (2.0 * area[i]),
        ];
        let sign = if dot(&k, &normal[i]) >= 0.0 {
            1.0
        } else {
            -1.0
        };
        let h = sign * norm(&k) / 2.0;
        let g = (2.0 * std::f64::consts::PI - angle_sum[i]) / area[i];
        let d = (h * h - g).max(0.0).sqrt();
        out.mean[i] = h;
        out.gaussian[i] = g;
        out.k1[i] = h + d;
        out.k2[i] = h - d;
        out.curvedness[i] = ((out.k1[i].powi(2) + out.k2[i].powi(2)) / 2.0).sqrt();
    }
    out
}

//! One-ring curvatures against closed forms (sphere, ellipsoid) and discrete Gauss-Bonnet.

use fdem_core::geometry::curvature::vertex_curvatures;
use fdem_core::geometry::generators::{ellipsoid_surface, sphere_surface};
use fdem_core::geometry::synthetic::{synthetic_grain, SyntheticSpectrum};
use std::f64::consts::PI;

#[test]
fn sphere_curvedness_is_one_over_radius() {
    let s = sphere_surface(1e-3, 3).unwrap();
    assert_eq!(s.triangles.len(), 1280);
    let c = vertex_curvatures(&s);
    for i in 0..s.points.len() {
        // Brief: curvedness 1/R = 2 mm^-1 = 2000 m^-1 within 0.5 % at every vertex.
        assert!(
            (c.curvedness[i] / 2000.0 - 1.0).abs() < 5e-3,
            "vertex {i}: {}",
            c.curvedness[i]
        );
        assert!((c.mean[i] / 2000.0 - 1.0).abs() < 5e-3);
        assert!(
            c.mean[i] > 0.0,
            "convex surface has positive mean curvature"
        );
    }
}

/// Closed-form principal curvatures of the ellipsoid x²/a² + y²/b² + z²/c² = 1 at a point
/// on it: K = 1/(a²b²c² q²), |H| = (a²+b²+c² - |x|²)/(2 a²b²c² q^{3/2}), q = Σ x_i²/a_i⁴.
fn ellipsoid_curvatures(p: &[f64; 3], ax: [f64; 3]) -> (f64, f64) {
    let (a2, b2, c2) = (ax[0] * ax[0], ax[1] * ax[1], ax[2] * ax[2]);
    let q = p[0] * p[0] / (a2 * a2) + p[1] * p[1] / (b2 * b2) + p[2] * p[2] / (c2 * c2);
    let k = 1.0 / (a2 * b2 * c2 * q * q);
    let r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
    let h = (a2 + b2 + c2 - r2) / (2.0 * a2 * b2 * c2 * q.powf(1.5));
    let d = (h * h - k).max(0.0).sqrt();
    (h + d, h - d)
}

#[test]
fn ellipsoid_curvedness_at_tips_and_on_average() {
    let ax = [0.6e-3, 0.5e-3, 0.4e-3];
    for level in [3u32, 4] {
        let s = ellipsoid_surface([2.0 * ax[0], 2.0 * ax[1], 2.0 * ax[2]], level).unwrap();
        let c = vertex_curvatures(&s);
        // The six axis tips are vertices (midpoints of icosahedron edges, level >= 1).
        let mut tips = 0;
        let mut worst_tip: f64 = 0.0;
        for (i, p) in s.points.iter().enumerate() {
            for k in 0..3 {
                let others_zero = (0..3)
                    .filter(|&j| j != k)
                    .all(|j| p[j].abs() < 1e-12 * ax[0]);
                if others_zero {
                    tips += 1;
                    // At the a-tip the principal curvatures are a/b² and a/c² (and cyclically).
                    let (j, l) = ((k + 1) % 3, (k + 2) % 3);
                    let k1 = ax[k] / (ax[j] * ax[j]);
                    let k2 = ax[k] / (ax[l] * ax[l]);
                    let kc = ((k1 * k1 + k2 * k2) / 2.0).sqrt();
                    let err = (c.curvedness[i] / kc - 1.0).abs();
                    worst_tip = worst_tip.max(err);
                    // Brief: within 7 % at the tips.
                    assert!(
                        err < 0.07,
                        "level {level} tip {k}: {} vs {kc}",
                        c.curvedness[i]
                    );
                }
            }
        }
        assert_eq!(tips, 6);
        // Mean curvedness: vertex average of the estimate against the vertex average of the
        // closed form at the same vertices (brief: within 1 %); also report the mean absolute
        // per-vertex relative error.
        let mut est = 0.0;
        let mut exact = 0.0;
        let mut abs_rel = 0.0;
        for (i, p) in s.points.iter().enumerate() {
            let (k1, k2) = ellipsoid_curvatures(p, ax);
            let kc = ((k1 * k1 + k2 * k2) / 2.0).sqrt();
            est += c.curvedness[i];
            exact += kc;
            abs_rel += (c.curvedness[i] / kc - 1.0).abs();
        }
        let n = s.points.len() as f64;
        let mean_err = (est - exact) / exact;
        println!(
            "ellipsoid level {level}: worst tip error {worst_tip:.4}, mean curvedness error {mean_err:.5}, mean |per-vertex error| {:.4}",
            abs_rel / n
        );
        assert!(mean_err.abs() < 0.01);
    }
}

#[test]
fn gauss_bonnet_holds_exactly() {
    // Σ K_g A = Σ (2π - Σθ) = 2π(V - E + F) = 4π for any closed genus-0 triangulation.
    let surfaces = [
        sphere_surface(1e-3, 3).unwrap(),
        ellipsoid_surface([2.6e-3, 1.3e-3, 0.65e-3], 3).unwrap(),
        synthetic_grain(4, &SyntheticSpectrum::default())
            .unwrap()
            .surface_mesh(4),
    ];
    for s in &surfaces {
        let c = vertex_curvatures(s);
        let total: f64 = c.gaussian.iter().zip(&c.area).map(|(g, a)| g * a).sum();
        assert!((total - 4.0 * PI).abs() < 1e-9, "{total}");
        // Mixed areas tile the surface exactly (Meyer et al.).
        let area: f64 = s
            .triangles
            .iter()
            .map(|t| {
                let (a, b, cc) = (s.points[t[0]], s.points[t[1]], s.points[t[2]]);
                let u = fdem_core::mesh::sub(&b, &a);
                let v = fdem_core::mesh::sub(&cc, &a);
                0.5 * fdem_core::mesh::norm(&fdem_core::mesh::cross(&u, &v))
            })
            .sum();
        let mixed: f64 = c.area.iter().sum();
        assert!((mixed - area).abs() < 1e-12 * area);
    }
}

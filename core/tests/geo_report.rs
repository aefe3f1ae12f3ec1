//! The shape report: diameters, loading directions, serialisation.

#![allow(clippy::needless_range_loop)]

use fdem_core::geometry::generators::{ellipsoid_surface, sphere_surface};
use fdem_core::geometry::report::{hemisphere_spiral, shape_report, ShapeReport};
use fdem_core::mesh::{dot, norm, sub};

#[test]
fn sphere_report() {
    let s = sphere_surface(1e-3, 3).unwrap();
    let r = shape_report(&s, 30);
    assert_eq!(r.vertices, 642);
    // Every vertex pairs with its antipode: 321 diameters, each exactly 2R (rounding).
    assert_eq!(r.diameters.len(), 321);
    for d in &r.diameters {
        assert!((d.length - 1e-3).abs() < 1e-15);
        // Combined curvedness of two vertices of curvedness 2000 m^-1 (0.5 %, see geo_curvature).
        assert!((d.k_com / 2000.0 - 1.0).abs() < 5e-3);
    }
    assert!((r.gauss_bonnet - 1.0).abs() < 1e-10);
    assert_eq!(r.directions.len(), 33);
    for d in &r.directions {
        let a = sub(&s.points[d.vertex_a], &r.centre);
        let b = sub(&s.points[d.vertex_b], &r.centre);
        assert!(dot(&a, &d.direction) > 0.0 && dot(&b, &d.direction) < 0.0);
        // Vertices nearest the line: within one edge angle (0.14 rad at 1,280 triangles) of
        // it, so the chord is within 1 - cos(0.14) = 1 % of the diameter.
        assert!(
            d.distance <= 1e-3 + 1e-15 && d.distance > 0.99e-3,
            "{}",
            d.distance
        );
    }
    // Equivalent diameter of the inscribed polyhedron: (0.99139)^(1/3) of 1 mm.
    assert!((r.equivalent_diameter / 1e-3 - 0.991_393_842_6f64.cbrt()).abs() < 1e-9);
}

#[test]
fn ellipsoid_report_principal_directions() {
    let dims = [2.6e-3, 1.3e-3, 0.65e-3];
    let s = ellipsoid_surface(dims, 3).unwrap();
    let r = shape_report(&s, 30);
    for k in 0..3 {
        assert!((r.principal_dimensions[k] - dims[k]).abs() < 1e-15);
    }
    assert!((r.elongation - 0.5).abs() < 1e-12 && (r.flatness - 0.5).abs() < 1e-12);
    // The principal-axis directions hit the axis tips exactly: distance = the dimension.
    for (k, name) in ["L", "I", "S"].iter().enumerate() {
        let d = r
            .directions
            .iter()
            .find(|d| d.label == format!("principal-{name}"))
            .unwrap();
        assert!(
            (d.distance - dims[k]).abs() < 1e-15,
            "{name}: {}",
            d.distance
        );
        // k_com at the tips of the long axis: both tips have curvedness from the closed form
        // a/b², a/c² (7 % as in geo_curvature).
        if k == 0 {
            let (a, b, c): (f64, f64, f64) = (1.3e-3, 0.65e-3, 0.325e-3);
            let kc = (((a / (b * b)).powi(2) + (a / (c * c)).powi(2)) / 2.0).sqrt();
            assert!((d.k_com / kc - 1.0).abs() < 0.07);
        }
    }
    let json = serde_json::to_string(&r).unwrap();
    let back: ShapeReport = serde_json::from_str(&json).unwrap();
    // serde_json's default float parser may differ from the printed value by an ulp.
    assert_eq!(back.diameters.len(), r.diameters.len());
    assert_eq!(back.directions.len(), r.directions.len());
    assert!((back.volume / r.volume - 1.0).abs() < 1e-15);
    for (a, b) in back.diameters.iter().zip(&r.diameters) {
        assert_eq!((a.vertex_a, a.vertex_b), (b.vertex_a, b.vertex_b));
        assert!((a.k_com / b.k_com - 1.0).abs() < 1e-15);
    }
}

#[test]
fn spiral_directions_cover_the_hemisphere_evenly() {
    let axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let n = 30;
    let d = hemisphere_spiral(n, &axes);
    // Each direction stands for a diameter: the angle between diameters i, j is
    // acos(|u_i·u_j|). Equal-area points on a hemisphere (area 2π) are about
    // sqrt(2π/n) = 0.46 rad apart; demand the closest pair to be at least half that and no
    // direction to leave the hemisphere.
    let mut min_sep = f64::INFINITY;
    for i in 0..n {
        assert!((norm(&d[i]) - 1.0).abs() < 1e-15 && d[i][2] > 0.0);
        for j in 0..i {
            min_sep = min_sep.min(dot(&d[i], &d[j]).abs().min(1.0).acos());
        }
    }
    println!("closest pair of 30 diameters: {min_sep:.3} rad");
    assert!(min_sep > 0.5 * (2.0 * std::f64::consts::PI / n as f64).sqrt());
    // Equal areas: the mean of z over the hemisphere is 1/2 (uniform density on z).
    let mean_z: f64 = d.iter().map(|u| u[2]).sum::<f64>() / n as f64;
    assert!((mean_z - 0.5).abs() < 1e-12);
}

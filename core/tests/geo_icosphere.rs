//! Icosphere counts, orientation, and antipodal partners.

use fdem_core::geometry::icosphere::{
    antipodes, antipodes_about, icosphere, icosphere_triangle_count,
};
use fdem_core::geometry::measures::surface_volume;
use fdem_core::mesh::{cross, dot, norm, sub};

#[test]
fn counts_and_unit_radius() {
    for k in 0..=4u32 {
        let m = icosphere(k);
        // Closed form: 20 * 4^k triangles, 10 * 4^k + 2 vertices (Euler: V - E + F = 2).
        assert_eq!(m.triangles.len(), 20 * 4usize.pow(k));
        assert_eq!(m.triangles.len(), icosphere_triangle_count(k));
        assert_eq!(m.points.len(), 10 * 4usize.pow(k) + 2);
        for p in &m.points {
            // Every vertex is normalised: |p| = 1 to rounding.
            assert!((norm(p) - 1.0).abs() < 1e-15);
        }
    }
}

#[test]
fn outward_ccw_orientation() {
    let m = icosphere(3);
    for t in &m.triangles {
        let (a, b, c) = (m.points[t[0]], m.points[t[1]], m.points[t[2]]);
        let n = cross(&sub(&b, &a), &sub(&c, &a));
        let centroid = [
            (a[0] + b[0] + c[0]) / 3.0,
            (a[1] + b[1] + c[1]) / 3.0,
            (a[2] + b[2] + c[2]) / 3.0,
        ];
        // The normal of a CCW-from-outside triangle points away from the centre.
        assert!(dot(&n, &centroid) > 0.0);
    }
    // Enclosed volume is positive and below the sphere's (inscribed polyhedron); for 1,280
    // triangles it is 0.99139 of 4π/3 (independent Python computation of the same polyhedron).
    let v = surface_volume(&m) / (4.0 * std::f64::consts::PI / 3.0);
    assert!((v - 0.991_393_842_6).abs() < 1e-9, "{v}");
}

#[test]
fn every_vertex_has_its_antipode() {
    for k in 0..=4u32 {
        let m = icosphere(k);
        let a = antipodes(&m);
        for (i, &j) in a.iter().enumerate() {
            let (p, q) = (m.points[i], m.points[j]);
            // Exactly opposite up to rounding of the normalisation (central symmetry).
            assert!(
                norm(&[p[0] + q[0], p[1] + q[1], p[2] + q[2]]) < 1e-14,
                "k {k} vertex {i}"
            );
            assert_eq!(a[j], i, "partner relation is an involution");
        }
    }
}

#[test]
fn antipodes_survive_radial_mapping_about_a_centre() {
    // Map the icosphere radially by a non-symmetric radius about an off-origin centre: the
    // partner is still the vertex of the opposite icosphere direction.
    let ico = icosphere(3);
    let c = [0.3, -0.2, 0.1];
    let mut m = ico.clone();
    for p in &mut m.points {
        let r = 1.0 + 0.3 * p[0] + 0.1 * p[1] * p[2];
        *p = [c[0] + r * p[0], c[1] + r * p[1], c[2] + r * p[2]];
    }
    let a = antipodes_about(&m, &c);
    let b = antipodes(&ico);
    assert_eq!(a, b);
}

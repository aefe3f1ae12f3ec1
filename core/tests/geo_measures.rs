//! Mass properties and principal frames against closed forms and against each other.

#![allow(clippy::needless_range_loop)]

use fdem_core::geometry::generators::ellipsoid_surface;
use fdem_core::geometry::icosphere::icosphere;
use fdem_core::geometry::measures::{
    principal_frame, surface_mass_properties, tet_mass_properties,
};
use fdem_core::geometry::synthetic::{synthetic_grain, SyntheticSpectrum};
use fdem_core::mesh::mesher::{mesh_star_shaped, MesherOptions};
use fdem_core::mesh::SurfaceMesh;
use std::f64::consts::PI;

fn rotate(m: &mut SurfaceMesh, r: &[[f64; 3]; 3], shift: [f64; 3]) {
    for p in &mut m.points {
        let q = *p;
        for i in 0..3 {
            p[i] = r[i][0] * q[0] + r[i][1] * q[1] + r[i][2] * q[2] + shift[i];
        }
    }
}

fn rotation() -> [[f64; 3]; 3] {
    // Rotation by 0.9 rad about (1, 2, 2)/3 (Rodrigues).
    let (x, y, z) = (1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0);
    let (s, c) = 0.9f64.sin_cos();
    let t = 1.0 - c;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

#[test]
fn ellipsoid_mass_properties_follow_the_affine_map() {
    let (a, b, c) = (1.3e-3, 0.65e-3, 0.325e-3);
    let ico = surface_mass_properties(&icosphere(4));
    let e = surface_mass_properties(&ellipsoid_surface([2.0 * a, 2.0 * b, 2.0 * c], 4).unwrap());
    // Linear map diag(a, b, c): volume scales by abc exactly; the icosphere's second moment is
    // isotropic (icosahedral symmetry), m 1, so the ellipsoid's is m diag(a², b², c²) and
    // I_xx = m (b² + c²) etc. Tolerances: rounding.
    assert!((e.volume - a * b * c * ico.volume).abs() < 1e-12 * e.volume);
    let m = ico.inertia[0][0] / 2.0;
    let expect = [
        m * (b * b + c * c),
        m * (a * a + c * c),
        m * (a * a + b * b),
    ];
    for k in 0..3 {
        assert!((e.inertia[k][k] / (a * b * c) - expect[k]).abs() < 1e-10 * expect[k]);
    }
    // Against the smooth ellipsoid, I_xx = V (b² + c²)/5: the 5,120-triangle polyhedron is
    // within 0.5 % (its volume deficit is 0.22 %, the second moment's about twice that).
    let v = 4.0 * PI * a * b * c / 3.0;
    assert!((e.inertia[0][0] / (v * (b * b + c * c) / 5.0) - 1.0).abs() < 5e-3);
    assert!(e.centre.iter().all(|x| x.abs() < 1e-18));
}

#[test]
fn principal_frame_of_a_rotated_shifted_ellipsoid() {
    let dims = [2.6e-3, 1.3e-3, 0.65e-3];
    let mut s = ellipsoid_surface(dims, 3).unwrap();
    let r = rotation();
    let shift = [1e-3, -2e-3, 0.5e-3];
    rotate(&mut s, &r, shift);
    let props = surface_mass_properties(&s);
    for k in 0..3 {
        assert!((props.centre[k] - shift[k]).abs() < 1e-15, "centre");
    }
    let f = principal_frame(&props, &s.points);
    for k in 0..3 {
        // The axis tips are vertices, so the extents are exactly the dimensions (rounding).
        assert!(
            (f.dimensions[k] - dims[k]).abs() < 1e-15,
            "{:?}",
            f.dimensions
        );
        // Axis k is the rotated coordinate axis k (up to sign).
        let col = [r[0][k], r[1][k], r[2][k]];
        let d = fdem_core::mesh::dot(&col, &f.axes[k]).abs();
        assert!((d - 1.0).abs() < 1e-12);
    }
}

#[test]
fn tet_mesh_and_surface_agree() {
    // Two independent computations of the same body: tets of the mesher against the
    // divergence theorem on its boundary; agree to rounding.
    let g = synthetic_grain(9, &SyntheticSpectrum::default()).unwrap();
    let centre = [0.2e-3, 0.1e-3, -0.3e-3];
    let f = |u: &[f64; 3]| g.radius(u);
    let (m, _) = mesh_star_shaped(centre, &f, &MesherOptions::new(0.1e-3)).unwrap();
    let t = tet_mass_properties(&m);
    let s = surface_mass_properties(&SurfaceMesh {
        points: m.points.clone(),
        triangles: m.triangles.clone(),
    });
    assert!((t.volume - s.volume).abs() < 1e-12 * s.volume);
    let scale = t.inertia[0][0].abs();
    for i in 0..3 {
        assert!((t.centre[i] - s.centre[i]).abs() < 1e-15);
        for j in 0..3 {
            assert!((t.inertia[i][j] - s.inertia[i][j]).abs() < 1e-10 * scale);
        }
    }
}

//! r-refinement of a spherical mesh file around a contact pole (`mesh::sphere_refine`),
//! checked against the closed form of the angle map on the Gmsh reference sphere.

use fdem_core::mesh::mesher::RefinementPoint;
use fdem_core::mesh::sphere_refine::refine_sphere_mesh;
use fdem_core::mesh::topology::{Facets, LOCAL_FACES};
use fdem_core::mesh::{norm, sub, TetMesh};
use std::path::Path;

fn reference_sphere() -> TetMesh {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/meshes/sphere_h75um.msh");
    fdem_core::io::read_mesh(&p, 1.0)
        .unwrap_or_else(|e| panic!("{e}"))
        .0
}

/// Boundary nodes and the mean boundary edge, computed here from the facets (not taken
/// from the function under test).
fn boundary(mesh: &TetMesh) -> (Vec<bool>, f64) {
    let f = Facets::of(mesh).unwrap_or_else(|e| panic!("{e}"));
    let mut on = vec![false; mesh.points.len()];
    let (mut sum, mut n) = (0.0, 0usize);
    for &(t, lf) in &f.boundary {
        let tri = LOCAL_FACES[lf].map(|k| mesh.tets[t][k]);
        for k in 0..3 {
            on[tri[k]] = true;
            sum += norm(&sub(&mesh.points[tri[k]], &mesh.points[tri[(k + 1) % 3]]));
            n += 1;
        }
    }
    (on, sum / n as f64)
}

fn angle_from_pole(x: &[f64; 3]) -> f64 {
    // Angle from +z through atan2 (accurate near the pole, unlike acos).
    (x[0].hypot(x[1])).atan2(x[2])
}

/// The map of the module docs with one point at the +z pole, `q = size / h`, `psi_1 =
/// 3 radius / R`: every node closer to the pole than psi_1/3 moves to q_s times its angle,
/// q_s = 1 - w (1 - q) with the strength w = smoothstep((r/R - 0.3)/0.7) of its radius r
/// (q on the surface); nodes at psi_1 or beyond and nodes within 0.3 R of the centre stay;
/// every node keeps its distance from the centre; the topology is the file's; the report
/// counts exactly the nodes within psi_1 beyond 0.3 R as moved. Tolerances: angles 1e-9 relative (atan2 and the map's acos/sin/cos round at
/// 1e-16 relative; the smallest angle considered is 1e-3 rad), positions 1e-12 of R.
#[test]
fn reference_sphere_pole_follows_the_angle_map() {
    let mesh0 = reference_sphere();
    let (on, h) = boundary(&mesh0);
    let r_sphere = 0.5e-3;
    let q = 1.0 / 3.0;
    // A wide region, so that the plateau (psi_1 / 3: 150 um of arc) holds surface nodes.
    let radius = 150e-6;
    let psi1 = 3.0 * radius / r_sphere;
    let mut mesh = mesh0.clone();
    let rep = refine_sphere_mesh(
        &mut mesh,
        &[RefinementPoint {
            point: [0.0, 0.0, r_sphere],
            size: q * h,
            radius,
        }],
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(norm(&rep.centre) < 1e-12 * r_sphere, "{:?}", rep.centre);
    assert!((rep.radius - r_sphere).abs() < 1e-12 * r_sphere);
    assert!((rep.h - h).abs() < 1e-12 * h);
    assert_eq!(mesh.tets, mesh0.tets);
    assert_eq!(mesh.points.len(), mesh0.points.len());
    let (mut plateau, mut interior, mut outside, mut inner) = (0, 0, 0, 0);
    let mut expect_moved = 0;
    for (v, (x0, x)) in mesh0.points.iter().zip(&mesh.points).enumerate() {
        let (r0, r) = (norm(x0), norm(x));
        assert!((r - r0).abs() < 1e-12 * r_sphere, "node {v}: r {r0} -> {r}");
        let (a0, a) = (angle_from_pole(x0), angle_from_pole(x));
        if a0 >= psi1 || r0 < 0.3 * r_sphere {
            assert!(norm(&sub(x, x0)) < 1e-12 * r_sphere, "node {v} moved");
            if r0 < 0.3 * r_sphere {
                inner += 1;
            } else {
                outside += 1;
            }
        } else {
            if a0 > 1e-14 {
                expect_moved += 1;
            }
            if a0 < psi1 / 3.0 && a0 > 1e-3 {
                let x = ((r0 / r_sphere - 0.3) / 0.7).clamp(0.0, 1.0);
                let q_s = 1.0 - x * x * (3.0 - 2.0 * x) * (1.0 - q);
                assert!((a - q_s * a0).abs() < 1e-9 * a0, "node {v}: {a0} -> {a}");
                if on[v] {
                    plateau += 1;
                } else {
                    interior += 1;
                }
            }
        }
        // Nowhere does a node move away from the pole.
        assert!(a <= a0 + 1e-12, "node {v}: {a0} -> {a}");
    }
    // The closed form was checked on real nodes of each kind.
    assert!(
        plateau >= 3 && interior >= 3 && outside > 1000 && inner > 0,
        "{plateau} {interior} {outside} {inner}"
    );
    assert_eq!(rep.moved, expect_moved);
    // Every tet stays positive; the quality report matches the mesh.
    let (inv, deg) = mesh.bad_tets(1e-12);
    assert!(inv.is_empty() && deg.is_empty());
    assert_eq!(rep.after.tets, 6041);
    assert!(rep.after.min_volume > 0.0 && rep.after.min_dihedral_deg < rep.before.min_dihedral_deg);
}

/// Bad input: a mesh that is not a sphere, a size outside [h/4, h], a zero radius, a point
/// at the centre: each an error naming the field and the value.
#[test]
fn bad_refinement_input_is_named() {
    let point = |size: f64, radius: f64| RefinementPoint {
        point: [0.0, 0.0, 0.5e-3],
        size,
        radius,
    };
    let mut cube = fdem_core::mesh::structured::box_mesh([0.0; 3], [1e-3; 3], [2, 2, 2]);
    let e = refine_sphere_mesh(&mut cube, &[point(1e-4, 1e-4)])
        .expect_err("a cube is not a sphere")
        .to_string();
    assert!(e.contains("needs a spherical grain"), "{e}");
    let mesh = reference_sphere();
    let (_, h) = boundary(&mesh);
    for (p, needle) in [
        (point(1.5 * h, 6e-5), "[0].size"),
        (point(0.2 * h, 6e-5), "[0].size"),
        (point(0.5 * h, 0.0), "[0].radius = 0"),
        (
            RefinementPoint {
                point: [0.0; 3],
                size: 0.5 * h,
                radius: 6e-5,
            },
            "[0].point",
        ),
    ] {
        let mut m = mesh.clone();
        let e = refine_sphere_mesh(&mut m, &[p])
            .expect_err(needle)
            .to_string();
        assert!(e.contains(needle) && e.contains("grain.refinement"), "{e}");
    }
}

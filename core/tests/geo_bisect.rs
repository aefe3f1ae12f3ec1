//! Graded split refinement of the built-in mesher (longest-edge bisection).

use fdem_core::mesh::mesher::{mesh_star_shaped, MesherOptions, RefinementMode, RefinementPoint};
use fdem_core::mesh::topology::Facets;
use fdem_core::mesh::{norm, sub};

/// A 1 mm sphere (h = 0.2 mm) refined to 10 um within 20 um of the +z pole: the mesh stays
/// conforming (every facet shared by at most two tets, and the boundary facets are exactly
/// the surface triangles), every tet is positive, every surface node lies on the sphere
/// (round-off: new boundary nodes are projected), no tet within the refined radius has an
/// edge above the target size, and the far side keeps the coarse size.
#[test]
fn split_refinement_grades_the_mesh_towards_a_pole() {
    let r = 0.5e-3;
    let mut o = MesherOptions::new(0.2e-3);
    let (plain, _) = mesh_star_shaped([0.0; 3], &|_u| r, &o).unwrap_or_else(|e| panic!("{e}"));
    o.refinement_mode = RefinementMode::Split;
    o.refinement_growth = 1.0;
    o.refinement = vec![RefinementPoint {
        point: [0.0, 0.0, r],
        size: 10e-6,
        radius: 20e-6,
    }];
    let (m, q) = mesh_star_shaped([0.0; 3], &|_u| r, &o).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("{q:?}");
    assert!(m.tets.len() > 2 * plain.tets.len());
    assert!(q.min_volume > 0.0 && q.min_dihedral_deg > 10.0, "{q:?}");
    let f = Facets::of(&m).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(f.boundary.len(), m.triangles.len());
    for s in &m.node_sets["surface"] {
        assert!((norm(&m.points[*s]) - r).abs() < 1e-12 * r);
    }
    let pole = [0.0, 0.0, r];
    let longest = |t: &[usize; 4]| {
        let mut l: f64 = 0.0;
        for i in 0..4 {
            for j in i + 1..4 {
                l = l.max(norm(&sub(&m.points[t[i]], &m.points[t[j]])));
            }
        }
        l
    };
    let centroid =
        |t: &[usize; 4]| [0, 1, 2].map(|k| t.iter().map(|&v| m.points[v][k]).sum::<f64>() / 4.0);
    let (mut near, mut far) = (0, 0.0f64);
    for t in &m.tets {
        let d = norm(&sub(&centroid(t), &pole));
        if d < 20e-6 {
            assert!(longest(t) <= 10e-6 * (1.0 + 1e-12));
            near += 1;
        }
        if centroid(t)[2] < -0.3e-3 {
            far = far.max(longest(t));
        }
    }
    assert!(near > 10, "{near} tets in the refined cap");
    assert!(far > 0.1e-3, "far side edge {far:e}");
    // Sizes beyond radius 20 um are rejected when above h, and must be > 0.
    o.refinement[0].size = 0.0;
    let e = mesh_star_shaped([0.0; 3], &|_u| r, &o)
        .unwrap_err()
        .to_string();
    assert!(e.contains("refinement[0].size"), "{e}");
}

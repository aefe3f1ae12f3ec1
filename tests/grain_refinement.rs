//! `grain.refinement` through a config: the mesh file's nodes move towards the points,
//! the tets stay, and the run's notes say what was done (the map itself is checked
//! against its closed form in core/tests/geo_sphere_refine.rs).

mod common;

use common::*;
use fdem_core::model::grain_mesh;
use std::path::Path;

#[test]
fn refinement_of_the_reference_sphere_from_a_config() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/meshes/sphere_h75um.msh");
    let text = |refinement: &str| {
        format!(
            "[grain]\nmesh = \"{}\"\nunits = \"m\"\n{refinement}\n{QUARTZ}\n[solver]\nend = {{ steps = 1 }}\n",
            file.display()
        )
    };
    let (plain, _) = grain_mesh(&scene(&text(""))).unwrap_or_else(|e| panic!("{e}"));
    let sc = scene(&text(
        "refinement = [{ point = [0, 0, 0.5e-3], size = 25e-6, radius = 60e-6 }, \
         { point = [0, 0, -0.5e-3], size = 25e-6, radius = 60e-6 }]",
    ));
    let (refined, notes) = grain_mesh(&sc).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(refined.tets, plain.tets);
    let note = notes
        .iter()
        .find(|n| n.starts_with("grain.refinement:"))
        .unwrap_or_else(|| panic!("no refinement note in {notes:?}"));
    // Nodes within psi_1 = 3 x 60 um / 0.5 mm of either pole and beyond 0.3 R move, the
    // others do not (1e-12 of R: the rounding of r (d / r)).
    let psi1 = 3.0 * 60e-6 / 0.5e-3;
    let mut moved = 0;
    for (a, b) in plain.points.iter().zip(&refined.points) {
        let r = fdem_core::mesh::norm(a);
        let polar = (a[0].hypot(a[1])).atan2(a[2].abs());
        let d = fdem_core::mesh::norm(&fdem_core::mesh::sub(a, b));
        if polar >= psi1 || r < 0.3 * 0.5e-3 {
            assert!(d < 1e-12 * 0.5e-3, "{a:?} moved by {d}");
        } else if d > 1e-12 * 0.5e-3 {
            moved += 1;
        }
    }
    assert!(moved > 20, "{moved}");
    assert!(
        note.contains(&format!("{moved} of {} nodes", plain.points.len())),
        "{note} ({moved} moved)"
    );
    // The model builds on the refined mesh: same tets and CIEs, a smaller step.
    let (m0, _) =
        fdem_core::model::build_model(&scene(&text("")), &plain).unwrap_or_else(|e| panic!("{e}"));
    let (m1, _) = fdem_core::model::build_model(&sc, &refined).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m0.n_nodes(), m1.n_nodes());
    let hmin =
        |m: &fdem_core::model::Model| m.tet_height.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(hmin(&m1) < hmin(&m0));
}

//! The Morton tet order (`grain.renumber`, default on) changes where the model's tets
//! sit in its arrays, never the physics.

mod common;

use fdem_core::mesh::tet_volume;
use fdem_core::model::{build_model, grain_mesh};
use fdem_core::solver::Simulation;
use std::path::Path;

/// The coarse reference crush built in Morton order and in file order: each model tet
/// is the input tet that `tet_input_id` names (same reference volume, same region tag),
/// and 3,000 steps of loading at the same explicit step (platens in contact, CIEs loaded,
/// 1.5 um travel) give the
/// same tool forces and energies to 1e-9 relative. The two orders add the same terms in
/// different orders, so they differ by rounding only (1e-16 per operation, grown to
/// 1e-12 here); a tet, tag or element set attached to the wrong element, or a
/// mis-mapped node, changes the forces at the per cent level.
#[test]
fn morton_order_gives_the_file_order_results() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/sphere_crush_coarse.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut results = Vec::new();
    for renumber in [true, false] {
        let t = text.replace(
            "units = \"m\"",
            &format!("units = \"m\"\nrenumber = {renumber}"),
        );
        let t = t.replace("../data/", &format!("{}/data/", env!("CARGO_MANIFEST_DIR")));
        // One explicit step for both: the computed one depends on the order at 1e-10
        // (Lanczos stops at a tolerance), which would show as a travel difference.
        let t = t.replace("safety_factor = 0.9", "time_step = 1.6e-9");
        let scene = common::scene(&t);
        assert_eq!(scene.grain.renumber, renumber);
        let (mesh, _) = grain_mesh(&scene).unwrap();
        let (model, report) = build_model(&scene, &mesh).unwrap();
        // Every input tet once, each model tet the one its input id names.
        let mut ids: Vec<u32> = model.tet_input_id.clone();
        ids.sort_unstable();
        assert_eq!(ids, (0..mesh.tets.len() as u32).collect::<Vec<_>>());
        for (e, &id) in model.tet_input_id.iter().enumerate() {
            let t = mesh.tets[id as usize];
            let v = tet_volume(
                &mesh.points[t[0]],
                &mesh.points[t[1]],
                &mesh.points[t[2]],
                &mesh.points[t[3]],
            );
            assert!(
                (model.tet_volume[e] - v).abs() <= 1e-12 * v,
                "tet {e} (input {id})"
            );
            assert_eq!(
                model.tet_tag[e],
                mesh.tet_tags.get(id as usize).copied().unwrap_or(0)
            );
        }
        if !renumber {
            assert!(model
                .tet_input_id
                .iter()
                .enumerate()
                .all(|(e, &i)| i as usize == e));
        }
        let mut sim = Simulation::new(&scene, model, report).unwrap();
        sim.advance(3000);
        let e = sim.energies();
        let f = [sim.model.tools[0].force[2], sim.model.tools[1].force[2]];
        results.push((f, sim.travel(), e.strain, e.cie_recoverable, e.kinetic));
    }
    let (a, b) = (results[0], results[1]);
    println!("morton {a:?}\nfile   {b:?}");
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs());
    assert!(a.0[0].abs() > 0.05, "the platens must be loaded: {a:?}");
    assert!(
        close(a.0[0], b.0[0]) && close(a.0[1], b.0[1]),
        "tool forces {a:?} vs {b:?}"
    );
    assert_eq!(a.1, b.1, "tool travel is prescribed");
    assert!(
        close(a.2, b.2) && close(a.3, b.3) && close(a.4, b.4),
        "energies {a:?} vs {b:?}"
    );
}

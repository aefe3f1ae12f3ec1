//! Criterion bench: fragment-contact search cost against the number of contact faces.
//! `cargo bench --bench contact`.
//!
//! A quartz box of n^3 Kuhn cells with CIEs on every interior facet, all failed, so
//! every facet of every tet is a contact face (the worst case: a fully fragmented
//! body). Two sizes, n = 6 and n = 12 (8x the faces). Timed: the broad phase alone
//! (`FragmentContact::rebuild`, the grid build and candidate lists) and one full
//! evaluation (`FragmentContact::update` without a rebuild: the narrow phase, the law and
//! the force scatter). Linear growth shows as a time per face that stays about the
//! same between the two sizes.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use fdem_core::mesh::structured::box_mesh;
use fdem_core::model::build_model;
use fdem_core::scene::{load_str, Scene};
use fdem_core::solver::Simulation;
use std::path::Path;

fn scene() -> Scene {
    let text = r#"
[grain]
generator = { type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }
[material]
density = 2650.0
[material.solid]
type = "linear_elastic"
youngs_modulus = 94.4e9
poisson_ratio = 0.118
[cohesive]
region = "all"
[cohesive.law]
type = "bilinear"
[contact]
fragments = true
[contact.law]
type = "penalty_coulomb"
friction = 0.5
[solver]
threads = 1
end = { steps = 1 }
"#;
    let reg = std::sync::Arc::new(fdem_plugins::builtin_registry());
    load_str(text, Path::new("bench.toml"), &reg).unwrap_or_else(|e| panic!("{e}"))
}

fn search(c: &mut Criterion) {
    let sc = scene();
    let mut group = c.benchmark_group("fragment_contact");
    for n in [6usize, 12] {
        let mesh = box_mesh([0.0; 3], [1e-3; 3], [n, n, n]);
        let (model, report) = build_model(&sc, &mesh).unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Simulation::new(&sc, model, report).unwrap_or_else(|e| panic!("{e}"));
        for c in 0..sim.ws.cie_slots.len() {
            sim.fail_cie(c);
        }
        // Adds every facet, builds the candidate list once.
        sim.advance(1);
        let law = sc.contact.as_ref().map(|c| c.law.as_ref()).expect("law");
        let (m, ws) = (&sim.model, &mut sim.ws);
        let fc = ws.fragment_contact.as_mut().expect("fragment contact on");
        let faces = fc.faces.len();
        eprintln!(
            "n = {n}: {faces} contact faces, {} contact nodes, {} candidate pairs",
            fc.nodes.len(),
            fc.stats.pairs
        );
        group.bench_with_input(
            BenchmarkId::new("broad_phase_rebuild", faces),
            &n,
            |b, _| b.iter(|| fc.rebuild(m, &m.x)),
        );
        let (x_prev, cie) = (ws.x_prev.clone(), ws.cie_slots.clone());
        group.bench_with_input(BenchmarkId::new("evaluate", faces), &n, |b, _| {
            b.iter(|| fc.update(law, m, &m.x, &x_prev, &cie, None))
        });
    }
    group.finish();
}

criterion_group!(benches, search);
criterion_main!(benches);

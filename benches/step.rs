//! Criterion benches of one explicit step of the bench scene (CIEs on every interior
//! facet, two platens pressing, fragment contact on), one thread:
//!
//! * `step_coarse_sphere_1_thread`: the coarse Gmsh sphere (898 tets, 1,606 CIEs);
//! * `step_reference_sphere_1_thread`: the reference Gmsh sphere (6,041 tets, 11,396
//!   CIEs; issue 8's target is 0.6 ms);
//! * `step_series/sphere-1x`, `step_series/sphere-8x`: the built-in-mesher spheres of
//!   `fdem bench --series` (7,760 and 59,920 tets), with element-steps per second as the
//!   throughput. The 64x sphere is left to `fdem bench --series` (its setup alone takes
//!   minutes).
//!
//! `cargo bench --bench step` (CI only compiles it).

#[allow(dead_code)]
#[path = "../src/bench.rs"]
mod bench;
#[allow(dead_code)]
#[path = "../src/bench_series.rs"]
mod bench_series;
#[allow(dead_code)]
#[path = "../src/callgrind.rs"]
mod callgrind;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::path::Path;

fn step(c: &mut Criterion) {
    for (name, file) in [
        (
            "step_coarse_sphere_1_thread",
            "data/meshes/sphere_h150um.msh",
        ),
        ("step_reference_sphere_1_thread", bench::DEFAULT_MESH),
    ] {
        let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
        let scene = bench::reference_scene(&mesh, 1).unwrap_or_else(|e| panic!("{e}"));
        let mut sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
        // Get tool contact and CIE loading going before timing.
        sim.advance(300);
        // `advance(n)` chains the steps as a run does (the next step's integration
        // inside the force sum, `solver::Next`); `advance(1)` would time `step()`.
        c.bench_function(name, |b| b.iter_custom(|n| timed(&mut sim, n)));
    }
}

/// Wall time of `n` chained steps.
fn timed(sim: &mut fdem_core::solver::Simulation<'_>, n: u64) -> std::time::Duration {
    let t = std::time::Instant::now();
    sim.advance(n);
    t.elapsed()
}

fn series(c: &mut Criterion) {
    let mut g = c.benchmark_group("step_series");
    g.sample_size(10);
    for name in ["sphere-1x", "sphere-8x"] {
        let m = bench_series::find(name).unwrap_or_else(|e| panic!("{e}"));
        let scene = m.scene(1).unwrap_or_else(|e| panic!("{e}"));
        let mut sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
        sim.advance(100);
        let elements = sim.model.tets.len() + sim.model.cie_nodes.len();
        g.throughput(Throughput::Elements(elements as u64));
        g.bench_function(name, |b| b.iter_custom(|n| timed(&mut sim, n)));
    }
    g.finish();
}

criterion_group!(benches, step, series);
criterion_main!(benches);

//! Criterion bench: one explicit step of the coarse reference crush (898 tets, 1,606
//! CIEs, two platens pressing) on one thread. `cargo bench --bench step`.

#[allow(dead_code)]
#[path = "../src/bench.rs"]
mod bench;

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;

fn step(c: &mut Criterion) {
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/meshes/sphere_h150um.msh");
    let scene = bench::reference_scene(&mesh, 1).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
    // Get tool contact and CIE loading going before timing.
    sim.advance(300);
    c.bench_function("step_coarse_sphere_1_thread", |b| b.iter(|| sim.advance(1)));
}

criterion_group!(benches, step);
criterion_main!(benches);

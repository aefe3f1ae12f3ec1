//! The step is deterministic: results do not depend on the thread count (issue: physics
//! core, speed). Every force is computed per element into its own buffer and gathered
//! per node in a fixed order, so 1 and 2 worker threads must give the same bits.

#[allow(dead_code)]
#[path = "../src/bench.rs"]
mod bench;

use fdem_core::solver::NoObserver;
use std::path::Path;

/// History rows of the coarse reference crush after `steps` steps on `threads` threads,
/// one row every 10 steps.
fn history(threads: usize, steps: u64) -> Vec<Vec<f64>> {
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/meshes/sphere_h150um.msh");
    let mut scene = bench::reference_scene(&mesh, threads).unwrap_or_else(|e| panic!("{e}"));
    scene.solver.end.travel = None;
    scene.solver.end.steps = Some(steps);
    scene.output.history_every = Some(10);
    let mut sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
    sim.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
    sim.rows.clone()
}

/// 300 steps of the coarse sphere between platens (898 tets, 1,606 CIEs, contact active)
/// on 1 and on 2 threads: every history column must match bit for bit (tolerance zero:
/// any thread-dependent summation order would show in the last bits of the energies).
#[test]
fn one_and_two_threads_give_bit_identical_histories() {
    let one = history(1, 300);
    let two = history(2, 300);
    assert_eq!(one.len(), 31, "rows at steps 0, 10, ..., 300");
    assert_eq!(one.len(), two.len());
    // The run must be loaded for the comparison to mean anything: by step 300 the
    // platens press the sphere, so the loading force (column 3) is positive.
    let last = one.last().expect("rows");
    assert!(last[3] > 0.0, "loading force {} N at step 300", last[3]);
    for (r1, r2) in one.iter().zip(&two) {
        let b1: Vec<u64> = r1.iter().map(|v| v.to_bits()).collect();
        let b2: Vec<u64> = r2.iter().map(|v| v.to_bits()).collect();
        assert_eq!(b1, b2, "1 thread {r1:?}\n2 threads {r2:?}");
    }
}

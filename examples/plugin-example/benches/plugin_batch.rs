//! Batch cost of the plugin bilinear law (`example/bilinear`, one C call per batch) against
//! the built-in `bilinear` on 34,200 points (11,400 CIEs x 3), a mix of elastic, softening
//! and separated points, plus a trivial elastic plugin law for the boundary cost alone. Run: `cargo bench -p fdem-plugin-example --bench plugin_batch`.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use fdem_core::laws::{CohesiveLaw, CohesiveResponse};
use std::hint::black_box;
use std::sync::Arc;

const POINTS: usize = 11_400 * 3;

struct Setup {
    delta: Vec<[f64; 3]>,
    state: Vec<f64>,
    out: Vec<CohesiveResponse>,
}

/// Separations up to 10 um (mode I separates at 7.9 um) in directions that cycle through
/// tension, shear and mixed mode; the law is run once so the history is representative.
fn setup(law: &dyn CohesiveLaw) -> Setup {
    let delta: Vec<[f64; 3]> = (0..POINTS)
        .map(|i| {
            let m = 1e-8 * (i % 1000) as f64;
            let a = 0.37 * i as f64;
            [m * a.cos(), m * a.sin() * 0.8, m * a.sin() * 0.6]
        })
        .collect();
    let ns = law.n_state();
    let mut state = vec![0.0; POINTS * ns];
    for i in 0..POINTS {
        law.init_state(i, &mut state[i * ns..(i + 1) * ns]);
    }
    let mut out = vec![CohesiveResponse::default(); POINTS];
    law.update_batch(&delta, &mut state, &mut out);
    Setup { delta, state, out }
}

fn bench(c: &mut Criterion) {
    let reg = Arc::new(common::registry().0);
    let mut g = c.benchmark_group("bilinear_batch_34200");
    g.throughput(Throughput::Elements(POINTS as u64));
    for name in ["bilinear", "example/bilinear"] {
        let law = common::build::<dyn CohesiveLaw>(&reg, &format!("{{ type = \"{name}\" }}"))
            .expect("law builds");
        let mut s = setup(law.as_ref());
        g.bench_function(
            if name == "bilinear" {
                "builtin"
            } else {
                "plugin"
            },
            |b| {
                b.iter(|| {
                    law.update_batch(black_box(&s.delta), &mut s.state, &mut s.out);
                    black_box(&s.out);
                })
            },
        );
    }
    // Boundary cost alone: a trivial elastic plugin law (t = k delta, no history), so the
    // time is the call, the output copy and the loop.
    let law = common::build::<dyn CohesiveLaw>(
        &reg,
        "{ type = \"example/fails_mid_run\", fail_above = 1.0 }",
    )
    .expect("law builds");
    let mut s = setup(law.as_ref());
    g.bench_function("plugin_trivial_elastic", |b| {
        b.iter(|| {
            law.update_batch(black_box(&s.delta), &mut s.state, &mut s.out);
            black_box(&s.out);
        })
    });
    g.finish();
}

/// Interleaved minimum: alternate the two laws batch by batch, 300 rounds, and keep each
/// one's fastest batch. On a loaded machine the minimum is the robust estimate of the
/// cost itself (load only ever adds time), and interleaving exposes both to the same load.
fn interleaved_min(_c: &mut Criterion) {
    let reg = Arc::new(common::registry().0);
    let laws: Vec<Box<dyn CohesiveLaw>> = ["bilinear", "example/bilinear"]
        .iter()
        .map(|n| common::build::<dyn CohesiveLaw>(&reg, &format!("{{ type = \"{n}\" }}")).unwrap())
        .collect();
    let mut setups: Vec<Setup> = laws.iter().map(|l| setup(l.as_ref())).collect();
    let mut best = [f64::INFINITY; 2];
    for _ in 0..300 {
        for (k, law) in laws.iter().enumerate() {
            let s = &mut setups[k];
            let t = std::time::Instant::now();
            law.update_batch(black_box(&s.delta), &mut s.state, &mut s.out);
            black_box(&s.out);
            best[k] = best[k].min(t.elapsed().as_secs_f64());
        }
    }
    println!(
        "interleaved minimum over 300 batches of {POINTS}: built-in {:.1} us, plugin {:.1} us, plugin / built-in = {:.3}",
        best[0] * 1e6,
        best[1] * 1e6,
        best[1] / best[0]
    );
}

criterion_group!(benches, bench, interleaved_min);
criterion_main!(benches);

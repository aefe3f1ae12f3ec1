//! The step is deterministic: results do not depend on the thread count nor on the run
//! (issue: physics core, speed; issue: fragments, item 4). Every force is computed per
//! element into its own buffer and gathered per node in a fixed order, and every sum over
//! elements runs in a fixed order, so 1 and 2 worker threads, and two runs on 2 threads
//! (whose work stealing differs), must give the same bits, also while CIEs fail.

#[allow(dead_code)]
#[path = "../src/bench.rs"]
mod bench;

use fdem_core::scene::{load_str, Scene};
use fdem_core::solver::NoObserver;
use std::path::Path;
use std::sync::Arc;

fn coarse_mesh() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/meshes/sphere_h150um.msh")
}

/// History rows of the coarse reference crush after `steps` steps on `threads` threads,
/// one row every 10 steps.
fn history(threads: usize, steps: u64) -> Vec<Vec<f64>> {
    let scene = bench::reference_scene(&coarse_mesh(), threads).unwrap_or_else(|e| panic!("{e}"));
    rows_of(scene, steps)
}

/// The reference crush made to break early: platens at 2.4 m/s each, CIEs weakened to
/// n_max = 8 MPa, s_max = t_max = 4 MPa, G_nc = 1 J/m^2, G_sc = 2 J/m^2, and bulk
/// viscosity on, so that within 1,000 steps CIEs damage, fail and are removed (and
/// fragment contact, on by default with CIEs, starts on their faces).
fn breaking_scene(threads: usize) -> Scene {
    load(&breaking_text(threads))
}

fn load(text: &str) -> Scene {
    let registry = Arc::new(fdem_plugins::builtin_registry());
    load_str(text, Path::new("breaking.toml"), &registry).unwrap_or_else(|e| panic!("{e}"))
}

/// The TOML of [`breaking_scene`].
fn breaking_text(threads: usize) -> String {
    let text = bench::reference_scene_text(&coarse_mesh(), threads)
        .replace("velocity = [0, 0, -0.2]", "velocity = [0, 0, -2.4]")
        .replace("velocity = [0, 0, 0.2]", "velocity = [0, 0, 2.4]")
        .replace(
            "n_max = 25.3e6, s_max = 12.6e6, t_max = 12.6e6",
            "n_max = 8e6, s_max = 4e6, t_max = 4e6",
        )
        .replace("g_nc = 100.0", "g_nc = 1.0")
        .replace("g_sc = 200.0", "g_sc = 2.0")
        .replace(
            "[output]",
            "bulk_viscosity = { linear = 0.06, quadratic = 1.2 }\n[output]",
        );
    assert!(text.contains("n_max = 8e6") && text.contains("bulk_viscosity"));
    text
}

/// Bit patterns of every history row.
fn bits(rows: &[Vec<f64>]) -> Vec<Vec<u64>> {
    rows.iter()
        .map(|r| r.iter().map(|v| v.to_bits()).collect())
        .collect()
}

/// Bit patterns of a node field (positions, velocities, ...).
fn field_bits(v: &[[f64; 3]]) -> Vec<u64> {
    v.iter().flatten().map(|c| c.to_bits()).collect()
}

/// History rows of `scene` run for `steps` steps, one row every 10 steps.
fn rows_of(mut scene: Scene, steps: u64) -> Vec<Vec<f64>> {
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

/// Two runs of the same scene on 2 threads give the same bits (tolerance zero: rayon's
/// work stealing differs from run to run, so any scheduling-dependent order of a sum
/// would show).
#[test]
fn two_runs_give_bit_identical_histories() {
    let first = history(2, 300);
    let second = history(2, 300);
    assert_eq!(first.len(), 31);
    assert!(first.last().expect("rows")[3] > 0.0, "loaded by step 300");
    assert_eq!(bits(&first), bits(&second));
}

/// While CIEs damage, fail and are removed (and bulk viscosity acts), 1 thread, 2
/// threads and a second run on 2 threads give the same bits over 1,000 steps.
#[test]
fn runs_with_failing_cies_are_bit_identical_across_threads_and_runs() {
    let one = rows_of(breaking_scene(1), 1000);
    let two = rows_of(breaking_scene(2), 1000);
    let again = rows_of(breaking_scene(2), 1000);
    assert_eq!(one.len(), 101, "rows at steps 0, 10, ..., 1000");
    // Columns 14 and 15 count damaged and failed CIEs (Simulation::history_header).
    let last = one.last().expect("rows");
    assert!(
        last[15] >= 10.0,
        "at least 10 CIEs must have failed by step 1000, got {}",
        last[15]
    );
    let first_failure = one.iter().position(|r| r[15] > 0.0).expect("a failure");
    assert!(
        first_failure < 90,
        "failures must start well before the end (row {first_failure})"
    );
    assert_eq!(bits(&one), bits(&two), "1 vs 2 threads");
    assert_eq!(bits(&two), bits(&again), "run to run");
}

/// The solver's own step loops (`Simulation::advance`, `Simulation::run`) compute the
/// next step's integration inside the force sum (`solver::Next`) and then only swap
/// buffers; a caller's loop of `Simulation::step` runs the integration pass every step.
/// Both are the same operations in the same order, so over 1,000 steps of the breaking
/// scene (with gravity on, so the mass term of the force sum is in play too, CIEs
/// failing, and a cap of nodes under a prescribed motion, whose components are redone
/// after the buffer swap) positions, velocities and accelerations must agree bit for bit
/// (tolerance zero), on 1 thread and on 2.
#[test]
fn chained_steps_equal_single_steps() {
    let pinned = "\n[[constraints]]\nname = \"cap\"\n\
        nodes = { box = { min = [0.4e-3, -1, -1], max = [1, 1, 1] } }\n\
        motion = { type = \"ramp\", velocity = [0.05, 0, 0], ramp_time = 1e-7 }\n";
    for threads in [1, 2] {
        let mut scene = load(&(breaking_text(threads) + pinned));
        assert!(!scene.constraints.is_empty());
        scene.solver.gravity = [0.0, 0.0, -9.81];
        scene.solver.end.travel = None;
        scene.solver.end.steps = Some(1000);
        let new = || bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
        let (mut chained, mut single, mut run) = (new(), new(), new());
        chained.advance(1000);
        // The kinetic energy at every step, from the accelerations each step() writes.
        let mut kinetic = vec![single.energies().kinetic.to_bits()];
        for _ in 0..1000 {
            single.step();
            kinetic.push(single.energies().kinetic.to_bits());
        }
        run.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
        // The run's rows take E_K (v + dt/2 a) from accelerations its chained force sums
        // leave to be filled in from the forces at each row: the same bits as the
        // accelerations step() writes at once (a row with stale ones would differ).
        let header = run.history_header();
        let col = |name: &str| header.iter().position(|h| h == name).expect(name);
        let (c_step, c_ek) = (col("step"), col("E_K [J]"));
        assert!(run.rows.len() >= 10, "{} rows", run.rows.len());
        for r in &run.rows {
            let i = r[c_step] as usize;
            assert_eq!(r[c_ek].to_bits(), kinetic[i], "E_K of the row at step {i}");
        }
        let failed = single
            .ws
            .cie_slots
            .iter()
            .filter(|s| s.damage == [1.0; 3])
            .count();
        assert!(failed >= 10, "{failed} CIEs failed by step 1000");
        // The solver's loops bound the moves since the last candidate build by the step's
        // largest |v| dt and check node by node only when the bound reaches half the
        // margin; a caller's loop of step() checks every step. The builds must fall on
        // the same steps (the same count here, and the same bits below), with far fewer
        // checks.
        let stats = |s: &fdem_core::solver::Simulation| {
            s.ws.fragment_contact
                .as_ref()
                .expect("fragment contact")
                .stats
        };
        let (c, s1, r) = (stats(&chained), stats(&single), stats(&run));
        assert!(s1.builds >= 2, "{s1:?}");
        assert_eq!((c.builds, r.builds), (s1.builds, s1.builds));
        assert!(s1.move_checks + s1.builds >= 1000, "{s1:?}");
        assert!(
            c.move_checks < s1.move_checks / 10 && r.move_checks < s1.move_checks / 10,
            "{c:?} {r:?}"
        );
        let state = |s: &fdem_core::solver::Simulation| {
            let m = &s.model;
            [&m.x, &m.v, &m.a].map(|f| field_bits(f))
        };
        assert_eq!(
            state(&chained),
            state(&single),
            "advance vs step, {threads} threads"
        );
        assert_eq!(
            state(&run),
            state(&single),
            "run vs step, {threads} threads"
        );
        assert_eq!(run.step, 1000);
        assert!(!single.model.constraints.is_empty(), "the cap has nodes");
        // The run did take the chained path: its last force sum predicted a next step.
        assert!(run.ws.next.is_valid() && !single.ws.next.is_valid());
        // The padding entry of the CIE forces is still -0.0: no CIE wrote into it.
        let pad = single.ws.cie_force.last().expect("the padding entry");
        assert!(pad
            .iter()
            .flatten()
            .all(|c| c.to_bits() == (-0.0f64).to_bits()));
        assert_eq!(single.ws.cie_force.len(), single.ws.cie_slots.len() + 1);
        assert_eq!(single.cie_forces().len(), single.ws.cie_slots.len());
    }
}

/// The hot loops (tets, CIE batches, tool contact, initiation index lanes, the node sum
/// with the next step's integration) are compiled for the baseline x86-64 instruction set,
/// with AVX and with AVX-512, and the widest the CPU has is picked (`fdem_core::isa`): this
/// test compares that one (AVX-512 on a CPU that has it, else AVX) with the baseline. All
/// encode the same IEEE operations in the same order, so over 1,000 steps of the breaking
/// scene with gravity (intact CIEs leaving their branch, damaged and removed CIEs, platen
/// contact, the mass term of the node sum) the history, positions, velocities,
/// accelerations and CIE forces must agree bit for bit (tolerance zero). On a CPU without
/// AVX both runs take the baseline and the test shows nothing; it says so. The switch is
/// process-wide: tests of this file running meanwhile may take the baseline for a while,
/// which by this very claim changes none of their bits.
#[test]
fn baseline_and_avx_loops_give_the_same_bits() {
    let mut scene = breaking_scene(1);
    scene.solver.gravity = [0.0, 0.0, -9.81];
    scene.solver.end.travel = None;
    scene.solver.end.steps = Some(1000);
    scene.output.history_every = Some(10);
    let run = |baseline: bool| {
        fdem_core::isa::set_baseline_only(baseline);
        let isa = fdem_core::isa::active();
        let mut sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
        sim.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
        fdem_core::isa::set_baseline_only(false);
        let m = &sim.model;
        let fields = [&m.x, &m.v, &m.a].map(|f| field_bits(f));
        let forces: Vec<u64> = sim
            .cie_forces()
            .iter()
            .flatten()
            .flatten()
            .map(|c| c.to_bits())
            .collect();
        let failed = sim.ws.cie_slots.iter().filter(|s| s.failed()).count();
        (isa, bits(&sim.rows), fields, forces, failed)
    };
    let simd = run(false);
    let base = run(true);
    assert_eq!(base.0, "baseline");
    if simd.0 == "baseline" {
        eprintln!("this CPU has no AVX: both runs took the baseline loops");
    }
    assert!(simd.4 >= 10, "{} CIEs failed by step 1000", simd.4);
    assert_eq!(simd.1, base.1, "history rows, {} vs baseline", simd.0);
    assert_eq!(simd.2, base.2, "x, v, a, {} vs baseline", simd.0);
    assert_eq!(simd.3, base.3, "CIE forces, {} vs baseline", simd.0);
}

/// Fragment contact cannot act before a CIE fails or a node comes within the search
/// margin of a face, so the run starts on the longer stable step without its springs
/// (`Simulation::dt_before_contact`) and switches to the full one at the next
/// integration. In the breaking scene: the two steps are 3.07e-9 and 2.86e-9 s (1.71e-9 s
/// before session 16, when the bound took E / h over the crack faces of outer nodes;
/// `fragment_contact::mixed_penalty`), and the
/// switch must come no later than the first history row with a failed CIE (measured:
/// the same row, step 490). Up to the switch the force-travel curve must match a run on
/// the full step throughout to 0.5 % of the peak force (measured 0.07 %: the two steps
/// differ only in the time discretisation of the same dynamics, an O(dt^2) difference),
/// and across the switch the run's own energy check (`solver.energy_tolerance`) must
/// hold to the end.
#[test]
fn time_step_switches_when_fragment_contact_can_act() {
    let mut scene = breaking_scene(1);
    scene.solver.end.travel = None;
    scene.solver.end.steps = Some(1000);
    scene.output.history_every = Some(10);
    let mut sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
    let before = sim
        .dt_before_contact
        .clone()
        .expect("a longer step before contact");
    eprintln!(
        "steps: {:.3e} s before contact can act, {:.3e} s after",
        before.used, sim.dt_report.used
    );
    assert!(
        before.used > sim.dt_report.used,
        "{before:?} vs {:?}",
        sim.dt_report
    );
    assert_eq!(sim.dt.to_bits(), before.used.to_bits());
    sim.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
    let at = sim.ws.dt_switch.at_step.expect("the run switched");
    assert_eq!(sim.dt.to_bits(), sim.dt_report.used.to_bits());
    // Columns: 0 step, 1 time, 2 travel, 3 force, 15 failed CIEs.
    let first_failed = sim.rows.iter().find(|r| r[15] > 0.0).expect("a failure")[0];
    assert!(
        at > 0 && at as f64 <= first_failed,
        "switch at {at}, first failure row {first_failed}"
    );
    let row_at = |step: u64| {
        sim.rows
            .iter()
            .find(|r| r[0] as u64 == step)
            .expect("a row")
    };
    let t = row_at(at / 10 * 10)[1];
    assert!(
        (t - (at / 10 * 10) as f64 * before.used).abs() < 1e-9 * t,
        "time {t} on the longer step"
    );
    // The same scene on the full step throughout, long enough to pass the switch travel.
    let mut full = breaking_scene(1);
    full.output.history_every = Some(10);
    full.solver.end.travel = None;
    full.solver.time_step = Some(sim.dt_report.used);
    full.solver.end.steps = Some((at as f64 * before.used / sim.dt_report.used) as u64 + 20);
    let mut f = bench::simulation(&full).unwrap_or_else(|e| panic!("{e}"));
    assert!(f.dt_before_contact.is_none());
    f.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
    let f_max = sim.rows.iter().map(|r| r[3]).fold(0.0, f64::max);
    let mut worst: f64 = 0.0;
    for r in sim.rows.iter().filter(|r| (r[0] as u64) < at && r[2] > 0.0) {
        // F of the full-step run at this travel, linearly between its rows.
        let i = f
            .rows
            .iter()
            .position(|g| g[2] >= r[2])
            .expect("travel covered");
        let (g0, g1) = (&f.rows[i - 1], &f.rows[i]);
        let w = (r[2] - g0[2]) / (g1[2] - g0[2]);
        worst = worst.max((r[3] - (g0[3] + w * (g1[3] - g0[3]))).abs() / f_max);
    }
    assert!(
        worst < 5e-3,
        "force before the switch differs by {worst} of F_max"
    );
}

/// The drift bound of fragment contact's broad phase (the solver's loops add each step's
/// largest |v| dt and check node by node only when the sum reaches half the Verlet
/// margin) must put every candidate build on the step where the node-by-node check of
/// every step puts it. With a margin of 20 nm in the breaking scene the moves, not the
/// CIE failures, trigger most builds: over 600 steps a loop of `step()` (which checks
/// every step) and `advance` (in chunks of 25 steps) must have built equally often
/// at the end of every chunk, more often than the default
/// margin's failures alone would (at least 50 builds asserted), with fewer node-by-node
/// checks in `advance`, and end with the same bits (tolerance zero). Measured: 196 builds
/// either way, 202 node-by-node checks against 588.
#[test]
fn drift_bound_keeps_the_builds_of_the_node_by_node_check() {
    let text = breaking_text(1).replace(
        "[contact.law]",
        "[contact]\nsearch_margin = 2e-8\n[contact.law]",
    );
    let mut scene = load(&text);
    scene.solver.end.travel = None;
    let new = || bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
    let (mut chained, mut single) = (new(), new());
    let stats = |s: &fdem_core::solver::Simulation| {
        s.ws.fragment_contact
            .as_ref()
            .expect("fragment contact")
            .stats
    };
    // In 25-step chunks, so that a build one step late would show in the counts.
    for chunk in 1..=24 {
        chained.advance(25);
        for _ in 0..25 {
            single.step();
        }
        let (c, s1) = (stats(&chained).builds, stats(&single).builds);
        assert_eq!(c, s1, "builds by step {}", 25 * chunk);
    }
    let (c, s1) = (stats(&chained), stats(&single));
    assert!(s1.builds >= 50, "{s1:?}");
    assert_eq!(c.builds, s1.builds, "{c:?} {s1:?}");
    assert!(c.move_checks < s1.move_checks, "{c:?} {s1:?}");
    let state = |s: &fdem_core::solver::Simulation| {
        let m = &s.model;
        [&m.x, &m.v].map(|f| field_bits(f))
    };
    assert_eq!(state(&chained), state(&single));
}

/// The tools' Verlet lists (`ToolCandidates`, skin a quarter of the smallest tet height
/// by default) change which (node, tool) pairs the contact sweep looks at, never a
/// result: with a skin of zero the lists are rebuilt every step and hold exactly the
/// nodes in contact or inside a tool. In the breaking scene with the top platen started
/// 2 um above the grain (so that its contact begins only once the lists have been
/// rebuilt with the platen closer), over 1,000 steps the default skin, a skin of 0.2 um
/// and a skin of zero must end with the same bits (tolerance zero), the top platen in
/// contact at the end.
#[test]
fn tool_candidate_lists_change_no_result() {
    let probe_scene = breaking_scene(1);
    let probe = bench::simulation(&probe_scene).unwrap_or_else(|e| panic!("{e}"));
    let z_top = probe.model.x0.iter().map(|p| p[2]).fold(f64::MIN, f64::max);
    drop(probe);
    let text = breaking_text(1).replace(
        "normal = [0, 0, -1]",
        &format!("point = [0, 0, {:e}], normal = [0, 0, -1]", z_top + 2e-6),
    );
    assert!(text.contains("point = ["));
    let mut scene = load(&text);
    scene.solver.end.travel = None;
    let run = |skin: Option<f64>| {
        let mut sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
        if let Some(skin) = skin {
            sim.tool_candidates = fdem_core::solver::tool_contact::ToolCandidates::new(skin);
        }
        sim.advance(1000);
        let m = &sim.model;
        let contact: Vec<u64> = sim
            .ws
            .contact_slots
            .iter()
            .flat_map(|c| c.force.map(f64::to_bits))
            .collect();
        let xv = [&m.x, &m.v].map(|f| field_bits(f));
        (
            xv,
            contact,
            sim.model.tools[0].force[2],
            sim.tool_candidates.builds,
        )
    };
    let (default, small, zero) = (run(None), run(Some(2e-7)), run(Some(0.0)));
    assert!(default.2.abs() > 0.0, "the top platen touches by step 1000");
    assert!(
        zero.3 >= 1000 && small.3 >= 5 && default.3 < small.3,
        "builds {} {} {}",
        default.3,
        small.3,
        zero.3
    );
    assert_eq!(
        (&default.0, &default.1),
        (&zero.0, &zero.1),
        "default skin against none"
    );
    assert_eq!(
        (&small.0, &small.1),
        (&zero.0, &zero.1),
        "0.2 um skin against none"
    );
}

/// The tool reactions are summed over each tool's Verlet-listed nodes only (a slot out
/// of contact holds +0.0). That must give the sum over every surface node's slot in node
/// order, bit for bit (tolerance zero: the claim is exact), through a crush whose platens
/// come into contact. Checked after every stride of 10 steps: `advance` rebuilds the
/// lists when it starts, so the last step of a stride mostly sums lists built steps
/// before (the build count shows it).
#[test]
fn tool_reactions_over_the_lists_equal_the_sum_over_all_nodes() {
    let mut scene = breaking_scene(1);
    scene.solver.end.travel = None;
    let mut sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
    let nt = sim.model.tools.len();
    assert!(nt >= 2, "two platens");
    let mut touched = 0;
    let strides = 60;
    for stride in 1..=strides {
        let step = 10 * stride;
        sim.advance(10);
        for t in 0..nt {
            let mut f = [0.0f64; 3];
            for node in sim.ws.contact_slots.chunks_exact(nt) {
                for (a, b) in f.iter_mut().zip(node[t].force) {
                    *a += b;
                }
            }
            let got = sim.model.tools[t].force;
            assert_eq!(
                got.map(f64::to_bits),
                f.map(f64::to_bits),
                "tool {t}, step {step}: {got:?} against {f:?}"
            );
            touched += (f != [0.0; 3]) as usize;
        }
    }
    assert!(
        touched > 0,
        "no contact force in 600 steps: the test saw nothing"
    );
    let builds = sim.tool_candidates.builds;
    assert!(
        builds < 2 * strides,
        "{builds} builds over {strides} strides: the lists were rebuilt nearly every step"
    );
}

/// At the switch of the time step the solver advances v by the mean of the two steps and
/// x by the new one (what `mean_step_rule_keeps_second_order` shows second order on an
/// oscillator): every node of the breaking scene (no prescribed nodes) must take exactly
/// v + (h1 + h2)/2 a and then x + h2 v over that step, bit for bit, and the step before
/// and after it h1 and h2 alone.
#[test]
fn the_switch_step_advances_v_by_the_mean_step() {
    let scene = breaking_scene(1);
    let mut sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
    let h1 = sim.dt_before_contact.as_ref().expect("two steps").used;
    let h2 = sim.dt_report.used;
    assert!(sim.model.constraints.is_empty());
    // One step: v + h a, x + h v, node by node.
    let check = |sim: &mut fdem_core::solver::Simulation, hv: f64, hx: f64| {
        let (x, v, a) = (
            sim.model.x.clone(),
            sim.model.v.clone(),
            sim.model.a.clone(),
        );
        sim.step();
        let vn: Vec<[f64; 3]> = v
            .iter()
            .zip(&a)
            .map(|(v, a)| [0, 1, 2].map(|k| v[k] + hv * a[k]))
            .collect();
        let xn: Vec<[f64; 3]> = x
            .iter()
            .zip(&vn)
            .map(|(x, v)| [0, 1, 2].map(|k| x[k] + hx * v[k]))
            .collect();
        assert_eq!(
            field_bits(&sim.model.v),
            field_bits(&vn),
            "v after step {}",
            sim.step
        );
        assert_eq!(
            field_bits(&sim.model.x),
            field_bits(&xn),
            "x after step {}",
            sim.step
        );
    };
    let mut n = 0;
    while !sim.ws.dt_switch.pending {
        check(&mut sim, h1, h1);
        n += 1;
        assert!(n < 2000, "no switch");
    }
    assert_eq!(sim.dt.to_bits(), h1.to_bits());
    check(&mut sim, 0.5 * (h1 + h2), h2);
    assert_eq!(sim.ws.dt_switch.at_step, Some(n));
    assert_eq!(sim.dt.to_bits(), h2.to_bits());
    check(&mut sim, h2, h2);
}

/// The step writes its tet forces in lanes (`solid::tet_forces_serial`: Dm^-1 and V0 from
/// `solid::TetLanes`, groups of 8 tets, blocks starting at a batch of 64), the per-tet
/// form (`solid::tet_forces`) one array entry per tet. On the coarse sphere (898 tets, so
/// a partial last batch) under a smooth deformation, both must give the forces and
/// energies of the matrix form tet by tet (F = Ds Dm^-1, the law's `stress`, the columns
/// of -(P Dm^-T) V0 and node 0 their negated sum, W V0) bit for bit (tolerance zero: the
/// same operations in the same order), the lanes read back through `solid::lane_force`
/// with the stretch split at tet 128 as a block split would, and the lanes past the last
/// tet must hold zeros (a checkpoint stores them).
#[test]
fn tet_lanes_equal_the_per_tet_forces() {
    use fdem_core::solver::solid;
    let scene = breaking_scene(1);
    let sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
    let m = &sim.model;
    let law = scene.material.solid.as_ref();
    let x: Vec<[f64; 3]> =
        m.x0.iter()
            .enumerate()
            .map(|(i, p)| {
                let s = 1e-3 * (0.37 * i as f64).sin();
                [p[0] * (1.0 + s), p[1] * (1.0 - 0.5 * s), p[2] + 1e-6 * s]
            })
            .collect();
    let nt = m.tets.len();
    assert!(nt % solid::CHUNK != 0 && nt > 2 * solid::CHUNK, "{nt} tets");
    let lanes = solid::TetLanes::new(m);
    let (mut fa, mut wa) = (vec![[[0.0; 3]; 4]; nt], vec![0.0; nt]);
    solid::tet_forces(law, &lanes, m, &x, &mut fa, &mut wa);
    let bits = |f: [[f64; 3]; 4]| f.map(|n| n.map(f64::to_bits));
    for t in 0..nt {
        let (p, w) = law.stress(&solid::deformation_gradient(m, &x, t));
        let h = -(p * m.tet_dm_inv[t].transpose()) * m.tet_volume[t];
        let c = |k: usize| [h[(0, k)], h[(1, k)], h[(2, k)]];
        let (c1, c2, c3) = (c(0), c(1), c(2));
        let node0 = [0, 1, 2].map(|r| -(c1[r] + c2[r] + c3[r]));
        assert_eq!(
            bits(fa[t]),
            bits([node0, c1, c2, c3]),
            "per-tet form, tet {t}"
        );
        let we = w * m.tet_volume[t];
        assert_eq!(wa[t].to_bits(), we.to_bits(), "per-tet energy, tet {t}");
    }
    let mut buf = vec![f64::NAN; solid::lane_force_len(nt)];
    let mut we = vec![f64::NAN; nt];
    let cut = 2 * solid::CHUNK;
    let (b0, b1) = buf.split_at_mut(solid::lane_force_offset(cut, 0));
    let (w0, w1) = we.split_at_mut(cut);
    solid::tet_forces_serial(law, &lanes, m, &x, 0, b0, w0);
    solid::tet_forces_serial(law, &lanes, m, &x, cut, b1, w1);
    for t in 0..nt {
        assert_eq!(bits(solid::lane_force(&buf, t)), bits(fa[t]), "tet {t}");
        assert_eq!(we[t].to_bits(), wa[t].to_bits(), "energy of tet {t}");
    }
    assert!(fa.iter().flatten().flatten().any(|&c| c != 0.0), "no force");
    for t in nt..nt.div_ceil(solid::CHUNK) * solid::CHUNK {
        // +0.0 bits: the lanes computed from zero Dm^-1 give -0.0 without the zeroing.
        assert_eq!(
            bits(solid::lane_force(&buf, t)),
            bits([[0.0; 3]; 4]),
            "padding {t}"
        );
    }
}

/// The AVX versions of the hot loops against the widest the CPU has. On a CPU with
/// AVX-512 the suite otherwise never runs the AVX versions (`fdem_core::isa` can force
/// the baseline only), so this test runs `fdem run` on the breaking scene (1,000 steps:
/// intact CIEs leaving their branch, damaged and removed CIEs, fragment contact, platen
/// contact) twice: natively, and under valgrind's `--tool=none`, which executes the
/// program unchanged but reports no AVX-512 to it, so it picks the AVX versions
/// (`summary.json`'s `hot_loops` names them). The two `history.csv` and `fragments.csv` must be
/// the same bytes (tolerance zero: the versions encode the same IEEE operations in the
/// same order, and the history prints every value to round-trip precision). When both
/// runs pick the same versions (no AVX-512 here, or a valgrind that passes it through)
/// the test says so. Without valgrind it is skipped with a note, except under CI
/// (`CI` set), where valgrind is part of the machine and its absence is a failure.
#[test]
fn avx_and_widest_loops_give_the_same_bytes_under_valgrind() {
    use std::process::Command;
    let have = Command::new("valgrind")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        assert!(
            std::env::var_os("CI").is_none(),
            "valgrind is not on PATH under CI"
        );
        eprintln!("valgrind is not on PATH: the AVX versions were not compared");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("breaking.toml");
    let text = breaking_text(1)
        .replace("end = { travel = 60e-6 }", "end = { steps = 1000 }")
        .replace("[output]", "[output]\nhistory_every = 10");
    std::fs::write(&config, &text).unwrap();
    let run = |under_valgrind: bool, out: &str| {
        let mut cmd = if under_valgrind {
            let mut c = Command::new("valgrind");
            c.args(["--tool=none", "-q"])
                .arg(env!("CARGO_BIN_EXE_fdem"));
            c
        } else {
            Command::new(env!("CARGO_BIN_EXE_fdem"))
        };
        let out_dir = dir.path().join(out);
        let o = cmd
            .arg("run")
            .arg(&config)
            .arg("--out")
            .arg(&out_dir)
            .arg("--quiet")
            .output()
            .expect("fdem runs");
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "{out}: {:?}\n{stderr}", o.status);
        let read =
            |f: &str| std::fs::read(out_dir.join(f)).unwrap_or_else(|e| panic!("{out}/{f}: {e}"));
        let summary: serde_json::Value = serde_json::from_slice(&read("summary.json")).unwrap();
        let isa = summary["hot_loops"].as_str().unwrap_or("?").to_string();
        let failed = summary["failures"]["failed"].as_u64().unwrap_or(0);
        assert!(failed >= 10, "{out}: {failed} CIEs failed by step 1000");
        (read("history.csv"), read("fragments.csv"), isa)
    };
    let native = run(false, "native");
    let avx = run(true, "valgrind");
    let rows = native.0.iter().filter(|&&b| b == b'\n').count();
    assert!(rows > 100, "{rows} history lines");
    assert!(
        native.0 == avx.0,
        "history.csv differs between the native run and the run under valgrind"
    );
    assert!(
        native.1 == avx.1,
        "fragments.csv differs between the native run and the run under valgrind"
    );
    if native.2 == avx.2 {
        eprintln!("both runs took the {} loops: nothing was compared", avx.2);
    } else {
        eprintln!("{} (native) and {} (valgrind) loops agree", native.2, avx.2);
    }
}

/// The node forces from the last force evaluation's buffers, summed straight from the
/// model's lists in the solver's order (gravity, tets, CIEs, tool contact slots,
/// fragment contact): the reference for the gather records (`solver::gather`), which
/// the node sum reads in place of the lists.
fn forces_from_the_lists(sim: &fdem_core::solver::Simulation) -> Vec<[f64; 3]> {
    let (m, ws) = (&sim.model, &sim.ws);
    let g = sim.scene.solver.gravity;
    let cie = sim.cie_forces();
    let nt = m.tools.len();
    let fragment = ws
        .fragment_contact
        .as_ref()
        .filter(|f| f.has_forces())
        .map(|f| &f.force);
    (0..m.x.len())
        .map(|v| {
            let mut s = if g == [0.0; 3] {
                [0.0; 3]
            } else {
                g.map(|gk| m.mass[v] * gk)
            };
            let mut add = |f: &[f64; 3]| (0..3).for_each(|k| s[k] += f[k]);
            for &e in m.node_tets.of(v) {
                let t = fdem_core::solver::solid::lane_force(&ws.tet_force, e as usize / 4);
                add(&t[e as usize % 4]);
            }
            for &e in m.node_cies.of(v) {
                add(&cie[e as usize / 6][e as usize % 6]);
            }
            let si = ws.surface_index[v];
            if si != u32::MAX {
                for slot in &ws.contact_slots[si as usize * nt..(si as usize + 1) * nt] {
                    add(&slot.force);
                }
            }
            if let Some(f) = fragment {
                add(&f[v]);
            }
            s
        })
        .collect()
}

/// The node sum reads each node's forces through fixed gather records (one tet, up to
/// three CIEs padded with -0.0, tet entries at their lane offsets) or, for other nodes,
/// the general lists. Every 50 steps of the breaking crush with gravity and a pinned cap
/// (2 threads, 1,000 steps: intact and failing CIEs, tool contact, fragment contact
/// acting), and of the same with CIEs only in the upper half (nodes shared by several
/// tets take the general path), the forces must equal the sums straight over the
/// model's lists ([`forces_from_the_lists`]) bit for bit (tolerance zero: the same
/// entries in the same order). A record pointing at a wrong entry fails it.
#[test]
fn node_forces_equal_the_sums_over_the_lists() {
    let pinned = "\n[[constraints]]\nname = \"cap\"\n\
        nodes = { box = { min = [0.4e-3, -1, -1], max = [1, 1, 1] } }\n\
        motion = { type = \"ramp\", velocity = [0.05, 0, 0], ramp_time = 1e-7 }\n";
    let upper_half = "region = { box = { min = [-1, -1, 0], max = [1, 1, 1] } }";
    let full = breaking_text(2) + pinned;
    let half = full.replace("region = \"all\"", upper_half);
    assert!(half.contains(upper_half));
    for (what, text) in [
        ("CIEs everywhere", &full),
        ("CIEs in the upper half", &half),
    ] {
        let mut scene = load(text);
        scene.solver.gravity = [0.0, 0.0, -9.81];
        scene.solver.end.travel = None;
        let mut sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
        let mut contact_acted = false;
        for _ in 0..20 {
            sim.advance(50);
            contact_acted |= sim
                .ws
                .fragment_contact
                .as_ref()
                .is_some_and(|f| f.has_forces());
            let lists = forces_from_the_lists(&sim);
            let differ: Vec<usize> = (0..lists.len())
                .filter(|&v| field_bits(&sim.model.f[v..=v]) != field_bits(&lists[v..=v]))
                .collect();
            assert!(
                differ.is_empty(),
                "{what}: the forces of {} nodes (the first {:?}) differ from the lists at step {}",
                differ.len(),
                &differ[..differ.len().min(5)],
                sim.step
            );
        }
        let general = sim
            .model
            .node_tets
            .ptr
            .windows(2)
            .filter(|w| w[1] - w[0] > 1)
            .count();
        if what == "CIEs everywhere" {
            assert!(contact_acted, "{what}: fragment contact never acted");
            assert_eq!(general, 0, "{what}");
        } else {
            assert!(general > 100, "{what}: {general} nodes of several tets");
        }
    }
}

/// An interrupt polled on the history row where the run ends anyway (here the step
/// limit) does not override the final reason: the run stops with `Steps` and its last
/// row is the uninterrupted run's. When the interrupt won, the checkpoint of that row
/// made a restart take one step more than the uninterrupted run (a review finding).
/// Without an end on that row the same observer stops the run as `Interrupted` at the
/// first row.
#[test]
fn an_interrupt_on_the_last_row_keeps_the_final_reason() {
    struct Always;
    impl fdem_core::solver::Observer for Always {
        fn interrupted(&self) -> bool {
            true
        }
    }
    use fdem_core::solver::StopReason;
    let mut scene = breaking_scene(1);
    scene.solver.end.travel = None;
    scene.solver.end.steps = Some(20);
    scene.output.history_every = Some(20);
    let mut sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(sim.run(&mut Always).unwrap(), StopReason::Steps);
    assert_eq!(sim.step, 20);
    scene.solver.end.steps = Some(100);
    let mut sim = bench::simulation(&scene).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(sim.run(&mut Always).unwrap(), StopReason::Interrupted);
    assert_eq!(sim.step, 20);
}

//! Solver health checks (inverted elements, penetration into a tool), the per-step peak
//! force, and mass scaling against closed forms.

mod common;

use common::*;
use fdem_core::mesh::structured::box_mesh;
use fdem_core::mesh::TetMesh;
use fdem_core::model::build_model;
use fdem_core::output::summarize;
use fdem_core::solver::{stable_time_step, NoObserver, Simulation, StopReason};

/// A 0.3 mm continuum box on a fixed base, pressed by a platen from above.
fn pressed_box(extra_contact: &str, velocity: f64, solver: &str, output: &str) -> String {
    format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[contact.law]
type = "penalty_coulomb"
{extra_contact}
[[tools]]
name = "press"
shape = {{ type = "platen", normal = [0, 0, -1] }}
motion = {{ type = "ramp", velocity = [0, 0, {velocity}], ramp_time = 2e-8 }}
[[constraints]]
name = "base"
nodes = {{ box = {{ min = [-1, -1, -1], max = [1, 1, 1e-9] }} }}
[solver]
{solver}
[output]
{output}
"#
    )
}

fn cube() -> TetMesh {
    box_mesh([0.0; 3], [3e-4; 3], [3, 3, 3])
}

/// det F of tet `e` at the simulation's current positions (computed here, independently
/// of the solver's check: current over reference volume).
fn det_f(sim: &Simulation, e: usize) -> f64 {
    let t = sim.model.tets[e];
    let p = t.map(|v| sim.model.x[v as usize]);
    let q = t.map(|v| sim.model.x0[v as usize]);
    let vol = |p: [[f64; 3]; 4]| fdem_core::mesh::tet_volume(&p[0], &p[1], &p[2], &p[3]);
    vol(p) / vol(q)
}

/// Three times the stable step makes the press-loaded box blow up; with the energy check
/// relaxed (so that it cannot fire first) the solver stops on an inverted element, names
/// it, and that tet really is inverted (det F <= 0, recomputed here) when the run stops.
#[test]
fn huge_step_is_stopped_as_an_inverted_element() {
    let probe = scene(&pressed_box("", -1.0, "end = { steps = 10 }", ""));
    let crit = simulation(&probe, &cube()).dt_report.critical;
    let sc = scene(&pressed_box(
        "",
        -1.0,
        &format!(
            "time_step = {:e}\nenergy_tolerance = 1e30\nend = {{ steps = 5000 }}",
            3.0 * crit
        ),
        "history_every = 1",
    ));
    let mut sim = simulation(&sc, &cube());
    let err = sim
        .run(&mut NoObserver)
        .expect_err("3x the limit must fail");
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(
        msg.contains("inverted element") && msg.contains("det F"),
        "{msg}"
    );
    assert!(msg.contains("time step"), "{msg}");
    let tet: usize = msg
        .split("tet ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no tet id in: {msg}"));
    let j = det_f(&sim, tet);
    assert!(j <= 0.0 || !j.is_finite(), "tet {tet} has det F = {j}");
    assert!(sim.rows.iter().flatten().all(|v| v.is_finite()));
}

/// A penalty 10^4 times softer than the default and a press closing at 20 m/s: the
/// platen sinks into the box. The solver stops when a node is deeper than the limit
/// (0.5 of its element height by default), naming the node and the tool, and the named
/// node really is that deep (the gap is recomputed here from the tool's geometry).
#[test]
fn soft_penalty_and_fast_tool_are_stopped_as_penetration() {
    let sc = scene(&pressed_box(
        "penalty_scale = 1e-4",
        -20.0,
        "end = { time = 2e-5 }",
        "history_every = 10",
    ));
    let mut sim = simulation(&sc, &cube());
    let err = sim
        .run(&mut NoObserver)
        .expect_err("the press must sink in");
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(msg.contains("excessive penetration"), "{msg}");
    assert!(msg.contains("tool \"press\""), "{msg}");
    assert!(msg.contains("max_penetration = 0.5"), "{msg}");
    let node: usize = msg
        .split("node ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no node id in: {msg}"));
    let (gap, _) = sim.model.tools[0].gap(&sim.model.x[node]);
    let height = sim
        .model
        .node_tets
        .of(node)
        .iter()
        .map(|&e| sim.model.tet_height[e as usize / 4])
        .fold(f64::INFINITY, f64::min);
    assert!(-gap > 0.5 * height, "gap {gap} vs height {height}");
    // The same scene with the default penalty runs through without the message.
    let sc = scene(&pressed_box(
        "",
        -20.0,
        "end = { time = 2e-7 }",
        "history_every = 10",
    ));
    let mut sim = simulation(&sc, &cube());
    sim.run(&mut NoObserver)
        .unwrap_or_else(|e| panic!("default penalty: {e}"));
}

/// F_max is sampled at every step: a run writing a history row every step and one
/// writing every 50th step report the same F_max, travel and time at it, bit for bit, and
/// both equal the largest force over the every-step history (the independent reference);
/// the sparse history alone would miss the peak.
#[test]
fn peak_force_does_not_depend_on_the_output_interval() {
    let run = |every: u64| {
        let sc = scene(&pressed_box(
            "",
            -1.0,
            // This test is about the peak, not the ledger: at a row every step the balance
            // check would see the start-up transient of the contact.
            "end = { time = 3e-7 }\nenergy_tolerance = 1e30",
            &format!("history_every = {every}"),
        ));
        let mut sim = simulation(&sc, &cube());
        let reason = sim.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(reason, StopReason::Time);
        let s = summarize(&sim, reason, 0.0);
        let row_max = sim.rows.iter().map(|r| r[3]).fold(f64::MIN, f64::max);
        (s.f_max, s.travel_at_f_max, s.time_at_f_max, row_max)
    };
    let (f1, u1, t1, rows1) = run(1);
    let (f50, u50, t50, rows50) = run(50);
    eprintln!("F_max {f1:e} N at {u1:e} m; rows every 50 steps peak at {rows50:e} N");
    assert!(f1 > 0.0);
    assert_eq!(f1, f50);
    assert_eq!(u1, u50);
    assert_eq!(t1, t50);
    assert_eq!(f1, rows1);
    assert!(rows50 <= f1);
}

/// Mass scaling by a factor 2 on a uniform Kuhn box: every tet is congruent, so every
/// tet has the same own step dt_e and gets the same density factor
/// s = (2 dt_0 sqrt(1.02) / (0.9 dt_e))^2 (dt_0 the unscaled step used, 1.02 the
/// power-iteration margin, 0.9 the safety factor): the added mass is (s - 1) M. dt_e is
/// computed here independently, by the power iteration on a model of one tet alone
/// (whose lumped masses are exactly rho V / 4); it converges to 1e-5, hence the 1e-4
/// tolerance. The run uses exactly the target step, every node's mass is s times the
/// original, so the added mass carries (s - 1) / s of E_K (round-off), and the energy
/// balance of a compressed, ringing box closes within 1 % of the external work.
#[test]
fn mass_scaling_reaches_the_target_and_keeps_the_ledger_closed() {
    let mesh = cube();
    // Prescribed top face instead of a platen: the tool's contact penalties would hold
    // the step below the target (mass scaling of tets cannot lift them; the solver says so).
    let constrained = |ms: &str| {
        format!(
            r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[[constraints]]
name = "base"
nodes = {{ box = {{ min = [-1, -1, -1], max = [1, 1, 1e-9] }} }}
[[constraints]]
name = "top"
nodes = {{ box = {{ min = [-1, -1, 2.9999e-4], max = [1, 1, 1] }} }}
motion = {{ type = "ramp", velocity = [0, 0, -1.0], ramp_time = 2e-8 }}
[solver]
end = {{ time = 4e-7 }}
{ms}
[output]
history_every = 20
"#
        )
    };
    let plain = scene(&constrained(""));
    let dt0 = simulation(&plain, &mesh).dt;
    let with_tool = scene(&pressed_box(
        "",
        -1.0,
        "end = { steps = 10 }\nmass_scaling = { factor = 2.0 }",
        "",
    ));
    let (mdl, rep) = build_model(&with_tool, &mesh).unwrap_or_else(|e| panic!("{e}"));
    let msg = Simulation::new(&with_tool, mdl, rep)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(msg.contains("contact penalties"), "{msg}");
    let one = TetMesh {
        points: mesh.tets[0].iter().map(|&v| mesh.points[v]).collect(),
        tets: vec![[0, 1, 2, 3]],
        ..Default::default()
    };
    let one_scene = scene(&format!(
        "[grain]\ngenerator = {{ type = \"box\", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}\n{QUARTZ}\n[solver]\nend = {{ steps = 1 }}\n"
    ));
    let (one_model, _) = build_model(&one_scene, &one).unwrap_or_else(|e| panic!("{e}"));
    let r = stable_time_step(
        &one_model,
        one_scene.material.solid.as_ref(),
        2650.0,
        None,
        None,
        1.0,
        None,
    );
    let dt_e = r.critical * fdem_core::solver::timestep::EIGEN_MARGIN.sqrt();
    let target = 2.0 * dt0;
    let s = (target * 1.02f64.sqrt() / (0.9 * dt_e)).powi(2);

    let sc = scene(&constrained("mass_scaling = { factor = 2.0 }"));
    let mut sim = simulation(&sc, &mesh);
    let rep = sim
        .dt_report
        .mass_scaling
        .clone()
        .expect("mass scaling report");
    let m0 = 2650.0 * 27e-12;
    eprintln!(
        "dt_e {dt_e:e} s (one tet), unscaled dt {dt0:e} s, target {target:e} s; s = {s:.6}; report {rep:?}"
    );
    assert_eq!(sim.dt, target);
    assert_eq!(rep.scaled_tets, mesh.tets.len());
    let closed = (s - 1.0) * m0;
    assert!(
        (rep.added_mass - closed).abs() < 1e-4 * closed,
        "added {:e} kg vs closed form {closed:e} kg",
        rep.added_mass
    );
    assert!((rep.added_fraction - (s - 1.0)).abs() < 1e-4 * (s - 1.0));
    assert!(sim.dt_report.critical * 0.9 >= target);
    sim.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
    let e = sim.energies();
    eprintln!("{e:?}");
    assert!(e.external_work > 0.0);
    assert!(e.balance_error.abs() < 0.01 * e.external_work, "{e:?}");
    let share = (s - 1.0) / s;
    assert!(
        (e.kinetic_added - share * e.kinetic).abs() < 1e-9 * e.kinetic,
        "E_K,added {:e} vs {share} E_K {:e}",
        e.kinetic_added,
        e.kinetic
    );
    // Reported in the history (last column) and in the summary's time-step report.
    let last = sim.rows.last().map(|r| r[r.len() - 1]).unwrap_or(f64::NAN);
    assert_eq!(last, e.kinetic_added);
    let json =
        serde_json::to_value(summarize(&sim, StopReason::Time, 0.0).time_step).unwrap_or_default();
    assert!(
        json["mass_scaling"]["added_mass"].as_f64().is_some(),
        "{json}"
    );
}

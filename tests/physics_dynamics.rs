//! Explicit dynamics against closed forms: wave speed, stable step, rigid rotation,
//! and the initiation criterion as a one-line switch.

mod common;

use common::*;
use fdem_core::mesh::structured::box_mesh;
use fdem_core::solver::{NoObserver, Simulation};

/// A continuum bar (20 mm x 0.5 mm x 0.5 mm, 80 x 2 x 2 cells) struck at x = 0 with a
/// velocity step of 1 m/s. The wave front (where the particle velocity reaches half the
/// impact velocity) must travel at sqrt(E/rho). With nu = 0 the bar and dilatational
/// speeds coincide, so the closed form is unambiguous. Timing the front between two
/// stations (5 and 15 mm) cancels the constant offset of the smeared front; 2 %
/// tolerance covers the mesh's dispersion (the front spreads over a few elements).
#[test]
fn bar_wave_front_travels_at_bar_speed() {
    let sc = scene(
        r#"
[grain]
generator = { type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }
[material]
density = 2650.0
[material.solid]
type = "linear_elastic"
youngs_modulus = 94.4e9
poisson_ratio = 0.0

[[constraints]]
name = "struck end"
nodes = { box = { min = [-1, -1, -1], max = [1e-9, 1, 1] } }
motion = { type = "ramp", velocity = [1.0, 0, 0], ramp_time = 0.0 }
components = [true, false, false]

[solver]
end = { time = 3e-6 }
"#,
    );
    let mesh = box_mesh([0.0, 0.0, 0.0], [20e-3, 0.5e-3, 0.5e-3], [80, 2, 2]);
    let mut sim = simulation(&sc, &mesh);
    let stations = [5e-3, 15e-3];
    let nodes: Vec<Vec<usize>> = stations
        .iter()
        .map(|&xs| {
            (0..sim.model.n_nodes())
                .filter(|&i| (sim.model.x0[i][0] - xs).abs() < 1e-9)
                .collect()
        })
        .collect();
    let mut arrival = [f64::NAN; 2];
    let mut prev = [0.0; 2];
    let mut t_prev = 0.0;
    while sim.time < 3e-6 && arrival.iter().any(|a| a.is_nan()) {
        sim.step();
        for s in 0..2 {
            let v: f64 =
                nodes[s].iter().map(|&i| sim.model.v[i][0]).sum::<f64>() / nodes[s].len() as f64;
            if arrival[s].is_nan() && v >= 0.5 {
                // Linear interpolation of the half-amplitude crossing.
                arrival[s] = t_prev + (sim.time - t_prev) * (0.5 - prev[s]) / (v - prev[s]);
            }
            prev[s] = v;
        }
        t_prev = sim.time;
    }
    let c = (10e-3) / (arrival[1] - arrival[0]);
    let exact = (94.4e9f64 / 2650.0).sqrt();
    eprintln!("front speed {c:.2} m/s, sqrt(E/rho) {exact:.2} m/s");
    assert!(
        (c - exact).abs() < 0.02 * exact,
        "front speed {c:.1} m/s vs sqrt(E/rho) = {exact:.1} m/s"
    );
}

/// A box with randomly displaced interior nodes (up to 30 % of the cell size) and CIEs
/// on every facet, squeezed by a platen: 10,000 steps at the reported step stay stable
/// (no error, energy balance within the default 5 %). The same scene at 1.5 times the
/// computed limit diverges and is stopped with a message naming the time step, and the
/// history it kept is finite. Fragment contact is off: no CIE fails here, and its
/// stable-step bound (a spring for every contact that could ever start, see
/// `fragment_contact::potential_springs`) would make 1.5x that step still stable; the
/// test is about the limit of the elements, the CIEs and the tool contact.
#[test]
fn reported_step_is_stable_and_one_and_a_half_times_it_is_not() {
    let base = format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[cohesive]
region = "all"
[cohesive.law]
type = "bilinear"
[contact]
fragments = false
[contact.law]
type = "penalty_coulomb"
[[tools]]
name = "press"
shape = {{ type = "platen", normal = [0, 0, -1] }}
motion = {{ type = "ramp", velocity = [0, 0, -0.05], ramp_time = 1e-6 }}
[[constraints]]
name = "base"
nodes = {{ box = {{ min = [-1, -1, -1], max = [1, 1, 1e-9] }} }}
"#
    );
    let mut mesh = box_mesh([0.0; 3], [3e-4; 3], [3, 3, 3]);
    let mut seed: u64 = 12345;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    for p in &mut mesh.points {
        if p.iter().all(|&c| c > 1e-9 && c < 3e-4 - 1e-9) {
            for c in p.iter_mut() {
                *c += 0.6 * 1e-4 * rnd();
            }
        }
    }
    assert!((0..mesh.tets.len()).all(|t| mesh.volume_of(t) > 0.0));

    let sc = scene(&format!("{base}\n[solver]\nend = {{ steps = 10000 }}\n"));
    let mut sim = simulation(&sc, &mesh);
    sim.run(&mut NoObserver)
        .unwrap_or_else(|e| panic!("run at the reported step failed: {e}"));
    assert_eq!(sim.step, 10_000);
    let critical = sim.dt_report.critical;
    eprintln!("time step report {:?}", sim.dt_report);

    let sc = scene(&format!(
        "{base}\n[solver]\ntime_step = {:e}\nend = {{ steps = 10000 }}\n[output]\nhistory_every = 10\n",
        1.5 * critical
    ));
    let mut sim = simulation(&sc, &mesh);
    let err = sim
        .run(&mut NoObserver)
        .expect_err("1.5x the limit must diverge");
    let msg = err.to_string();
    eprintln!("1.5x: {msg}");
    assert!(
        msg.contains("time step") && (msg.contains("unstable") || msg.contains("energy balance")),
        "{msg}"
    );
    assert!(sim.step < 10_000);
    assert!(sim.rows.iter().flatten().all(|v| v.is_finite()));
}

/// 90 degrees of rigid rotation of a whole model: St Venant-Kirchhoff gives zero force
/// (round-off: relative 1e-9 of E h^2, the force scale of a unit strain); the linear law
/// gives forces of order E h^2 (its small-strain measure sym(R - I) = diag(-1, -1, 0) is
/// a 100 % spurious strain), which is why fragments need the rotation-exact law.
#[test]
fn rigid_rotation_is_stress_free_only_with_the_rotation_exact_law() {
    let mesh = box_mesh([0.0; 3], [2e-4; 3], [2, 2, 2]);
    let h: f64 = 1e-4;
    for (law, exact) in [("st_venant_kirchhoff", true), ("linear_elastic", false)] {
        let sc = scene(&format!(
            r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
[material]
density = 2650.0
[material.solid]
type = "{law}"
[solver]
end = {{ steps = 1 }}
"#
        ));
        let mut sim = simulation(&sc, &mesh);
        for i in 0..sim.model.n_nodes() {
            let p = sim.model.x0[i];
            sim.model.x[i] = [-p[1], p[0], p[2]];
        }
        let m = &sim.model;
        let mut f = vec![[[0.0; 3]; 4]; m.tets.len()];
        let mut w = vec![0.0; m.tets.len()];
        let lanes = fdem_core::solver::solid::TetLanes::new(m);
        let solid = sc.material.solid.as_ref();
        fdem_core::solver::solid::tet_forces(solid, &lanes, m, &m.x, &mut f, &mut w);
        let fmax = f
            .iter()
            .flatten()
            .flatten()
            .fold(0.0f64, |a, &b| a.max(b.abs()));
        let scale = 94.4e9 * h * h;
        if exact {
            assert!(fmax < 1e-9 * scale, "{law}: max force {fmax:e} N");
        } else {
            assert!(
                fmax > 0.1 * scale,
                "{law}: rotation error {:.3} E h^2",
                fmax / scale
            );
        }
        let _ = Simulation::history_header(&sim);
    }
}

/// The same interface scene twice, differing in one `type =` line: pulled along a
/// direction where t_n/N_max = t_s/S_max, the quadratic criterion initiates when each
/// ratio is 1/sqrt(2), the maximum criterion when each is 1. Loading is slow
/// (quasi-static) and linear before initiation, so the top displacement at the first
/// damage must differ by the factor 1/sqrt(2); 5 % covers the step and row resolution
/// and the blocks' small dynamic oscillation.
#[test]
fn initiation_criterion_is_a_one_line_switch() {
    let a = 1e-4;
    // delta_s / delta_n = k_n S / (k_s N) makes the two ratios equal.
    let ratio = 9.44e13 * 12.6e6 / (4.22e13 * 25.3e6);
    let v = 0.05;
    let run = |criterion: &str| -> f64 {
        let text = format!(
            r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[cohesive]
region = {{ between = {{ a = "top", b = "bottom" }} }}
[cohesive.law]
type = "bilinear"
[cohesive.law.initiation]
type = "{criterion}"
[[constraints]]
name = "top"
nodes = {{ box = {{ min = [-1, -1, 0.99e-4], max = [1, 1, 1] }} }}
motion = {{ type = "ramp", velocity = [{vs}, 0, {v}], ramp_time = 1e-6 }}
[[constraints]]
name = "bottom"
nodes = {{ box = {{ min = [-1, -1, -1], max = [1, 1, -0.99e-4] }} }}
[solver]
end = {{ time = 2e-5 }}
[output]
history_every = 5
"#,
            vs = v * ratio
        );
        let sc = scene(&text);
        let mesh = split_box([0.0, 0.0, -a], [a, a, a], [1, 1, 2]);
        let mut sim = simulation(&sc, &mesh);
        sim.run(&mut NoObserver).unwrap();
        let header = sim.history_header();
        let col = header
            .iter()
            .position(|h| h.starts_with("cies_damaged"))
            .unwrap();
        let row = sim
            .rows
            .iter()
            .find(|r| r[col] > 0.0)
            .unwrap_or_else(|| panic!("{criterion}: never initiated"));
        let t = row[1];
        fdem_core::model::tools::displacement(&sc.constraints[0].motion, t)[2]
    };
    let u_max = run("max_nominal_stress");
    let u_quad = run("quadratic_nominal_stress");
    let r = u_quad / u_max;
    eprintln!("onset displacement: max {u_max:.4e} m, quadratic {u_quad:.4e} m, ratio {r:.4}");
    assert!(
        (r - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.05 * std::f64::consts::FRAC_1_SQRT_2,
        "onset displacement ratio quadratic/max = {r:.4} (expected 1/sqrt 2)"
    );
}

/// Bulk viscosity on the struck bar: the dissipated energy E_V enters the ledger (the
/// balance closes within 1 % of the external work, as without it), it is positive, and
/// it damps the numerical ringing behind the front: the peak particle velocity at the far
/// station overshoots the impact velocity (numerical ringing: +21 % undamped) by less
/// (+3 % with b1 = 0.5).
#[test]
fn bulk_viscosity_damps_ringing_and_closes_the_ledger() {
    let run = |bv: &str| {
        let sc = scene(&format!(
            r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
[material]
density = 2650.0
[material.solid]
type = "linear_elastic"
youngs_modulus = 94.4e9
poisson_ratio = 0.25
[[constraints]]
name = "struck end"
nodes = {{ box = {{ min = [-1, -1, -1], max = [1e-9, 1, 1] }} }}
motion = {{ type = "ramp", velocity = [1.0, 0, 0], ramp_time = 0.0 }}
components = [true, false, false]
[solver]
end = {{ time = 2.5e-6 }}
{bv}
"#
        ));
        let mesh = box_mesh([0.0, 0.0, 0.0], [20e-3, 0.5e-3, 0.5e-3], [80, 2, 2]);
        let mut sim = simulation(&sc, &mesh);
        let station: Vec<usize> = (0..sim.model.n_nodes())
            .filter(|&i| (sim.model.x0[i][0] - 10e-3).abs() < 1e-9)
            .collect();
        let mut vmax: f64 = 0.0;
        while sim.time < 2.5e-6 {
            sim.step();
            let v = station.iter().map(|&i| sim.model.v[i][0]).sum::<f64>() / station.len() as f64;
            vmax = vmax.max(v);
        }
        (vmax, sim.energies(), sim.dt_report.clone())
    };
    let (v_plain, e_plain, _) = run("");
    let (v_visc, e_visc, dt) = run("bulk_viscosity = { linear = 0.5, quadratic = 1.2 }");
    eprintln!(
        "peak velocity at 10 mm: {v_plain:.3} m/s undamped, {v_visc:.3} m/s with bulk viscosity; E_V = {:.3e} J of E_W {:.3e} J, balance {:.2e}; dt {:.3e} s",
        e_visc.viscous, e_visc.external_work, e_visc.balance_error, dt.used
    );
    assert_eq!(e_plain.viscous, 0.0);
    assert!(e_visc.viscous > 0.0);
    assert!(e_visc.balance_error.abs() < 0.01 * e_visc.external_work);
    assert!(e_plain.balance_error.abs() < 0.01 * e_plain.external_work);
    assert!(v_visc < v_plain, "{v_visc} vs {v_plain}");
}

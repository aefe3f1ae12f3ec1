//! Single-interface drivers for the bilinear law (PHYSICS.md section 4): one integration
//! point driven along a prescribed separation path, no dynamics.

use fdem_core::laws::CohesiveLaw;
use fdem_plugins::bilinear::{slot, Bilinear};

struct Run {
    peak_traction: f64,
    dissipated: f64,
    final_damage: f64,
    state: Vec<f64>,
}

fn eff(t: &[f64; 3]) -> f64 {
    (t[0].max(0.0).powi(2) + t[1] * t[1] + t[2] * t[2]).sqrt()
}

/// Drive along `dir * s` for s in [0, s_end] in `n` equal increments, plus the exact point
/// `s_exact` (so the onset is sampled), integrating the work by the trapezoidal rule.
fn drive(law: &Bilinear, dir: [f64; 3], s_exact: f64, s_end: f64, n: usize) -> Run {
    let mut state = vec![0.0; law.n_state()];
    law.init_state(0, &mut state);
    let mut path: Vec<f64> = (0..=n).map(|i| s_end * i as f64 / n as f64).collect();
    path.push(s_exact);
    path.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let mut work = 0.0;
    let mut prev_t = [0.0; 3];
    let mut prev_d = [0.0; 3];
    let mut peak: f64 = 0.0;
    let mut last = None;
    for s in path {
        let d = [dir[0] * s, dir[1] * s, dir[2] * s];
        let r = law.update(&d, &mut state);
        for k in 0..3 {
            work += 0.5 * (r.traction[k] + prev_t[k]) * (d[k] - prev_d[k]);
        }
        peak = peak.max(eff(&r.traction));
        prev_t = r.traction;
        prev_d = d;
        last = Some(r);
    }
    let last = last.unwrap();
    Run {
        peak_traction: peak,
        dissipated: work - last.recoverable,
        final_damage: last.damage,
        state,
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Mode I: peak = N_max, onset at N_max / k_n, full separation at 2 G_nC / N_max,
/// dissipation G_nC = 100 J/m^2. Tolerances: onset and peak are computed in closed form
/// (1e-9 covers round-off); the dissipated energy is a trapezoidal integral of a
/// piecewise-linear curve whose kinks fall inside increments, so its error is below one
/// increment's triangle, 1e-4 relative with 20,000 increments (we assert 0.1 %).
#[test]
fn pure_mode_one() {
    let law = Bilinear::default();
    let n_max = 25.3e6;
    let d0 = n_max / law.k_n;
    let dsep = 2.0 * 100.0 / n_max;
    let r = drive(&law, [1.0, 0.0, 0.0], d0, 1.2 * dsep, 20_000);
    assert!(rel(r.peak_traction, n_max) < 1e-9, "{}", r.peak_traction);
    assert!(rel(r.state[slot::DELTA_0], d0) < 1e-9);
    assert!(rel(r.state[slot::DELTA_SEP], dsep) < 1e-9);
    assert_eq!(r.final_damage, 1.0);
    assert!(rel(r.dissipated, 100.0) < 1e-3, "{}", r.dissipated);
    assert!(r.state[slot::CHI].abs() < 1e-12, "pure tension: chi = 0");
}

/// Mode II: peak S_max, G_sC = 200 J/m^2, chi = 1 (same tolerances as mode I).
#[test]
fn pure_mode_two() {
    let law = Bilinear::default();
    let s_max = 12.6e6;
    let d0 = s_max / law.k_s;
    let dsep = 2.0 * 200.0 / s_max;
    let r = drive(&law, [0.0, 1.0, 0.0], d0, 1.2 * dsep, 20_000);
    assert!(rel(r.peak_traction, s_max) < 1e-9);
    assert!(rel(r.state[slot::DELTA_0], d0) < 1e-9);
    assert!(rel(r.state[slot::DELTA_SEP], dsep) < 1e-9);
    assert!(rel(r.dissipated, 200.0) < 1e-3, "{}", r.dissipated);
    assert!((r.state[slot::CHI] - 1.0).abs() < 1e-12);
}

/// Mixed mode with k_n = k_s and equal normal and shear opening: the shear share is 1/2,
/// BK gives G_C = 100 + 100 (1/2)^2 = 125 J/m^2; the max-stress criterion initiates on the
/// shear component at t_s = S_max, so sigma_eff0 = sqrt(2) S_max.
#[test]
fn mixed_mode() {
    let law = Bilinear {
        k_s: 9.44e13,
        k_t: 9.44e13,
        ..Bilinear::default()
    };
    let s_max = 12.6e6;
    let dir = [
        std::f64::consts::FRAC_1_SQRT_2,
        std::f64::consts::FRAC_1_SQRT_2,
        0.0,
    ];
    let d0 = 2f64.sqrt() * s_max / law.k_n; // effective separation at onset
    let sigma0 = 2f64.sqrt() * s_max;
    let dsep = 2.0 * 125.0 / sigma0;
    let r = drive(&law, dir, d0, 1.2 * dsep, 20_000);
    assert!(rel(r.peak_traction, sigma0) < 1e-9);
    assert!(rel(r.state[slot::DELTA_0], d0) < 1e-9);
    assert!(rel(r.state[slot::G_C], 125.0) < 1e-12);
    assert!(rel(r.dissipated, 125.0) < 1e-3, "{}", r.dissipated);
    assert!((r.state[slot::CHI] - 0.5).abs() < 1e-12);
}

/// An increment that overshoots the strength still initiates exactly at it: one step from
/// 0 to 3 delta_0 records delta_0 and sigma_eff0 = N_max in closed form.
#[test]
fn overshooting_increment_initiates_at_the_strength() {
    let law = Bilinear::default();
    let mut st = vec![0.0; law.n_state()];
    law.init_state(0, &mut st);
    let d0 = 25.3e6 / law.k_n;
    let r = law.update(&[3.0 * d0, 0.0, 0.0], &mut st);
    assert!(rel(st[slot::DELTA_0], d0) < 1e-12);
    let dsep = 2.0 * 100.0 / 25.3e6;
    let expected_d = dsep * (3.0 * d0 - d0) / (3.0 * d0 * (dsep - d0));
    assert!(rel(r.damage, expected_d) < 1e-12);
}

/// Unloading from the softening branch follows the secant to the origin with the damage
/// frozen; reloading retraces it. Compression after damage uses the undamaged k_n.
#[test]
fn unloading_follows_the_secant_and_compression_is_undamaged() {
    let law = Bilinear::default();
    let mut st = vec![0.0; law.n_state()];
    law.init_state(0, &mut st);
    let dsep = 2.0 * 100.0 / 25.3e6;
    let d_mid = 0.5 * dsep;
    let mut steps = 0;
    let mut d = 0.0;
    while d < d_mid {
        d = (steps as f64 + 1.0) * d_mid / 500.0;
        law.update(&[d, 0.0, 0.0], &mut st);
        steps += 1;
    }
    let damage = st[slot::DAMAGE];
    assert!(damage > 0.5 && damage < 1.0);
    for i in (0..=10).rev() {
        let x = d_mid * i as f64 / 10.0;
        let r = law.update(&[x, 0.0, 0.0], &mut st);
        // Secant: t = (1 - D) k_n x, with D unchanged (round-off only).
        assert!((r.traction[0] - (1.0 - damage) * law.k_n * x).abs() <= 1e-9 * law.k_n * d_mid);
        assert_eq!(r.damage, damage);
    }
    let r = law.update(&[-1e-6, 0.0, 0.0], &mut st);
    assert_eq!(r.traction[0], -law.k_n * 1e-6);
    assert_eq!(r.damage, damage);
}

/// Pure compression, however large, causes no damage.
#[test]
fn compression_causes_no_damage() {
    let law = Bilinear::default();
    let mut st = vec![0.0; law.n_state()];
    law.init_state(0, &mut st);
    for i in 1..100 {
        let r = law.update(&[-1e-5 * i as f64, 0.0, 0.0], &mut st);
        assert_eq!(r.damage, 0.0);
        assert_eq!(r.mode_mix, -1.0);
    }
}

//! Study charts: Pareto front, Richardson extrapolation, initial stiffness, stability
//! classification, and the chart files of tiny fake study directories (no simulation).

use fdem_core::study::charts::{
    classify, element_size, hertz_platens, hertz_sphere, initial_stiffness, pareto_front,
    reference, richardson, varies_jointly, write_mesh_dependence, write_speed_accuracy,
    write_stability, StabilityClass,
};
use fdem_core::study::runner::CaseStatus;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fdem_charts_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("{e}"));
    d
}

/// A product of two parameters varies them jointly; a one-at-a-time sweep from a
/// reference, a single line, or a single value of either does not.
#[test]
fn joint_variation_is_a_product_not_a_sweep() {
    // 3 x 2 product of dt ratios and speeds.
    let product: Vec<[f64; 2]> = [0.5, 1.0, 2.0]
        .iter()
        .flat_map(|&d| [0.2, 2.0].map(|v| [d, v]))
        .collect();
    assert!(varies_jointly(&product));
    // One at a time from the reference (0.9, 0.2): dt swept at 0.2 m/s, speed swept at 0.9.
    let sweep = [
        [0.9, 0.2],
        [0.5, 0.2],
        [2.0, 0.2],
        [0.9, 0.02],
        [0.9, 2.0],
        [0.9, 20.0],
    ];
    assert!(!varies_jointly(&sweep));
    // The same with rounding noise below 1e-9 relative on the reference dt ratio.
    let noisy = sweep.map(|[d, v]| [if d == 0.9 { d * (1.0 + 1e-12) } else { d }, v]);
    assert!(!varies_jointly(&noisy));
    // Neither the order of the points nor that of the parameters matters: a cross about
    // (0.9, 0.2) with a tie between two values of the second parameter, in every order.
    let tie = [[0.9, 0.02], [0.5, 0.2], [0.9, 2.0]];
    for order in [[0, 1, 2], [1, 0, 2], [2, 1, 0], [1, 2, 0]] {
        let p: Vec<[f64; 2]> = order.iter().map(|&i| tie[i]).collect();
        let swapped: Vec<[f64; 2]> = p.iter().map(|&[a, b]| [b, a]).collect();
        assert!(!varies_jointly(&p) && !varies_jointly(&swapped), "{p:?}");
    }
    // A product with one extra point off the grid stays joint, in either parameter order.
    let mut extra = product.clone();
    extra.push([4.0, 20.0]);
    let swapped: Vec<[f64; 2]> = extra.iter().map(|&[a, b]| [b, a]).collect();
    assert!(varies_jointly(&extra) && varies_jointly(&swapped));
    // One speed only, or one dt only.
    assert!(!varies_jointly(&[[0.5, 0.2], [1.0, 0.2], [2.0, 0.2]]));
    assert!(!varies_jointly(&[[0.9, 0.2], [0.9, 2.0]]));
    assert!(!varies_jointly(&[]));
}

/// Hertz between two rigid tools against its closed forms: two platens give
/// (sqrt 2 / 3) E* sqrt(R) D^1.5; two equal caps of radius R_t give (4/3) E* sqrt(R_eq)
/// (D/2)^1.5 with R_eq = R R_t / (R + R_t) (each contact takes half the approach); a platen
/// and a cap split D so that both carry the same force. Tolerance 1e-12 relative: the
/// same arithmetic in another order (powf of 2/3 and 1.5 round at 1e-16).
#[test]
fn hertz_between_platens_and_caps() {
    let (e, nu, r) = (94.4e9, 0.118, 0.5e-3);
    let e_star = e / (1.0 - nu * nu);
    for d in [1e-7, 1e-6, 1e-5] {
        let platens = hertz_sphere(e, nu, r, [0.0, 0.0], d).unwrap_or(f64::NAN);
        let closed = hertz_platens(e, nu, r, d);
        assert!(
            (platens - closed).abs() <= 1e-12 * closed,
            "{platens} {closed}"
        );
        let rt = 0.2e-3;
        let caps = hertz_sphere(e, nu, r, [1.0 / rt, 1.0 / rt], d).unwrap_or(f64::NAN);
        let r_eq = r * rt / (r + rt);
        let closed = 4.0 / 3.0 * e_star * r_eq.sqrt() * (d / 2.0).powf(1.5);
        assert!((caps - closed).abs() <= 1e-12 * closed, "{caps} {closed}");
        // Platen + cap: the force F gives each contact its own approach; they add to d.
        let f = hertz_sphere(e, nu, r, [0.0, 1.0 / rt], d).unwrap_or(f64::NAN);
        let d_i = |r_i: f64| (f / (4.0 / 3.0 * e_star * r_i.sqrt())).powf(2.0 / 3.0);
        let sum = d_i(r) + d_i(r_eq);
        assert!((sum - d).abs() <= 1e-12 * d, "{sum} {d}");
    }
    // Two flat surfaces are no Hertz contact; nor is a non-positive modulus.
    assert!(hertz_sphere(e, nu, f64::INFINITY, [0.0, 0.0], 1e-6).is_none());
    assert!(hertz_sphere(-e, nu, r, [0.0, 0.0], 1e-6).is_none());
}

#[test]
fn pareto_front_of_synthetic_points() {
    // Closed form: on (t, e) = (k, 1/k) for k = 1..5 every point is optimal (trading time
    // for error); (3, 0.5) and (5, 0.9) are dominated by (2, 0.5) and (4, 0.25); (0.5, 2)
    // is the fastest and so optimal; a NaN is never on the front.
    let mut pts: Vec<(f64, f64)> = (1..=5).map(|k| (k as f64, 1.0 / k as f64)).collect();
    pts.push((3.0, 0.5));
    pts.push((5.0, 0.9));
    pts.push((0.5, 2.0));
    pts.push((0.1, f64::NAN));
    let f = pareto_front(&pts);
    assert_eq!(f, vec![7, 0, 1, 2, 3, 4]);
    // Exact duplicates do not dominate each other.
    assert_eq!(pareto_front(&[(1.0, 1.0), (1.0, 1.0)]), vec![0, 1]);
}

#[test]
fn richardson_recovers_an_exact_power_law() {
    // q = 3 + 5 h^1.7 at non-uniform h: the bisection recovers p and q_inf to its
    // convergence (200 halvings of [0.05, 12]: far below 1e-9).
    let q = |h: f64| 3.0 + 5.0 * h.powf(1.7);
    let r = richardson([(0.4, q(0.4)), (0.1, q(0.1)), (0.25, q(0.25))]).expect("a fit");
    assert!((r.order - 1.7).abs() < 1e-9, "p = {}", r.order);
    assert!((r.q_inf - 3.0).abs() < 1e-9, "q_inf = {}", r.q_inf);
    assert!((r.c - 5.0).abs() < 1e-8, "c = {}", r.c);
    // Not monotone: no order p fits.
    assert!(richardson([(0.1, 1.0), (0.2, 2.0), (0.3, 1.5)]).is_none());
    // reference(): 3 sizes -> the extrapolated value; the coarser-dt duplicate of h = 0.1
    // is ignored in favour of the one with the smaller dt.
    let vals = [
        (0.1, 1e-9, q(0.1)),
        (0.1, 2e-9, 99.0),
        (0.25, 1e-9, q(0.25)),
        (0.4, 1e-9, q(0.4)),
    ];
    let (v, note) = reference(&vals).expect("a reference");
    assert!(
        (v - 3.0).abs() < 1e-9 && note.contains("Richardson"),
        "{v} {note}"
    );
    // q = -1 + 20 h (p = 1, exact in three points) is positive at every size but its
    // limit is negative (e.g. a stiffness falling with h): rejected, the finest case.
    let lin = |h: f64| -1.0 + 20.0 * h;
    let signed = [
        (0.1, 1e-9, lin(0.1)),
        (0.2, 1e-9, lin(0.2)),
        (0.4, 1e-9, lin(0.4)),
    ];
    let (v, note) = reference(&signed).expect("a reference");
    assert!(
        (v - 1.0).abs() < 1e-12 && note.contains("changes sign"),
        "{v} {note}"
    );
    // Two sizes: the finest case.
    let (v, note) = reference(&vals[..2]).expect("a reference");
    assert_eq!(v, q(0.1));
    assert!(note.contains("finest"));
}

#[test]
fn initial_stiffness_of_a_synthetic_history() {
    // F = 2e5 * (x - 1e-6) past a 1 um gap, peak 10 N at x = 51 um, then a drop. The
    // window [1, 4] N is on the linear part: the least-squares slope is exact (to rounding).
    let k = 2e5;
    let mut c: Vec<(f64, f64)> = (0..=60)
        .map(|i| {
            let x = i as f64 * 1e-6;
            (x, (k * (x - 1e-6)).clamp(0.0, 10.0))
        })
        .collect();
    c.push((61e-6, 2.0));
    let k0 = initial_stiffness(&c).expect("a slope");
    assert!((k0 - k).abs() < 1e-6 * k, "k0 = {k0}");
    // Fewer than 2 rows in the window: none.
    assert!(initial_stiffness(&[(0.0, 0.0), (1e-6, 10.0)]).is_none());
    // Hertz: doubling D multiplies F by 2^1.5 (exact), and the value at D = R/100.
    let f1 = hertz_platens(94.4e9, 0.118, 0.5e-3, 1e-6);
    let f2 = hertz_platens(94.4e9, 0.118, 0.5e-3, 2e-6);
    assert!((f2 / f1 - 2f64.powf(1.5)).abs() < 1e-12);
    let e_star = 94.4e9 / (1.0 - 0.118f64 * 0.118);
    assert!((f1 - 2f64.sqrt() / 3.0 * e_star * (0.5e-3f64).sqrt() * 1e-9).abs() < 1e-9 * f1);
    // Element size of a regular tet of edge a: V = a^3 / (6 sqrt 2).
    let a: f64 = 1e-4;
    assert!((element_size(a.powi(3) / (6.0 * 2f64.sqrt()) * 10.0, 10.0) - a).abs() < 1e-12 * a);
}

#[test]
fn classification_of_synthetic_summaries() {
    use StabilityClass::*;
    let msg = |m: &str| format!("solver stopped at step 10 (t = 1e-8 s): {m}");
    let f = |m: &str| classify(CaseStatus::Failed, Some(&msg(m)), None, None, 0.05);
    assert_eq!(
        f("energy balance error 1e-3 J exceeds 0.05 of the external work"),
        (EnergyBalance, Some("energy_balance"))
    );
    assert_eq!(
        f("node 3 has a non-finite position: the run is unstable"),
        (Failed, Some("non_finite"))
    );
    assert_eq!(
        f("inverted element: tet 4 has det F = -1e-2"),
        (Failed, Some("inverted_element"))
    );
    assert_eq!(
        f("excessive penetration: node 1 (mesh node 1) is 1e-6 m inside"),
        (Failed, Some("penetration"))
    );
    assert_eq!(f("something else"), (Failed, Some("other")));
    let ok = |b, q| classify(CaseStatus::Ok, None, Some(b), Some(q), 0.05).0;
    assert_eq!(ok(0.01, 0.05), Stable);
    assert_eq!(ok(0.05, 0.1), Stable); // at the limits: still within
    assert_eq!(ok(0.01, 0.2), QuasiStatic);
    assert_eq!(ok(0.08, 0.2), EnergyBalance);
    assert_eq!(ok(f64::NAN, 0.0), EnergyBalance); // a NaN ratio is not within the limit
}

/// Write one fake finished case: case.json, done, summary.json, scene.toml, history.csv.
#[allow(clippy::too_many_arguments)]
fn fake_case(
    dir: &Path,
    index: usize,
    status: &str,
    message: Option<&str>,
    h: f64,
    wall: f64,
    k: f64,
    f_max: f64,
    (dt_used, dt_crit): (f64, f64),
    (balance, qs): (f64, f64),
    speed: f64,
    pattern: &str,
) {
    let id = format!("{index:03}-c{index}");
    let c = dir.join("cases").join(&id);
    std::fs::create_dir_all(&c).unwrap_or_else(|e| panic!("{e}"));
    let w = |n: &str, t: String| std::fs::write(c.join(n), t).unwrap_or_else(|e| panic!("{e}"));
    w(
        "case.json",
        format!(
            r#"{{"study":"fake","fingerprint":"0","index":{index},"id":"{id}","label":"c{index}","params":[],"rotational":null}}"#
        ),
    );
    let m = message
        .map(|m| format!(r#","message":"{m}""#))
        .unwrap_or_default();
    w(
        "done",
        format!(r#"{{"status":"{status}"{m},"fingerprint":"0","wall_seconds":{wall}}}"#),
    );
    // 1 mm sphere: V = pi d^3 / 6; tets chosen so that the element size is h.
    let d = 1e-3;
    let v = std::f64::consts::PI / 6.0 * d * d * d;
    let tets = 6.0 * 2f64.sqrt() * v / (h * h * h);
    w(
        "summary.json",
        format!(
            r#"{{"stop_reason":"travel","steps":100,"wall_seconds":{wall},"f_max":{f_max},"sigma_f":{},"loading_distance":{d},"max_balance_ratio":{balance},"max_quasi_static_ratio_before_peak":{qs},"time_step":{{"used":{dt_used},"critical":{dt_crit}}},"model":{{"tets":{tets},"volume":{v}}},"failures":{{"failed":5,"tension":1,"shear":0,"mixed":0}},"fragments":{{"count":2,"pattern":"{pattern}"}}}}"#,
            f_max / (d * d)
        ),
    );
    w(
        "scene.toml",
        format!(
            r#"[material.solid]
type = "linear_elastic"
youngs_modulus = 94.4e9
poisson_ratio = 0.118
[cohesive]
region = "all"
[cohesive.law]
k_n = 9.44e13
[contact.law]
penalty_scale = 2.0
[[tools]]
shape = {{ type = "platen", normal = [0, 0, -1] }}
motion = {{ type = "ramp", velocity = [0, 0, -{speed}] }}
[[tools]]
shape = {{ type = "platen", normal = [0, 0, 1] }}
"#
        ),
    );
    let mut hist = String::from("step,time [s],travel [m],force [N]\n");
    for i in 0..=20 {
        let x = i as f64 * 1e-6;
        let f = (k * x).min(f_max);
        hist.push_str(&format!("{i},{},{x},{f}\n", i as f64 * 1e-8));
    }
    w("history.csv", hist);
}

fn csv_rows(p: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn chart_files_of_a_fake_study() {
    let dir = tmp("fake");
    // Three element sizes with an exact power law in F_max: F = 10 + 40 h[mm]^2 N, and
    // stiffness k = 1e6 (1 + h[mm]) N/m; the coarsest case is the fastest.
    let hs = [0.1e-3, 0.2e-3, 0.4e-3];
    let walls = [40.0, 8.0, 2.0];
    for (i, (&h, &wall)) in hs.iter().zip(&walls).enumerate() {
        let hm = h * 1e3;
        let f = 10.0 + 40.0 * hm * hm;
        let k = 1e6 * (1.0 + hm);
        fake_case(
            &dir,
            i,
            "ok",
            None,
            h,
            wall,
            k,
            f,
            (1e-9, 2e-9),
            (0.01, 0.02),
            0.2,
            if i == 0 { "split" } else { "crushed" },
        );
    }
    // A slow, inaccurate case (dominated) and a failed one.
    fake_case(
        &dir,
        3,
        "ok",
        None,
        0.4e-3,
        50.0,
        2e6,
        20.0,
        // Same dt as case 2, so case 2 (the first) stays the h = 0.4 mm representative.
        (1e-9, 2e-9),
        (0.01, 0.3),
        2.0,
        "crushed",
    );
    fake_case(
        &dir,
        4,
        "failed",
        Some("solver stopped at step 9 (t = 1e-8 s): inverted element: tet 2 has det F = -1"),
        0.4e-3,
        1.0,
        1e6,
        1.0,
        (4e-9, 2e-9),
        (0.0, 0.0),
        20.0,
        "n/a",
    );
    let out = dir.join("charts");
    let w = write_speed_accuracy(&dir, &out).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        w.notes.iter().any(|n| n.contains("Richardson")),
        "{:?}",
        w.notes
    );
    let rows = csv_rows(&out.join("speed_accuracy.csv"));
    assert_eq!(rows.len(), 4, "the failed case has no accuracy row");
    // Peak-force error against the extrapolated F(0) = 10 N: case 1 (h = 0.2 mm) has
    // F = 11.6 N, error 0.16 (to the bisection's precision).
    let e1: f64 = rows[1][4].parse().unwrap_or(f64::NAN);
    assert!((e1 - 0.16).abs() < 1e-6, "{e1}");
    // Pareto (time, F error): all three mesh cases are optimal; the 50 s case is dominated.
    let front: Vec<&str> = rows.iter().map(|r| r[8].as_str()).collect();
    assert_eq!(front, ["yes", "yes", "yes", "no"]);
    // Hertz applies (a sphere between platens): every ok case has a value.
    assert!(rows.iter().all(|r| r[7] != "n/a"));
    for stem in [
        "speed_accuracy_peak_force",
        "speed_accuracy_initial_stiffness",
    ] {
        for ext in ["svg", "png"] {
            assert!(out.join(format!("{stem}.{ext}")).is_file(), "{stem}.{ext}");
        }
    }
    let w = write_stability(&dir, &out).unwrap_or_else(|e| panic!("{e}"));
    let rows = csv_rows(&out.join("stability.csv"));
    assert_eq!(rows.len(), 5);
    let classes: Vec<&str> = rows.iter().map(|r| r[11].as_str()).collect();
    assert_eq!(
        classes,
        [
            "stable",
            "stable",
            "stable",
            "quasi_static_exceeded",
            "failed"
        ]
    );
    assert_eq!(rows[4][12], "inverted_element");
    // dt/dt_crit of the failed case: 4e-9 / 2e-9.
    assert_eq!(rows[4][2].parse::<f64>().ok(), Some(2.0));
    // dt and speed vary, k_n and the penalty do not: two one-parameter maps. The (dt,
    // speed) points (0.5, 0.2) x 3, (0.5, 2) and (2, 20) are a cross about (0.5, 20), not
    // a product: no two-parameter map.
    let stems: Vec<String> = w
        .charts
        .iter()
        .map(|p| {
            p.file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    assert_eq!(stems, ["stability_dt", "stability_speed"]);
    write_mesh_dependence(&dir, &out).unwrap_or_else(|e| panic!("{e}"));
    let rows = csv_rows(&out.join("mesh_dependence.csv"));
    assert_eq!(rows.len(), 4);
    let h0: f64 = rows[0][1].parse().unwrap_or(f64::NAN);
    assert!((h0 - 0.1e-3).abs() < 1e-12, "h = {h0}");
    assert_eq!(rows[0][5], "split");
    assert!(out.join("mesh_dependence.svg").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Rewrite a fake case's scene `[cohesive]` table (before `[cohesive.law]`) and, for a
/// continuum case, its history with a strain-energy column.
fn set_variant(dir: &Path, index: usize, cohesive: &str) {
    let p = dir
        .join("cases")
        .join(format!("{index:03}-c{index}"))
        .join("scene.toml");
    let s = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{e}"));
    let s = s.replace("[cohesive]\nregion = \"all\"\n", cohesive);
    std::fs::write(&p, s).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn model_variants_against_the_intrinsic_reference() {
    let dir = tmp("variants");
    // Intrinsic reference: F = 10 + 40 h[mm]^2 N at h = 0.1, 0.2, 0.4 mm (Richardson
    // F(0) = 10 N, as in chart_files_of_a_fake_study).
    for (i, &h) in [0.1e-3, 0.2e-3, 0.4e-3].iter().enumerate() {
        let hm: f64 = h * 1e3;
        let f = 10.0 + 40.0 * hm * hm;
        let p = if i == 0 { "split" } else { "crushed" };
        fake_case(
            &dir,
            i,
            "ok",
            None,
            h,
            10.0 / (i + 1) as f64,
            1e6,
            f,
            (1e-9, 2e-9),
            (0.01, 0.02),
            0.2,
            p,
        );
    }
    // The finest intrinsic case stored at most E_c = 2e-4 J.
    let s0 = dir.join("cases/000-c0/summary.json");
    let t = std::fs::read_to_string(&s0).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(
        &s0,
        t.replace("\"steps\":100", "\"steps\":100,\"max_stored_elastic\":2e-4"),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    // Extrinsic, F_max 12 N, and a region-limited case, F_max 9 N (neither may move the
    // reference): errors 0.2 and 0.1 against 10 N.
    fake_case(
        &dir,
        3,
        "ok",
        None,
        0.2e-3,
        3.0,
        1e6,
        12.0,
        (1e-9, 2e-9),
        (0.01, 0.02),
        0.2,
        "split",
    );
    set_variant(
        &dir,
        3,
        "[cohesive]\nregion = \"all\"\ninsertion = \"extrinsic\"\n",
    );
    fake_case(
        &dir,
        4,
        "ok",
        None,
        0.2e-3,
        2.0,
        1e6,
        9.0,
        (1e-9, 2e-9),
        (0.01, 0.02),
        0.2,
        "split",
    );
    set_variant(
        &dir,
        4,
        "[cohesive]\nregion = { box = { min = [-1, -1, -1], max = [1, 1, 1] } }\n",
    );
    // Continuum: F = k x, E_S = k x^2 / 2 with k = 4e6 N/m, rows every 1 um. E_S reaches
    // E_c = 2e-4 J exactly at the row x = 10 um, so the energy criterion predicts
    // F = k x = 40 N (no interpolation error): error 3 against the reference 10 N. Its
    // own F_max (80 N at the end of its travel) must not be used.
    fake_case(
        &dir,
        5,
        "ok",
        None,
        0.2e-3,
        0.5,
        4e6,
        80.0,
        (1e-9, 2e-9),
        (0.01, 0.02),
        0.2,
        "intact",
    );
    set_variant(&dir, 5, "[cohesive]\nregion = \"none\"\n");
    let k = 4e6;
    let mut hist = String::from("step,time [s],travel [m],force [N],E_S [J]\n");
    for i in 0..=20 {
        let x = i as f64 * 1e-6;
        hist.push_str(&format!(
            "{i},{},{x},{},{}\n",
            i as f64 * 1e-8,
            k * x,
            0.5 * k * x * x
        ));
    }
    std::fs::write(dir.join("cases/005-c5/history.csv"), hist).unwrap_or_else(|e| panic!("{e}"));
    // Cases 0-5 stopped on their breakage criteria; case 6 (intrinsic, h = 0.1 mm at a
    // smaller dt, so it would represent that size) ran to its travel bound without
    // breaking: its 1000 N is no breakage force and must change neither the reference
    // nor E_c (it stored no energy in its summary, so as E_c source it would give none).
    for i in 0..6 {
        let p = dir.join(format!("cases/{i:03}-c{i}/summary.json"));
        let t = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{e}"));
        std::fs::write(&p, t.replace("\"travel\"", "\"breakage\""))
            .unwrap_or_else(|e| panic!("{e}"));
    }
    fake_case(
        &dir,
        6,
        "ok",
        None,
        0.1e-3,
        20.0,
        1e6,
        1000.0,
        (5e-10, 2e-9),
        (0.01, 0.02),
        0.2,
        "crushed",
    );

    let out = dir.join("charts");
    let w = write_speed_accuracy(&dir, &out).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        w.notes
            .iter()
            .any(|n| n.contains("reference model: intrinsic (4 case(s))")),
        "{:?}",
        w.notes
    );
    let rows = csv_rows(&out.join("speed_accuracy.csv"));
    let by_id = |id: &str| {
        rows.iter()
            .find(|r| r[0] == id)
            .unwrap_or_else(|| panic!("no row {id}"))
            .clone()
    };
    // Columns: 3 F_max, 4 its error, 11 variant, 13 broke. Tolerance: the Richardson
    // bisection converges far below 1e-6 relative.
    let err = |id: &str| by_id(id)[4].parse::<f64>().unwrap_or(f64::NAN);
    assert!((err("003-c3") - 0.2).abs() < 1e-6, "{}", err("003-c3"));
    assert!((err("004-c4") - 0.1).abs() < 1e-6, "{}", err("004-c4"));
    assert!((err("005-c5") - 3.0).abs() < 1e-6, "{}", err("005-c5"));
    let f5: f64 = by_id("005-c5")[3].parse().unwrap_or(f64::NAN);
    assert!((f5 - 40.0).abs() < 1e-9, "predicted {f5}");
    let variants: Vec<String> = ["000-c0", "003-c3", "004-c4", "005-c5"]
        .iter()
        .map(|id| by_id(id)[11].clone())
        .collect();
    assert_eq!(
        variants,
        ["intrinsic", "extrinsic", "region-limited", "continuum"]
    );
    assert_eq!(
        by_id("005-c5")[13],
        "yes",
        "the continuum prediction exists"
    );
    // Column 14: max_quasi_static_ratio_before_peak of the summary (written as 0.02).
    assert_eq!(by_id("003-c3")[14].parse::<f64>().ok(), Some(0.02));
    assert_eq!(
        (by_id("006-c6")[4].as_str(), by_id("006-c6")[13].as_str()),
        ("n/a", "no")
    );
    assert!(w
        .notes
        .iter()
        .any(|n| n.starts_with("not broken") && n.contains("006-c6")));

    // Mesh dependence: every case in the CSV, the continuum (which cannot break) in no
    // chart series; the sigma_f of the intrinsic series has 3 sizes: a Richardson note.
    let w = write_mesh_dependence(&dir, &out).unwrap_or_else(|e| panic!("{e}"));
    let rows = csv_rows(&out.join("mesh_dependence.csv"));
    assert_eq!(rows.len(), 7);
    assert!(
        w.notes
            .iter()
            .any(|n| n.starts_with("intrinsic sigma_f over h: Richardson")),
        "{:?}",
        w.notes
    );
    assert!(
        !w.notes.iter().any(|n| n.starts_with("continuum")),
        "{:?}",
        w.notes
    );
    for stem in ["mesh_dependence", "mesh_dependence_fragments"] {
        assert!(out.join(format!("{stem}.svg")).is_file(), "{stem}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

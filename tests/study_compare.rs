//! Cheaper models of a rotational study (`[compare]`): the Hertz estimate, the reading of
//! a critical value off a sampled history, config errors, and a small study end to end
//! with its elastic-only twins, report section and resume.

mod common;

use fdem_core::analysis::hertz::{equivalent_radius, rigid_contact_modulus, HertzSeries};
use fdem_core::analysis::surrogate::force_at_level;
use fdem_core::error::Error;
use fdem_core::study::{CaseModel, Study};
use std::path::Path;

/// A sphere of radius R = 0.2 mm between two rigid caps of radius R_t = 0.2 mm, E =
/// 70.3125 GPa, nu = 0.25. By hand: E* = E / (1 - 1/16) = 75 GPa; 1/R_eff = 1/R + 1/R_t
/// = 10^4 /m, R_eff = 1e-4 m, sqrt(R_eff) = 1e-2 m^0.5; K = (4/3) 75e9 1e-2 = 1e9 N/m^1.5.
/// The two contacts are equal, so each takes half of the total approach D = 2 um:
/// D_i = 1e-6 m, D_i^1.5 = 1e-9, F = K D_i^1.5 = 1 N. Stored energy U = (2/5) F D =
/// 0.4 * 1 * 2e-6 = 8e-7 J. Tolerance 1e-13 relative: a handful of roundings of powf and
/// sqrt on numbers of order one (each ~1e-16).
#[test]
fn hertz_sphere_between_two_caps_matches_the_hand_computation() {
    let e = 70.3125e9;
    let nu = 0.25;
    let r = 0.2e-3;
    let e_star = rigid_contact_modulus(e, nu).expect("modulus");
    assert!((e_star - 75e9).abs() <= 1e-13 * 75e9, "E* = {e_star}");
    let r_eff = equivalent_radius(1.0 / r, 1.0 / 0.2e-3).expect("radius");
    assert!((r_eff - 1e-4).abs() <= 1e-13 * 1e-4, "R_eff = {r_eff}");
    let h = HertzSeries::between_tools(e, nu, [1.0 / r, 1.0 / r], Some(0.2e-3)).expect("hertz");
    assert!((h.stiffness(0) - 1e9).abs() <= 1e-13 * 1e9);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-13 * b.abs();
    assert!(close(h.force(2e-6), 1.0), "F(2 um) = {}", h.force(2e-6));
    assert!(close(h.approach(1.0), 2e-6));
    assert!(close(h.energy_at_force(1.0), 8e-7));
    assert!(close(h.force_at_energy(8e-7), 1.0));
    // Platens (1/R_t = 0): R_eff = R = 2e-4, K = (4/3) 75e9 sqrt(2e-4) = 1e11 sqrt(2e-4);
    // F at D_i = 1e-6 is K 1e-9 = 100 sqrt(2e-4) = sqrt(2) N.
    let p = HertzSeries::between_tools(e, nu, [1.0 / r, 1.0 / r], None).expect("platens");
    assert!(close(p.force(2e-6), 2f64.sqrt()), "{}", p.force(2e-6));
}

/// Unequal contacts: the approaches add (D = D_1 + D_2 with D_i = (F / K_i)^(2/3)) and
/// the energy-force inversion is exact: U(F(U)) = U and F(U(F)) = F to 1e-12 relative
/// over twelve decades of energy (the closed forms need only powf; 1e-12 leaves room for
/// the ~1e-15 rounding of each of the few operations).
#[test]
fn hertz_energy_force_inversion_is_exact() {
    let h = HertzSeries::new(84.9e9, [1.3e-4, 0.37e-4]).expect("hertz");
    for k in -12..=0 {
        let u = 3.7 * 10f64.powi(k) * 1e-6;
        let f = h.force_at_energy(u);
        assert!(((h.energy_at_force(f) - u) / u).abs() < 1e-12, "U = {u}");
        let [d1, d2] = h.approaches(f);
        assert!(((d1 + d2 - h.approach(f)) / h.approach(f)).abs() < 1e-12);
        let d_independent =
            (f / h.stiffness(0)).powf(2.0 / 3.0) + (f / h.stiffness(1)).powf(2.0 / 3.0);
        assert!(((h.approach(f) - d_independent) / d_independent).abs() < 1e-12);
        let ff = 0.37 * 10f64.powi(k);
        assert!(((h.force_at_energy(h.energy_at_force(ff)) - ff) / ff).abs() < 1e-12);
    }
}

/// A piecewise-linear history (knots in travel t: E = 0, 1, 4, 9 [1e-7 J], F = 0, 2, 3,
/// 3.5 [N]) sampled at its knots and, separately, with 7 extra samples per segment on the
/// same straight pieces: the force at the critical energy is the hand value on both
/// (E_c = 2.5e-7 is half-way along the second piece: F = 2 + 0.5 (3 - 2) = 2.5 N; E_c =
/// 8e-7 is 4/5 along the third: F = 3 + 0.8 * 0.5 = 3.4 N), to 1e-14 relative (the
/// round-off of one interpolation of numbers of order one). A level never reached gives
/// None; a history starting above it gives its first force.
#[test]
fn elastic_prediction_interpolates_a_piecewise_linear_history_exactly() {
    let e = [0.0, 1e-7, 4e-7, 9e-7];
    let f = [0.0, 2.0, 3.0, 3.5];
    let mut ed = Vec::new();
    let mut fd = Vec::new();
    for k in 0..3 {
        for j in 0..8 {
            let s = j as f64 / 8.0;
            ed.push(e[k] + s * (e[k + 1] - e[k]));
            fd.push(f[k] + s * (f[k + 1] - f[k]));
        }
    }
    ed.push(e[3]);
    fd.push(f[3]);
    for (ee, ff) in [(&e[..], &f[..]), (&ed[..], &fd[..])] {
        for (ec, want) in [(2.5e-7, 2.5), (8e-7, 3.4), (1e-7, 2.0), (9e-7, 3.5)] {
            let got = force_at_level(ee, ff, ec).expect("ok").expect("reached");
            assert!(
                (got - want).abs() <= 1e-14 * want,
                "E_c = {ec}: {got} != {want}"
            );
        }
        assert_eq!(force_at_level(ee, ff, 1e-6).expect("ok"), None);
        assert_eq!(force_at_level(ee, ff, -1.0).expect("ok"), Some(0.0));
    }
}

/// The scene part of the small rotational study below (tools become the caps).
const SCENE: &str = r#"
[base]
title = "small ellipsoid between caps"
[base.grain]
generator = { type = "ellipsoid", dimensions = [1.2e-3, 0.9e-3, 0.6e-3], surface_subdivisions = 2, mesh = { h = 1.5e-4 } }
[base.material]
density = 2650.0
[base.material.solid]
type = "linear_elastic"
youngs_modulus = 94.4e9
poisson_ratio = 0.118
[base.cohesive]
region = "all"
[base.cohesive.law]
type = "bilinear"
[base.contact.law]
type = "penalty_coulomb"
friction = 0.5
[[base.tools]]
name = "top"
shape = { type = "sphere", radius = 0.2e-3, axis = [0, 0, 1] }
motion = { type = "ramp", velocity = [0, 0, -0.2], ramp_time = 2e-6 }
[[base.tools]]
name = "bottom"
shape = { type = "sphere", radius = 0.2e-3, axis = [0, 0, -1] }
motion = { type = "ramp", velocity = [0, 0, 0.2], ramp_time = 2e-6 }
[base.solver]
end = { travel = 100e-6, breakage = true }
[[base.breakage.criteria]]
type = "stress"
residual_fraction = 0.5
[[base.breakage.criteria]]
type = "max_elastic_energy"
residual_fraction = 0.5
[base.breakage]
post_breakage_travel = 2e-6
[base.output]
snapshots = false
"#;

fn load(text: &str, dir: &Path) -> Result<Study, Error> {
    let file = dir.join("s.toml");
    std::fs::write(&file, text).expect("temp file");
    Study::load(&file, &common::registry())
}

fn config_error(text: &str) -> (Option<usize>, String) {
    let tmp = tempfile::tempdir().expect("tempdir");
    match load(text, tmp.path()) {
        Err(Error::Config { line, message, .. }) => (line, message),
        Err(e) => panic!("not a config error: {e}"),
        Ok(_) => panic!("accepted:\n{text}"),
    }
}

const ROT: &str = "[rotational]\ndirections = 2\nprincipal_axes = false\n";

#[test]
fn bad_compare_fields_are_config_errors_naming_the_field() {
    // Lines 4 to 6 are the [compare] header and its keys in each text below: the error
    // points at the header or at the bad key.
    let cases: [(String, &[&str]); 6] = [
        (
            format!("{ROT}[compare]\nelastic = true\n{SCENE}"),
            &["elastic", "elastic_only", "hertz"],
        ),
        (
            format!("{ROT}[compare]\nelastic_only = true\nelastic_travel = -1e-6\n{SCENE}"),
            &["compare.elastic_travel = -1e-6", "> 0"],
        ),
        (
            format!("{ROT}[compare]\nelastic_only = false\nhertz = false\n{SCENE}"),
            &["compare nothing"],
        ),
        (
            format!("{ROT}[compare]\nelastic_only = \"yes\"\n{SCENE}"),
            &["compare.elastic_only = \"yes\"", "bool"],
        ),
        (
            format!("{ROT}[compare]\nelastic_only = true\nelastic_travel = \"far\"\n{SCENE}"),
            &["compare.elastic_travel = \"far\"", "number"],
        ),
        (
            format!("{ROT}[compare]\nhertz = true\nelastic_travel = 5e-5\n{SCENE}"),
            &["compare.elastic_travel", "elastic_only = false"],
        ),
    ];
    for (text, want) in &cases {
        let (line, msg) = config_error(text);
        for w in *want {
            assert!(msg.contains(w), "`{w}` not in: {msg}");
        }
        assert!(matches!(line, Some(4..=6)), "line {line:?}: {msg}");
    }
    // Not a rotational study: [compare] has nothing to predict.
    let (_, msg) = config_error(&format!("[compare]\nhertz = true\n{SCENE}"));
    assert!(msg.contains("[rotational]"), "{msg}");
    // No travel bound for the twins.
    let no_travel = SCENE.replace(
        "end = { travel = 100e-6, breakage = true }",
        "end = { steps = 100 }",
    );
    let (_, msg) = config_error(&format!("{ROT}[compare]\nelastic_only = true\n{no_travel}"));
    assert!(msg.contains("compare.elastic_travel"), "{msg}");
}

/// Planning: with `elastic_only` every FDEM case gets a twin after all FDEM cases, the
/// same rotated grain, no CIEs and the travel bound; the FDEM cases are unchanged.
#[test]
fn elastic_twins_are_planned_after_the_fdem_cases() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let plain = load(&format!("{ROT}{SCENE}"), tmp.path()).expect("plain");
    let s = load(
        &format!("{ROT}[compare]\nelastic_only = true\nelastic_travel = 40e-6\n{SCENE}"),
        tmp.path(),
    )
    .expect("compare");
    assert_eq!(s.cases.len(), 2 * plain.cases.len());
    let n = plain.cases.len();
    for (k, c) in s.cases.iter().enumerate() {
        assert_eq!(c.index, k);
        if k < n {
            assert_eq!(c.model, CaseModel::Fdem);
            assert_eq!(c.scene_text, plain.cases[k].scene_text);
            continue;
        }
        let fdem = &s.cases[k - n];
        assert_eq!(c.model, CaseModel::ElasticOnly);
        assert_eq!(c.twin_of.as_deref(), Some(fdem.id.as_str()));
        assert_eq!(c.rotational, fdem.rotational);
        let t: toml::Table = toml::from_str(&c.scene_text).expect("toml");
        let get = |p: &str| fdem_core::study::path::get(&t, p).cloned();
        assert_eq!(
            get("cohesive.region"),
            Some(toml::Value::String("none".into()))
        );
        assert_eq!(get("cohesive.law"), None);
        assert_eq!(get("solver.end.travel"), Some(toml::Value::Float(40e-6)));
        assert_eq!(get("solver.end.breakage"), None);
        let tf: toml::Table = toml::from_str(&fdem.scene_text).expect("toml");
        assert_eq!(t.get("tools"), tf.get("tools"));
        assert_eq!(t.get("constraints"), tf.get("constraints"));
    }
}

fn fdem_study(file: &Path, out: &Path) {
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_fdem"))
        .args(["--quiet", "study"])
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(["--jobs", "2"])
        .status()
        .expect("fdem study");
    assert!(st.success());
}

/// A small rotational study (2 spiral directions + 3 principal axes of a coarse
/// ellipsoid) with `[compare]` on, run by the binary: the twins ran without CIEs, the
/// report has the section with finite predictions and positive wall times, and a second
/// run re-runs only the twin whose `done` marker was removed.
#[test]
fn a_small_study_with_compare_reports_the_cheaper_models_and_resumes() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let file = tmp.path().join("cmp.toml");
    // 20 um of approach: the continuum twins store far more than any FDEM case's
    // largest elastic energy by then (they are stiffer), and the test stays short.
    let text = format!(
        "[rotational]\ndirections = 2\nprincipal_axes = true\n[compare]\nelastic_only = true\nhertz = true\nelastic_travel = 20e-6\n{SCENE}"
    );
    std::fs::write(&file, &text).expect("write");
    let out = tmp.path().join("out");
    fdem_study(&file, &out);
    let study = Study::load(&file, &common::registry()).expect("study");
    let twins: Vec<_> = study
        .cases
        .iter()
        .filter(|c| c.model == CaseModel::ElasticOnly)
        .collect();
    assert_eq!(twins.len(), 5);
    let summary = |id: &str| -> serde_json::Value {
        serde_json::from_str(
            &std::fs::read_to_string(out.join("cases").join(id).join("summary.json"))
                .expect("summary"),
        )
        .expect("json")
    };
    for t in &twins {
        let s = summary(&t.id);
        assert_eq!(s["model"]["cies"].as_u64(), Some(0), "{}: CIEs", t.id);
        assert_eq!(s["failures"]["failed"].as_f64(), Some(0.0), "{}", t.id);
        // FDEM twin has CIEs: the two models differ.
        let f = summary(t.twin_of.as_deref().expect("twin of"));
        assert!(f["model"]["cies"].as_u64().unwrap_or(0) > 0);
    }
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(md.contains("## Cheaper models"), "{md}");
    assert!(md.contains("### Criterion: max stored elastic energy"));
    assert!(
        md.contains("| elastic-only | held-out half |") && md.contains("| Hertz | held-out half |")
    );
    assert!(md.contains("none (no model run)"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).expect("json"))
            .expect("json");
    let cm = &json["cheaper_models"];
    assert!(cm["n_cases"].as_u64().unwrap_or(0) >= 2, "{cm}");
    assert_eq!(json["cases"].as_array().map(|a| a.len()), Some(5));
    assert_eq!(json["elastic_cases"].as_array().map(|a| a.len()), Some(5));
    let mut predicted = 0;
    for c in cm["cases"].as_array().expect("cases") {
        for k in ["split_half", "all_cases"] {
            for v in c[k].as_array().expect(k) {
                if let Some(x) = v.as_f64() {
                    assert!(x.is_finite() && x > 0.0, "{c}");
                    predicted += 1;
                }
            }
        }
        // Stress and Hertz always predict.
        assert!(c["split_half"][0].as_f64().is_some() && c["split_half"][3].as_f64().is_some());
    }
    assert!(predicted > 0);
    for t in cm["tables"].as_array().expect("tables") {
        for r in t["rows"].as_array().expect("rows") {
            if r["model"] == "σ_c d² (geometry only)" {
                assert!(r["wall"].is_null());
                continue;
            }
            let w = &r["wall"];
            assert!(w["median"].as_f64().expect("median") > 0.0, "{r}");
            assert!(w["total"].as_f64().expect("total") > 0.0, "{r}");
        }
    }
    assert!(out.join("cheaper_models.csv").exists());
    assert!(out.join("charts/cheaper_models.svg").exists());
    assert!(out.join("charts/cheaper_models.png").exists());
    // Resume: remove one twin's marker; only it runs again.
    let done = |id: &str| out.join("cases").join(id).join("done");
    let mtime = |id: &str| {
        std::fs::metadata(done(id))
            .expect("done")
            .modified()
            .expect("mtime")
    };
    let before: Vec<_> = study.cases.iter().map(|c| mtime(&c.id)).collect();
    std::fs::remove_file(done(&twins[1].id)).expect("remove done");
    fdem_study(&file, &out);
    for (c, m0) in study.cases.iter().zip(&before) {
        if c.id == twins[1].id {
            assert!(done(&c.id).exists(), "re-run twin marked done");
        } else {
            assert_eq!(mtime(&c.id), *m0, "{} ran again", c.id);
        }
    }
}

//! Studies: variation expansion, dotted-path errors, resume, shards, rotational geometry,
//! and the report of a real 2-case study run by the `fdem` binary.

mod common;

use fdem_core::error::Error;
use fdem_core::geometry::report::hemisphere_spiral;
use fdem_core::study::rotational::{
    apply, cap_centre, rotational_cases, rotational_plan, RotationalSpec,
};
use fdem_core::study::runner::{read_done, CaseStatus};
use fdem_core::study::{rotation_onto_z, run_study, shard_indices, Outcome, RunOptions, Study};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// A tiny box scene (one hex cell, 6 tets, CIEs everywhere) between platens, 40 steps.
const BASE: &str = r#"
[base]
title = "tiny box"
[base.grain]
generator = { type = "box", min = [0, 0, 0], max = [1e-3, 1e-3, 1e-3], cells = [1, 1, 1] }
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
shape = { type = "platen", normal = [0, 0, -1] }
motion = { type = "ramp", velocity = [0, 0, -0.2], ramp_time = 4e-7 }
[[base.tools]]
name = "bottom"
shape = { type = "platen", normal = [0, 0, 1] }
motion = { type = "ramp", velocity = [0, 0, 0.2], ramp_time = 4e-7 }
# The energy balance of 40 steps of a 6-tet box is not what these tests are about.
[base.solver]
end = { steps = 40 }
energy_tolerance = 0.5
[base.output]
snapshots = false
"#;

fn load(text: &str, dir: &Path) -> Result<Study, Error> {
    let file = dir.join("s.toml");
    std::fs::write(&file, text).expect("temp file");
    let mut s = Study::load(&file, &common::registry())?;
    s.dir = dir.join("out");
    Ok(s)
}

fn study(text: &str, dir: &Path) -> Study {
    load(text, dir).unwrap_or_else(|e| panic!("{e}"))
}

fn scene_value(case_text: &str, path: &str) -> toml::Value {
    let t: toml::Table = toml::from_str(case_text).expect("case text is TOML");
    fdem_core::study::path::get(&t, path)
        .unwrap_or_else(|| panic!("{path} missing"))
        .clone()
}

#[test]
fn product_and_list_axes_expand_to_the_expected_cases() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let text = format!(
        r#"
[[vary]]
path = "material.density"
values = [2000.0, 2650.0]
[[vary]]
set = [{{ "solver.safety_factor" = 0.5, "cohesive.law.g_nc" = 50.0 }},
       {{ "solver.safety_factor" = 0.6, "cohesive.law.g_nc" = 60.0 }},
       {{ "solver.safety_factor" = 0.7, "cohesive.law.g_nc" = 70.0 }}]
{BASE}"#
    );
    let s = study(&text, tmp.path());
    // A product of a 2-value axis and a 3-entry list axis: 2 x 3 cases, first axis slowest.
    assert_eq!(s.cases.len(), 6);
    for (k, c) in s.cases.iter().enumerate() {
        assert_eq!(c.index, k);
        let density = [2000.0, 2650.0][k / 3];
        let sf = [0.5, 0.6, 0.7][k % 3];
        assert_eq!(
            scene_value(&c.scene_text, "material.density").as_float(),
            Some(density)
        );
        assert_eq!(
            scene_value(&c.scene_text, "solver.safety_factor").as_float(),
            Some(sf)
        );
        // The list axis sets its parameters together.
        assert_eq!(
            scene_value(&c.scene_text, "cohesive.law.g_nc").as_float(),
            Some(sf * 100.0)
        );
        assert_eq!(c.params.len(), 3);
    }
    let mut ids: Vec<&str> = s.cases.iter().map(|c| c.id.as_str()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), 6, "case ids are unique");
    // Stable: expanding again gives the same ids.
    let again = study(&text, tmp.path());
    assert!(s.cases.iter().zip(&again.cases).all(|(a, b)| a.id == b.id));
    // No [[vary]]: the base is the one case.
    assert_eq!(study(BASE, tmp.path()).cases.len(), 1);
}

#[test]
fn bad_parameter_paths_name_the_study_file_the_case_and_the_path() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let cases = [
        // An index past the end of `tools` (2 tools).
        (
            "tools.5.shape.radius",
            "1e-4",
            "index 5 is past the end of `tools`",
        ),
        // A key into a number.
        (
            "material.density.x",
            "1.0",
            "`material.density` is the value",
        ),
        // A field the scene does not have: rejected by the scene's own deserialization.
        ("solver.no_such_field", "1.0", "no_such_field"),
    ];
    for (path, value, expected) in cases {
        let text = format!("[[vary]]\npath = \"{path}\"\nvalues = [{value}]\n{BASE}");
        let e = load(&text, tmp.path()).expect_err(path);
        let msg = e.to_string();
        match &e {
            Error::Config { file, .. } => assert!(file.ends_with("s.toml"), "{msg}"),
            other => panic!("expected a config error, got {other:?}"),
        }
        assert!(msg.contains(expected), "{path}: {msg}");
        let last = path.rsplit('.').next().unwrap_or(path);
        assert!(
            msg.contains(&format!("case [{last}=")),
            "names the case: {msg}"
        );
    }
    // An empty value list is an empty study.
    let text = format!("[[vary]]\npath = \"material.density\"\nvalues = []\n{BASE}");
    let msg = load(&text, tmp.path()).expect_err("empty").to_string();
    assert!(msg.contains("empty"), "{msg}");
}

fn three_cases(dir: &Path) -> Study {
    let text =
        format!("[[vary]]\npath = \"material.density\"\nvalues = [2000.0, 2300.0, 2650.0]\n{BASE}");
    study(&text, dir)
}

/// A run function that counts its calls and writes a marker file (no simulation).
fn counting(
    counter: &AtomicUsize,
) -> impl Fn(&fdem_core::study::Case, &Path, &Path) -> fdem_core::Result<Outcome> + Sync + '_ {
    move |_c, toml, dir| {
        assert!(toml.exists(), "case.toml is written before the run");
        counter.fetch_add(1, Ordering::SeqCst);
        std::fs::write(dir.join("ran"), b"1").map_err(|e| Error::io(dir, e))?;
        Ok(Outcome::Finished)
    }
}

#[test]
fn resume_runs_only_unfinished_cases() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let s = three_cases(tmp.path());
    let n = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let opts = RunOptions {
        jobs: 2,
        ..Default::default()
    };
    let r = run_study(&s, &opts, &counting(&n), &|_| {}, &stop).expect("run");
    assert_eq!((r.ok, r.skipped, n.load(Ordering::SeqCst)), (3, 0, 3));
    for c in &s.cases {
        let m = read_done(&s.case_dir(c)).expect("done marker");
        assert_eq!(m.status, CaseStatus::Ok);
    }
    // Everything done: nothing runs again.
    let r = run_study(&s, &opts, &counting(&n), &|_| {}, &stop).expect("rerun");
    assert_eq!((r.ok, r.skipped, n.load(Ordering::SeqCst)), (0, 3, 3));
    // A case left half-written (its marker gone, a stale file inside) is emptied and rerun.
    let d1 = s.case_dir(&s.cases[1]);
    std::fs::remove_file(d1.join("done")).expect("rm done");
    std::fs::write(d1.join("stale"), b"x").expect("stale");
    let r = run_study(&s, &opts, &counting(&n), &|_| {}, &stop).expect("resume");
    assert_eq!((r.ok, r.skipped, n.load(Ordering::SeqCst)), (1, 2, 4));
    assert!(
        !d1.join("stale").exists(),
        "the half-written directory was cleared"
    );
    // A failing case is recorded with its message and the study goes on.
    std::fs::remove_file(d1.join("done")).expect("rm done");
    let fail = |c: &fdem_core::study::Case, _: &Path, _: &Path| -> fdem_core::Result<Outcome> {
        Err(Error::Other(format!("diverged in {}", c.id)))
    };
    let r = run_study(&s, &opts, &fail, &|_| {}, &stop).expect("failing run");
    assert_eq!((r.failed, r.skipped), (1, 2));
    let m = read_done(&d1).expect("marker");
    assert_eq!(m.status, CaseStatus::Failed);
    assert!(m.message.unwrap_or_default().contains("diverged in"));
}

/// A case whose run waits on a rayon pool of its own (as the solver does) does not let
/// the study start further cases meanwhile: at most `jobs` cases are ever in flight.
/// (A rayon worker waiting on another pool steals work from its own; the study's workers
/// are plain threads.) Each run sleeps 50 ms inside its pool so the runs overlap.
#[test]
fn at_most_jobs_cases_run_at_once_when_cases_use_their_own_rayon_pool() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let text = format!(
        "[[vary]]\npath = \"material.density\"\nvalues = [2000.0, 2100.0, 2200.0, 2300.0, 2400.0, 2500.0]\n{BASE}"
    );
    let s = study(&text, tmp.path());
    let (running, most) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let run = |_c: &fdem_core::study::Case, _: &Path, _: &Path| -> fdem_core::Result<Outcome> {
        let now = running.fetch_add(1, Ordering::SeqCst) + 1;
        most.fetch_max(now, Ordering::SeqCst);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .map_err(|e| Error::Other(e.to_string()))?;
        pool.install(|| std::thread::sleep(std::time::Duration::from_millis(50)));
        running.fetch_sub(1, Ordering::SeqCst);
        Ok(Outcome::Finished)
    };
    let opts = RunOptions {
        jobs: 2,
        ..Default::default()
    };
    let r = run_study(&s, &opts, &run, &|_| {}, &AtomicBool::new(false)).expect("run");
    assert_eq!(r.ok, 6);
    assert!(
        most.load(Ordering::SeqCst) <= 2,
        "{} cases at once",
        most.load(Ordering::SeqCst)
    );
}

#[test]
fn a_directory_of_another_study_is_refused_unless_forced() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let s = three_cases(tmp.path());
    let n = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    run_study(&s, &RunOptions::default(), &counting(&n), &|_| {}, &stop).expect("run");
    let other = {
        let text = format!("[[vary]]\npath = \"material.density\"\nvalues = [2100.0]\n{BASE}");
        study(&text, tmp.path())
    };
    let e = run_study(
        &other,
        &RunOptions::default(),
        &counting(&n),
        &|_| {},
        &stop,
    )
    .expect_err("different fingerprint");
    assert!(e.to_string().contains("different study config"), "{e}");
    assert_eq!(n.load(Ordering::SeqCst), 3, "no case ran");
    let forced = RunOptions {
        force: true,
        ..Default::default()
    };
    run_study(&other, &forced, &counting(&n), &|_| {}, &stop).expect("forced");
}

/// Forced onto a directory of another config with the same case ids, every case runs
/// again: the finished cases there hold the other config's results (a review finding:
/// they were kept, and `fdem report` reported them under the new config). Run once more
/// unforced, nothing runs.
#[test]
fn a_forced_directory_runs_the_cases_of_the_other_config_again() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let s = three_cases(tmp.path());
    let n = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    run_study(&s, &RunOptions::default(), &counting(&n), &|_| {}, &stop).expect("run");
    assert_eq!(n.load(Ordering::SeqCst), 3);
    let other = {
        let text = format!(
            "[[vary]]\npath = \"material.density\"\nvalues = [2000.0, 2300.0, 2650.0]\n{}",
            BASE.replace("title = \"tiny box\"", "title = \"tiny box, other config\"")
        );
        study(&text, tmp.path())
    };
    assert_ne!(other.fingerprint, s.fingerprint);
    assert_eq!(
        other.cases.iter().map(|c| &c.id).collect::<Vec<_>>(),
        s.cases.iter().map(|c| &c.id).collect::<Vec<_>>(),
        "the same case ids"
    );
    let forced = RunOptions {
        force: true,
        ..Default::default()
    };
    let r = run_study(&other, &forced, &counting(&n), &|_| {}, &stop).expect("forced");
    assert_eq!(
        (r.ok, n.load(Ordering::SeqCst)),
        (3, 6),
        "every case ran again"
    );
    let r = run_study(
        &other,
        &RunOptions::default(),
        &counting(&n),
        &|_| {},
        &stop,
    )
    .expect("resume");
    assert_eq!(
        (r.ok, n.load(Ordering::SeqCst)),
        (0, 6),
        "nothing left to run"
    );
}

#[test]
fn shards_partition_the_cases_exactly() {
    for n_cases in [1usize, 5, 10, 33] {
        for n in 1..=4usize.min(n_cases) {
            let mut all: Vec<usize> = (1..=n)
                .flat_map(|i| shard_indices(n_cases, i, n).expect("shard"))
                .collect();
            // Each shard takes every n-th case: sizes differ by at most one.
            let sizes: Vec<usize> = (1..=n)
                .map(|i| shard_indices(n_cases, i, n).unwrap().len())
                .collect();
            assert!(sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1);
            all.sort();
            assert_eq!(
                all,
                (0..n_cases).collect::<Vec<_>>(),
                "{n_cases} cases, {n} shards"
            );
        }
    }
    assert!(shard_indices(5, 0, 2).is_err());
    assert!(shard_indices(5, 3, 2).is_err());
    assert!(shard_indices(2, 3, 3).is_err(), "a shard with no case");
    assert!(fdem_core::study::parse_shard("2/1").is_err());
    assert_eq!(fdem_core::study::parse_shard("2/4").unwrap(), (2, 4));
    // Two shards run separately finish every case exactly once.
    let tmp = tempfile::tempdir().expect("tempdir");
    let s = three_cases(tmp.path());
    let n = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    for i in 1..=2 {
        let o = RunOptions {
            shard: Some((i, 2)),
            ..Default::default()
        };
        run_study(&s, &o, &counting(&n), &|_| {}, &stop).expect("shard run");
    }
    assert_eq!(n.load(Ordering::SeqCst), 3);
    assert!(s.cases.iter().all(|c| read_done(&s.case_dir(c)).is_some()));
}

fn angle_between_diameters(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).abs();
    d.min(1.0).acos()
}

#[test]
fn spiral_directions_are_spread_by_equal_spherical_angles() {
    let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for n in [10usize, 30, 100, 300] {
        let dirs = hemisphere_spiral(n, &id);
        assert_eq!(dirs.len(), n);
        for d in &dirs {
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-14, "unit");
            assert!(d[2] > 0.0, "on the hemisphere");
        }
        // Equal-area bands: the share of directions with z > t is the share of the
        // hemisphere's area above t, 1 - t (Archimedes), to within one direction.
        for t in [0.25, 0.5, 0.75] {
            let above = dirs.iter().filter(|d| d[2] > t).count() as f64;
            assert!(
                (above / n as f64 - (1.0 - t)).abs() <= 1.0 / n as f64,
                "n {n}, t {t}"
            );
        }
        // Separation of diameters. Closed form: n caps packed hexagonally on the
        // hemisphere's 2 pi sr have spacing s = sqrt(4 pi / (sqrt(3) n)), and no set of n
        // diameters can be farther apart (packing density <= pi/sqrt(12)); the spiral
        // reaches at least 0.4 s (its worst pairs are near the equator, where a diameter's
        // two ends meet), so no two directions are the same diameter.
        let s = (4.0 * std::f64::consts::PI / (3f64.sqrt() * n as f64)).sqrt();
        let mut min = f64::INFINITY;
        for i in 0..n {
            for j in i + 1..n {
                min = min.min(angle_between_diameters(&dirs[i], &dirs[j]));
            }
        }
        assert!(min >= 0.4 * s && min <= 1.05 * s, "n {n}: min {min}, s {s}");
    }
}

#[test]
fn the_rotation_maps_the_diameter_onto_z() {
    let mut rng = fdem_core::geometry::rng::SplitMix64::new(3);
    for _ in 0..200 {
        let v = [rng.normal(), rng.normal(), rng.normal()];
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let u = v.map(|x| x / l);
        let r = rotation_onto_z(&u);
        let z = apply(&r, &u);
        // The sign of a diameter is free: u or -u goes to +z. 1e-12 is ~10^4 ulp.
        let s = z[2].signum();
        assert!(
            z[0].abs() < 1e-12 && z[1].abs() < 1e-12 && (z[2] - s).abs() < 1e-12,
            "{z:?}"
        );
        // A proper rotation: R R^T = I, det R = 1.
        for i in 0..3 {
            for j in 0..3 {
                let d: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
                assert!((d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
            - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
            + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
        assert!((det - 1.0).abs() < 1e-12);
    }
    // Exactly +z and -z (the same diameter): the identity, no round-off at all.
    let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    assert_eq!(rotation_onto_z(&[0.0, 0.0, 1.0]), id);
    assert_eq!(rotation_onto_z(&[0.0, 0.0, -1.0]), id);
}

#[test]
fn rotational_cases_put_each_diameter_on_z_with_touching_caps() {
    let surface =
        fdem_core::geometry::ellipsoid_surface([2.6e-3, 1.3e-3, 0.65e-3], 2).expect("surface");
    let (mesh, _) = fdem_core::mesh::mesher::mesh_star_surface(
        &surface,
        [0.0; 3],
        &fdem_core::mesh::mesher::MesherOptions::new(2.5e-4),
    )
    .expect("mesh");
    let spec = RotationalSpec {
        directions: 8,
        ..Default::default()
    };
    let (cases, dups) = rotational_plan(&mesh, &spec).expect("cases");
    // Every direction is either a case or left out as a duplicate of a kept one.
    assert_eq!(cases.len() + dups.len(), 8 + 3);
    let all = rotational_cases(
        &mesh,
        &RotationalSpec {
            dedupe_contacts: false,
            ..spec.clone()
        },
    )
    .expect("all cases");
    assert_eq!(all.len(), 8 + 3);
    // The contact vertices of a case in the unrotated grain: R^T p + centre (R is
    // orthogonal), sorted so the pair has no order. Tolerance 1e-12 m: far above the
    // round-off of rotating coordinates ~1e-3 m (~1e-19 m), far below the vertex spacing
    // (~1e-4 m).
    let pair = |c: &fdem_core::study::RotationalCase| {
        let r = &c.rotation;
        let back = |p: &[f64; 3]| {
            [0, 1, 2].map(|j| r[0][j] * p[0] + r[1][j] * p[1] + r[2][j] * p[2] + c.centre[j])
        };
        let mut v = [back(&c.contacts[0]), back(&c.contacts[1])];
        v.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        v
    };
    let same = |a: &[[f64; 3]; 2], b: &[[f64; 3]; 2]| {
        (0..2).all(|i| (0..3).all(|k| (a[i][k] - b[i][k]).abs() < 1e-12))
    };
    for d in &dups {
        let kept = cases
            .iter()
            .find(|c| c.label == d.same_as)
            .unwrap_or_else(|| panic!("{} kept", d.same_as));
        let dropped = all.iter().find(|c| c.label == d.label).expect("dropped");
        assert!(
            same(&pair(kept), &pair(dropped)),
            "{} vs {}",
            d.label,
            d.same_as
        );
    }
    // The number of distinct vertex pairs among all directions is the number kept.
    let mut distinct: Vec<[[f64; 3]; 2]> = Vec::new();
    for c in &all {
        let p = pair(c);
        if !distinct.iter().any(|q| same(q, &p)) {
            distinct.push(p);
        }
    }
    assert_eq!(distinct.len(), cases.len());
    // The kept cases load distinct vertex pairs.
    for (i, a) in cases.iter().enumerate() {
        for b in &cases[i + 1..] {
            assert!(!same(&pair(a), &pair(b)), "{} and {}", a.label, b.label);
        }
    }
    let surf = fdem_core::study::rotational::boundary_surface(&mesh).expect("surface");
    for c in &cases {
        let [top, bottom] = c.contacts;
        // The chord between the contact vertices is parallel to z (to round-off of
        // coordinates ~1e-3 m: 1e-12 relative).
        assert!(
            (top[0] - bottom[0]).abs() < 1e-15 && (top[1] - bottom[1]).abs() < 1e-15,
            "{}",
            c.label
        );
        assert!(((top[2] - bottom[2]) - c.distance).abs() < 1e-12 * c.distance);
        // The curvedness combination of PHYSICS.md section 8.
        let k = ((c.curvedness[0].powi(2) + c.curvedness[1].powi(2)) / 2.0).sqrt();
        assert!((k - c.k_com).abs() <= 1e-12 * k);
        // Caps: no surface vertex inside, and touching (closest vertex on the sphere).
        let pts: Vec<[f64; 3]> = surf
            .points
            .iter()
            .map(|p| {
                apply(
                    &c.rotation,
                    &[p[0] - c.centre[0], p[1] - c.centre[1], p[2] - c.centre[2]],
                )
            })
            .collect();
        for (k, centre) in c.cap_centres.iter().enumerate() {
            let gap = pts
                .iter()
                .map(|p| {
                    ((p[0] - centre[0]).powi(2)
                        + (p[1] - centre[1]).powi(2)
                        + (p[2] - centre[2]).powi(2))
                    .sqrt()
                        - c.cap_radius
                })
                .fold(f64::INFINITY, f64::min);
            assert!(gap.abs() < 1e-12, "{} cap {k}: gap {gap}", c.label);
            assert_eq!(centre[2] > 0.0, k == 0, "tool 0 on top");
        }
    }
    // The principal-S case of an ellipsoid: d is the short dimension, 0.65 mm (the mesh
    // vertex on the axis is exact for the icosphere's polar vertices only: 2 % tolerance).
    let s = cases
        .iter()
        .find(|c| c.label == "principal-S")
        .expect("principal-S");
    assert!(
        (s.distance - 0.65e-3).abs() < 0.02 * 0.65e-3,
        "{}",
        s.distance
    );
    // A cap placed by cap_centre on a flat patch below the vertex touches at the vertex.
    let c = cap_centre(
        &[[0.0, 0.0, 0.0], [1e-4, 0.0, -1e-5]],
        &[0.0, 0.0, 0.0],
        2e-4,
        true,
    );
    assert_eq!(c, [0.0, 0.0, 2e-4]);
}

/// `fdem study` of the base scene at densities 2,000 and 2,650 kg/m^3 in `dir` (2 jobs,
/// `extra` arguments): its output folder and exit status.
fn two_density_study(
    dir: &std::path::Path,
    extra: &[&str],
) -> (std::path::PathBuf, std::process::ExitStatus) {
    let text = format!("[[vary]]\npath = \"material.density\"\nvalues = [2000.0, 2650.0]\n{BASE}");
    let file = dir.join("two.toml");
    std::fs::write(&file, text).expect("write");
    let out = dir.join("out");
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_fdem"))
        .args(["--quiet", "study"])
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .args(["--jobs", "2"])
        .args(extra)
        .status()
        .expect("fdem study");
    (out, st)
}

#[test]
fn the_report_of_a_two_case_study_holds_the_cases_values() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (out, st) = two_density_study(tmp.path(), &[]);
    assert!(st.success());
    let csv = std::fs::read_to_string(out.join("cases.csv")).expect("cases.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    for col in fdem_core::study::report::CSV_COLUMNS {
        assert!(header.contains(&col), "column {col}");
    }
    assert!(header.contains(&"material.density"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    for r in &rows {
        let id = r[col("id")];
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("cases").join(id).join("summary.json"))
                .expect("summary"),
        )
        .expect("json");
        // Written in shortest round-trip form: equal to the bit.
        for (c, k) in [
            ("F_max [N]", "f_max"),
            ("sigma_f [Pa]", "sigma_f"),
            ("d [m]", "loading_distance"),
            ("max_stored_elastic [J]", "max_stored_elastic"),
            ("travel_at_F_max [m]", "travel_at_f_max"),
        ] {
            let v: f64 = r[col(c)]
                .parse()
                .unwrap_or_else(|_| panic!("{c} = {}", r[col(c)]));
            assert_eq!(v, s[k].as_f64().expect(k), "{id}: {c}");
        }
        assert_eq!(
            r[col("failed_cies")].parse::<f64>().unwrap(),
            s["failures"]["failed"].as_f64().unwrap()
        );
        assert_eq!(r[col("status")], "ok");
        // No fragment analysis in these runs: shown as n/a.
        if s.get("fragments").is_none() {
            assert_eq!(r[col("pattern")], "n/a");
        }
    }
    assert_ne!(
        rows[0][col("material.density")],
        rows[1][col("material.density")]
    );
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(md.contains("## Breakage criteria compared") && md.contains("2 finished cases"));
    let json = report_json(&out);
    assert_eq!(json["cases"].as_array().map(|a| a.len()), Some(2));
    assert!(out.join("charts/force_travel.svg").exists());
    // Running again skips both cases (their `done` markers are unchanged).
    let m0 = std::fs::metadata(out.join("cases").join(rows[0][col("id")]).join("done"))
        .unwrap()
        .modified()
        .unwrap();
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_fdem"))
        .args(["--quiet", "study"])
        .arg(tmp.path().join("two.toml"))
        .arg("--out")
        .arg(&out)
        .status()
        .expect("fdem study again");
    assert!(st.success());
    let m1 = std::fs::metadata(out.join("cases").join(rows[0][col("id")]).join("done"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(m0, m1);
}

#[test]
fn every_shipped_study_config_expands_and_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/studies");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).expect("configs/studies") {
        let p = e.expect("entry").path();
        if p.extension().and_then(|x| x.to_str()) != Some("toml") {
            continue;
        }
        let s =
            Study::load(&p, &common::registry()).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(!s.cases.is_empty());
        n += 1;
    }
    assert!(
        n >= 5,
        "mesh_sensitivity, sphere_indenters, ellipsoid_rotational, grain_rotational, quickstart"
    );
}

/// `hold_contacts` (default true): each cap case's scene holds exactly the model nodes at
/// its two contact vertices in x and y (z free), and nothing else; `false` and the platen
/// case hold nothing. Checked by building the case's model from its written inputs and
/// comparing the constrained nodes' positions with the contact vertices (to 1e-15 m, the
/// round-off of the written coordinates ~1e-3 m; the selection box is 1 nm, far below the
/// 0.25 mm element size, so a neighbouring vertex can never be caught).
#[test]
fn rotational_cap_cases_hold_their_two_contact_vertices_laterally() {
    let dir = tempfile::tempdir().expect("temp dir");
    let text = |hold: bool| {
        format!(
            r#"
[study]
title = "hold"
[rotational]
directions = 2
principal_axes = false
platens_short_axis = true
hold_contacts = {hold}
[base]
[base.grain]
generator = {{ type = "ellipsoid", dimensions = [1.2e-3, 0.9e-3, 0.6e-3], surface_subdivisions = 1, mesh = {{ h = 2.5e-4 }} }}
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
[[base.tools]]
name = "top"
shape = {{ type = "platen", normal = [0, 0, -1] }}
motion = {{ type = "ramp", velocity = [0, 0, -0.2], ramp_time = 4e-7 }}
[[base.tools]]
name = "bottom"
shape = {{ type = "platen", normal = [0, 0, 1] }}
[base.solver]
end = {{ steps = 10 }}
"#
        )
    };
    for hold in [true, false] {
        let s = study(&text(hold), dir.path());
        assert_eq!(s.cases.len(), 3, "2 spiral directions + platens-S");
        for case in &s.cases {
            let rc = case.rotational.as_ref().expect("rotational case");
            let cdir = dir.path().join(format!("inputs-{hold}-{}", case.id));
            let cfg = case.write_inputs(&s, &cdir).expect("inputs");
            let text = std::fs::read_to_string(&cfg).expect("case.toml");
            let scene = fdem_core::scene::load_str(&text, &cfg, &common::registry())
                .unwrap_or_else(|e| panic!("{}: {e}", case.id));
            let mesh = fdem_core::model::grain_mesh(&scene).expect("mesh").0;
            let (model, _) = fdem_core::model::build_model(&scene, &mesh).expect("model");
            if !hold || rc.platens {
                assert!(model.constraints.is_empty(), "{}: {hold}", case.id);
                continue;
            }
            assert!(!model.constraints.is_empty(), "{}", case.id);
            for c in &model.constraints {
                assert_eq!(c.components, [true, true, false], "{}", case.id);
                let p = model.x0[c.node as usize];
                let near = rc
                    .contacts
                    .iter()
                    .any(|q| (0..3).all(|k| (p[k] - q[k]).abs() < 1e-15));
                assert!(
                    near,
                    "{}: held node at {p:?} is not a contact vertex",
                    case.id
                );
            }
            // Both vertices are held: in an FDEM body each is copied once per tet around it.
            for q in &rc.contacts {
                let n = model
                    .constraints
                    .iter()
                    .filter(|c| {
                        let p = model.x0[c.node as usize];
                        (0..3).all(|k| (p[k] - q[k]).abs() < 1e-15)
                    })
                    .count();
                assert!(n >= 1, "{}: vertex {q:?} not held", case.id);
            }
        }
    }
}

/// Two shards run into separate directories, their case directories copied together and
/// merged by `fdem report`, give the same `cases.csv` as one run of the whole study, byte
/// for byte once the wall-time column is removed (the runs are deterministic; tolerance
/// zero), and the same case count in `report.json`.
#[test]
fn two_shards_merged_give_the_report_of_one_run() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let text =
        format!("[[vary]]\npath = \"material.density\"\nvalues = [2000.0, 2650.0, 3000.0]\n{BASE}");
    let file = tmp.path().join("three.toml");
    std::fs::write(&file, text).expect("write");
    let fdem = |args: &[&str], out: &Path| {
        let st = std::process::Command::new(env!("CARGO_BIN_EXE_fdem"))
            .arg("--quiet")
            .args(args)
            .arg("--out")
            .arg(out)
            .status()
            .expect("fdem");
        assert!(st.success(), "{args:?}");
    };
    let f = file.to_str().expect("utf-8 path");
    let (whole, a, b) = (
        tmp.path().join("whole"),
        tmp.path().join("a"),
        tmp.path().join("b"),
    );
    fdem(&["study", f], &whole);
    fdem(&["study", f, "--shard", "1/2"], &a);
    fdem(&["study", f, "--shard", "2/2"], &b);
    let ids = |d: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(d.join("cases"))
            .expect("cases")
            .map(|e| e.expect("entry").file_name().into_string().expect("name"))
            .collect();
        v.sort();
        v
    };
    let (ia, ib) = (ids(&a), ids(&b));
    assert_eq!(ia.len() + ib.len(), 3);
    assert!(ia.iter().all(|i| !ib.contains(i)), "shards overlap");
    for id in &ib {
        let (src, dst) = (b.join("cases").join(id), a.join("cases").join(id));
        std::fs::create_dir_all(&dst).expect("mkdir");
        for e in std::fs::read_dir(&src).expect("case dir") {
            let e = e.expect("entry");
            if e.file_type().expect("type").is_file() {
                std::fs::copy(e.path(), dst.join(e.file_name())).expect("copy");
            }
        }
    }
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_fdem"))
        .args(["--quiet", "report"])
        .arg(&a)
        .status()
        .expect("fdem report");
    assert!(st.success());
    let no_wall = |d: &Path| {
        let csv = std::fs::read_to_string(d.join("cases.csv")).expect("cases.csv");
        let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
        let w = header
            .iter()
            .position(|h| h.starts_with("wall_seconds"))
            .expect("wall column");
        csv.lines()
            .map(|l| {
                let mut c: Vec<&str> = l.split(',').collect();
                c.remove(w);
                c.join(",")
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(no_wall(&a), no_wall(&whole));
    let n = |d: &Path| {
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).expect("json"))
                .expect("json");
        j["cases"].as_array().map(|c| c.len())
    };
    assert_eq!(n(&a), Some(3));
}

/// A study named by a relative path (`fdem study study/s.toml`, run from the folder
/// above) whose base scene is another file that names its mesh relative to itself
/// (`../meshes/sphere.msh`): every path must reach the cases' configs absolute, since the
/// cases run from their own folders. Before the study's folder was made absolute, each
/// case failed with "cannot read .../cases/<id>/study/../configs/../meshes/sphere.msh"
/// and the study still exited 0.
#[test]
fn a_study_given_by_a_relative_path_finds_the_base_scenes_mesh() {
    let tmp = tempfile::tempdir().expect("tempdir");
    for d in ["study", "configs", "meshes"] {
        std::fs::create_dir(tmp.path().join(d)).unwrap();
    }
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data/meshes/sphere_h150um.msh"),
        tmp.path().join("meshes/sphere.msh"),
    )
    .unwrap();
    // The inline base of BASE as a scene file of its own, on the mesh instead of the box.
    let scene: String = BASE
        .lines()
        .filter(|l| l.trim() != "[base]")
        .map(|l| {
            if l.starts_with("generator") {
                "mesh = \"../meshes/sphere.msh\"\nunits = \"m\"".to_string()
            } else {
                l.replace("[base.", "[").replace("[[base.", "[[")
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(
        scene.contains("[grain]\nmesh = ") && !scene.contains("base"),
        "{scene}"
    );
    std::fs::write(tmp.path().join("configs/base.toml"), scene).unwrap();
    std::fs::write(
        tmp.path().join("study/s.toml"),
        "base = \"../configs/base.toml\"\n[study]\nname = \"rel\"\n[[vary]]\npath = \"contact.law.friction\"\nvalues = [0.3, 0.5]\n",
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fdem"))
        .args([
            "--quiet",
            "study",
            "study/s.toml",
            "--out",
            "out",
            "--no-report",
        ])
        .current_dir(tmp.path())
        .output()
        .expect("fdem study");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let cases: Vec<_> = std::fs::read_dir(tmp.path().join("out/cases"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(cases.len(), 2);
    for c in &cases {
        let done = read_done(c).unwrap_or_else(|| panic!("{}: no done marker", c.display()));
        assert_eq!(
            done.status,
            CaseStatus::Ok,
            "{}: {:?}\n{stderr}",
            c.display(),
            done.message
        );
        let case = std::fs::read_to_string(c.join("case.toml")).unwrap();
        let mesh = scene_value(&case, "grain.mesh");
        let mesh = Path::new(mesh.as_str().unwrap());
        assert!(mesh.is_absolute() && mesh.is_file(), "{}", mesh.display());
    }
}

/// `fdem report` on a study whose finished cases have damaged outputs: a `summary.json`
/// cut short (a full disk, a bad copy between shards), a `history.csv` with a garbage
/// row, or none. Each such case is listed as `damaged`, naming the file, and left out of the
/// statistics; the report is still written with the other case, and the exit code is 2.
/// (Before, a cut summary made the case `ok` with n/a values, "2 finished case(s) (0
/// failed)", exit 0; a garbage history row stopped the whole report.)
#[test]
fn damaged_case_outputs_are_reported_as_damaged_and_the_report_is_still_written() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (out, st) = two_density_study(tmp.path(), &["--no-report"]);
    assert!(st.success());
    let mut ids: Vec<String> = std::fs::read_dir(out.join("cases"))
        .expect("cases")
        .map(|e| e.expect("entry").file_name().into_string().expect("name"))
        .collect();
    ids.sort();
    assert_eq!(ids.len(), 2);
    let report = || {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_fdem"))
            .arg("report")
            .arg(&out)
            .output()
            .expect("fdem report");
        let csv = std::fs::read_to_string(out.join("cases.csv")).expect("cases.csv written");
        let status: Vec<String> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(3).expect("status column").to_string())
            .collect();
        let md = std::fs::read_to_string(out.join("report.md")).expect("report.md written");
        (o, status, md)
    };
    let (o, status, _) = report();
    assert!(o.status.success());
    assert_eq!(status, ["ok", "ok"]);

    // Case 1's summary.json cut in half.
    let summary = out.join("cases").join(&ids[1]).join("summary.json");
    let whole = std::fs::read(&summary).expect("summary.json");
    std::fs::write(&summary, &whole[..whole.len() / 2]).expect("cut");
    let (o, status, md) = report();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert_eq!(status, ["ok", "damaged"]);
    let named = format!("{} is damaged: not JSON", summary.display());
    assert!(
        stderr.contains(&ids[1]) && stderr.contains(&named),
        "{stderr}"
    );
    assert!(md.contains("(1 ok, 0 failed, 1 damaged)"), "{md}");
    assert!(md.contains(&named), "{md}");
    let json = report_json(&out);
    assert_eq!(json["cases"][1]["status"], "damaged");
    assert_eq!(json["cases"][0]["status"], "ok");

    // Summary restored; case 0's history.csv gets a row that is not numbers.
    std::fs::write(&summary, &whole).expect("restore");
    let history = out.join("cases").join(&ids[0]).join("history.csv");
    let mut h = std::fs::read_to_string(&history).expect("history.csv");
    h.push_str("1.0,garbage\n");
    std::fs::write(&history, h).expect("garble");
    let (o, status, md) = report();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert_eq!(status, ["damaged", "ok"]);
    let named = format!("history.csv is damaged: {}", history.display());
    assert!(
        stderr.contains(&ids[0]) && stderr.contains(&named),
        "{stderr}"
    );
    assert!(md.contains(&named), "{md}");

    // A finished case without history.csv (a run always writes one) is damaged too.
    std::fs::remove_file(&history).expect("remove history.csv");
    let (o, status, _) = report();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert_eq!(status, ["damaged", "ok"]);
    let named = format!("history.csv is damaged: {}: missing", history.display());
    assert!(stderr.contains(&named), "{stderr}");
}

/// The fields of one `cases.csv` line (a field in double quotes may hold commas).
fn csv_fields(line: &str) -> Vec<String> {
    let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(std::mem::take(&mut field)),
            c => field.push(c),
        }
    }
    fields.push(field);
    fields
}

/// `fdem report` of `out`: its output, the rows of `cases.csv` as (column, value) maps,
/// and `report.md`.
/// The `report.json` of the study folder `out`, parsed.
fn report_json(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).expect("json"))
        .expect("report.json parses")
}

fn report_of(
    out: &Path,
) -> (
    std::process::Output,
    Vec<std::collections::BTreeMap<String, String>>,
    String,
) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_fdem"))
        .arg("report")
        .arg(out)
        .output()
        .expect("fdem report");
    let csv = std::fs::read_to_string(out.join("cases.csv")).unwrap_or_else(|e| {
        panic!(
            "cases.csv not written ({e}): {}",
            String::from_utf8_lossy(&o.stderr)
        )
    });
    let mut lines = csv.lines();
    let header = csv_fields(lines.next().expect("header"));
    let rows = lines
        .map(|l| header.iter().cloned().zip(csv_fields(l)).collect())
        .collect();
    let md = std::fs::read_to_string(out.join("report.md")).expect("report.md written");
    (o, rows, md)
}

/// The ids of the case directories under `out/cases`, sorted (so by index).
fn case_ids(out: &Path) -> Vec<String> {
    let mut ids: Vec<String> = std::fs::read_dir(out.join("cases"))
        .expect("cases")
        .map(|e| e.expect("entry").file_name().into_string().expect("name"))
        .collect();
    ids.sort();
    ids
}

/// `fdem report` on a study in which a finished case's `case.json` is missing or does not
/// parse (a bad copy between shards): the case is listed as `damaged`, naming the file
/// and why, at the index `study.json` gives it, and left out of the statistics; the
/// report is still written and the exit code is 2. (Before, the whole report stopped:
/// "not a case.json", exit 2, no cases.csv.)
#[test]
fn a_damaged_case_json_makes_its_case_damaged_and_the_report_is_still_written() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (out, st) = two_density_study(tmp.path(), &["--no-report"]);
    assert!(st.success());
    let ids = case_ids(&out);
    assert_eq!(ids.len(), 2);
    let info = out.join("cases").join(&ids[0]).join("case.json");
    let whole = std::fs::read(&info).expect("case.json");

    // Case 0's case.json cut in half.
    std::fs::write(&info, &whole[..whole.len() / 2]).expect("cut");
    let (o, rows, md) = report_of(&out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    let col = |k: usize, c: &str| rows[k][c].clone();
    assert_eq!(
        [col(0, "status"), col(1, "status")],
        ["damaged", "ok"],
        "{rows:?}"
    );
    assert_eq!(
        [col(0, "index"), col(0, "id")],
        ["0".to_string(), ids[0].clone()]
    );
    let named = format!("{} is damaged: not a case.json", info.display());
    assert!(
        stderr.contains(&format!("case {} is damaged", ids[0])) && stderr.contains(&named),
        "{stderr}"
    );
    assert!(md.contains("(1 ok, 0 failed, 1 damaged)"), "{md}");
    assert!(md.contains(&named), "{md}");
    let json = report_json(&out);
    assert_eq!(json["cases"][0]["status"], "damaged");
    assert_eq!(json["cases"][1]["status"], "ok");
    // Left out of the statistics: the pattern count (over the ok cases) holds case 1 only.
    assert_eq!(
        json["stats"]["patterns"]["intact"].as_u64(),
        Some(1),
        "{json}"
    );

    // Missing altogether.
    std::fs::remove_file(&info).expect("remove case.json");
    let (o, rows, md) = report_of(&out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert_eq!(rows[0]["status"], "damaged");
    let named = format!("{} is damaged: cannot read it", info.display());
    assert!(stderr.contains(&named), "{stderr}");
    assert!(md.contains(&named), "{md}");

    // A finished case directory that study.json does not list and whose name gives no
    // index (copied in by hand) is listed after the others.
    let stray = out.join("cases").join("stray");
    std::fs::create_dir(&stray).expect("mkdir");
    for f in ["done", "summary.json", "history.csv"] {
        std::fs::copy(out.join("cases").join(&ids[1]).join(f), stray.join(f)).expect("copy");
    }
    let (o, rows, _) = report_of(&out);
    assert_eq!(o.status.code(), Some(2));
    let listed: Vec<[&str; 3]> = rows
        .iter()
        .map(|r| [&r["index"], &r["id"], &r["status"]].map(String::as_str))
        .collect();
    assert_eq!(
        listed,
        [
            ["0", ids[0].as_str(), "damaged"],
            ["1", ids[1].as_str(), "ok"],
            ["2", "stray", "damaged"]
        ]
    );
}

/// The two-density study made into one FDEM case and its elastic-only twin: case 1's plan
/// (`case.json`, its directory name, `study.json`) rewritten as `[compare] elastic_only`
/// writes a twin of case 0 (a real twin needs a rotational study of minutes). Returns the
/// output folder and the ids of the FDEM case and the twin.
fn fdem_case_and_twin(dir: &Path) -> (std::path::PathBuf, String, String) {
    let (out, st) = two_density_study(dir, &["--no-report"]);
    assert!(st.success());
    let ids = case_ids(&out);
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).expect("read")).expect("json")
    };
    let fdem = read(&out.join("cases").join(&ids[0]).join("case.json"));
    let twin_id = "001-density-2000.0_elastic-only".to_string();
    let twin_dir = out.join("cases").join(&twin_id);
    std::fs::rename(out.join("cases").join(&ids[1]), &twin_dir).expect("rename");
    let mut twin = read(&twin_dir.join("case.json"));
    twin["id"] = twin_id.clone().into();
    twin["label"] = "density=2000.0, elastic-only".into();
    twin["params"] = fdem["params"].clone();
    twin["model"] = "elastic_only".into();
    twin["twin_of"] = ids[0].clone().into();
    std::fs::write(twin_dir.join("case.json"), twin.to_string()).expect("write");
    let mut marker = read(&out.join("study.json"));
    marker["cases"][1] = twin_id.clone().into();
    std::fs::write(out.join("study.json"), marker.to_string()).expect("write");
    (out, ids[0].clone(), twin_id)
}

/// report.md's headline counts a damaged elastic-only twin (in the twins' clause), as its
/// "Damaged cases" section lists it. (Before, the headline said "(1 ok, 0 failed)" and
/// no damaged case while the section listed the twin.)
#[test]
fn a_damaged_twin_is_counted_in_the_headline_as_the_damaged_section_lists_it() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (out, _, twin) = fdem_case_and_twin(tmp.path());
    let (o, rows, md) = report_of(&out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(rows[1]["model"], "elastic_only");
    assert!(
        md.contains("1 finished cases (1 ok, 0 failed), plus 1 elastic-only twin(s) (section"),
        "{md}"
    );
    assert!(!md.contains("## Damaged cases"), "{md}");

    let summary = out.join("cases").join(&twin).join("summary.json");
    std::fs::write(&summary, "{").expect("cut");
    let (o, rows, md) = report_of(&out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert_eq!(rows[1]["status"], "damaged");
    assert!(
        md.contains(
            "1 finished cases (1 ok, 0 failed), plus 1 elastic-only twin(s) (1 damaged; section"
        ),
        "{md}"
    );
    let section = md
        .split("## Damaged cases")
        .nth(1)
        .expect("a Damaged cases section")
        .split("\n## ")
        .next()
        .unwrap_or_default();
    let listed: Vec<&str> = section.lines().filter(|l| l.starts_with("- ")).collect();
    assert_eq!(listed.len(), 1, "{section}");
    assert!(listed[0].starts_with(&format!("- `{twin}`")), "{section}");
}

/// A lost `case.json` is recovered from the case's partner: a twin's label, model and
/// FDEM case from its FDEM case (the twin's id is that of "<FDEM label>, elastic-only"),
/// an FDEM case's label from its twin (`twin_of`). The case is damaged all the same.
#[test]
fn the_plan_of_a_case_whose_case_json_is_lost_is_recovered_from_its_twin() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (out, fdem, twin) = fdem_case_and_twin(tmp.path());
    let info = |id: &str| out.join("cases").join(id).join("case.json");
    let twin_info = std::fs::read(info(&twin)).expect("case.json");
    // The plan of a row as cases.csv gives it: index, id, status, model, label.
    let plan = |r: &std::collections::BTreeMap<String, String>| {
        ["index", "id", "status", "model", "label"].map(|k| r[k].clone())
    };

    std::fs::remove_file(info(&twin)).expect("remove");
    let (o, rows, _) = report_of(&out);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        plan(&rows[1]),
        [
            "1",
            twin.as_str(),
            "damaged",
            "elastic_only",
            "density=2000.0, elastic-only"
        ],
        "{rows:?}"
    );
    assert_eq!(rows[1]["material.density"], "2000.0");
    let json = report_json(&out);
    assert_eq!(json["elastic_cases"][0]["twin_of"], fdem.as_str());
    assert_eq!(json["cases"].as_array().map(|a| a.len()), Some(1));

    std::fs::write(info(&twin), twin_info).expect("restore");
    std::fs::remove_file(info(&fdem)).expect("remove");
    let (o, rows, _) = report_of(&out);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        plan(&rows[0]),
        ["0", fdem.as_str(), "damaged", "fdem", "density=2000.0"],
        "{rows:?}"
    );
    assert_eq!(rows[1]["status"], "ok");
}

/// A study case killed after a checkpoint continues from it on the next `fdem study`
/// instead of starting afresh (a review finding: the runner emptied its directory, and a
/// long case lost what it had computed). The kill is simulated: a finished case whose
/// `done` marker is removed, with a file of ours beside its checkpoint (an emptied
/// directory would lose it), and the rows after the checkpoint cut from its history. The
/// resumed case must end with the uninterrupted run's `history.csv`, byte for byte (a
/// restart is bit-identical, tests/checkpoint_restart.rs), and be marked ok. A case whose
/// `case.toml` differs from the study's is started afresh.
#[test]
fn a_killed_case_with_a_checkpoint_continues_from_it() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let base = BASE
        .replace("end = { steps = 40 }", "end = { steps = 200 }")
        .replace(
            "[base.output]\nsnapshots = false",
            "[base.output]\nsnapshots = false\ncheckpoint_every = 100\nhistory_every = 10",
        );
    let text = format!("[[vary]]\npath = \"material.density\"\nvalues = [2650.0]\n{base}");
    let file = tmp.path().join("k.toml");
    std::fs::write(&file, text).expect("write");
    let out = tmp.path().join("out");
    let run = || {
        std::process::Command::new(env!("CARGO_BIN_EXE_fdem"))
            .args(["--quiet", "study"])
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .status()
            .expect("fdem study")
    };
    assert!(run().success());
    let case_dir = std::fs::read_dir(out.join("cases"))
        .expect("cases")
        .next()
        .expect("one case")
        .expect("entry")
        .path();
    let done_history = std::fs::read(case_dir.join("history.csv")).expect("history");
    let ck = fdem_core::solver::checkpoint::Checkpoint::read(
        &case_dir.join(fdem_core::solver::checkpoint::FILE_NAME),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        ck.state.step, 100,
        "the checkpoint of step 100 (none at the end)"
    );
    // As if killed at step 150: no marker, the history cut after the row of step 150
    // (rows every 10 steps; the restart drops the rows after its checkpoint).
    std::fs::remove_file(case_dir.join("done")).expect("rm done");
    let text = String::from_utf8(done_history.clone()).expect("utf8");
    let cut: String = text
        .lines()
        .take(1 + 16)
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(case_dir.join("history.csv"), cut).expect("cut");
    std::fs::write(case_dir.join("ours.txt"), "kept").expect("sentinel");
    assert!(run().success());
    assert!(
        case_dir.join("ours.txt").exists(),
        "the case directory was emptied"
    );
    assert_eq!(
        std::fs::read(case_dir.join("history.csv")).expect("history"),
        done_history,
        "resumed history"
    );
    let done = std::fs::read_to_string(case_dir.join("done")).expect("done");
    assert!(done.contains("\"ok\""), "{done}");
    // The same directory with another case.toml: started afresh.
    std::fs::remove_file(case_dir.join("done")).expect("rm done");
    let toml = std::fs::read_to_string(case_dir.join("case.toml")).expect("case.toml");
    std::fs::write(case_dir.join("case.toml"), format!("{toml}\n# edited\n")).expect("edit");
    assert!(run().success());
    assert!(
        !case_dir.join("ours.txt").exists(),
        "a different case.toml must start afresh"
    );
}

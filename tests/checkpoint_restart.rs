//! Checkpoint and restart (issue: fragments, item 5): a run killed with SIGKILL or
//! stopped with SIGINT and continued with `fdem run --restart` gives the same history,
//! bit for bit, and the same summary (except the wall time) as an uninterrupted run; a
//! checkpoint of another scene or a damaged file is refused with a clear message.
//!
//! The scene: the coarse 1 mm sphere (898 tets, 1,606 CIEs) between platens closing at
//! 2.4 m/s, with weak CIEs (n_max = 8 MPa, G_c = 1 J/m^2) so that CIEs damage and fail
//! within a few hundred steps, bulk viscosity on, and the stress criterion stopping the
//! run 6 um of travel after breakage (about step 1720): every kind of dynamic state
//! (tet, CIE and contact histories, viscous slots, the breakage travel) is live when the
//! checkpoints at steps 500, 1000 and 1500 are written.

use fdem_core::model::{build_model, grain_mesh};
use fdem_core::scene::{load_str, Scene};
use fdem_core::solver::checkpoint::{self, Checkpoint, Fingerprint, OutputState};
use fdem_core::solver::{Observer, Simulation};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::Arc;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const FDEM: &str = env!("CARGO_BIN_EXE_fdem");

/// The test scene; `end_steps` caps the run, `friction` is the tool contact friction.
/// The platens close at 2.4 m/s each so that, with fragment contact (on by default with
/// CIEs, and its share of the stable step), the grain still breaks before step 1000.
fn config_text(end_steps: u64, friction: f64) -> String {
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/meshes/sphere_h150um.msh");
    let mesh = toml::Value::String(mesh.display().to_string());
    format!(
        r#"
title = "restart test: coarse sphere, weak CIEs"
[grain]
mesh = {mesh}
units = "m"
[material]
density = 2650.0
[material.solid]
type = "linear_elastic"
youngs_modulus = 94.4e9
poisson_ratio = 0.118
[cohesive]
region = "all"
[cohesive.law]
type = "bilinear"
k_n = 9.44e13
k_s = 4.22e13
k_t = 4.22e13
g_nc = 1.0
g_sc = 2.0
initiation = {{ type = "max_nominal_stress", n_max = 8e6, s_max = 4e6, t_max = 4e6 }}
mixed_mode = {{ type = "bk", eta = 2.0 }}
[contact.law]
type = "penalty_coulomb"
friction = {friction}
[[tools]]
name = "top"
shape = {{ type = "platen", normal = [0, 0, -1] }}
motion = {{ type = "ramp", velocity = [0, 0, -2.4], ramp_time = 2e-6 }}
[[tools]]
name = "bottom"
shape = {{ type = "platen", normal = [0, 0, 1] }}
motion = {{ type = "ramp", velocity = [0, 0, 2.4], ramp_time = 2e-6 }}
[solver]
safety_factor = 0.9
threads = 2
end = {{ steps = {end_steps}, breakage = true }}
bulk_viscosity = {{ linear = 0.06, quadratic = 1.2 }}
[[breakage.criteria]]
type = "stress"
residual_fraction = 0.5
[breakage]
post_breakage_travel = 6e-6
[output]
history_every = 20
snapshot_every = 500
checkpoint_every = 500
"#
    )
}

/// A fresh folder holding `config.toml` with `text`; the run directory is `run/` in it.
fn case(text: &str) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    let config = dir.path().join("config.toml");
    std::fs::write(&config, text).expect("write config");
    let run = dir.path().join("run");
    (dir, config, run)
}

fn command(config: &Path, run: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(FDEM);
    c.arg("-q")
        .arg("run")
        .arg(config)
        .arg("--out")
        .arg(run)
        .args(extra);
    c
}

fn run_to_end(config: &Path, run: &Path, extra: &[&str]) -> Output {
    command(config, run, extra).output().expect("run fdem")
}

fn spawn(config: &Path, run: &Path) -> Child {
    command(config, run, &[])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn fdem")
}

/// Lines of `history.csv` in `run` (0 before it exists).
fn history_lines(run: &Path) -> usize {
    std::fs::read_to_string(run.join("history.csv"))
        .map(|s| s.lines().count())
        .unwrap_or(0)
}

/// Wait until `history.csv` has `lines` lines; panics if the child exits first.
fn wait_for_lines(child: &mut Child, run: &Path, lines: usize) {
    let start = Instant::now();
    while history_lines(run) < lines {
        if let Some(status) = child.try_wait().expect("poll child") {
            panic!("fdem exited ({status}) before writing {lines} history lines");
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no progress in 120 s"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// summary.json without the wall time.
fn summary(run: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(run.join("summary.json")).expect("summary.json");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("summary is JSON");
    // Wall times differ run to run; `timing` also counts only this process's steps.
    let o = v.as_object_mut().expect("object");
    o.remove("wall_seconds");
    o.remove("timing");
    v
}

fn read(run: &Path, name: &str) -> Vec<u8> {
    std::fs::read(run.join(name)).unwrap_or_else(|e| panic!("{}: {e}", run.join(name).display()))
}

/// The uninterrupted run, once for all tests.
fn reference() -> &'static Path {
    static REF: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let (_, run) = REF.get_or_init(|| {
        let (dir, config, run) = case(&config_text(2400, 0.5));
        let out = run_to_end(&config, &run, &[]);
        assert!(out.status.success(), "{out:?}");
        (dir, run)
    });
    run
}

/// Exact equality of histories and summaries, and a run that really broke CIEs.
fn assert_same_as_reference(run: &Path) {
    let reference = reference();
    let (h_ref, h) = (read(reference, "history.csv"), read(run, "history.csv"));
    assert!(
        h_ref == h,
        "history.csv differs from the uninterrupted run's ({} vs {} bytes)",
        h_ref.len(),
        h.len()
    );
    assert_eq!(summary(reference), summary(run));
    let s = summary(reference);
    assert_eq!(
        s["stop_reason"], "breakage",
        "the run must stop by breakage"
    );
    assert!(
        s["failures"]["failed"].as_u64().unwrap_or(0) > 0,
        "CIEs must fail for the test to cover removal"
    );
}

/// SIGKILL after the checkpoint at step 1000 (the grain is broken by then, so the
/// breakage travel is part of the restored state), with rows written after it that the
/// restart must drop; restarted on one thread (the thread count may change).
#[test]
fn sigkill_then_restart_matches_an_uninterrupted_run() {
    let (_dir, config, run) = case(&config_text(2400, 0.5));
    let mut child = spawn(&config, &run);
    // Rows every 20 steps: line 1 + 1000/20 + 1 = 52 is the row of step 1000; wait 8
    // rows past it (the next checkpoint is at step 1500).
    wait_for_lines(&mut child, &run, 60);
    child.kill().expect("SIGKILL");
    let status = child.wait().expect("wait");
    assert!(!status.success(), "killed, not finished: {status}");
    let killed_lines = history_lines(&run);
    let ck = Checkpoint::read(&run.join(checkpoint::FILE_NAME)).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(ck.state.step, 1000, "the checkpoint of step 1000");
    assert_eq!(ck.state.rows.len(), 51, "rows of steps 0, 20, ..., 1000");
    assert!(
        ck.state.broken_at_travel.is_some(),
        "broken before step 1000"
    );
    assert!(
        killed_lines > 52,
        "history.csv ({killed_lines} lines) must hold rows past the checkpoint"
    );
    let out = run_to_end(&config, &run, &["--restart", "--threads", "1"]);
    assert!(out.status.success(), "{out:?}");
    assert_same_as_reference(&run);
    // The snapshot series continues where the checkpoint left it.
    let reference = reference();
    assert_eq!(
        read(reference, "snapshots.pvd"),
        read(&run, "snapshots.pvd")
    );
    // The last snapshot: the one of the final step.
    let steps = summary(reference)["steps"].as_u64().expect("steps");
    let last = format!("snapshots/step_{steps:09}.vtu");
    assert!(
        read(reference, &last) == read(&run, &last),
        "{last} differs"
    );
}

/// SIGINT stops at the next history row with exit code 130, after writing the summary,
/// the history so far and a checkpoint of that very step; a restart from it matches.
#[cfg(unix)]
#[test]
fn sigint_writes_outputs_and_a_checkpoint_and_restart_matches() {
    let (_dir, config, run) = case(&config_text(2400, 0.5));
    let mut child = spawn(&config, &run);
    wait_for_lines(&mut child, &run, 30);
    let kill = Command::new("kill")
        .arg("-INT")
        .arg(child.id().to_string())
        .status()
        .expect("kill -INT");
    assert!(kill.success());
    let status = child.wait().expect("wait");
    assert_eq!(status.code(), Some(130), "{status}");
    let s = summary(&run);
    assert_eq!(s["stop_reason"], "interrupted");
    let step = s["steps"].as_u64().expect("steps");
    let ck = Checkpoint::read(&run.join(checkpoint::FILE_NAME)).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(ck.state.step, step, "checkpoint of the interrupted step");
    assert_eq!(step % 20, 0, "interrupted at a history row");
    assert!(step < 1720, "interrupted before the end (step {step})");
    assert_eq!(
        history_lines(&run),
        ck.state.rows.len() + 1,
        "history.csv holds exactly the checkpoint's rows"
    );
    let out = run_to_end(&config, &run, &["--restart"]);
    assert!(out.status.success(), "{out:?}");
    assert_same_as_reference(&run);
}

/// A short run that leaves a checkpoint at step 100.
fn short_run() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let text = config_text(150, 0.5).replace("checkpoint_every = 500", "checkpoint_every = 100");
    let (dir, config, run) = case(&text);
    let out = run_to_end(&config, &run, &[]);
    assert!(out.status.success(), "{out:?}");
    assert!(run.join(checkpoint::FILE_NAME).is_file());
    (dir, config, run)
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Restarting with another friction coefficient is refused, naming the file and the key
/// with both values; another thread count is accepted.
#[test]
fn restart_with_a_changed_config_is_refused() {
    let (_dir, config, run) = short_run();
    std::fs::write(&config, config_text(150, 0.4)).expect("rewrite config");
    let out = run_to_end(&config, &run, &["--restart"]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = stderr(&out);
    assert!(err.contains("checkpoint.bin"), "{err}");
    assert!(
        err.contains("contact.law.friction: 0.5 in the checkpoint, 0.4 now"),
        "{err}"
    );
    std::fs::write(&config, config_text(150, 0.5)).expect("restore config");
    let out = run_to_end(&config, &run, &["--restart", "--threads", "1"]);
    assert!(out.status.success(), "{out:?}");
}

/// A changed mesh behind the same config text is refused (model sizes differ).
#[test]
fn restart_with_a_changed_mesh_is_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/meshes");
    let mesh = dir.path().join("grain.msh");
    std::fs::copy(data.join("sphere_h150um.msh"), &mesh).expect("copy mesh");
    let text = config_text(150, 0.5)
        .replace("checkpoint_every = 500", "checkpoint_every = 100")
        .lines()
        .map(|l| {
            if l.starts_with("mesh = ") {
                "mesh = \"grain.msh\"".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let config = dir.path().join("config.toml");
    std::fs::write(&config, text).expect("write config");
    let run = dir.path().join("run");
    assert!(run_to_end(&config, &run, &[]).status.success());
    std::fs::copy(data.join("sphere_h75um.msh"), &mesh).expect("swap mesh");
    let out = run_to_end(&config, &run, &["--restart"]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = stderr(&out);
    assert!(
        err.contains("checkpoint.bin") && err.contains("model tets: 898 in the checkpoint"),
        "{err}"
    );
}

/// Truncated, corrupted and foreign checkpoint files, and none at all: exit code 2 with
/// a message naming the file and the problem, never a panic.
#[test]
fn damaged_or_missing_checkpoints_give_clear_errors() {
    let (_dir, config, run) = short_run();
    let path = run.join(checkpoint::FILE_NAME);
    let good = std::fs::read(&path).expect("checkpoint");
    let mut flipped = good.clone();
    let mid = good.len() / 2;
    flipped[mid] ^= 0x10;
    let cases: [(&str, Vec<u8>, &str); 4] = [
        ("truncated", good[..mid].to_vec(), "truncated"),
        ("corrupted", flipped, "CRC-32"),
        (
            "foreign",
            b"this is a text file, not a checkpoint".to_vec(),
            "FDEMCKPT",
        ),
        ("empty", Vec::new(), "header"),
    ];
    for (what, bytes, expect) in cases {
        std::fs::write(&path, &bytes).expect("write damaged checkpoint");
        let out = run_to_end(&config, &run, &["--restart"]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{what}: {err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert!(
            err.contains("checkpoint.bin") && err.contains(expect),
            "{what}: {err}"
        );
    }
    std::fs::remove_file(&path).expect("remove");
    let out = run_to_end(&config, &run, &["--restart"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no checkpoint to restart from"));
}

// ---- the library API, in process

fn scene(text: &str) -> Scene {
    let registry = Arc::new(fdem_plugins::builtin_registry());
    load_str(text, Path::new("test.toml"), &registry).unwrap_or_else(|e| panic!("{e}"))
}

fn simulation(scene: &Scene) -> Simulation<'_> {
    let (mesh, _) = grain_mesh(scene).unwrap_or_else(|e| panic!("{e}"));
    let (model, report) = build_model(scene, &mesh).unwrap_or_else(|e| panic!("{e}"));
    Simulation::new(scene, model, report).unwrap_or_else(|e| panic!("{e}"))
}

fn bits(v: &[[f64; 3]]) -> Vec<u64> {
    v.iter().flatten().map(|c| c.to_bits()).collect()
}

/// The checkpoint bytes of `sim` now.
fn encoded(sim: &Simulation) -> Vec<u8> {
    let fp = Fingerprint::of(sim).unwrap_or_else(|e| panic!("{e}"));
    Checkpoint::capture(sim, fp, OutputState::default())
        .encode()
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Encode after 700 steps (CIEs damaged and failing), decode into a freshly built
/// simulation, advance both 300 steps: positions, velocities, CIE damage and every
/// energy agree bit for bit (tolerance zero: the restored state is the same bits and the
/// same operations follow).
#[test]
fn encoded_state_restores_bit_for_bit() {
    let s = scene(&config_text(2400, 0.5));
    let mut a = simulation(&s);
    a.advance(700);
    let bytes = encoded(&a);
    let ck = Checkpoint::decode(&bytes, Path::new("mem.bin")).unwrap_or_else(|e| panic!("{e}"));
    let mut b = simulation(&s);
    ck.ensure_matches(&Fingerprint::of(&b).unwrap(), Path::new("mem.bin"))
        .unwrap_or_else(|e| panic!("{e}"));
    ck.state.restore(&mut b).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(b.step, 700);
    a.advance(300);
    b.advance(300);
    let failed = a.ws.cie_slots.iter().filter(|c| c.failed()).count();
    assert!(failed > 0, "CIEs must have failed by step 1000");
    assert_eq!(bits(&a.model.x), bits(&b.model.x));
    assert_eq!(bits(&a.model.v), bits(&b.model.v));
    let damage = |s: &Simulation| -> Vec<u64> {
        s.ws.cie_slots
            .iter()
            .flat_map(|c| c.damage.map(f64::to_bits))
            .collect()
    };
    assert_eq!(damage(&a), damage(&b));
    let e = |s: &Simulation| -> Vec<u64> { s.history_row().iter().map(|v| v.to_bits()).collect() };
    assert_eq!(e(&a), e(&b));
}

/// A state whose arrays do not fit the model (as a hand-edited or foreign file with a
/// valid CRC would hold) is refused by `restore` with what does not fit, leaving the
/// simulation as it was, instead of an index out of bounds later: one inverse mass short,
/// a forged surface index, fragment labels of another model. (A helper's forged
/// checkpoints panicked in the node sum and in the fragment properties.)
#[test]
fn states_that_do_not_fit_the_model_are_refused() {
    let s = scene(&config_text(2400, 0.5));
    let mut a = simulation(&s);
    a.advance(50);
    let bytes = encoded(&a);
    let fresh = || {
        Checkpoint::decode(&bytes, Path::new("mem.bin"))
            .unwrap_or_else(|e| panic!("{e}"))
            .state
    };
    // Another model: a small box instead of the sphere.
    let other_text: String = config_text(2400, 0.5)
        .lines()
        .map(|l| {
            if l.starts_with("mesh = ") {
                "generator = { type = \"box\", min = [-1e-4, -1e-4, -1e-4], max = [1e-4, 1e-4, 1e-4], cells = [2, 2, 2] }"
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let other = scene(&other_text);
    let other_sim = simulation(&other);
    assert_ne!(other_sim.model.tets.len(), a.model.tets.len());
    type Edit = Box<dyn Fn(&mut checkpoint::SimState<'static>)>;
    let edits: Vec<(Edit, &str)> = vec![
        (
            Box::new(|st| {
                st.ws.to_mut().inv_mass.pop();
            }),
            "inverse masses",
        ),
        (
            Box::new(|st| {
                st.ws.to_mut().surface_index[0] = 1_000_000;
            }),
            "surface nodes or masses are not the model's",
        ),
        (
            Box::new(move |st| {
                *st.fragments.to_mut() = other_sim.fragments.clone();
            }),
            "fragment labels cover",
        ),
    ];
    for (edit, expect) in edits {
        let mut st = fresh();
        edit(&mut st);
        let mut b = simulation(&s);
        let err = st.restore(&mut b).expect_err(expect).to_string();
        assert!(err.contains(expect), "`{expect}` not in: {err}");
        assert_eq!(b.step, 0, "{expect}: the simulation was changed");
    }
}

/// The fingerprint ignores the thread count and the checkpoint settings, names a changed
/// law parameter with both values, and catches a moved mesh node behind an unchanged
/// config.
#[test]
fn fingerprint_ignores_threads_and_names_what_changed() {
    let base = config_text(2400, 0.5);
    let s0 = scene(&base);
    let fp0 = Fingerprint::of(&simulation(&s0)).unwrap();
    let s1 = scene(
        &base
            .replace("threads = 2", "threads = 1")
            .replace("checkpoint_every = 500", "checkpoint_minutes = 5.0"),
    );
    let fp1 = Fingerprint::of(&simulation(&s1)).unwrap();
    assert!(
        fp0.differences(&fp1).is_empty(),
        "{:?}",
        fp0.differences(&fp1)
    );
    let s2 = scene(&base.replace("n_max = 8e6", "n_max = 9e6"));
    let fp2 = Fingerprint::of(&simulation(&s2)).unwrap();
    assert_eq!(
        fp0.differences(&fp2),
        vec![
            "cohesive.law.initiation.n_max: 8000000.0 in the checkpoint, 9000000.0 now".to_string()
        ]
    );
    let (mut mesh, _) = grain_mesh(&s0).unwrap();
    mesh.points[0][0] += 1e-9;
    let (model, report) = build_model(&s0, &mesh).unwrap();
    let moved = Simulation::new(&s0, model, report).unwrap();
    let d = fp0.differences(&Fingerprint::of(&moved).unwrap());
    assert_eq!(d.len(), 1);
    assert!(d[0].contains("reference positions"), "{d:?}");
}

/// A payload cut short behind a header that matches it (valid length and CRC) fails in
/// the decoder with an error, not a panic; so does every prefix of a good file.
#[test]
fn decoding_damaged_bytes_never_panics() {
    let s = scene(&config_text(2400, 0.5));
    let mut sim = simulation(&s);
    sim.advance(10);
    let fp = Fingerprint::of(&sim).unwrap();
    let good = Checkpoint::capture(&sim, fp, OutputState::default())
        .encode()
        .unwrap();
    let p = Path::new("x.bin");
    for cut in [0, 7, 8, 12, 23, 24, 25, good.len() / 3, good.len() - 1] {
        assert!(Checkpoint::decode(&good[..cut], p).is_err(), "prefix {cut}");
    }
    let payload = &good[24..good.len() / 2];
    let mut forged = good[..12].to_vec();
    forged.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    forged.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    forged.extend_from_slice(payload);
    let e = Checkpoint::decode(&forged, p).expect_err("cut payload must fail");
    assert!(e.to_string().contains("cannot decode the payload"), "{e}");
}

/// Counts checkpoint calls.
struct Count(usize);
impl Observer for Count {
    fn checkpoint(&mut self, _sim: &Simulation) -> fdem_core::Result<()> {
        self.0 += 1;
        Ok(())
    }
}

/// Step-count checkpoints come exactly every `checkpoint_every` steps (not at the final
/// step); timed ones as soon as the wall time has passed: with 1e-9 minutes (60 ns,
/// shorter than any step) at every step but the last.
#[test]
fn checkpoints_come_every_n_steps_or_minutes() {
    let base = config_text(250, 0.5).replace("snapshot_every = 500\n", "");
    let s = scene(&base.replace("checkpoint_every = 500", "checkpoint_every = 100"));
    let mut c = Count(0);
    simulation(&s).run(&mut c).unwrap();
    assert_eq!(c.0, 2, "steps 100 and 200 of 250");
    let s = scene(&base.replace("checkpoint_every = 500", "checkpoint_minutes = 1e-9"));
    let mut c = Count(0);
    simulation(&s).run(&mut c).unwrap();
    assert_eq!(c.0, 249, "after every step but the last of 250");
}

/// The checkpoint settings are validated with the file, the line, the field and the value.
#[test]
fn bad_checkpoint_settings_are_rejected() {
    let registry = Arc::new(fdem_plugins::builtin_registry());
    for (from, to, expect) in [
        (
            "checkpoint_every = 500",
            "checkpoint_every = 0",
            "output.checkpoint_every = 0",
        ),
        (
            "checkpoint_every = 500",
            "checkpoint_minutes = -1.0",
            "output.checkpoint_minutes = -1",
        ),
    ] {
        let text = config_text(100, 0.5).replace(from, to);
        let line = 1 + text.lines().position(|l| l == to).expect("line");
        let e = load_str(&text, Path::new("bad.toml"), &registry)
            .map(|_| ())
            .expect_err("must be rejected");
        let msg = e.to_string();
        assert!(msg.contains(expect), "{msg}");
        assert!(msg.starts_with(&format!("bad.toml:{line}:")), "{msg}");
    }
}

/// With `checkpoint_keep_previous`, the one before the latest stays as
/// `checkpoint.prev.bin`, which a restart uses when the latest is missing (a run killed
/// between the rename and the write).
#[test]
fn the_previous_checkpoint_is_kept_and_used_as_fallback() {
    let text = config_text(250, 0.5)
        .replace(
            "checkpoint_every = 500",
            "checkpoint_every = 100\ncheckpoint_keep_previous = true",
        )
        .replace("snapshot_every = 500", "snapshots = false");
    let s = scene(&text);
    let dir = tempfile::tempdir().expect("temp dir");
    let mut writer = fdem_core::output::RunWriter::create(dir.path(), &s).unwrap();
    simulation(&s).run(&mut writer).unwrap();
    let step = |name: &str| {
        Checkpoint::read(&dir.path().join(name))
            .unwrap_or_else(|e| panic!("{e}"))
            .state
            .step
    };
    assert_eq!(step(checkpoint::FILE_NAME), 200);
    assert_eq!(step(checkpoint::PREVIOUS_FILE_NAME), 100);
    let latest = checkpoint::latest_in(dir.path()).unwrap();
    assert_eq!(latest, dir.path().join(checkpoint::FILE_NAME));
    std::fs::remove_file(&latest).unwrap();
    let fallback = checkpoint::latest_in(dir.path()).unwrap();
    assert_eq!(fallback, dir.path().join(checkpoint::PREVIOUS_FILE_NAME));
    // A fresh run in the same directory drops both: they belong to the earlier run.
    fdem_core::output::RunWriter::create(dir.path(), &s).unwrap();
    assert!(checkpoint::latest_in(dir.path()).is_err());
}

/// The run starts on the longer step before fragment contact can act and switches when
/// it can (`Simulation::dt_before_contact`, `Workspace::dt_switch`). A checkpoint taken
/// halfway to the switch, and one taken at the very moment the switch is pending (after
/// the force evaluation that found it, before the integration that makes it), restore
/// bit for bit: the restored runs switch at the same step and agree with the
/// uninterrupted one 300 steps later in positions, velocities and the history row
/// (tolerance zero). A run restored after the switch keeps the history-row spacing of
/// the run it continues, which is set by the step the run started on.
#[test]
fn restores_across_the_time_step_switch() {
    let s = scene(&config_text(2400, 0.5));
    let mut a = simulation(&s);
    assert!(a.dt_before_contact.is_some(), "the scene has two steps");
    let mut n = 0;
    while !a.ws.dt_switch.pending {
        a.step();
        n += 1;
        assert!(n < 2400, "no switch");
    }
    let restored = |from: &Simulation| {
        let mut b = simulation(&s);
        ck_restore(from, &mut b);
        b
    };
    let row =
        |s: &Simulation| -> Vec<u64> { s.history_row().iter().map(|v| v.to_bits()).collect() };
    // Halfway: restored onto the longer step, it switches where the first run does.
    let mut half = simulation(&s);
    half.advance(n / 2);
    let mut half_b = restored(&half);
    assert_eq!(half_b.dt.to_bits(), half.dt.to_bits());
    half.advance(n - n / 2 + 300);
    half_b.advance(n - n / 2 + 300);
    // At the pending switch.
    let mut b = restored(&a);
    assert!(b.ws.dt_switch.pending);
    a.advance(300);
    b.advance(300);
    // Without `history_every` the rows fall every thousandth of the estimated steps, at
    // the step the run started on: a run restored after the switch keeps that spacing.
    let mut no_every = scene(&config_text(2400, 0.5));
    no_every.output.history_every = None;
    // An end by travel, so that the estimated steps depend on the step.
    no_every.solver.end.steps = None;
    no_every.solver.end.travel = Some(20e-6);
    let fresh = simulation(&no_every);
    let mut c = simulation(&no_every);
    ck_restore(&a, &mut c);
    assert_eq!(c.ws.dt_switch.at_step, Some(n));
    assert_eq!(c.dt.to_bits(), c.dt_report.used.to_bits());
    assert!(fresh.dt > c.dt, "the fresh run starts on the longer step");
    assert_eq!(c.output_interval(), fresh.output_interval());
    for (x, y) in [(&a, &b), (&half, &half_b), (&a, &half)] {
        assert_eq!(x.ws.dt_switch.at_step, Some(n));
        assert_eq!(y.ws.dt_switch.at_step, Some(n));
        assert_eq!(bits(&x.model.x), bits(&y.model.x));
        assert_eq!(bits(&x.model.v), bits(&y.model.v));
        assert_eq!(row(x), row(y));
    }
}

/// Encode `from`'s state and restore it into `into` (built from a scene with the same
/// fingerprint).
fn ck_restore(from: &Simulation, into: &mut Simulation) {
    let fp = Fingerprint::of(from).unwrap_or_else(|e| panic!("{e}"));
    let bytes = Checkpoint::capture(from, fp, OutputState::default())
        .encode()
        .unwrap_or_else(|e| panic!("{e}"));
    let ck = Checkpoint::decode(&bytes, Path::new("mem.bin")).unwrap_or_else(|e| panic!("{e}"));
    ck.state.restore(into).unwrap_or_else(|e| panic!("{e}"));
}

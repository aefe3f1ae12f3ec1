//! Run-time plugins end to end: the example plugin is built as a shared library, found
//! through FDEM_PLUGIN_PATH and used by configs through the `fdem` command.

mod common;

use common::{cube_platens_with_default_nested_laws, plugin_dir};
use std::path::Path;
use std::process::Command;

fn fdem(args: &[&str], plugin_path: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fdem"))
        .args(args)
        .env("FDEM_PLUGIN_PATH", plugin_path)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run fdem")
}

/// The shipped plugin config runs to its end and writes its summary.
#[test]
fn shipped_plugin_config_runs() {
    let dir = plugin_dir();
    let out = tempfile::tempdir().unwrap();
    let o = fdem(
        &[
            "run",
            "configs/plugin_weibull.toml",
            "--out",
            out.path().to_str().unwrap(),
            "-q",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["stop_reason"], "travel");
    let o = fdem(
        &["plugins", "--config", "configs/plugin_weibull.toml"],
        &dir,
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("example/weibull_strength"), "{text}");
    assert!(text.contains("example/bilinear"), "{text}");
}

/// The same scene with the built-in bilinear law and with the plugin's re-implementation:
/// the forces and motions are identical bit for bit (same arithmetic in the same order),
/// the CIE energies to rounding (the two bookkeepings of intact points, see below).
#[test]
fn plugin_bilinear_matches_the_built_in_on_a_scene() {
    let dir = plugin_dir();
    // The plugin law nests its own criterion and rule: use their defaults in both runs.
    let base = cube_platens_with_default_nested_laws();
    let tmp = tempfile::tempdir().unwrap();
    let mut histories = Vec::new();
    for (name, law) in [("builtin", "bilinear"), ("plugin", "example/bilinear")] {
        let mut text = base.replace("type = \"bilinear\"", &format!("type = \"{law}\""));
        if law.contains('/') {
            text = format!("plugins = [\"libfdem_plugin_example.so\"]\n{text}");
        }
        let cfg = tmp.path().join(format!("{name}.toml"));
        std::fs::write(&cfg, text).unwrap();
        let out = tmp.path().join(name);
        let o = fdem(
            &[
                "run",
                cfg.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "-q",
            ],
            &dir,
        );
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        histories.push(std::fs::read_to_string(out.join("history.csv")).unwrap());
    }
    assert!(histories[0].lines().count() > 10);
    // Damage must have happened, or the comparison would not exercise the softening law.
    let last = histories[0].lines().last().unwrap();
    let damaged: f64 = last.split(',').nth(14).unwrap().parse().unwrap();
    assert!(damaged > 0.0, "no CIE damaged: {last}");
    // The plugin law has no intact branch, so its run keeps the full per-step bookkeeping
    // (trapezoidal work, slot history) of every point; the built-in law's intact CIEs are
    // evaluated without history (`solver::cohesive`). The forces are the same arithmetic
    // (raw bits: tests/intact_branch.rs), so every kinematic and force column prints the
    // same. The CIE energies differ in rounding only: for an intact point the trapezoidal
    // sum telescopes to 1/2 delta K delta in exact arithmetic, and the built-in run books
    // that closed form (measured: 1.9e-13 E_W at most, in the balance error). The file
    // prints 10 significant digits, so a value may also flip its last digit: the bound is
    // 1e-10 E_W or two units of the 10th digit, whichever is larger, six orders below the
    // 1e-4 E_W balance errors that mean anything physically; leaving out the intact CIEs'
    // energy would miss by about E_E itself.
    let columns: Vec<&str> = histories[0].lines().next().unwrap().split(',').collect();
    let rounding_only = ["E_E [J]", "E_D [J]", "E_stored [J]", "balance_error [J]"];
    let e_w = columns.iter().position(|c| *c == "E_W [J]").unwrap();
    assert_eq!(histories[0].lines().count(), histories[1].lines().count());
    for (row, (a, b)) in histories[0]
        .lines()
        .zip(histories[1].lines())
        .enumerate()
        .skip(1)
    {
        let (a, b): (Vec<&str>, Vec<&str>) = (a.split(',').collect(), b.split(',').collect());
        let scale = a[e_w].parse::<f64>().unwrap().abs().max(1e-30);
        for (c, name) in columns.iter().enumerate() {
            if rounding_only.contains(name) {
                let (x, y): (f64, f64) = (a[c].parse().unwrap(), b[c].parse().unwrap());
                assert!(
                    (x - y).abs() <= (1e-10 * scale).max(2e-9 * x.abs().max(y.abs())),
                    "row {row}, {name}: {x:e} against {y:e} (E_W {scale:e})"
                );
            } else {
                assert_eq!(a[c], b[c], "row {row}, {name}");
            }
        }
    }
}

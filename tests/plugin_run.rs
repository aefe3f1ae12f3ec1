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
/// both declare the intact branch (the plugin through the interface), so the solver
/// evaluates their intact CIEs the same way and calls the laws for the same points with
/// the same arithmetic: every column of the history prints the same.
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
    // Zero tolerance: the plugin law is the built-in's arithmetic, operation for
    // operation (examples/plugin-example/tests/plugin_exact.rs), and with the intact
    // branch on both sides the bookkeeping is the same too (before interface v2 the plugin
    // law took the full per-step bookkeeping, and its CIE energies differed in rounding).
    assert_eq!(histories[0].lines().count(), histories[1].lines().count());
    for (row, (a, b)) in histories[0].lines().zip(histories[1].lines()).enumerate() {
        assert_eq!(a, b, "row {row}");
    }
}

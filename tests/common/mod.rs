//! Helpers shared by the integration tests.
#![allow(dead_code)]

use fdem_core::laws::Registry;
use fdem_core::mesh::TetMesh;
use fdem_core::model::build_model;
use fdem_core::scene::{load_str, Scene};
use fdem_core::solver::Simulation;
use std::path::Path;
use std::sync::Arc;

/// The built-in registry.
pub fn registry() -> Arc<Registry> {
    Arc::new(fdem_plugins::builtin_registry())
}

/// Parse a scene from TOML text (named `test.toml` in errors).
pub fn scene(text: &str) -> Scene {
    load_str(text, Path::new("test.toml"), &registry()).unwrap_or_else(|e| panic!("{e}"))
}

/// Build a simulation of `scene` on `mesh`.
pub fn simulation<'a>(scene: &'a Scene, mesh: &TetMesh) -> Simulation<'a> {
    let (model, report) = build_model(scene, mesh).unwrap_or_else(|e| panic!("{e}"));
    Simulation::new(scene, model, report).unwrap_or_else(|e| panic!("{e}"))
}

/// Two tets mirrored about z = 0 sharing an equilateral face (0, 1, 2) of edge `a` [m],
/// apexes at height `a` above and below its centroid (3-fold symmetric about z).
pub fn two_tets(a: f64) -> TetMesh {
    let c = [0.5 * a, a * 3f64.sqrt() / 6.0];
    TetMesh {
        points: vec![
            [0.0, 0.0, 0.0],
            [a, 0.0, 0.0],
            [0.5 * a, 0.5 * a * 3f64.sqrt(), 0.0],
            [c[0], c[1], a],
            [c[0], c[1], -a],
        ],
        tets: vec![[0, 1, 2, 3], [0, 2, 1, 4]],
        ..Default::default()
    }
}

/// The shipped `configs/cube_platens.toml` with its cohesive law's nested `initiation`
/// and `mixed_mode` lines removed, so that the law's defaults apply (as they do for a
/// law built in code with `..Default::default()` and for the plugin copy of the law).
pub fn cube_platens_with_default_nested_laws() -> String {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/cube_platens.toml"),
    )
    .unwrap();
    text.lines()
        .filter(|l| !l.starts_with("initiation =") && !l.starts_with("mixed_mode ="))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Reference material block.
pub const QUARTZ: &str = r#"
[material]
density = 2650.0
[material.solid]
type = "linear_elastic"
youngs_modulus = 94.4e9
poisson_ratio = 0.118
"#;

/// A box split at z = 0 into element sets "bottom" (tag 1) and "top" (tag 2).
pub fn split_box(lo: [f64; 3], hi: [f64; 3], cells: [usize; 3]) -> TetMesh {
    let mut m = fdem_core::mesh::structured::box_mesh(lo, hi, cells);
    let mut top = Vec::new();
    let mut bottom = Vec::new();
    for t in 0..m.tets.len() {
        let zc: f64 = m.tets[t].iter().map(|&v| m.points[v][2]).sum::<f64>() / 4.0;
        if zc > 0.0 {
            top.push(t);
            m.tet_tags.push(2);
        } else {
            bottom.push(t);
            m.tet_tags.push(1);
        }
    }
    m.element_sets.insert("top".into(), top);
    m.element_sets.insert("bottom".into(), bottom);
    m
}

/// Build the example plugin with the cargo (and target directory) running this test and
/// return the folder holding the library.
pub fn plugin_dir() -> std::path::PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = std::process::Command::new(cargo);
    cmd.current_dir(env!("CARGO_MANIFEST_DIR")).args([
        "build",
        "--message-format=json-render-diagnostics",
        "-p",
        "fdem-plugin-example",
    ]);
    if !cfg!(debug_assertions) {
        cmd.arg("--release");
    }
    let out = cmd
        .stderr(std::process::Stdio::inherit())
        .output()
        .expect("run cargo");
    assert!(out.status.success(), "building the example plugin failed");
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let Ok(msg) = serde_json::from_str::<serde_json::Value>(line) else {
            continue;
        };
        if msg["reason"] == "compiler-artifact" && msg["target"]["name"] == "fdem_plugin_example" {
            for f in msg["filenames"].as_array().into_iter().flatten() {
                let f = std::path::PathBuf::from(f.as_str().unwrap_or_default());
                if f.to_string_lossy().ends_with(std::env::consts::DLL_SUFFIX) {
                    return f.parent().unwrap().to_path_buf();
                }
            }
        }
    }
    panic!("cargo reported no library for fdem-plugin-example");
}

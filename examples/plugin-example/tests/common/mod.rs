//! Shared by the tests and the benchmark: build the plugin libraries with the same cargo
//! (and target directory) that runs us, and load them into a registry with the built-ins.
#![allow(dead_code)]

use fdem_core::laws::dynamic::{load_plugin, PluginInfo};
use fdem_core::laws::Registry;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::OnceLock;

/// The three cdylibs of this crate's tests.
pub struct Libs {
    /// The example plugin.
    pub example: PathBuf,
    /// A plugin reporting a future interface version.
    pub bad_abi: PathBuf,
    /// A shared library without the entry point.
    pub no_entry: PathBuf,
}

/// Build (once per test binary) and locate the libraries. `cargo build` is asked for its
/// artifact list in JSON, so the paths are right whatever CARGO_TARGET_DIR is; it inherits
/// our environment (hence the same target directory and flags) and, in an optimised test
/// or bench build, builds the release profile.
pub fn libs() -> &'static Libs {
    static LIBS: OnceLock<Libs> = OnceLock::new();
    LIBS.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let packages = [
            ("fdem-plugin-example", "fdem_plugin_example"),
            ("fdem-plugin-bad-abi", "fdem_plugin_bad_abi"),
            ("fdem-plugin-no-entry", "fdem_plugin_no_entry"),
        ];
        let mut cmd = Command::new(cargo);
        cmd.current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["build", "--message-format=json-render-diagnostics"]);
        for (p, _) in packages {
            cmd.args(["-p", p]);
        }
        if !cfg!(debug_assertions) {
            cmd.arg("--release");
        }
        let out = cmd
            .stderr(Stdio::inherit())
            .output()
            .expect("cannot run cargo to build the plugin libraries");
        assert!(out.status.success(), "cargo build of the plugins failed");
        let mut found: Vec<Option<PathBuf>> = vec![None; packages.len()];
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            let Ok(msg) = serde_json::from_str::<serde_json::Value>(line) else {
                continue;
            };
            if msg["reason"] != "compiler-artifact" {
                continue;
            }
            let target = msg["target"]["name"].as_str().unwrap_or_default();
            let Some(i) = packages.iter().position(|(_, t)| *t == target) else {
                continue;
            };
            for f in msg["filenames"].as_array().into_iter().flatten() {
                let f = f.as_str().unwrap_or_default();
                if f.ends_with(std::env::consts::DLL_SUFFIX) {
                    found[i] = Some(PathBuf::from(f));
                }
            }
        }
        let mut it = found
            .into_iter()
            .zip(packages)
            .map(|(f, (p, _))| f.unwrap_or_else(|| panic!("cargo reported no library for {p}")));
        Libs {
            example: it.next().unwrap(),
            bad_abi: it.next().unwrap(),
            no_entry: it.next().unwrap(),
        }
    })
}

/// The built-in laws plus the example plugin.
pub fn registry() -> (Registry, PluginInfo) {
    let mut reg = fdem_plugins::builtin_registry();
    let info = load_plugin(&libs().example, &mut reg).expect("the example plugin loads");
    (reg, info)
}

/// Build a law of seam `T` from an inline table, with `reg` as the current registry
/// (nested law tables such as a bilinear law's `initiation` resolve through it).
pub fn build<T: ?Sized + fdem_core::laws::Registered>(
    reg: &std::sync::Arc<Registry>,
    text: &str,
) -> Result<Box<T>, String> {
    reg.with_current(|| reg.build::<T>(table(text)))
}

/// Parse a TOML inline table, e.g. `{ type = "bilinear" }`.
pub fn table(text: &str) -> toml::Value {
    let doc: toml::Table = toml::from_str(&format!("law = {text}")).expect("test TOML");
    doc["law"].clone()
}

//! Every way loading or running a plugin can fail gives an `Error::Plugin` (or a registry
//! error string) naming the library and the law, and the host process survives: the
//! panicking fixtures run inside this test process.

mod common;

use fdem_core::laws::dynamic::{check_plugins, load_plugin, resolve_plugin_in, PluginCohesive};
use fdem_core::laws::{CohesiveLaw, CohesiveResponse, Registry};
use fdem_core::Error;
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn plugin_error(path: &Path) -> (String, String) {
    let mut reg = Registry::new();
    match load_plugin(path, &mut reg) {
        Err(Error::Plugin { library, message }) => (library, message),
        Err(e) => panic!("expected Error::Plugin, got {e}"),
        Ok(_) => panic!("{} must not load", path.display()),
    }
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("plugin_errors");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn missing_file() {
    let p = tmp("libdoes_not_exist.so");
    let (lib, msg) = plugin_error(&p);
    assert_eq!(lib, p.display().to_string());
    assert_eq!(msg, "no such file");
}

#[test]
fn text_file_is_not_a_shared_library() {
    let p = tmp("libtext.so");
    std::fs::write(&p, "this is not a shared library\n").unwrap();
    let (lib, msg) = plugin_error(&p);
    assert_eq!(lib, p.display().to_string());
    assert!(msg.starts_with("not a loadable shared library: "), "{msg}");
}

#[test]
fn library_without_entry_point() {
    let p = &common::libs().no_entry;
    let (lib, msg) = plugin_error(p);
    assert_eq!(lib, p.display().to_string());
    assert!(msg.starts_with("no entry point `fdem_plugin_v1`"), "{msg}");
}

#[test]
fn interface_version_mismatch() {
    let p = &common::libs().bad_abi;
    let (lib, msg) = plugin_error(p);
    assert_eq!(lib, p.display().to_string());
    let v = fdem_plugin_sdk::abi::ABI_VERSION;
    assert!(
        msg.starts_with(&format!(
            "plugin interface version {}, but this fdem speaks version {v}: rebuild",
            v + 1
        )),
        "{msg}"
    );
}

/// Loading the same plugin twice: the second load is refused with the registry's wording
/// and adds nothing (the registry still has one copy of each law).
#[test]
fn duplicate_law_names() {
    let (mut reg, info) = common::registry();
    let before = reg.all_infos().len();
    let p = &common::libs().example;
    let err = load_plugin(p, &mut reg).expect_err("second load");
    let lib = p.display().to_string();
    let first = &info.laws[0];
    assert_eq!(
        err.to_string(),
        format!(
            "plugin {lib}: {} `{}` from {lib} is already defined by {lib}",
            first.kind.label(),
            first.name
        )
    );
    assert_eq!(reg.all_infos().len(), before);
}

fn build_err(text: &str) -> String {
    let reg = Arc::new(common::registry().0);
    common::build::<dyn CohesiveLaw>(&reg, text).expect_err("must be rejected")
}

/// Parameter errors name the law, the library, the field and the value, like built-ins.
#[test]
fn plugin_rejects_its_parameters() {
    let lib = common::libs().example.display().to_string();
    let head =
        format!("cohesive law `example/exp_softening`: plugin {lib} rejected its parameters: ");
    assert_eq!(
        build_err("{ type = \"example/exp_softening\", k = -1.0 }"),
        format!("{head}`k` = -1: must be a finite number > 0")
    );
    // A huge value is written short, not in 309 digits.
    assert_eq!(
        build_err("{ type = \"example/exp_softening\", k = -1e308 }"),
        format!("{head}`k` = -1e308: must be a finite number > 0")
    );
    let m = build_err("{ type = \"example/exp_softening\", kk = 1.0 }");
    assert!(
        m.starts_with(&head) && m.contains("unknown field `kk`"),
        "{m}"
    );
    // A type error names the key and the value too (serde's message names neither).
    let m = build_err("{ type = \"example/exp_softening\", sigma_max = \"strong\" }");
    assert!(
        m.starts_with(&format!(
            "{head}`sigma_max` = \"strong\": invalid type: string \"strong\""
        )),
        "{m}"
    );
    let m = build_err("{ type = \"example/exp_softening\", k = true }");
    assert!(
        m.starts_with(&format!("{head}`k` = true: invalid type: boolean")),
        "{m}"
    );
    // g_c below sigma_max^2 / (2 k) = (25.3e6)^2 / (2 * 9.44e13) = 3.39 J/m^2.
    let m = build_err("{ type = \"example/exp_softening\", g_c = 3.0 }");
    assert!(
        m.starts_with(&format!("{head}`g_c` = 3: must exceed")),
        "{m}"
    );
    // Nested tables of the plugin bilinear law.
    let m = build_err("{ type = \"example/bilinear\", initiation = { type = \"max_nominal_stress\", n_max = 0.0 } }");
    assert!(
        m.ends_with("`initiation.n_max` = 0: must be a finite number > 0"),
        "{m}"
    );
    let m = build_err(
        "{ type = \"example/bilinear\", mixed_mode = { type = \"bk\", eta = 2.0, beta = 1.0 } }",
    );
    assert!(m.contains("unknown field `beta`"), "{m}");
}

/// A law that declares an intact branch with a stiffness that is not finite and positive
/// is refused when it is built, with a message naming the law, the library and the
/// stiffness; with a positive one it builds and reports it.
#[test]
fn bad_intact_stiffness_is_refused() {
    let lib = common::libs().example.display().to_string();
    assert_eq!(
        build_err("{ type = \"example/bad_intact\" }"),
        format!(
            "cohesive law `example/bad_intact`: plugin {lib} declares an intact branch for \
             `example/bad_intact` with stiffness [0e0, 1e13, 1e13] Pa/m (each component \
             must be finite and > 0)"
        )
    );
    let m = build_err("{ type = \"example/bad_intact\", declared = [1e13, nan, 1e13] }");
    assert!(m.contains("with stiffness [1e13, NaN, 1e13] Pa/m"), "{m}");
    let reg = Arc::new(common::registry().0);
    let ok = common::build::<dyn CohesiveLaw>(
        &reg,
        "{ type = \"example/bad_intact\", declared = [2e13, 1e13, 1e13] }",
    )
    .expect("a positive stiffness is accepted");
    assert_eq!(ok.intact_stiffness(), Some([2e13, 1e13, 1e13]));
}

#[test]
fn panic_while_building_is_an_error() {
    let lib = common::libs().example.display().to_string();
    assert_eq!(
        build_err("{ type = \"example/panics\", stage = \"create\" }"),
        format!(
            "cohesive law `example/panics`: plugin {lib} panicked while building it: \
             example/panics was told to panic in create"
        )
    );
}

fn slot_message(info: &fdem_core::laws::dynamic::PluginInfo) -> String {
    match check_plugins(std::slice::from_ref(info)) {
        Err(Error::Plugin { library, message }) => {
            assert_eq!(library, info.path.display().to_string());
            message
        }
        other => panic!("expected a recorded plugin error, got {other:?}"),
    }
}

/// A panic in `update` is caught in the plugin: the outputs are NaN, the error is
/// recorded once, and a second check finds the slot empty again.
#[test]
fn panic_mid_run_is_recorded() {
    let (reg, info) = common::registry();
    let reg = Arc::new(reg);
    let law = common::build::<dyn CohesiveLaw>(&reg, "{ type = \"example/panics\" }").unwrap();
    let mut state = vec![0.0; law.n_state()];
    law.init_state(0, &mut state);
    assert!(check_plugins(std::slice::from_ref(&info)).is_ok());
    let r = law.update(&[1e-7, 0.0, 0.0], &mut state);
    assert!(r.traction.iter().all(|t| t.is_nan()) && r.damage.is_nan());
    assert_eq!(
        slot_message(&info),
        "cohesive law `example/panics` panicked in update: example/panics was told to panic in update"
    );
    assert!(check_plugins(std::slice::from_ref(&info)).is_ok());

    let law = common::build::<dyn CohesiveLaw>(
        &reg,
        "{ type = \"example/panics\", stage = \"init_state\" }",
    )
    .unwrap();
    let mut state = vec![0.0; law.n_state()];
    law.init_state(17, &mut state);
    assert!(state[0].is_nan());
    assert_eq!(
        slot_message(&info),
        "cohesive law `example/panics` panicked in init_state: example/panics was told to \
         panic in init_state (point 17)"
    );
}

/// An error returned mid-run: the first batch is fine, the second fails with the plugin's
/// message; the host keeps running.
#[test]
fn error_mid_run_is_recorded() {
    let (reg, info) = common::registry();
    let reg = Arc::new(reg);
    let law = common::build::<dyn CohesiveLaw>(
        &reg,
        "{ type = \"example/fails_mid_run\", fail_above = 1e-6, k = 2e13 }",
    )
    .unwrap();
    let mut out = vec![CohesiveResponse::default(); 2];
    law.update_batch(&[[5e-7, 0.0, 0.0], [0.0, 1e-7, 0.0]], &mut [], &mut out);
    // Elastic: t = k delta (exact products).
    assert_eq!(out[0].traction, [2e13 * 5e-7, 0.0, 0.0]);
    assert_eq!(out[1].traction, [0.0, 2e13 * 1e-7, 0.0]);
    assert!(!info.errors.is_set());
    law.update_batch(&[[5e-7, 0.0, 0.0], [2e-6, 0.0, 0.0]], &mut [], &mut out);
    assert!(out.iter().all(|r| r.traction[0].is_nan()));
    assert_eq!(
        slot_message(&info),
        "cohesive law `example/fails_mid_run` failed in update: normal separation 2e-6 m \
         exceeds fail_above = 1e-6 m"
    );
}

/// Mismatched batch arrays are refused without calling the plugin (no out-of-bounds
/// access across the boundary).
#[test]
fn mismatched_batch_is_an_error_not_a_crash() {
    let (reg, info) = common::registry();
    let reg = Arc::new(reg);
    let law =
        common::build::<dyn CohesiveLaw>(&reg, "{ type = \"example/exp_softening\" }").unwrap();
    let mut out = vec![CohesiveResponse::default(); 2];
    let mut state = vec![0.0; 3]; // needs 2 points x 2 slots
    law.update_batch(&[[1e-7, 0.0, 0.0]; 2], &mut state, &mut out);
    assert!(out[0].traction[0].is_nan());
    assert!(
        slot_message(&info).contains("batch of 2 separations given 2 outputs and 3 history values")
    );
}

/// typetag cannot build plugin laws; the adapter's own Deserialize says where they come from.
#[test]
fn direct_deserialization_points_to_the_registry() {
    use serde::Deserialize;
    let e = PluginCohesive::deserialize(common::table("{ type = \"example/exp_softening\" }"))
        .expect_err("no direct deserialization");
    assert!(
        e.to_string().contains("resolved through the law registry"),
        "{e}"
    );
}

#[test]
fn search_path_for_bare_names() {
    let base = tmp("search");
    let (a, b, conf) = (base.join("a"), base.join("b"), base.join("conf"));
    for d in [&a, &b, &conf.join("sub")] {
        std::fs::create_dir_all(d).unwrap();
    }
    let file = format!(
        "{}foo{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    std::fs::write(b.join(&file), "x").unwrap();
    std::fs::write(conf.join("sub").join(&file), "x").unwrap();
    let search = vec![a.clone(), b.clone()];
    // Bare names: the platform file name is tried, along the search path in order.
    assert_eq!(
        resolve_plugin_in("foo", &conf, &search).unwrap(),
        b.join(&file)
    );
    assert_eq!(
        resolve_plugin_in(&file, &conf, &search).unwrap(),
        b.join(&file)
    );
    // Paths are relative to the config file's directory.
    let rel = format!("sub/{file}");
    assert_eq!(
        resolve_plugin_in(&rel, &conf, &search).unwrap(),
        conf.join(&rel)
    );
    match resolve_plugin_in("bar", &conf, &search) {
        Err(Error::Plugin { library, message }) => {
            assert_eq!(library, "bar");
            assert!(
                message.starts_with("not found: looked for bar or "),
                "{message}"
            );
            assert!(message.contains(&a.display().to_string()), "{message}");
        }
        other => panic!("{other:?}"),
    }
}

//! Bad input through the real `fdem` binary (issues: foundation, physics core).
//!
//! Every malformed config is written to a temporary folder and given to `fdem check` (some
//! to `fdem run`). Each must exit with code 2 (bad input; 101 would be a panic, 0 an
//! accepted config), print no panic, and name on stderr the config file, the line where
//! the parser knows it, the field and the offending value (or the known names for an
//! unknown law, or the path for a mesh file). All cases run and the failures are reported
//! together, so one run shows every unclear message. `FDEM_SHOW_MESSAGES=1 cargo test
//! --test config_errors -- --nocapture` prints every message.

mod common;

use common::plugin_dir;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A small valid scene: a 0.2 mm box of 8 cells (48 tets) with CIEs on every interior
/// facet between two platens. Every malformed case below is one edit of it.
/// The non-ASCII title checks that locating lines never slices inside a character.
const BASE: &str = r#"title = "malformed-config test base: Quarzkörner, 0.2 mm → ≈ 48 tets"

[grain]
generator = { type = "box", min = [-1e-4, -1e-4, -1e-4], max = [1e-4, 1e-4, 1e-4], cells = [2, 2, 2] }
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
g_nc = 100.0
g_sc = 200.0
initiation = { type = "max_nominal_stress", n_max = 25.3e6, s_max = 12.6e6 }
mixed_mode = { type = "bk", eta = 2.0 }

[contact.law]
type = "penalty_coulomb"
friction = 0.5

[[tools]]
name = "top"
shape = { type = "platen", normal = [0, 0, -1] }
motion = { type = "ramp", velocity = [0, 0, -0.2], ramp_time = 1e-6 }

[[tools]]
name = "bottom"
shape = { type = "platen", normal = [0, 0, 1] }
motion = { type = "ramp", velocity = [0, 0, 0.2], ramp_time = 1e-6 }

[solver]
safety_factor = 0.9
end = { travel = 2e-6 }

[output]
history_every = 20
"#;

/// `text` with the one occurrence of `from` replaced by `to`.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "`{from}` must occur once");
    text.replacen(from, to, 1)
}

/// 1-based line of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("`{needle}` not in the config"))
        + 1
}

/// A mesh in Gmsh 2.2 ASCII: `nodes` (ids 1..), tets as (element id, 1-based nodes).
fn msh22(nodes: &[[f64; 3]], tets: &[(usize, [usize; 4])]) -> String {
    let mut s = String::from("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n");
    s += &format!("{}\n", nodes.len());
    for (i, p) in nodes.iter().enumerate() {
        s += &format!("{} {} {} {}\n", i + 1, p[0], p[1], p[2]);
    }
    s += &format!("$EndNodes\n$Elements\n{}\n", tets.len());
    for (id, t) in tets {
        s += &format!("{id} 4 2 1 1 {} {} {} {}\n", t[0], t[1], t[2], t[3]);
    }
    s + "$EndElements\n"
}

/// A scene on a mesh file, without tools (held by a constraint).
fn mesh_scene(mesh: &str) -> String {
    format!(
        r#"[grain]
mesh = "{mesh}"
units = "m"

[material]
density = 2650.0
[material.solid]
type = "linear_elastic"
youngs_modulus = 94.4e9
poisson_ratio = 0.118

[solver]
end = {{ steps = 10 }}
"#
    )
}

/// The unit right tet (0,0,0), (1,0,0), (0,1,0), (0,0,1) and its neighbours.
const NODES: [[f64; 3]; 6] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [1.0, 1.0, 0.0],
];

struct Case {
    name: &'static str,
    /// `check` or `run`.
    command: &'static str,
    config: String,
    /// Other files written beside the config (name, contents).
    files: Vec<(&'static str, String)>,
    /// Line the message must name (`file:line`), where the parser knows it.
    line: Option<usize>,
    /// Substrings stderr must contain: field, value, known names, paths.
    expect: Vec<String>,
}

fn case(name: &'static str, config: String, line: Option<usize>, expect: &[&str]) -> Case {
    Case {
        name,
        command: "check",
        config,
        files: Vec::new(),
        line,
        expect: expect.iter().map(|s| s.to_string()).collect(),
    }
}

/// An edit of [`BASE`]; the line is that of the first line holding `at` in the result.
fn base_case(name: &'static str, from: &str, to: &str, at: Option<&str>, expect: &[&str]) -> Case {
    let config = edit(BASE, from, to);
    let line = at.map(|a| line_of(&config, a));
    case(name, config, line, expect)
}

fn cases() -> Vec<Case> {
    let mut v = vec![
        // --- Worker threads: a mistyped count is refused, not spawned -------------------
        base_case(
            "too_many_threads",
            "safety_factor = 0.9",
            "safety_factor = 0.9\nthreads = 99999999999",
            Some("threads ="),
            &["solver.threads = 99999999999", "at most 1024 worker threads"],
        ),
        base_case(
            "energy_check_floor_nan",
            "safety_factor = 0.9",
            "safety_factor = 0.9\nenergy_check_floor = nan",
            Some("energy_check_floor"),
            &["solver.energy_check_floor = NaN", "finite number >= 0"],
        ),
        base_case(
            "post_breakage_travel_negative",
            "[output]",
            "[breakage]\npost_breakage_travel = -1e-6\n[output]",
            Some("post_breakage_travel"),
            &["breakage.post_breakage_travel = -1e-6", "finite length >= 0"],
        ),
        // --- Sizes: a mistyped count is refused, not allocated --------------------------
        base_case(
            "box_cells_overflow",
            "cells = [2, 2, 2]",
            "cells = [4611686018427387904, 4, 1]",
            Some("generator ="),
            &["cells = [4611686018427387904, 4, 1]", "over 2^64 cells", "10000000"],
        ),
        base_case(
            "box_cells_too_many",
            "cells = [2, 2, 2]",
            "cells = [1000, 1000, 1000]",
            Some("generator ="),
            &["1000000000 cells", "more than the 10000000 allowed"],
        ),
        // --- Law names -----------------------------------------------------------------
        base_case(
            "unknown_solid_law",
            r#"type = "linear_elastic""#,
            r#"type = "linear_elastik""#,
            Some("linear_elastik"),
            &["unknown solid law `linear_elastik`", "linear_elastic", "st_venant_kirchhoff"],
        ),
        base_case(
            "unknown_initiation",
            r#"type = "max_nominal_stress""#,
            r#"type = "max_stress""#,
            Some("max_stress"),
            &[
                "unknown initiation criterion `max_stress`",
                "max_nominal_stress",
                "quadratic_nominal_stress",
            ],
        ),
        base_case(
            "unknown_plugin_style_contact_law",
            r#"type = "penalty_coulomb""#,
            r#"type = "mylib_hertz_mindlin""#,
            Some("mylib_hertz_mindlin"),
            &["unknown contact law `mylib_hertz_mindlin`", "penalty_coulomb"],
        ),
        base_case(
            "unknown_breakage_criterion",
            "[output]",
            "[[breakage.criteria]]\ntype = \"weibull\"\n\n[output]",
            Some("weibull"),
            &["unknown breakage criterion `weibull`", "stress", "max_elastic_energy"],
        ),
        base_case(
            "law_without_type",
            "type = \"penalty_coulomb\"\n",
            "",
            Some("[contact.law]"),
            &["missing `type`", "contact law", "penalty_coulomb"],
        ),
        // --- Keys and types ------------------------------------------------------------
        base_case(
            "unknown_top_level_section",
            "[output]",
            "[solverr]\nthreads = 1\n\n[output]",
            Some("[solverr]"),
            &["solverr"],
        ),
        base_case(
            "unknown_key_in_section",
            "safety_factor = 0.9",
            "safety_factor = 0.9\nsafty = 1",
            Some("safty"),
            &["safty"],
        ),
        base_case(
            "unknown_key_in_law",
            "youngs_modulus = 94.4e9",
            "young_modulus = 94.4e9",
            Some("young_modulus"),
            &["young_modulus"],
        ),
        base_case(
            "string_for_a_number",
            "density = 2650.0",
            r#"density = "heavy""#,
            Some("density"),
            &["material.density: invalid type: string \"heavy\"", "expected a number"],
        ),
        base_case(
            "string_for_a_law_number",
            "poisson_ratio = 0.118",
            r#"poisson_ratio = "0.118""#,
            Some("poisson_ratio"),
            &["`material.solid.poisson_ratio` = \"0.118\"", "expected a number"],
        ),
        base_case(
            "missing_field",
            "name = \"top\"\nshape = { type = \"platen\", normal = [0, 0, -1] }\n",
            "name = \"top\"\n",
            Some("[[tools]]"),
            &["missing field `shape`"],
        ),
        case(
            "missing_material",
            {
                let start = BASE.find("[material]").unwrap();
                let end = BASE.find("[cohesive]").unwrap();
                format!("{}{}", &BASE[..start], &BASE[end..])
            },
            None,
            &["missing field `material`"],
        ),
        base_case(
            "toml_syntax_error",
            "friction = 0.5",
            "friction = ",
            Some("friction"),
            &["friction"],
        ),
        // --- Physically impossible values ----------------------------------------------
        base_case(
            "youngs_modulus_zero",
            "youngs_modulus = 94.4e9",
            "youngs_modulus = 0.0",
            Some("youngs_modulus"),
            &["`material.solid.youngs_modulus` = 0", "> 0"],
        ),
        base_case(
            "poisson_ratio_half",
            "poisson_ratio = 0.118",
            "poisson_ratio = 0.5",
            Some("poisson_ratio"),
            &["`material.solid.poisson_ratio` = 0.5", "(-1, 0.5)"],
        ),
        base_case(
            "poisson_ratio_below_minus_one",
            "poisson_ratio = 0.118",
            "poisson_ratio = -1.2",
            Some("poisson_ratio"),
            &["`material.solid.poisson_ratio` = -1.2", "(-1, 0.5)"],
        ),
        base_case(
            "density_negative",
            "density = 2650.0",
            "density = -1.0",
            Some("density"),
            &["material.density = -1", "> 0"],
        ),
        base_case(
            "tensile_strength_zero",
            "n_max = 25.3e6",
            "n_max = 0.0",
            Some("n_max"),
            &["initiation criterion `max_nominal_stress`", "`cohesive.law.initiation.n_max` = 0", "> 0"],
        ),
        base_case(
            "fracture_energy_negative",
            "g_nc = 100.0",
            "g_nc = -5.0",
            Some("g_nc"),
            &["cohesive law `bilinear`", "`cohesive.law.g_nc` = -5", "> 0"],
        ),
        base_case(
            "bk_exponent_negative",
            "eta = 2.0",
            "eta = -2.0",
            Some("eta"),
            &["mixed-mode rule `bk`", "`cohesive.law.mixed_mode.eta` = -2", "> 0"],
        ),
        base_case(
            "friction_negative",
            "friction = 0.5",
            "friction = -0.5",
            Some("friction"),
            &["contact law `penalty_coulomb`", "`contact.law.friction` = -0.5", ">= 0"],
        ),
        base_case(
            "safety_factor_above_one",
            "safety_factor = 0.9",
            "safety_factor = 1.5",
            Some("safety_factor"),
            &["solver.safety_factor = 1.5", "(0, 1]"],
        ),
        base_case(
            "safety_factor_zero",
            "safety_factor = 0.9",
            "safety_factor = 0.0",
            Some("safety_factor"),
            &["solver.safety_factor = 0", "(0, 1]"],
        ),
        base_case(
            "time_step_factor_negative",
            "safety_factor = 0.9",
            "safety_factor = 0.9\ntime_step_factor = -2.0",
            Some("time_step_factor"),
            &["solver.time_step_factor = -2", "> 0"],
        ),
        base_case(
            "time_step_factor_with_time_step",
            "safety_factor = 0.9",
            "safety_factor = 0.9\ntime_step_factor = 2.0\ntime_step = 1e-9",
            Some("time_step_factor"),
            &["solver.time_step_factor = 2", "solver.time_step"],
        ),
        // --- Motion, outputs, end --------------------------------------------------------
        base_case(
            "zero_velocity",
            "velocity = [0, 0, -0.2]",
            "velocity = [0, 0, 0]",
            Some("velocity = [0, 0, 0]"),
            &["tool `top`", "velocity", "[0.0, 0.0, 0.0]"],
        ),
        base_case(
            "nan_velocity",
            "velocity = [0, 0, 0.2]",
            "velocity = [0, 0, nan]",
            Some("nan"),
            &["tool `bottom`", "velocity", "NaN"],
        ),
        base_case(
            "negative_ramp_time",
            "velocity = [0, 0, 0.2], ramp_time = 1e-6",
            "velocity = [0, 0, 0.2], ramp_time = -1e-6",
            Some("ramp_time = -1e-6"),
            &["tool `bottom`", "ramp_time = -1e-6"],
        ),
        base_case(
            "velocity_of_two_components",
            "velocity = [0, 0, -0.2]",
            "velocity = [0, -0.2]",
            Some("velocity = [0, -0.2]"),
            &["tools[0].motion", "invalid length 2", "length 3"],
        ),
        base_case(
            "negative_cell_count",
            "cells = [2, 2, 2]",
            "cells = [2, -1, 2]",
            Some("cells"),
            &["grain.generator", "-1", "expected an integer >= 0"],
        ),
        base_case(
            "displacement_times_not_increasing",
            "motion = { type = \"ramp\", velocity = [0, 0, 0.2], ramp_time = 1e-6 }",
            "motion = { type = \"displacement\", times = [0, 0], values = [[0, 0, 0], [0, 0, 1e-6]] }",
            Some("times = [0, 0]"),
            &["tool `bottom`", "times [0.0, 0.0]", "increase strictly"],
        ),
        base_case(
            "history_every_zero",
            "history_every = 20",
            "history_every = 0",
            Some("history_every"),
            &["output.history_every", "= 0"],
        ),
        base_case(
            "no_end_condition",
            "end = { travel = 2e-6 }\n",
            "",
            Some("[solver]"),
            &["solver.end", "travel", "steps"],
        ),
        base_case(
            "empty_box_generator",
            "cells = [2, 2, 2]",
            "cells = [2, 0, 2]",
            Some("cells"),
            &["cells", "[2, 0, 2]"],
        ),
        // --- Geometry and selections (the model builder) ---------------------------------
        base_case(
            "tool_starts_inside_grain",
            "shape = { type = \"platen\", normal = [0, 0, -1] }",
            "shape = { type = \"platen\", point = [0, 0, 0], normal = [0, 0, -1] }",
            Some("point = [0, 0, 0]"),
            &["tool `top`", "starts inside the grain", "gap -1.000e-4 m"],
        ),
        base_case(
            "constraint_selects_no_node",
            "[solver]",
            "[[constraints]]\nname = \"clamp\"\nnodes = { box = { min = [1, 1, 1], max = [2, 2, 2] } }\n\n[solver]",
            Some("nodes = { box"),
            &["constraint 0 `clamp`", "selects no node", "min = [1.0, 1.0, 1.0]"],
        ),
        base_case(
            "constraint_unknown_node_set",
            "[solver]",
            "[[constraints]]\nname = \"base\"\nnodes = { node_set = \"bottom_face\" }\n\n[solver]",
            Some("node_set"),
            &["constraint 0 `base`", "\"bottom_face\"", "not in the mesh"],
        ),
        base_case(
            "cie_region_selects_no_facet",
            "region = \"all\"",
            "region = { box = { min = [1, 1, 1], max = [2, 2, 2] } }",
            Some("region = { box"),
            &["cohesive.region", "selects no interior facet", "min = [1.0, 1.0, 1.0]"],
        ),
        base_case(
            "cie_region_unknown_element_set",
            "region = \"all\"",
            "region = { element_set = \"crack\" }",
            Some("region = {"),
            &["cohesive.region", "\"crack\"", "not in the mesh"],
        ),
        // --- Type errors inside law tables name the whole path of the key and the value --
        // (serde's own message named neither for a boolean or an array, nor the table.)
        base_case(
            "law_string_for_a_number",
            "g_nc = 100.0",
            "g_nc = \"big\"",
            Some("g_nc"),
            &["`cohesive.law.g_nc` = \"big\"", "invalid type: string", "expected a number"],
        ),
        base_case(
            "law_array_for_a_number",
            "youngs_modulus = 94.4e9",
            "youngs_modulus = [94.4e9]",
            Some("youngs_modulus"),
            &["`material.solid.youngs_modulus` = [94400000000.0]", "invalid type: sequence", "expected a number"],
        ),
        base_case(
            "nested_law_boolean_for_a_number",
            "eta = 2.0",
            "eta = true",
            Some("eta = true"),
            &["mixed-mode rule `bk`", "`cohesive.law.mixed_mode.eta` = true", "invalid type: boolean", "expected a number"],
        ),
        base_case(
            "nested_law_string_for_a_number",
            "n_max = 25.3e6",
            "n_max = \"strong\"",
            Some("n_max"),
            &["`cohesive.law.initiation.n_max` = \"strong\"", "expected a number"],
        ),
        base_case(
            "contact_law_boolean_for_a_number",
            "friction = 0.5",
            "friction = false",
            Some("friction"),
            &["contact law `penalty_coulomb`", "`contact.law.friction` = false", "expected a number"],
        ),
        base_case(
            "breakage_criterion_boolean_for_a_number",
            "[output]",
            "[[breakage.criteria]]\ntype = \"stress\"\nmin_force = true\n\n[output]",
            Some("min_force"),
            &["breakage criterion `stress`", "`breakage.criteria[0].min_force` = true", "expected a number"],
        ),
        // --- The second [[breakage.criteria]] is reported at its own lines ---------------
        // (every error of the list was reported in the first entry).
        base_case(
            "second_breakage_criterion_out_of_range",
            "[output]",
            "[[breakage.criteria]]\ntype = \"stress\"\nresidual_fraction = 0.5\n\n[[breakage.criteria]]\ntype = \"stress\"\nresidual_fraction = 2.0\n\n[output]",
            Some("residual_fraction = 2.0"),
            &["`breakage.criteria[1].residual_fraction` = 2", "(0, 1)"],
        ),
        base_case(
            "second_breakage_criterion_wrong_type",
            "[output]",
            "[[breakage.criteria]]\ntype = \"stress\"\nmin_force = 1e-3\n\n[[breakage.criteria]]\ntype = \"max_elastic_energy\"\nmin_energy = \"x\"\n\n[output]",
            Some("min_energy"),
            &["breakage criterion `max_elastic_energy`", "`breakage.criteria[1].min_energy` = \"x\"", "expected a number"],
        ),
        base_case(
            "second_breakage_criterion_unknown",
            "[output]",
            "[[breakage.criteria]]\ntype = \"stress\"\n\n[[breakage.criteria]]\ntype = \"weibull\"\n\n[output]",
            Some("weibull"),
            &["unknown breakage criterion `weibull`", "max_elastic_energy"],
        ),
        // The inline form `criteria = [{ .. }, { .. }]`, entries on lines of their own: an
        // error in entry 1 is at entry 1's line (it was at entry 0's, the first line with
        // the same key, or the list's first line).
        base_case(
            "inline_second_breakage_criterion_out_of_range",
            "[output]",
            "[breakage]\ncriteria = [\n  { type = \"stress\", residual_fraction = 0.5 },\n  { type = \"stress\", residual_fraction = 2.0 },\n]\n\n[output]",
            Some("residual_fraction = 2.0"),
            &["`breakage.criteria[1].residual_fraction` = 2", "(0, 1)"],
        ),
        base_case(
            "inline_second_breakage_criterion_without_type",
            "[output]",
            "[breakage]\ncriteria = [{ type = \"stress\" },\n  # the second one\n  { residual_fraction = 0.5 }]\n\n[output]",
            Some("{ residual_fraction = 0.5 }"),
            &["missing `type`", "breakage criterion"],
        ),
        // --- Huge and tiny values are written short, not in hundreds of digits -----------
        base_case(
            "law_value_1e308",
            "poisson_ratio = 0.118",
            "poisson_ratio = 1e308",
            Some("poisson_ratio"),
            &["`material.solid.poisson_ratio` = 1e308:", "(-1, 0.5)"],
        ),
        base_case(
            "end_travel_minus_1e308",
            "end = { travel = 2e-6 }",
            "end = { travel = -1e308 }",
            Some("travel = -1e308"),
            &["solver.end.travel = -1e308 must"],
        ),
        base_case(
            "density_minus_1e308",
            "density = 2650.0",
            "density = -1e308",
            Some("density"),
            &["material.density = -1e308:"],
        ),
        base_case(
            "cie_region_radius_1e-300",
            "region = \"all\"",
            "region = { sphere = { centre = [0, 0, 0], radius = 1e-300 } }",
            Some("region = {"),
            &["cohesive.region = { sphere = { centre = [0.0, 0.0, 0.0], radius = 1e-300 } }", "selects no interior facet"],
        ),
        // --- The model refuses a value: the file, the line and the fields ---------------
        base_case(
            "box_cells_of_zero_volume",
            "min = [-1e-4, -1e-4, -1e-4], max = [1e-4, 1e-4, 1e-4]",
            "min = [0, 0, 0], max = [1e-200, 1e-200, 1e-200]",
            Some("generator ="),
            &["grain.generator box", "max = [1e-200, 1e-200, 1e-200]", "cells of volume 0 m^3"],
        ),
        base_case(
            "density_too_small_for_a_stable_step",
            "density = 2650.0",
            "density = 1e-300",
            Some("[material]"),
            &["the stable time step is inf s", "material.density = 1e-300"],
        ),
    ];

    // --- Mesh files ---------------------------------------------------------------------
    let c = mesh_scene("no_such_grain.msh");
    v.push(case(
        "missing_mesh_file",
        c.clone(),
        Some(line_of(&c, "mesh =")),
        &["grain.mesh", "no_such_grain.msh", "cannot read"],
    ));
    let c = mesh_scene("garbage.msh");
    let mut g = case(
        "garbage_mesh_file",
        c.clone(),
        Some(line_of(&c, "mesh =")),
        &["garbage.msh", "(line 1)", "$MeshFormat"],
    );
    g.files
        .push(("garbage.msh", "this is not a mesh\n\u{1}\u{2}\n".into()));
    v.push(g);
    // An SH coefficient file (`grain.generator.path`) that cannot be read is bad input,
    // like a mesh file (exit code 2 at the path's line; it was 4 before session 15).
    let sh_scene = |path: &str| {
        edit(
            BASE,
            "generator = { type = \"box\", min = [-1e-4, -1e-4, -1e-4], max = [1e-4, 1e-4, 1e-4], cells = [2, 2, 2] }",
            &format!("generator = {{ type = \"sh_file\", path = \"{path}\", mesh = {{ h = 5e-5 }} }}"),
        )
    };
    let c = sh_scene("no_such_grain.sh");
    v.push(case(
        "missing_sh_file",
        c.clone(),
        Some(line_of(&c, "generator =")),
        &["grain.generator.path", "cannot read", "no_such_grain.sh"],
    ));
    let c = sh_scene("garbage.sh");
    let mut g = case(
        "garbage_sh_file",
        c.clone(),
        Some(line_of(&c, "generator =")),
        &[
            "garbage.sh",
            "(line 1)",
            "n m re im",
            "grain.generator.path of",
        ],
    );
    g.files
        .push(("garbage.sh", "this is not an SH file\n".into()));
    v.push(g);
    // grain.refinement: only for a mesh file, and its values checked against the mesh.
    let c = edit(
        BASE,
        "units = \"m\"\n",
        "units = \"m\"\nrefinement = [{ point = [0, 0, 1e-4], size = 3e-5, radius = 5e-5 }]\n",
    );
    v.push(case(
        "refinement_without_a_mesh_file",
        c.clone(),
        Some(line_of(&c, "refinement =")),
        &["grain.refinement", "mesh file", "mesh.refinement"],
    ));
    let sphere = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/meshes/sphere_h75um.msh");
    let c = edit(
        &mesh_scene(&sphere.display().to_string()),
        "units = \"m\"\n",
        "units = \"m\"\nrefinement = [{ point = [0, 0, 5e-4], size = 1e-6, radius = 6e-5 }]\n",
    );
    v.push(case(
        "refinement_size_below_a_quarter_of_h",
        c.clone(),
        Some(line_of(&c, "refinement =")),
        &["grain.refinement", "[0].size = 1e-6", "between h/4 and h"],
    ));
    let c = mesh_scene("grain.stl");
    let mut g = case(
        "surface_mesh_as_grain",
        c.clone(),
        Some(line_of(&c, "mesh =")),
        &["grain.stl", "unknown mesh extension `.stl`", "msh"],
    );
    g.files.push(("grain.stl", "solid s\nendsolid s\n".into()));
    v.push(g);
    v.push(case(
        "empty_config",
        String::new(),
        None,
        &["missing field `grain`"],
    ));
    let c = format!("plugins = [\"libfdem_no_such_plugin.so\"]\n{BASE}");
    v.push(case(
        "missing_plugin_library",
        c.clone(),
        Some(1),
        &["libfdem_no_such_plugin.so", "not found"],
    ));
    // Element 7 is inverted (nodes 1 3 2 4), element 9 has zero volume (four nodes in
    // the plane z = 0). The reader re-orients inverted tets with a warning (tested in
    // `inverted_tet_is_reoriented_with_a_warning`) but rejects degenerate ones by id.
    let c = mesh_scene("bad_tets.msh");
    let mut g = case(
        "zero_volume_tet",
        c.clone(),
        Some(line_of(&c, "mesh =")),
        &["bad_tets.msh", "degenerate", "element ids 9"],
    );
    g.files.push((
        "bad_tets.msh",
        msh22(&NODES, &[(7, [1, 3, 2, 4]), (9, [1, 2, 3, 6])]),
    ));
    v.push(g);

    // --- Grain generators and the mesher refuse a value: the file, the line, the field ----
    // (these were "model: `dims[1]` = ...", without file or line).
    for (name, generator, at, expect) in [
        (
            "ellipsoid_negative_dimension",
            "generator = { type = \"ellipsoid\", dimensions = [2e-4, -1e-4, 1e-4], mesh = { h = 5e-5 } }",
            "generator =",
            &["`grain.generator.dimensions[1]` = -0.0001", "finite length > 0"][..],
        ),
        (
            "sphere_zero_diameter",
            "generator = { type = \"sphere\", diameter = 0.0, mesh = { h = 5e-5 } }",
            "generator =",
            &["`grain.generator.diameter` = 0", "finite length > 0"][..],
        ),
        (
            "sphere_too_many_subdivisions",
            "generator = { type = \"sphere\", diameter = 2e-4, surface_subdivisions = 40, mesh = { h = 5e-5 } }",
            "generator =",
            &["`grain.generator.surface_subdivisions` = 40", "at most 8"][..],
        ),
        (
            "mesher_negative_h",
            "generator = { type = \"sphere\", diameter = 2e-4, mesh = { h = -5e-5 } }",
            "generator =",
            &["`grain.generator.mesh.h` = -5e-5", "finite length > 0"][..],
        ),
        (
            "mesher_grading_below_one",
            "generator = { type = \"sphere\", diameter = 2e-4, mesh = { h = 5e-5, grading = 0.5 } }",
            "generator =",
            &["`grain.generator.mesh.grading` = 0.5", ">= 1"][..],
        ),
        (
            "mesher_h_too_small",
            "generator = { type = \"sphere\", diameter = 2e-4, mesh = { h = 1e-12 } }",
            "generator =",
            &["`grain.generator.mesh.h` = 1e-12 m is too small"][..],
        ),
        (
            // Was accepted: a 20-tet icosahedron, 39 % short of the volume.
            "mesher_h_too_large",
            "generator = { type = \"sphere\", diameter = 2e-4, mesh = { h = 1e308 } }",
            "generator =",
            &["`grain.generator.mesh.h` = 1e308 m is too large", "icosahedron of 20 tets", "at most 7.7782e-5 m"][..],
        ),
        (
            "mesher_h_above_the_thickness",
            "generator = { type = \"ellipsoid\", dimensions = [2e-4, 2e-4, 2e-5], mesh = { h = 3e-5 } }",
            "generator =",
            &["`grain.generator.mesh.h` = 3e-5 m is larger than the body's thinnest extent", "2.0000e-5 m", "at most 2.0000e-5 m"][..],
        ),
        (
            "mesher_refinement_size_negative",
            "generator = { type = \"sphere\", diameter = 2e-4, mesh = { h = 5e-5, refinement = [\n  { point = [0, 0, 1e-4], size = 2e-5, radius = 4e-5 },\n  { point = [0, 0, -1e-4], size = -2e-5, radius = 4e-5 },\n] } }",
            "size = -2e-5",
            &["`grain.generator.mesh.refinement[1].size` = -2e-5 m", "between h/4 and h"][..],
        ),
        (
            "synthetic_spectrum_degree",
            "generator = { type = \"synthetic\", seed = 7, spectrum = { degree = 1000 }, mesh = { h = 1e-4 } }",
            "generator =",
            &["`grain.generator.spectrum.degree` = 1000", "2..=40"][..],
        ),
        (
            // Was "synthetic grain (seed 7): volume NaN m^3 is not positive".
            "synthetic_spectrum_beta_too_large",
            "generator = { type = \"synthetic\", seed = 7, spectrum = { beta_roundness = 1e308 }, mesh = { h = 1e-4 } }",
            "generator =",
            &["`grain.generator.spectrum.beta_roundness` = 1e308", "in [0, 100]", "decay exponent of D_n"][..],
        ),
        (
            "synthetic_spectrum_roughness_beta_too_large",
            "generator = { type = \"synthetic\", seed = 7, spectrum = { beta_roughness = 600.0 }, mesh = { h = 1e-4 } }",
            "generator =",
            &["`grain.generator.spectrum.beta_roughness` = 600", "in [0, 100]", "a larger value gives the same grain"][..],
        ),
    ] {
        let c = edit(
            BASE,
            "generator = { type = \"box\", min = [-1e-4, -1e-4, -1e-4], max = [1e-4, 1e-4, 1e-4], cells = [2, 2, 2] }",
            generator,
        );
        v.push(case(name, c.clone(), Some(line_of(&c, at)), expect));
    }

    // Below a `"""` title continued by line-ending backslashes the line is still right
    // (each escaped newline was not counted: the mesher's error came 2 lines early).
    let c = edit(
        &edit(
            BASE,
            "title = \"malformed-config test base: Quarzkörner, 0.2 mm → ≈ 48 tets\"",
            "title = \"\"\"malformed-config test base, \\\n  continued \\\n  twice\"\"\"",
        ),
        "generator = { type = \"box\", min = [-1e-4, -1e-4, -1e-4], max = [1e-4, 1e-4, 1e-4], cells = [2, 2, 2] }",
        "generator = { type = \"sphere\", diameter = 2e-4, mesh = { h = -5e-5 } }",
    );
    v.push(case(
        "line_below_a_continued_multiline_string",
        c.clone(),
        Some(line_of(&c, "generator =")),
        &["`grain.generator.mesh.h` = -5e-5", "finite length > 0"],
    ));

    // --- `fdem run` stops before the first step -----------------------------------------
    let mut r = base_case(
        "run_unknown_law",
        r#"type = "bilinear""#,
        r#"type = "trilinear""#,
        Some("trilinear"),
        &["unknown cohesive law `trilinear`", "bilinear"],
    );
    r.command = "run";
    v.push(r);
    let mut r = base_case(
        "run_tool_inside_grain",
        "shape = { type = \"platen\", normal = [0, 0, 1] }",
        "shape = { type = \"platen\", point = [0, 0, 5e-5], normal = [0, 0, 1] }",
        Some("point = [0, 0, 5e-5]"),
        &[
            "tool `bottom`",
            "starts inside the grain",
            "gap -1.500e-4 m",
        ],
    );
    r.command = "run";
    v.push(r);
    v
}

fn fdem(args: &[&std::ffi::OsStr], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fdem"))
        .args(args)
        .current_dir(cwd)
        .env("RUST_BACKTRACE", "0")
        .output()
        .expect("the fdem binary runs")
}

/// Run one case; returns what is wrong with its outcome, if anything.
fn judge(c: &Case, dir: &Path) -> Option<String> {
    let sub = dir.join(c.name);
    std::fs::create_dir_all(&sub).unwrap();
    let config = sub.join(format!("{}.toml", c.name));
    std::fs::write(&config, &c.config).unwrap();
    for (name, text) in &c.files {
        std::fs::write(sub.join(name), text).unwrap();
    }
    let out_dir = sub.join("run_out");
    let mut args: Vec<&std::ffi::OsStr> = vec![c.command.as_ref(), config.as_os_str()];
    if c.command == "run" {
        args.extend(["--quiet".as_ref(), "--out".as_ref(), out_dir.as_os_str()]);
    }
    let out = fdem(&args, &sub);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if std::env::var_os("FDEM_SHOW_MESSAGES").is_some() {
        println!("{:<36} {}", c.name, stderr.trim());
    }
    let mut wrong = Vec::new();
    if out.status.code() != Some(2) {
        wrong.push(format!("exit code {:?}, expected 2", out.status.code()));
    }
    if stderr.contains("panicked") {
        wrong.push("it panicked".into());
    }
    let file = format!("{}.toml", c.name);
    if !stderr.contains(&file) {
        wrong.push(format!("no config file name `{file}`"));
    }
    let names_a_line = stderr
        .match_indices(&format!("{file}:"))
        .any(|(i, m)| stderr[i + m.len()..].starts_with(|ch: char| ch.is_ascii_digit()));
    if c.line.is_none() && names_a_line {
        wrong.push("names a line where none applies".into());
    }
    if let Some(l) = c.line {
        if !stderr.contains(&format!("{file}:{l}:")) && !stderr.contains(&format!("{file}:{l})")) {
            wrong.push(format!("no line `{file}:{l}`"));
        }
    }
    for e in &c.expect {
        if !stderr.contains(e.as_str()) {
            wrong.push(format!("no `{e}`"));
        }
    }
    // A number is written short (1e308), never spelled out in hundreds of digits.
    let longest_digits = stderr
        .split(|ch: char| !ch.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0);
    if longest_digits > 24 {
        wrong.push(format!("a number of {longest_digits} digits"));
    }
    if stderr.lines().count() > 3 {
        wrong.push(format!(
            "{} lines (keep it to one or two)",
            stderr.lines().count()
        ));
    }
    if c.command == "run" && out_dir.join("history.csv").exists() {
        wrong.push("the run wrote a history: it did not stop before the first step".into());
    }
    if wrong.is_empty() {
        None
    } else {
        Some(format!(
            "case `{}` ({}): {}\n  stderr: {}",
            c.name,
            c.command,
            wrong.join("; "),
            stderr.trim()
        ))
    }
}

/// At least 20 distinct malformed configs, each rejected with exit code 2 and a message
/// naming the file, the line, the field and the value.
#[test]
fn malformed_configs_are_rejected_with_clear_messages() {
    let dir = tempfile::tempdir().unwrap();
    // The base itself is valid: every failure below comes from the one edit.
    let base = dir.path().join("base.toml");
    std::fs::write(&base, BASE).unwrap();
    let out = fdem(&["check".as_ref(), base.as_os_str()], dir.path());
    assert!(
        out.status.success(),
        "the base config must check: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cases = cases();
    assert!(cases.len() >= 20);
    let names: std::collections::BTreeSet<_> = cases.iter().map(|c| c.name).collect();
    assert_eq!(names.len(), cases.len(), "case names are distinct");
    let failures: Vec<String> = cases.iter().filter_map(|c| judge(c, dir.path())).collect();
    assert!(
        failures.is_empty(),
        "{} of {} cases wrong:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// A missing config file is bad input too: exit 2 naming the path.
#[test]
fn missing_config_file_names_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nowhere.toml");
    let out = fdem(&["check".as_ref(), path.as_os_str()], dir.path());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("nowhere.toml") && stderr.contains("cannot read"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");

    // A config that is not UTF-8 text.
    let path = dir.path().join("binary.toml");
    std::fs::write(&path, [0x74u8, 0x69, 0xff, 0xfe, 0x00, 0x3d]).unwrap();
    let out = fdem(&["check".as_ref(), path.as_os_str()], dir.path());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("binary.toml") && stderr.contains("UTF-8"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// An inverted tet is not an error: the reader swaps two of its nodes and warns, naming
/// the element id; the mesh then checks (volume 1/6 + 1/3 = 1/2 m^3, both tets positive).
#[test]
fn inverted_tet_is_reoriented_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    // Element 7 (nodes 1 3 2 4) is the unit right tet with negative orientation; element
    // 8 (2 3 4 5) is positive (volume 1/3) and shares the face 2 3 4 with it.
    std::fs::write(
        dir.path().join("inverted.msh"),
        msh22(&NODES[..5], &[(7, [1, 3, 2, 4]), (8, [2, 3, 4, 5])]),
    )
    .unwrap();
    let config = dir.path().join("inverted.toml");
    std::fs::write(&config, mesh_scene("inverted.msh")).unwrap();
    let out = fdem(&["check".as_ref(), config.as_os_str()], dir.path());
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        stdout.contains("inverted tet(s) re-oriented") && stdout.contains("element ids 7"),
        "{stdout}"
    );
    // 5 nodes, 2 tets; the printed volume 1/2 m^3 to the 4 decimals `check` prints.
    assert!(stdout.contains("2 tets"), "{stdout}");
    assert!(stdout.contains("volume 5.0000e-1 m^3"), "{stdout}");
}

/// Every config shipped in configs/ is accepted by `fdem check` (configs naming run-time
/// plugins find the example plugin through FDEM_PLUGIN_PATH, as their comments say).
#[test]
fn every_shipped_config_checks() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut configs: Vec<PathBuf> = std::fs::read_dir(root.join("configs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    configs.sort();
    assert!(!configs.is_empty());
    let needs_plugins = |c: &Path| {
        std::fs::read_to_string(c)
            .unwrap()
            .lines()
            .any(|l| l.trim_start().starts_with("plugins"))
    };
    let plugins = configs.iter().any(|c| needs_plugins(c)).then(plugin_dir);
    for c in &configs {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_fdem"));
        cmd.arg("check").arg(c).current_dir(&root);
        if let Some(p) = &plugins {
            cmd.env("FDEM_PLUGIN_PATH", p);
        }
        let out = cmd.output().expect("the fdem binary runs");
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && stdout.lines().any(|l| l.trim() == "ok"),
            "{}: exit {:?}\n{stdout}\n{}",
            c.display(),
            out.status.code(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// `fdem plugins` lists every built-in law under its name with every parameter.
#[test]
fn plugins_lists_every_builtin_law_with_its_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let out = fdem(&["plugins".as_ref()], dir.path());
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    let reg = fdem_plugins::builtin_registry();
    let infos = reg.all_infos();
    assert!(infos.len() >= 10, "{} built-in laws", infos.len());
    let lines: Vec<&str> = stdout.lines().collect();
    for info in infos {
        // The law's block: its header line, then indented lines up to the next blank one.
        let header = format!("{}  [built-in]", info.name);
        let start = lines
            .iter()
            .position(|l| *l == header)
            .unwrap_or_else(|| panic!("no `{header}` in:\n{stdout}"));
        let block: Vec<&str> = lines[start + 1..]
            .iter()
            .take_while(|l| !l.trim().is_empty())
            .copied()
            .collect();
        assert!(
            block.iter().any(|l| l.trim() == info.summary),
            "{}: summary missing",
            info.name
        );
        for (param, unit, _, _) in &info.params {
            assert!(
                block.iter().any(|l| {
                    let mut w = l.split_whitespace();
                    w.next() == Some(param.as_str()) && w.next() == Some(unit.as_str())
                }),
                "{}: parameter `{param}` [{unit}] missing from\n{}",
                info.name,
                block.join("\n")
            );
        }
    }
}

/// `fdem args` in `cwd` with its stdout a pipe whose read end is closed before it
/// starts, so its first write to stdout fails whatever the timing.
#[cfg(unix)]
fn fdem_without_reader(args: &[&std::ffi::OsStr], cwd: &Path) -> Output {
    use std::os::fd::{FromRawFd, OwnedFd};
    // (`std::io::pipe` needs Rust 1.87, above the workspace's rust-version.) Close on
    // exec, so that no `fdem` another test spawns meanwhile inherits the read end and
    // keeps the pipe open; elsewhere than Linux that race remains.
    let mut fds = [0; 2];
    // SAFETY: `pipe2`/`pipe` fill both descriptors on success, each owned once below.
    #[cfg(target_os = "linux")]
    let made = unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) };
    #[cfg(not(target_os = "linux"))]
    let made = unsafe { libc::pipe(fds.as_mut_ptr()) };
    assert_eq!(made, 0, "a pipe");
    let (reader, writer) = unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
    drop(reader);
    Command::new(env!("CARGO_BIN_EXE_fdem"))
        .args(args)
        .current_dir(cwd)
        .env("RUST_BACKTRACE", "0")
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .expect("the fdem binary runs")
}

/// A reader that goes away (`fdem plugins | head -1`) ends `fdem` quietly, as it ends
/// other Unix tools: on SIGPIPE, with nothing on stderr, instead of a panic on the
/// failed `println!` (exit 101 and a backtrace).
#[cfg(unix)]
#[test]
fn closed_stdout_ends_quietly_on_sigpipe() {
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir().unwrap();
    let out = fdem_without_reader(&["plugins".as_ref()], dir.path());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.signal(),
        Some(13),
        "status {:?}, stderr:\n{stderr}",
        out.status
    );
    assert!(stderr.is_empty(), "stderr:\n{stderr}");
}

/// `fdem run` with its stdout gone keeps SIGPIPE ignored: it runs to the end, writes
/// its results, drops the summary lines it cannot print and exits 0, without a panic.
#[cfg(unix)]
#[test]
fn run_with_closed_stdout_writes_its_results() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("base.toml");
    std::fs::write(&config, BASE).unwrap();
    let out_dir = dir.path().join("out");
    let out = fdem_without_reader(
        &[
            "run".as_ref(),
            config.as_os_str(),
            "--out".as_ref(),
            out_dir.as_os_str(),
        ],
        dir.path(),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "status {:?}, stderr:\n{stderr}",
        out.status
    );
    assert!(!stderr.contains("panicked"), "stderr:\n{stderr}");
    for f in ["summary.json", "history.csv", "fragments.csv"] {
        assert!(dir.path().join("out").join(f).is_file(), "{f} missing");
    }
}

/// Counts on the command line that would exhaust memory are refused with the flag and
/// the value named, exit 2 (they panicked on a capacity overflow or aborted).
#[test]
fn huge_counts_on_the_command_line_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/meshes/sphere_h150um.msh");
    for (args, expect) in [
        (
            vec![
                "shape".as_ref(),
                "--directions".as_ref(),
                "18446744073709551615".as_ref(),
                mesh.as_os_str(),
            ],
            "--directions = 18446744073709551615: at most 1000000 directions",
        ),
        (
            vec![
                "bench".as_ref(),
                "--threads".as_ref(),
                "1,99999999999".as_ref(),
            ],
            "--threads = 99999999999: at most 1024 worker threads",
        ),
    ] {
        let out = fdem(&args, dir.path());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expect), "{args:?}: {stderr}");
    }
}

/// `fdem bench --paired`: fewer than two rounds is refused with the option and the value
/// named; a short paired run on the coarse sphere advances both thread counts in
/// lockstep to the same bits (`identical yes` on both rows, one state digest) and exits
/// successfully.
#[test]
fn bench_paired_checks_its_rounds_and_agrees_across_threads() {
    let dir = tempfile::tempdir().unwrap();
    let out = fdem(
        &["bench".as_ref(), "--paired".as_ref(), "1".as_ref()],
        dir.path(),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("--paired 1") && stderr.contains("at least 2 rounds"),
        "{stderr}"
    );
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/meshes/sphere_h150um.msh");
    let out = fdem(
        &[
            "bench".as_ref(),
            "--mesh".as_ref(),
            mesh.as_os_str(),
            "--paired".as_ref(),
            "3".as_ref(),
            "--steps".as_ref(),
            "5".as_ref(),
            "--warmup".as_ref(),
            "5".as_ref(),
        ],
        dir.path(),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<Vec<&str>> = stdout
        .lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>())
        .filter(|w| matches!(w.first(), Some(&"1") | Some(&"2")))
        .collect();
    assert_eq!(rows.len(), 2, "{stdout}");
    for r in &rows {
        assert_eq!(r[r.len() - 2], "yes", "{stdout}");
    }
    assert_eq!(rows[0].last(), rows[1].last(), "one digest: {stdout}");
    assert!(stdout.contains("3 rounds of 5 steps"), "{stdout}");
}

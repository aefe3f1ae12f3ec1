//! A study config: a base scene plus variations, expanded into cases.
//!
//! ```toml
//! [study]
//! name = "mesh_sensitivity"          # default: the file name without .toml
//! title = "1 mm sphere, platens, four element sizes"
//! dir = "runs/mesh_sensitivity"      # default: runs/<name> (relative to the working dir)
//!
//! base = "../sphere_crush.toml"      # a scene file (relative to this file) ...
//! # [base] ...                       # ... or the scene inline as a [base] table
//!
//! [[vary]]                           # one axis: one parameter, a list of values
//! path = "grain.generator.mesh.h"
//! values = [1.5e-4, 1.0e-4]
//! labels = ["h150", "h100"]          # optional, one per value
//!
//! [[vary]]                           # one axis: several parameters changed together
//! set = [{ "tools.0.shape.radius" = 1e-4, "tools.1.shape.radius" = 1e-4 },
//!        { "tools.0.shape.radius" = 2e-4, "tools.1.shape.radius" = 2e-4 }]
//!
//! [rotational]                       # optional: every case above, along many directions
//! directions = 30
//! principal_axes = true
//! cap_radius = 0.2e-3
//!
//! [compare]                          # optional, rotational studies: cheaper models
//! elastic_only = true                # an elastic-only twin (no CIEs) of every case
//! hertz = true                       # the closed-form Hertz estimate in the report
//! ```
//!
//! The cases are the product of the `[[vary]]` axes (the first axis varies slowest),
//! each then expanded along the rotational directions. Each parameter is a dotted path into
//! the scene's TOML ([`super::path`]), set in the value tree *before* the scene is
//! deserialized, so every check of a plain scene applies to every case; an error names the
//! study file, the case and the varied paths. With `[compare] elastic_only = true` the
//! elastic-only twin of every rotational case follows all FDEM cases ([`super::compare`]).

use super::compare::{elastic_only_scene, CaseModel, CompareSpec};
use super::path;
use super::rotational::{rotate_mesh, rotational_plan, RotationalCase, RotationalSpec};
use crate::error::{Error, Result};
use crate::laws::Registry;
use crate::mesh::TetMesh;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::{Table, Value};

/// The `[study]` header.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    title: String,
    #[serde(default)]
    dir: Option<PathBuf>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
enum BaseSpec {
    File(PathBuf),
    Inline(Table),
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct VarySpec {
    #[serde(default)]
    path: Option<String>,
    #[serde(default)]
    values: Option<Vec<Value>>,
    #[serde(default)]
    set: Option<Vec<Table>>,
    #[serde(default)]
    labels: Option<Vec<String>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    #[serde(default)]
    study: Header,
    base: BaseSpec,
    #[serde(default)]
    vary: Vec<VarySpec>,
    #[serde(default)]
    rotational: Option<RotationalSpec>,
    #[serde(default)]
    compare: Option<CompareSpec>,
}

/// One value choice of one axis: a label and the parameters it sets.
#[derive(Debug, Clone)]
struct Choice {
    label: String,
    sets: Vec<(String, Value)>,
}

/// One case of a study, ready to write and run.
#[derive(Debug, Clone)]
pub struct Case {
    /// Position in the study (0-based); `--shard i/n` takes the cases with `index % n == i - 1`.
    pub index: usize,
    /// Stable directory name: `<index, 3 digits>-<label slug>`.
    pub id: String,
    /// Human-readable label, e.g. `h=0.00015, spiral-3`.
    pub label: String,
    /// The varied parameters (dotted path, value as TOML text), in axis order.
    pub params: Vec<(String, String)>,
    /// The scene as TOML text, paths absolute; for a rotational case its grain is
    /// `grain.msh` in the case directory (written by [`Case::write_inputs`]).
    pub scene_text: String,
    /// Rotational set-up, if any.
    pub rotational: Option<RotationalCase>,
    /// The unrotated grain mesh of a rotational case (shared by its directions).
    pub grain: Option<Arc<TetMesh>>,
    /// The model the case runs: FDEM, or the elastic-only twin of an FDEM case.
    pub model: CaseModel,
    /// For an elastic-only twin, the id of its FDEM case.
    pub twin_of: Option<String>,
}

/// What `case.json` in a case directory holds: the case as planned, for the report.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CaseInfo {
    /// Study name.
    pub study: String,
    /// Study config fingerprint (see [`Study::fingerprint`]).
    pub fingerprint: String,
    /// Case index.
    pub index: usize,
    /// Case id (directory name).
    pub id: String,
    /// Case label.
    pub label: String,
    /// Varied parameters (path, TOML value text).
    pub params: Vec<(String, String)>,
    /// Rotational set-up, if any.
    pub rotational: Option<RotationalCase>,
    /// The model the case runs (absent in case files written before `[compare]`: FDEM).
    #[serde(default)]
    pub model: CaseModel,
    /// For an elastic-only twin, the id of its FDEM case.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twin_of: Option<String>,
    /// The study's `[compare]` table, if any (so the report knows what to compare).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare: Option<CompareSpec>,
}

/// A study: its cases and where results go.
#[derive(Debug, Clone)]
pub struct Study {
    /// The study config file.
    pub file: PathBuf,
    /// Name (default: the file stem).
    pub name: String,
    /// Free text.
    pub title: String,
    /// Result directory (cases under `<dir>/cases/<id>/`).
    pub dir: PathBuf,
    /// FNV-1a 64 fingerprint of the study text and of the base scene text (hex): a result
    /// directory written by a different config is refused.
    pub fingerprint: String,
    /// The cases, in index order.
    pub cases: Vec<Case>,
    /// The `[compare]` table, if any.
    pub compare: Option<CompareSpec>,
    /// Rotational directions left out because they load the same contact vertices as a
    /// kept one (`rotational.dedupe_contacts`), one message each.
    pub duplicates: Vec<String>,
}

fn config_err(file: &Path, line: Option<usize>, message: String) -> Error {
    Error::Config {
        file: file.to_path_buf(),
        line,
        message,
    }
}

/// 1-based line of the first `key = ...` at the start of a line.
fn line_of_key(text: &str, key: &str) -> Option<usize> {
    text.lines()
        .position(|l| {
            l.trim_start()
                .strip_prefix(key)
                .is_some_and(|r| r.trim_start().starts_with('='))
        })
        .map(|i| i + 1)
}

/// 1-based line of the `n`-th (0-based) table header `header`.
fn line_of_header(text: &str, header: &str, n: usize) -> Option<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.trim() == header)
        .nth(n)
        .map(|(i, _)| i + 1)
}

fn line_of_byte(text: &str, byte: usize) -> usize {
    text.as_bytes()[..byte.min(text.len())]
        .iter()
        .filter(|&&c| c == b'\n')
        .count()
        + 1
}

/// FNV-1a, 64 bit, as 16 hex digits.
pub fn fnv1a_hex(parts: &[&[u8]]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for &b in *p {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        // Separator so that ("ab", "c") and ("a", "bc") differ.
        h ^= 0xff;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Short text of a TOML value for labels (strings unquoted).
fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Table(t) => t
            .get("type")
            .and_then(|v| v.as_str())
            .map(str::to_string)
            .unwrap_or_else(|| v.to_string()),
        other => other.to_string(),
    }
}

/// Directory-safe slug of a label, at most 48 characters.
pub(crate) fn slug(label: &str) -> String {
    let s: String = label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' || c == '_' {
                c
            } else if c == '=' {
                '-'
            } else {
                '_'
            }
        })
        .collect();
    let s = s.trim_matches('_').replace("__", "_");
    s.chars().take(48).collect()
}

impl Study {
    /// Read and expand the study in `file`, resolving law names in `registry` to check
    /// every case scene. Rotational studies mesh their grain(s) here.
    pub fn load(file: &Path, registry: &Arc<Registry>) -> Result<Study> {
        let text = std::fs::read_to_string(file)
            .map_err(|e| config_err(file, None, format!("cannot read the study file: {e}")))?;
        Study::load_str(&text, file, registry)
    }

    /// [`Study::load`] from text; `file` names it in errors and anchors relative paths.
    pub fn load_str(text: &str, file: &Path, registry: &Arc<Registry>) -> Result<Study> {
        let spec: StudyFile = toml::from_str(text).map_err(|e| {
            config_err(
                file,
                e.span().map(|s| line_of_byte(text, s.start)),
                format!("study config: {}", e.message().trim()),
            )
        })?;
        // The study's folder made absolute: the cases run from their own folders, so a
        // path fixed against a relative folder (`fdem study sub/s.toml`) would point
        // from there.
        let here = std::path::absolute(file)
            .map_err(|e| config_err(file, None, format!("cannot resolve its folder: {e}")))?
            .parent()
            .unwrap_or(Path::new("/"))
            .to_path_buf();
        let name = spec.study.name.clone().unwrap_or_else(|| {
            file.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "study".into())
        });
        let (mut base, base_dir, base_text) = match &spec.base {
            BaseSpec::Inline(t) => (t.clone(), here.clone(), String::new()),
            BaseSpec::File(p) => {
                let p = here.join(p);
                let t = std::fs::read_to_string(&p).map_err(|e| {
                    config_err(
                        file,
                        line_of_key(text, "base"),
                        format!("base = {}: cannot read the base scene: {e}", p.display()),
                    )
                })?;
                let table: Table = toml::from_str(&t).map_err(|e| {
                    config_err(
                        &p,
                        e.span().map(|s| line_of_byte(&t, s.start)),
                        format!("base scene of {}: {}", file.display(), e.message().trim()),
                    )
                })?;
                let dir = p.parent().unwrap_or(Path::new("")).to_path_buf();
                (table, dir, t)
            }
        };
        absolutize(&mut base, &base_dir, &[]);
        // The run directory of a case is chosen by the study, not by the base scene.
        if let Some(Value::Table(o)) = base.get_mut("output") {
            o.remove("dir");
        }
        let axes = expand_axes(&spec.vary, file, text)?;
        let dir = spec
            .study
            .dir
            .clone()
            .unwrap_or_else(|| PathBuf::from("runs").join(&name));
        let fingerprint = fnv1a_hex(&[text.as_bytes(), base_text.as_bytes()]);
        let mut cases = Vec::new();
        let mut duplicates = Vec::new();
        for combo in product(&axes) {
            let mut table = base.clone();
            let mut params = Vec::new();
            let mut labels = Vec::new();
            let mut varied = Vec::new();
            for c in &combo {
                labels.push(c.label.clone());
                for (p, v) in &c.sets {
                    path::set(&mut table, p, v.clone()).map_err(|m| {
                        config_err(file, None, format!("case [{}]: {m}", labels.join(", ")))
                    })?;
                    params.push((p.clone(), v.to_string()));
                    varied.push(p.as_str());
                }
            }
            absolutize(&mut table, &here, &varied);
            let label = labels.join(", ");
            match &spec.rotational {
                None => {
                    let index = cases.len();
                    let scene_text = scene_text(&table, file, &label)?;
                    cases.push(Case {
                        index,
                        id: case_id(index, &label),
                        label,
                        params,
                        scene_text,
                        rotational: None,
                        grain: None,
                        model: CaseModel::Fdem,
                        twin_of: None,
                    });
                }
                Some(rot) => {
                    let ctx = |m: String| {
                        config_err(
                            file,
                            line_of_header(text, "[rotational]", 0),
                            format!("case [{label}]: rotational: {m}"),
                        )
                    };
                    let scene_text0 = scene_text(&table, file, &label)?;
                    let scene = crate::scene::load_str(
                        &scene_text0,
                        &file.with_extension("case.toml"),
                        registry,
                    )
                    .map_err(|e| wrap_case(file, &label, &params, e))?;
                    let (mesh, _) = crate::model::grain_mesh(&scene)
                        .map_err(|e| wrap_case(file, &label, &params, e))?;
                    let n_tools = table
                        .get("tools")
                        .and_then(|t| t.as_array())
                        .map(|a| a.len())
                        .unwrap_or(0);
                    if n_tools < 2 {
                        return Err(ctx(format!(
                            "the base scene has {n_tools} [[tools]]; rotational loading needs two (tool 0 becomes the top cap, tool 1 the bottom cap)"
                        )));
                    }
                    let mesh = Arc::new(mesh);
                    let (dirs, dups) =
                        rotational_plan(&mesh, rot).map_err(|e| ctx(e.to_string()))?;
                    for d in dups {
                        let what = if label.is_empty() {
                            String::new()
                        } else {
                            format!("[{label}] ")
                        };
                        duplicates.push(format!(
                            "{what}{}: same contact vertices as {}, left out",
                            d.label, d.same_as
                        ));
                    }
                    for rc in dirs {
                        let index = cases.len();
                        let full = if label.is_empty() {
                            rc.label.clone()
                        } else {
                            format!("{label}, {}", rc.label)
                        };
                        let mut t = table.clone();
                        rotational_scene(&mut t, &rc);
                        let scene_text = scene_text(&t, file, &full)?;
                        cases.push(Case {
                            index,
                            id: case_id(index, &full),
                            label: full,
                            params: params.clone(),
                            scene_text,
                            rotational: Some(rc),
                            grain: Some(mesh.clone()),
                            model: CaseModel::Fdem,
                            twin_of: None,
                        });
                    }
                }
            }
        }
        if cases.is_empty() {
            return Err(config_err(file, None, "the study has no case".into()));
        }
        if let Some(cmp) = &spec.compare {
            let line = line_of_header(text, "[compare]", 0);
            let e = |m: String| config_err(file, line, m);
            cmp.validate().map_err(e)?;
            if spec.rotational.is_none() {
                return Err(e(
                    "compare: the cheaper models predict the cases of a rotational study; add a [rotational] table (or drop [compare])".into(),
                ));
            }
            if cmp.elastic_only {
                let n = cases.len();
                for k in 0..n {
                    let twin = elastic_twin(&cases[k], cases.len(), cmp)
                        .map_err(|m| e(format!("case [{}]: {m}", cases[k].label)))?;
                    cases.push(twin);
                }
            }
        }
        let study = Study {
            file: file.to_path_buf(),
            name,
            title: spec.study.title.clone(),
            dir,
            fingerprint,
            cases,
            compare: spec.compare.clone(),
            duplicates,
        };
        study.check_cases(registry)?;
        Ok(study)
    }

    /// Parse and validate every case scene (no meshing); the first error, naming the
    /// study file, the case and its varied paths.
    pub fn check_cases(&self, registry: &Arc<Registry>) -> Result<()> {
        for c in &self.cases {
            let p = self.dir.join("cases").join(&c.id).join("case.toml");
            crate::scene::load_str(&c.scene_text, &p, registry)
                .map_err(|e| wrap_case(&self.file, &c.label, &c.params, e))?;
        }
        Ok(())
    }

    /// The case directory of `case`.
    pub fn case_dir(&self, case: &Case) -> PathBuf {
        self.dir.join("cases").join(&case.id)
    }
}

impl Case {
    /// Write `case.toml`, `case.json` and, for a rotational case, the rotated grain
    /// `grain.msh` into `dir`; returns the path of `case.toml`.
    pub fn write_inputs(&self, study: &Study, dir: &Path) -> Result<PathBuf> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        if let (Some(rc), Some(mesh)) = (&self.rotational, &self.grain) {
            let m = rotate_mesh(mesh, &rc.rotation, &rc.centre);
            crate::io::write_msh41(&dir.join("grain.msh"), &m)?;
        }
        let info = CaseInfo {
            study: study.name.clone(),
            fingerprint: study.fingerprint.clone(),
            index: self.index,
            id: self.id.clone(),
            label: self.label.clone(),
            params: self.params.clone(),
            rotational: self.rotational.clone(),
            model: self.model,
            twin_of: self.twin_of.clone(),
            compare: study.compare.clone(),
        };
        let json = serde_json::to_string_pretty(&info)
            .map_err(|e| Error::Other(format!("cannot serialize case {}: {e}", self.id)))?;
        crate::io::atomic_write(&dir.join("case.json"), json.as_bytes())?;
        let p = dir.join("case.toml");
        crate::io::atomic_write(&p, self.scene_text.as_bytes())?;
        Ok(p)
    }
}

/// What the label of an elastic-only twin adds to its FDEM case's label.
pub(crate) const ELASTIC_LABEL: &str = ", elastic-only";

/// The elastic-only twin of the FDEM case `c`, as case `index` (see [`super::compare`]).
fn elastic_twin(c: &Case, index: usize, cmp: &CompareSpec) -> std::result::Result<Case, String> {
    let mut t: Table = toml::from_str(&c.scene_text)
        .map_err(|e| format!("cannot read back the case scene: {e}"))?;
    let travel = cmp.travel_for(&t)?;
    elastic_only_scene(&mut t, travel);
    let scene_text =
        toml::to_string(&t).map_err(|e| format!("cannot write the elastic-only scene: {e}"))?;
    let label = format!("{}{ELASTIC_LABEL}", c.label);
    Ok(Case {
        index,
        id: case_id(index, &label),
        label,
        params: c.params.clone(),
        scene_text,
        rotational: c.rotational.clone(),
        grain: c.grain.clone(),
        model: CaseModel::ElasticOnly,
        twin_of: Some(c.id.clone()),
    })
}

/// The id (directory name) of case `index` labelled `label`: `NNN-<label slug>`.
pub(crate) fn case_id(index: usize, label: &str) -> String {
    let s = slug(label);
    if s.is_empty() {
        format!("{index:03}")
    } else {
        format!("{index:03}-{s}")
    }
}

fn wrap_case(file: &Path, label: &str, params: &[(String, String)], e: Error) -> Error {
    let varied: Vec<&str> = params.iter().map(|(p, _)| p.as_str()).collect();
    let what = if varied.is_empty() {
        String::new()
    } else {
        format!(" (varied: {})", varied.join(", "))
    };
    config_err(
        file,
        None,
        format!("case [{label}]{what}: the case scene is invalid: {e}"),
    )
}

fn scene_text(table: &Table, file: &Path, label: &str) -> Result<String> {
    toml::to_string(table).map_err(|e| {
        config_err(
            file,
            None,
            format!("case [{label}]: cannot write the scene: {e}"),
        )
    })
}

/// Point the scene's grain at `grain.msh` beside `case.toml`, make tools 0 and 1 the caps,
/// and set the loading distance.
fn rotational_scene(t: &mut Table, rc: &RotationalCase) {
    let mut grain = Table::new();
    grain.insert("mesh".into(), Value::String("grain.msh".into()));
    grain.insert("units".into(), Value::String("m".into()));
    t.insert("grain".into(), Value::Table(grain));
    if let Some(Value::Array(tools)) = t.get_mut("tools") {
        for (k, tool) in tools.iter_mut().take(2).enumerate() {
            if let Value::Table(tt) = tool {
                let mut shape = Table::new();
                if rc.platens {
                    let n = if k == 0 { -1.0 } else { 1.0 };
                    shape.insert("type".into(), Value::String("platen".into()));
                    shape.insert(
                        "normal".into(),
                        Value::Array([0.0, 0.0, n].iter().map(|&x| Value::Float(x)).collect()),
                    );
                    tt.insert("shape".into(), Value::Table(shape));
                    continue;
                }
                shape.insert("type".into(), Value::String("sphere".into()));
                shape.insert("radius".into(), Value::Float(rc.cap_radius));
                shape.insert(
                    "centre".into(),
                    Value::Array(rc.cap_centres[k].iter().map(|&x| Value::Float(x)).collect()),
                );
                tt.insert("shape".into(), Value::Table(shape));
            }
        }
    }
    if rc.hold_contacts && !rc.platens {
        // The mesh nodes at the two contact vertices, held in x and y (z free): a box of
        // half-width HOLD_BOX around each vertex, far below any element size and far
        // above the round-off of the written mesh coordinates.
        let cons = t
            .entry("constraints".to_string())
            .or_insert_with(|| Value::Array(Vec::new()));
        if let Value::Array(cons) = cons {
            for (name, p) in ["hold_top", "hold_bottom"].iter().zip(&rc.contacts) {
                let corner = |s: f64| {
                    Value::Array(p.iter().map(|&x| Value::Float(x + s * HOLD_BOX)).collect())
                };
                let mut b = Table::new();
                b.insert("min".into(), corner(-1.0));
                b.insert("max".into(), corner(1.0));
                let mut nodes = Table::new();
                nodes.insert("box".into(), Value::Table(b));
                let mut c = Table::new();
                c.insert("name".into(), Value::String((*name).into()));
                c.insert("nodes".into(), Value::Table(nodes));
                c.insert(
                    "components".into(),
                    Value::Array(vec![
                        Value::Boolean(true),
                        Value::Boolean(true),
                        Value::Boolean(false),
                    ]),
                );
                cons.push(Value::Table(c));
            }
        }
    }
    let b = t
        .entry("breakage".to_string())
        .or_insert_with(|| Value::Table(Table::new()));
    if let Value::Table(b) = b {
        b.insert("loading_distance".into(), Value::Float(rc.distance));
    }
}

/// Half-width of the box that picks a contact vertex's nodes \[m\] (1 nm).
const HOLD_BOX: f64 = 1e-9;

/// Make the scene's file paths absolute: `grain.mesh`, `grain.generator.path`,
/// `grain.surface.path`, `grain.ct.path` and path-like `plugins` entries, against `dir`
/// (the study's folder for varied paths, the base scene's for the others; absolute).
/// Already-absolute paths are left alone, so applying this twice is harmless.
fn absolutize(t: &mut Table, dir: &Path, varied: &[&str]) {
    let fix = |v: &mut Value, d: &Path| {
        if let Value::String(s) = v {
            let p = Path::new(s.as_str());
            if p.is_relative() {
                *s = d.join(p).to_string_lossy().into_owned();
            }
        }
    };
    let touched = |k: &str| {
        varied.is_empty()
            || varied
                .iter()
                .any(|v| k == *v || k.starts_with(&format!("{v}.")))
    };
    for k in [
        "grain.mesh",
        "grain.generator.path",
        "grain.surface.path",
        "grain.ct.path",
    ] {
        // Base paths were fixed against the base's folder already; varied ones are fixed here.
        if touched(k) {
            if let Some(v) = get_mut(t, k) {
                fix(v, dir);
            }
        }
    }
    if touched("plugins") {
        if let Some(Value::Array(ps)) = t.get_mut("plugins") {
            for p in ps {
                // Bare library names are searched in FDEM_PLUGIN_PATH: leave them.
                let pathlike = p
                    .as_str()
                    .map(|s| s.contains('/') || s.contains('\\') || s.contains('.'))
                    .unwrap_or(false);
                if pathlike {
                    fix(p, dir);
                }
            }
        }
    }
}

fn get_mut<'a>(t: &'a mut Table, dotted: &str) -> Option<&'a mut Value> {
    let mut segs = dotted.split('.');
    let mut cur = t.get_mut(segs.next()?)?;
    for s in segs {
        cur = cur.as_table_mut()?.get_mut(s)?;
    }
    Some(cur)
}

fn expand_axes(vary: &[VarySpec], file: &Path, text: &str) -> Result<Vec<Vec<Choice>>> {
    let mut axes = Vec::new();
    for (k, v) in vary.iter().enumerate() {
        let line = line_of_header(text, "[[vary]]", k);
        let e = |m: String| config_err(file, line, format!("vary[{k}]: {m}"));
        let choices: Vec<Choice> = match (&v.path, &v.values, &v.set) {
            (Some(p), Some(values), None) => {
                path::segments(p).map_err(e)?;
                let last = p.rsplit('.').next().unwrap_or(p);
                values
                    .iter()
                    .map(|val| Choice {
                        label: format!("{last}={}", value_text(val)),
                        sets: vec![(p.clone(), val.clone())],
                    })
                    .collect()
            }
            (None, None, Some(sets)) => {
                let mut out = Vec::new();
                for (j, s) in sets.iter().enumerate() {
                    if s.is_empty() {
                        return Err(e(format!("set[{j}] is empty")));
                    }
                    let mut sets = Vec::new();
                    let mut parts = Vec::new();
                    for (p, val) in s {
                        path::segments(p).map_err(|m| e(format!("set[{j}]: {m}")))?;
                        let last = p.rsplit('.').next().unwrap_or(p);
                        let part = format!("{last}={}", value_text(val));
                        if !parts.contains(&part) {
                            parts.push(part);
                        }
                        sets.push((p.clone(), val.clone()));
                    }
                    out.push(Choice {
                        label: parts.join(" "),
                        sets,
                    });
                }
                out
            }
            _ => {
                return Err(e(
                    "give either `path` and `values` (one parameter) or `set` (a list of tables of path = value)".into(),
                ))
            }
        };
        if choices.is_empty() {
            return Err(e("no values: the study would be empty".into()));
        }
        let choices = match &v.labels {
            None => choices,
            Some(l) if l.len() == choices.len() => choices
                .into_iter()
                .zip(l)
                .map(|(c, l)| Choice {
                    label: l.clone(),
                    sets: c.sets,
                })
                .collect(),
            Some(l) => {
                return Err(e(format!(
                    "{} labels for {} values",
                    l.len(),
                    choices.len()
                )))
            }
        };
        axes.push(choices);
    }
    Ok(axes)
}

/// Every combination of one choice per axis, the first axis varying slowest; one empty
/// combination when there is no axis.
fn product(axes: &[Vec<Choice>]) -> Vec<Vec<&Choice>> {
    let mut out: Vec<Vec<&Choice>> = vec![Vec::new()];
    for axis in axes {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                axis.iter().map(move |c| {
                    let mut p = prefix.clone();
                    p.push(c);
                    p
                })
            })
            .collect();
    }
    out
}

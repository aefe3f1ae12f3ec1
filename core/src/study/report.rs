//! The study report: per-case values, statistics over the cases, charts.
//!
//! [`collect`] reads every finished case directory under `<dir>/cases/` (so shards run on
//! different machines merge by copying their case directories into one place);
//! [`write_report`] writes, each atomically:
//!
//! * `cases.csv`: one row per case (columns in [`CSV_COLUMNS`] order, then the varied
//!   parameters), numbers in shortest round-trip form, `n/a` where a value is absent;
//! * `report.json`: the same rows plus the statistics;
//! * `report.md`: tables and the charts;
//! * `charts/*.svg` and `charts/*.png`.
//!
//! Definitions. "At breakage" is the history row at the peak force F_max (the first row
//! with the largest force: the load-bearing capacity is lost after it); "max" is the
//! largest value over the whole history. The stored elastic energy is E_S + E_E. The
//! relative contact radius is 1/R* = 1/R_1 + 1/R_2 with R_1 = d/2 (exact for a sphere)
//! and R_2 the radius of the first spherical tool (a platen: 1/R_2 = 0). Fragments, the
//! fractal dimension and the pattern class come from `summary.json["fragments"]` when the
//! run wrote them (`n/a` otherwise).

use super::cheaper::{cheaper_models, CheaperModels};
use super::compare::{CaseModel, CompareSpec};
use super::config::{case_id, slug, CaseInfo, ELASTIC_LABEL};
use super::runner::{read_done, CaseStatus};
use crate::analysis::chart::{Chart, Style};
use crate::analysis::criteria::{compare_criteria, CriterionReport, CriterionValues};
use crate::analysis::stats::{coefficient_of_variation, mean, power_law_fit, weibull_fit};
use crate::analysis::stats::{PowerLawFit, WeibullFit};
use crate::error::{Error, Result};
use serde::Serialize;
use serde_json::Value as Json;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The energies of one history row \[J\].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct EnergySet {
    /// External work E_W.
    pub e_w: f64,
    /// Kinetic E_K.
    pub e_k: f64,
    /// Strain energy of the solids E_S.
    pub e_s: f64,
    /// Recoverable CIE energy E_E.
    pub e_e: f64,
    /// Damage-dissipated CIE energy E_D.
    pub e_d: f64,
    /// Friction E_F.
    pub e_f: f64,
    /// Contact penalty energy.
    pub e_contact: f64,
}

/// The history columns of the energies, in [`EnergySet`] order.
const ENERGY_COLUMNS: [&str; 7] = [
    "E_W [J]",
    "E_K [J]",
    "E_S [J]",
    "E_E [J]",
    "E_D [J]",
    "E_F [J]",
    "E_contact [J]",
];

impl EnergySet {
    fn from(v: [f64; 7]) -> Self {
        EnergySet {
            e_w: v[0],
            e_k: v[1],
            e_s: v[2],
            e_e: v[3],
            e_d: v[4],
            e_f: v[5],
            e_contact: v[6],
        }
    }
    fn values(&self) -> [f64; 7] {
        [
            self.e_w,
            self.e_k,
            self.e_s,
            self.e_e,
            self.e_d,
            self.e_f,
            self.e_contact,
        ]
    }
}

/// Fragment results written by the fragment analysis, when present.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct FragmentValues {
    /// Number of fragments.
    pub count: Option<f64>,
    /// Pattern class label.
    pub pattern: Option<String>,
    /// Fractal dimension D_f.
    pub fractal_dimension: Option<f64>,
    /// R^2 of the fractal fit.
    pub fractal_r2: Option<f64>,
}

/// One case of the report.
#[derive(Debug, Clone, Serialize)]
pub struct CaseRow {
    /// Case index.
    pub index: usize,
    /// Case id (directory name).
    pub id: String,
    /// Label.
    pub label: String,
    /// `ok` or `failed`.
    pub status: CaseStatus,
    /// The model the case ran (FDEM or an elastic-only twin).
    pub model: CaseModel,
    /// For an elastic-only twin, the id of its FDEM case.
    pub twin_of: Option<String>,
    /// Error of a failed case.
    pub message: Option<String>,
    /// Varied parameters (path, TOML value text).
    pub params: Vec<(String, String)>,
    /// Why the run stopped (summary `stop_reason`).
    pub stop_reason: Option<String>,
    /// Steps run.
    pub steps: Option<f64>,
    /// Wall time of the run \[s\].
    pub wall_seconds: Option<f64>,
    /// Loading distance d \[m\].
    pub d: Option<f64>,
    /// Peak force F_max \[N\].
    pub f_max: Option<f64>,
    /// Breakage stress sigma_f = F_max / d^2 \[Pa\].
    pub sigma_f: Option<f64>,
    /// Tool approach at F_max \[m\].
    pub travel_at_f_max: Option<f64>,
    /// Curvedness of the top and bottom contact points [1/m] (rotational cases).
    pub curvedness: Option<[f64; 2]>,
    /// Combined curvedness k_com [1/m] (rotational cases).
    pub k_com: Option<f64>,
    /// Radius of the first spherical tool \[m\] (none for platens).
    pub tool_radius: Option<f64>,
    /// Relative contact radius R* \[m\].
    pub r_star: Option<f64>,
    /// Grain volume [m^3].
    pub volume: Option<f64>,
    /// Energies at breakage (the F_max row) \[J\].
    pub at_breakage: Option<EnergySet>,
    /// Largest value of each energy over the history \[J\].
    pub maxima: Option<EnergySet>,
    /// Energies at the end of the run \[J\].
    pub at_end: Option<EnergySet>,
    /// Maximum stored elastic energy max(E_S + E_E) \[J\] (summary).
    pub max_stored_elastic: Option<f64>,
    /// Failed CIEs.
    pub failed_cies: Option<f64>,
    /// CIEs in the model (summary `model.cies`).
    pub cies: Option<f64>,
    /// Young's modulus of the grain's solid law \[Pa\] (scene `material.solid`).
    pub youngs_modulus: Option<f64>,
    /// Poisson's ratio of the grain's solid law [-].
    pub poisson_ratio: Option<f64>,
    /// The study's `[compare]` table, from `case.json`.
    #[serde(skip)]
    pub compare: Option<CompareSpec>,
    /// Shares of tension, shear and mixed failures among failed CIEs [-].
    pub failure_shares: Option<[f64; 3]>,
    /// Fragment results.
    pub fragments: FragmentValues,
    /// Force-travel curve (travel \[m\], force \[N\]) from the history.
    #[serde(skip)]
    pub curve: Vec<(f64, f64)>,
    /// Energy histories (travel \[m\], energies \[J\]).
    #[serde(skip)]
    pub energy_curve: Vec<(f64, EnergySet)>,
    /// `case.json` is missing or does not parse: the index, label and model were
    /// recovered (see [`collect`]) or are unknown.
    #[serde(skip)]
    pub info_damaged: bool,
}

impl CaseRow {
    fn ok(&self) -> bool {
        self.status == CaseStatus::Ok
    }

    /// Finished and at least one CIE failed: its F_max is a breakage force. A run in which
    /// no CIE failed (the grain slipped out, or the run ended before breakage) says
    /// nothing about strength and is left out of the statistics over the cases.
    pub fn broke(&self) -> bool {
        self.ok() && self.failed_cies.is_some_and(|n| n > 0.0)
    }
}

/// A fit, or why it is not available.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum Fitted<T> {
    /// The fit.
    Fit(T),
    /// Why there is none (too few cases, a non-positive value, ...).
    NotAvailable {
        /// The reason.
        not_available: String,
    },
}

impl<T> Fitted<T> {
    fn of(r: Result<T>) -> Self {
        match r {
            Ok(t) => Fitted::Fit(t),
            Err(e) => Fitted::NotAvailable {
                not_available: e.to_string(),
            },
        }
    }
}

/// Distribution of one quantity over the cases that broke ([`CaseRow::broke`]).
#[derive(Debug, Clone, Serialize)]
pub struct Distribution {
    /// Quantity name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Number of values.
    pub n: usize,
    /// Mean [unit].
    pub mean: Option<f64>,
    /// Coefficient of variation [-].
    pub cv: Option<f64>,
    /// Weibull rank-regression fit.
    pub weibull: Fitted<WeibullFit>,
}

/// Statistics over the cases.
#[derive(Debug, Clone, Serialize)]
pub struct StudyStats {
    /// sigma_f and the energies.
    pub distributions: Vec<Distribution>,
    /// Power-law fits `y = a x^b`, by name (`sigma_f_vs_d`, ...).
    pub power_laws: BTreeMap<String, Fitted<PowerLawFit>>,
    /// Mean energy ratios over the cases that broke with E_W > 0, at breakage and at the end.
    pub energy_ratios: BTreeMap<String, Option<f64>>,
    /// Breakage criteria compared.
    pub criteria: Fitted<Vec<CriterionReport>>,
    /// Number of cases per pattern class.
    pub patterns: BTreeMap<String, usize>,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Study name (from `study.json`, else the directory name).
    pub study: String,
    /// Title.
    pub title: String,
    /// Cases the study has (from `study.json`), if known.
    pub planned_cases: Option<usize>,
    /// Rotational directions left out as duplicates (from `study.json`).
    pub duplicate_directions: Vec<String>,
    /// Finished FDEM cases, by index.
    pub cases: Vec<CaseRow>,
    /// Finished elastic-only twins (`[compare] elastic_only`), by index; not in `stats`.
    pub elastic_cases: Vec<CaseRow>,
    /// Statistics over the FDEM cases.
    pub stats: StudyStats,
    /// The criteria predicted by cheaper models (`[compare]`), if the study asks for it.
    pub cheaper_models: Option<Fitted<CheaperModels>>,
}

fn f(v: &Json, key: &str) -> Option<f64> {
    v.get(key).and_then(Json::as_f64)
}

/// Read one history.csv: header names and rows.
fn read_history(p: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let text = std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for (i, l) in lines.enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let row: std::result::Result<Vec<f64>, _> =
            l.split(',').map(|x| x.trim().parse::<f64>()).collect();
        match row {
            Ok(r) if r.len() == header.len() => rows.push(r),
            // A last line cut by a kill is not an error of the report.
            _ => {
                return Err(Error::mesh(
                    p,
                    Some(crate::error::Location::Line(i + 2)),
                    "history row is not a full row of numbers",
                ))
            }
        }
    }
    Ok((header, rows))
}

/// The report row of the case in `dir` (`None` when it has no `done` marker).
pub fn read_case(dir: &Path) -> Result<Option<CaseRow>> {
    let Some(done) = read_done(dir) else {
        return Ok(None);
    };
    let info_path = dir.join("case.json");
    // A case.json that is missing or does not parse makes the case damaged, like its
    // other outputs (it does not stop the report). Its plan is lost: the row gets the id
    // from the directory name, and [`collect`] recovers the index from `study.json` and
    // the label and model from the case's elastic-only twin or FDEM case, when it can.
    let info: std::result::Result<CaseInfo, String> = match std::fs::read_to_string(&info_path) {
        Ok(t) => serde_json::from_str(&t)
            .map_err(|e| format!("{} is damaged: not a case.json ({e})", info_path.display())),
        Err(e) => Err(format!(
            "{} is damaged: cannot read it ({e})",
            info_path.display()
        )),
    };
    let (info, info_damaged) = match info {
        Ok(info) => (info, None),
        Err(why) => {
            let id = dir
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let info = CaseInfo {
                study: String::new(),
                fingerprint: String::new(),
                // Case ids start with the index (`NNN-label`); collect() prefers study.json.
                index: leading_index(&id).unwrap_or(usize::MAX),
                label: "n/a".into(),
                id,
                params: Vec::new(),
                rotational: None,
                model: CaseModel::Fdem,
                twin_of: None,
                compare: None,
            };
            // The run's own failure is kept in the message.
            let why = match (done.status, &done.message) {
                (CaseStatus::Failed, Some(m)) => format!("{why}; the run had failed: {m}"),
                (CaseStatus::Failed, None) => format!("{why}; the run had failed"),
                _ => why,
            };
            (info, Some(why))
        }
    };
    let mut row = CaseRow {
        index: info.index,
        id: info.id.clone(),
        label: info.label.clone(),
        status: if info_damaged.is_some() {
            CaseStatus::Damaged
        } else {
            done.status
        },
        model: info.model,
        twin_of: info.twin_of.clone(),
        message: info_damaged.clone().or_else(|| done.message.clone()),
        info_damaged: info_damaged.is_some(),
        params: info.params.clone(),
        stop_reason: None,
        steps: None,
        wall_seconds: Some(done.wall_seconds),
        d: None,
        f_max: None,
        sigma_f: None,
        travel_at_f_max: None,
        curvedness: info.rotational.as_ref().map(|r| r.curvedness),
        k_com: info.rotational.as_ref().map(|r| r.k_com),
        tool_radius: None,
        r_star: None,
        volume: None,
        at_breakage: None,
        maxima: None,
        at_end: None,
        max_stored_elastic: None,
        failed_cies: None,
        cies: None,
        youngs_modulus: None,
        poisson_ratio: None,
        compare: info.compare.clone(),
        failure_shares: None,
        fragments: FragmentValues::default(),
        curve: Vec::new(),
        energy_curve: Vec::new(),
    };
    // A finished case whose outputs are missing or do not parse is listed as damaged,
    // naming the file, not as ok with its values absent (nor does it stop the report).
    let damaged = |row: &mut CaseRow, message: String| {
        if row.ok() {
            row.status = CaseStatus::Damaged;
            row.message = Some(message);
        }
    };
    let sp = dir.join("summary.json");
    let summary: Option<Json> = match std::fs::read_to_string(&sp) {
        Ok(t) => match serde_json::from_str::<Json>(&t) {
            Ok(v) if v.is_object() => Some(v),
            Ok(_) => {
                damaged(
                    &mut row,
                    format!("{} is damaged: not a JSON object", sp.display()),
                );
                None
            }
            Err(e) => {
                damaged(
                    &mut row,
                    format!("{} is damaged: not JSON ({e})", sp.display()),
                );
                None
            }
        },
        Err(e) => {
            damaged(
                &mut row,
                format!("{} is damaged: cannot read it ({e})", sp.display()),
            );
            None
        }
    };
    if let Some(s) = &summary {
        row.stop_reason = s
            .get("stop_reason")
            .and_then(Json::as_str)
            .map(str::to_string);
        row.steps = f(s, "steps");
        row.wall_seconds = f(s, "wall_seconds").or(row.wall_seconds);
        row.d = f(s, "loading_distance");
        row.f_max = f(s, "f_max");
        row.sigma_f = f(s, "sigma_f");
        row.travel_at_f_max = f(s, "travel_at_f_max");
        row.max_stored_elastic = f(s, "max_stored_elastic");
        row.volume = s.get("model").and_then(|m| f(m, "volume"));
        row.cies = s.get("model").and_then(|m| f(m, "cies"));
        if let Some(fl) = s.get("failures") {
            row.failed_cies = f(fl, "failed");
            if let (Some(t), Some(sh), Some(m)) = (f(fl, "tension"), f(fl, "shear"), f(fl, "mixed"))
            {
                row.failure_shares = Some([t, sh, m]);
            }
        }
        if let Some(fr) = s.get("fragments") {
            row.fragments = FragmentValues {
                count: f(fr, "count"),
                pattern: fr.get("pattern").and_then(|p| match p {
                    Json::String(s) => Some(s.clone()),
                    Json::Null => None,
                    other => Some(other.to_string()),
                }),
                fractal_dimension: f(fr, "fractal_dimension"),
                fractal_r2: f(fr, "fractal_r2"),
            };
        }
    }
    // Tool radius from the scene as run.
    let scene: Option<toml::Table> = std::fs::read_to_string(dir.join("scene.toml"))
        .ok()
        .and_then(|t| toml::from_str(&t).ok());
    let solid = scene
        .as_ref()
        .and_then(|s| s.get("material"))
        .and_then(|m| m.get("solid"));
    let num = |v: Option<&toml::Value>| {
        v.and_then(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
    };
    row.youngs_modulus = num(solid.and_then(|s| s.get("youngs_modulus")));
    row.poisson_ratio = num(solid.and_then(|s| s.get("poisson_ratio")));
    if let Some(tools) = scene
        .as_ref()
        .and_then(|s| s.get("tools"))
        .and_then(|t| t.as_array())
    {
        row.tool_radius = tools.iter().find_map(|t| {
            let sh = t.get("shape")?;
            (sh.get("type")?.as_str()? == "sphere")
                .then(|| sh.get("radius").and_then(|r| r.as_float()))
                .flatten()
        });
    }
    if let Some(d) = row.d.filter(|d| *d > 0.0) {
        let inv = 2.0 / d + row.tool_radius.map(|r| 1.0 / r).unwrap_or(0.0);
        row.r_star = Some(1.0 / inv);
    }
    let hp = dir.join("history.csv");
    // A run always writes history.csv: a finished case without one is damaged.
    let history = if row.ok() && !hp.exists() {
        Err(Error::Other(format!("{}: missing", hp.display())))
    } else if row.ok() {
        read_history(&hp).and_then(|(header, rows)| {
            let col = |name: &str| header.iter().position(|h| h == name);
            match (col("travel [m]"), col("force [N]")) {
                (Some(ct), Some(cf)) => Ok(Some((header.clone(), rows, ct, cf))),
                _ => Err(Error::Other(format!(
                    "{}: no `travel [m]` or `force [N]` column",
                    hp.display()
                ))),
            }
        })
    } else {
        Ok(None)
    };
    let history = history.unwrap_or_else(|e| {
        damaged(&mut row, format!("history.csv is damaged: {e}"));
        None
    });
    if let Some((header, rows, ct, cf)) = history {
        let col = |name: &str| header.iter().position(|h| h == name);
        let ce: Vec<Option<usize>> = ENERGY_COLUMNS.iter().map(|n| col(n)).collect();
        let energies = |r: &[f64]| {
            EnergySet::from([0, 1, 2, 3, 4, 5, 6].map(|k| ce[k].map(|c| r[c]).unwrap_or(0.0)))
        };
        row.curve = rows.iter().map(|r| (r[ct], r[cf])).collect();
        row.energy_curve = rows.iter().map(|r| (r[ct], energies(r))).collect();
        if !rows.is_empty() {
            // The first row with the largest force.
            let mut ip = 0;
            for (i, r) in rows.iter().enumerate() {
                if r[cf] > rows[ip][cf] {
                    ip = i;
                }
            }
            row.at_breakage = Some(energies(&rows[ip]));
            row.at_end = Some(energies(&rows[rows.len() - 1]));
            let mut mx = [f64::NEG_INFINITY; 7];
            for r in &rows {
                let e = energies(r).values();
                for k in 0..7 {
                    mx[k] = mx[k].max(e[k]);
                }
            }
            row.maxima = Some(EnergySet::from(mx));
        }
    }
    Ok(Some(row))
}

/// Every finished case under `<dir>/cases/`, by index.
pub fn collect(dir: &Path) -> Result<Vec<CaseRow>> {
    let cases = dir.join("cases");
    let entries = std::fs::read_dir(&cases).map_err(|e| Error::io(&cases, e))?;
    let mut rows = Vec::new();
    for e in entries {
        let e = e.map_err(|e| Error::io(&cases, e))?;
        if e.path().is_dir() {
            if let Some(r) = read_case(&e.path())? {
                rows.push(r);
            }
        }
    }
    recover_plans(dir, &mut rows);
    rows.sort_by_key(|r| r.index);
    if let Some(w) = rows.windows(2).find(|w| w[0].index == w[1].index) {
        return Err(Error::Other(format!(
            "{}: cases {} and {} have the same index {}: the directory mixes two studies",
            cases.display(),
            w[0].id,
            w[1].id,
            w[0].index
        )));
    }
    Ok(rows)
}

/// The index a case id starts with (ids are `NNN-label`, see [`super::config`]).
fn leading_index(id: &str) -> Option<usize> {
    let digits: String = id.chars().take_while(char::is_ascii_digit).collect();
    digits.parse().ok()
}

/// Fill in the plan of each case whose `case.json` is damaged, as far as the study
/// directory still tells it: the index is the case's position in `study.json` (else the
/// digits its id starts with, else after every other case); the label, model and varied
/// parameters come from its partner: an elastic-only twin names its FDEM case
/// (`twin_of`), and the id of a twin is that of the label "<FDEM label>, elastic-only" at
/// its index. A case with no partner keeps the label `n/a` and counts as an FDEM case
/// (unless its id ends as a twin's does).
fn recover_plans(dir: &Path, rows: &mut [CaseRow]) {
    let marker: Option<super::runner::StudyMarker> =
        std::fs::read_to_string(dir.join("study.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
    for k in 0..rows.len() {
        if !rows[k].info_damaged {
            continue;
        }
        let id = rows[k].id.clone();
        if let Some(i) = marker
            .as_ref()
            .and_then(|m| m.cases.iter().position(|c| *c == id))
        {
            rows[k].index = i;
        }
        let index = rows[k].index;
        let known = || rows.iter().filter(|r| !r.info_damaged);
        let partner = if let Some(t) = known().find(|t| t.twin_of.as_deref() == Some(&id)) {
            let label = t.label.strip_suffix(ELASTIC_LABEL).unwrap_or(&t.label);
            Some((label.to_string(), CaseModel::Fdem, None, t))
        } else {
            known()
                .filter(|r| r.model == CaseModel::Fdem)
                .find(|r| case_id(index, &format!("{}{ELASTIC_LABEL}", r.label)) == id)
                .map(|r| {
                    let label = format!("{}{ELASTIC_LABEL}", r.label);
                    (label, CaseModel::ElasticOnly, Some(r.id.clone()), r)
                })
        };
        match partner {
            Some((label, model, twin_of, p)) => {
                let (params, curvedness, k_com, compare) =
                    (p.params.clone(), p.curvedness, p.k_com, p.compare.clone());
                let r = &mut rows[k];
                r.label = label;
                r.model = model;
                r.twin_of = twin_of;
                r.params = params;
                r.curvedness = curvedness;
                r.k_com = k_com;
                r.compare = compare;
            }
            None if id.ends_with(&slug(ELASTIC_LABEL)) => {
                rows[k].model = CaseModel::ElasticOnly;
            }
            None => {}
        }
    }
    // An index still unknown: after every other case, in id order.
    let next = rows
        .iter()
        .map(|r| r.index)
        .filter(|i| *i != usize::MAX)
        .max()
        .map_or(0, |i| i + 1);
    let mut unknown: Vec<usize> = (0..rows.len())
        .filter(|&k| rows[k].index == usize::MAX)
        .collect();
    unknown.sort_by(|&a, &b| rows[a].id.cmp(&rows[b].id));
    for (i, k) in (next..).zip(unknown) {
        rows[k].index = i;
    }
}

fn distribution(name: &str, unit: &str, values: &[f64]) -> Distribution {
    Distribution {
        name: name.into(),
        unit: unit.into(),
        n: values.len(),
        mean: mean(values).ok(),
        cv: coefficient_of_variation(values).ok(),
        weibull: Fitted::of(weibull_fit(values)),
    }
}

/// The quantities whose distributions are reported: (name, unit, value of a row).
type Getter = fn(&CaseRow) -> Option<f64>;
const QUANTITIES: [(&str, &str, Getter); 7] = [
    ("sigma_f", "Pa", |r| r.sigma_f),
    ("max_stored_elastic", "J", |r| r.max_stored_elastic),
    ("E_W_at_breakage", "J", |r| r.at_breakage.map(|e| e.e_w)),
    ("E_S_at_breakage", "J", |r| r.at_breakage.map(|e| e.e_s)),
    ("E_E_at_breakage", "J", |r| r.at_breakage.map(|e| e.e_e)),
    ("E_D_end", "J", |r| r.at_end.map(|e| e.e_d)),
    ("E_F_end", "J", |r| r.at_end.map(|e| e.e_f)),
];

fn values(rows: &[&CaseRow], g: Getter) -> Vec<f64> {
    rows.iter()
        .filter_map(|r| g(r))
        .filter(|v| v.is_finite())
        .collect()
}

fn pairs(rows: &[&CaseRow], x: Getter, y: Getter) -> (Vec<f64>, Vec<f64>) {
    rows.iter()
        .filter_map(|r| Some((x(r)?, y(r)?)))
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .unzip()
}

/// The statistics over the cases that broke ([`CaseRow::broke`]); patterns over all ok cases.
pub fn study_stats(rows: &[CaseRow]) -> StudyStats {
    let ok: Vec<&CaseRow> = rows.iter().filter(|r| r.broke()).collect();
    let distributions = QUANTITIES
        .iter()
        .map(|(n, u, g)| distribution(n, u, &values(&ok, *g)))
        .collect();
    let mut power_laws = BTreeMap::new();
    let laws: [(&str, Getter, Getter); 5] = [
        ("sigma_f_vs_d", |r| r.d, |r| r.sigma_f),
        ("sigma_f_vs_k_com", |r| r.k_com, |r| r.sigma_f),
        ("sigma_f_vs_r_star", |r| r.r_star, |r| r.sigma_f),
        (
            "input_energy_vs_r_star",
            |r| r.r_star,
            |r| r.at_breakage.map(|e| e.e_w),
        ),
        (
            "input_energy_density_vs_r_star",
            |r| r.r_star,
            |r| Some(r.at_breakage?.e_w / r.volume?),
        ),
    ];
    for (name, x, y) in laws {
        let (xs, ys) = pairs(&ok, x, y);
        power_laws.insert(name.to_string(), Fitted::of(power_law_fit(&xs, &ys)));
    }
    let mut energy_ratios = BTreeMap::new();
    for (when, g) in [
        (
            "at_breakage",
            (|r: &CaseRow| r.at_breakage) as fn(&CaseRow) -> Option<EnergySet>,
        ),
        ("end", |r: &CaseRow| r.at_end),
    ] {
        let sets: Vec<EnergySet> = ok
            .iter()
            .filter_map(|r| g(r))
            .filter(|e| e.e_w > 0.0)
            .collect();
        for (name, k) in [("E_E/E_W", 3), ("E_D/E_W", 4), ("E_F/E_W", 5)] {
            let v: Vec<f64> = sets.iter().map(|e| e.values()[k] / e.e_w).collect();
            energy_ratios.insert(format!("{name} {when}"), mean(&v).ok());
        }
    }
    let criteria = {
        let crit = |name: &str, unit: &str, g: Getter| CriterionValues {
            name: name.into(),
            unit: unit.into(),
            values: values(&ok, g),
        };
        Fitted::of(compare_criteria(&[
            crit("sigma_f (stress)", "Pa", |r| r.sigma_f),
            crit("max stored elastic energy", "J", |r| r.max_stored_elastic),
        ]))
    };
    let mut patterns = BTreeMap::new();
    for r in rows.iter().filter(|r| r.ok()) {
        let p = r.fragments.pattern.clone().unwrap_or_else(|| "n/a".into());
        *patterns.entry(p).or_insert(0) += 1;
    }
    StudyStats {
        distributions,
        power_laws,
        energy_ratios,
        criteria,
        patterns,
    }
}

/// Columns of `cases.csv` before the varied parameters.
pub const CSV_COLUMNS: [&str; 40] = [
    "index",
    "id",
    "label",
    "status",
    "model",
    "stop_reason",
    "steps",
    "wall_seconds [s]",
    "d [m]",
    "F_max [N]",
    "sigma_f [Pa]",
    "travel_at_F_max [m]",
    "kC_top [1/m]",
    "kC_bottom [1/m]",
    "k_com [1/m]",
    "tool_radius [m]",
    "R_star [m]",
    "volume [m^3]",
    "E_W_at_breakage [J]",
    "E_K_at_breakage [J]",
    "E_S_at_breakage [J]",
    "E_E_at_breakage [J]",
    "E_D_at_breakage [J]",
    "E_F_at_breakage [J]",
    "E_W_max [J]",
    "E_K_max [J]",
    "E_S_max [J]",
    "E_E_max [J]",
    "E_D_max [J]",
    "E_F_max [J]",
    "max_stored_elastic [J]",
    "failed_cies",
    "cies",
    "share_tension",
    "share_shear",
    "share_mixed",
    "fragments",
    "pattern",
    "fractal_dimension",
    "fractal_r2",
];

fn num(v: Option<f64>) -> String {
    match v {
        Some(x) => format!("{x:e}"),
        None => "n/a".into(),
    }
}

fn csv_field(s: &str) -> String {
    if s.contains(',') || s.contains('"') || s.contains('\n') {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv_row(r: &CaseRow, params: &[String]) -> Vec<String> {
    let e6 = |e: Option<EnergySet>| -> [Option<f64>; 6] {
        match e {
            Some(e) => [e.e_w, e.e_k, e.e_s, e.e_e, e.e_d, e.e_f].map(Some),
            None => [None; 6],
        }
    };
    let status = match r.status {
        CaseStatus::Ok => "ok",
        CaseStatus::Failed => "failed",
        CaseStatus::Damaged => "damaged",
    };
    let mut v = vec![
        r.index.to_string(),
        r.id.clone(),
        r.label.clone(),
        status.to_string(),
        r.model.as_str().to_string(),
        r.stop_reason.clone().unwrap_or_else(|| "n/a".into()),
        num(r.steps),
        num(r.wall_seconds),
        num(r.d),
        num(r.f_max),
        num(r.sigma_f),
        num(r.travel_at_f_max),
        num(r.curvedness.map(|c| c[0])),
        num(r.curvedness.map(|c| c[1])),
        num(r.k_com),
        num(r.tool_radius),
        num(r.r_star),
        num(r.volume),
    ];
    v.extend(e6(r.at_breakage).iter().map(|x| num(*x)));
    v.extend(e6(r.maxima).iter().map(|x| num(*x)));
    v.push(num(r.max_stored_elastic));
    v.push(num(r.failed_cies));
    v.push(num(r.cies));
    for k in 0..3 {
        v.push(num(r.failure_shares.map(|s| s[k])));
    }
    v.push(num(r.fragments.count));
    v.push(r.fragments.pattern.clone().unwrap_or_else(|| "n/a".into()));
    v.push(num(r.fragments.fractal_dimension));
    v.push(num(r.fragments.fractal_r2));
    for p in params {
        v.push(
            r.params
                .iter()
                .find(|(k, _)| k == p)
                .map(|(_, x)| x.clone())
                .unwrap_or_else(|| "n/a".into()),
        );
    }
    v
}

/// `cases.csv` text.
pub fn cases_csv(rows: &[CaseRow]) -> String {
    let mut params: Vec<String> = Vec::new();
    for r in rows {
        for (p, _) in &r.params {
            if !params.contains(p) {
                params.push(p.clone());
            }
        }
    }
    let mut out = String::new();
    let header: Vec<String> = CSV_COLUMNS
        .iter()
        .map(|s| s.to_string())
        .chain(params.iter().cloned())
        .collect();
    let _ = writeln!(
        out,
        "{}",
        header
            .iter()
            .map(|h| csv_field(h))
            .collect::<Vec<_>>()
            .join(",")
    );
    for r in rows {
        let line: Vec<String> = csv_row(r, &params).iter().map(|s| csv_field(s)).collect();
        let _ = writeln!(out, "{}", line.join(","));
    }
    out
}

/// Build the report of the study directory `dir` (see the module doc) and write it there.
pub fn write_report(dir: &Path) -> Result<Report> {
    let (rows, elastic): (Vec<CaseRow>, Vec<CaseRow>) = collect(dir)?
        .into_iter()
        .partition(|r| r.model == CaseModel::Fdem);
    let compare = rows.iter().chain(&elastic).find_map(|r| r.compare.clone());
    let cheaper = compare.map(|c| Fitted::of(cheaper_models(&rows, &elastic, &c)));
    let marker: Option<super::runner::StudyMarker> =
        std::fs::read_to_string(dir.join("study.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
    let report = Report {
        study: marker.as_ref().map(|m| m.name.clone()).unwrap_or_else(|| {
            dir.file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        }),
        title: marker.as_ref().map(|m| m.title.clone()).unwrap_or_default(),
        planned_cases: marker.as_ref().map(|m| m.cases.len()),
        duplicate_directions: marker
            .as_ref()
            .map(|m| m.duplicates.clone())
            .unwrap_or_default(),
        stats: study_stats(&rows),
        cases: rows,
        elastic_cases: elastic,
        cheaper_models: cheaper,
    };
    let all: Vec<CaseRow> = report
        .cases
        .iter()
        .chain(&report.elastic_cases)
        .cloned()
        .collect();
    crate::io::atomic_write(&dir.join("cases.csv"), cases_csv(&all).as_bytes())?;
    if let Some(Fitted::Fit(c)) = &report.cheaper_models {
        crate::io::atomic_write(
            &dir.join("cheaper_models.csv"),
            super::cheaper::predictions_csv(c).as_bytes(),
        )?;
    }
    let json = serde_json::to_string_pretty(&report)
        .map_err(|e| Error::Other(format!("cannot serialize the report: {e}")))?;
    crate::io::atomic_write(&dir.join("report.json"), json.as_bytes())?;
    let charts = write_charts(dir, &report);
    let md = markdown(&report, &charts);
    crate::io::atomic_write(&dir.join("report.md"), md.as_bytes())?;
    Ok(report)
}

/// A log-log scatter chart of two case quantities.
struct Scatter {
    stem: &'static str,
    title: &'static str,
    x_label: &'static str,
    y_label: &'static str,
    x: Getter,
    y: Getter,
}

/// A chart written (its file stem under `charts/`) or why not.
type ChartResult = (String, String, std::result::Result<PathBuf, String>);

fn write_charts(dir: &Path, rep: &Report) -> Vec<ChartResult> {
    let cdir = dir.join("charts");
    let mut out: Vec<ChartResult> = Vec::new();
    if let Err(e) = std::fs::create_dir_all(&cdir) {
        out.push(("charts".into(), "charts".into(), Err(e.to_string())));
        return out;
    }
    let ok: Vec<&CaseRow> = rep.cases.iter().filter(|r| r.ok()).collect();
    let mut put = |stem: &str, caption: &str, c: Result<Chart>| {
        let r = c
            .and_then(|c| c.write(&cdir.join(stem)))
            .map(|(svg, _)| svg)
            .map_err(|e| e.to_string());
        out.push((stem.to_string(), caption.to_string(), r));
    };
    // Force-travel curves of at most 8 cases, evenly spread over the ok cases.
    let with_curves: Vec<&&CaseRow> = ok.iter().filter(|r| !r.curve.is_empty()).collect();
    let n = with_curves.len();
    let pick: Vec<usize> = if n <= 8 {
        (0..n).collect()
    } else {
        (0..8).map(|k| k * (n - 1) / 7).collect()
    };
    let mut c = Chart::new(
        "Force against tool approach",
        "tool approach δ [mm]",
        "force F [N]",
    );
    for &k in &pick {
        let r = with_curves[k];
        let x: Vec<f64> = r.curve.iter().map(|p| p.0 * 1e3).collect();
        let y: Vec<f64> = r.curve.iter().map(|p| p.1).collect();
        c = c.series(&r.label, &x, &y, Style::Line);
    }
    let cap = if n > 8 {
        format!("Force against tool approach, 8 of the {n} cases (evenly spread).")
    } else {
        "Force against tool approach of every case.".into()
    };
    put("force_travel", &cap, Ok(c));
    // Energy evolution of the case with the median sigma_f.
    let mut by_sigma: Vec<&&CaseRow> = with_curves
        .iter()
        .copied()
        .filter(|r| r.sigma_f.is_some())
        .collect();
    by_sigma.sort_by(|a, b| {
        a.sigma_f
            .partial_cmp(&b.sigma_f)
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    if let Some(r) = by_sigma.get(by_sigma.len() / 2) {
        let x: Vec<f64> = r.energy_curve.iter().map(|p| p.0 * 1e3).collect();
        let mut c = Chart::new(
            &format!("Energies of case {}", r.id),
            "tool approach δ [mm]",
            "energy [J]",
        );
        for (k, name) in ["E_W", "E_K", "E_S", "E_E", "E_D", "E_F"]
            .iter()
            .enumerate()
        {
            let y: Vec<f64> = r.energy_curve.iter().map(|p| p.1.values()[k]).collect();
            c = c.series(name, &x, &y, Style::Line);
        }
        put(
            "energy_evolution",
            &format!(
                "Energy evolution of case `{}` ({}), the case of median σ_f.",
                r.id, r.label
            ),
            Ok(c),
        );
    }
    // Statistics over the cases that broke (see CaseRow::broke).
    let ok: Vec<&CaseRow> = rep.cases.iter().filter(|r| r.broke()).collect();
    let sig = values(&ok, |r| r.sigma_f);
    let sig_mpa: Vec<f64> = sig.iter().map(|s| s / 1e6).collect();
    put(
        "sigma_f_cumulative",
        "Cumulative distribution of the breakage stress.",
        Chart::cumulative(
            "Breakage stress: cumulative distribution",
            "σ_f [MPa]",
            &[("σ_f", &sig_mpa)],
        ),
    );
    put(
        "sigma_f_weibull",
        "Weibull plot of the breakage stress (median ranks; fitted modulus m, scale x0, R² in the legend).",
        Chart::weibull("Breakage stress: Weibull plot", "σ_f [MPa]", &[("σ_f", &sig_mpa)]),
    );
    let energy_groups: Vec<(&str, Vec<f64>)> = QUANTITIES[1..]
        .iter()
        .map(|(n, _, g)| {
            (
                *n,
                values(&ok, *g)
                    .into_iter()
                    .map(|v| v * 1e6)
                    .collect::<Vec<f64>>(),
            )
        })
        .filter(|(_, v)| v.len() >= 2 && v.iter().all(|x| *x > 0.0))
        .collect();
    let groups: Vec<(&str, &[f64])> = energy_groups
        .iter()
        .map(|(n, v)| (*n, v.as_slice()))
        .collect();
    put(
        "energies_cumulative",
        "Cumulative distributions of the energies (groups with a non-positive value are left out).",
        Chart::cumulative("Energies: cumulative distributions", "energy [µJ]", &groups)
            .map(|c| c.log_x()),
    );
    put(
        "energies_weibull",
        "Weibull plots of the energies, with fitted modulus, scale and R².",
        Chart::weibull("Energies: Weibull plots", "energy [µJ]", &groups),
    );
    let scatter =
        |title: &str, xl: &str, yl: &str, xs: &[f64], ys: &[f64], fit: Option<&PowerLawFit>| {
            let mut c =
                Chart::new(title, xl, yl)
                    .log_x()
                    .log_y()
                    .series("cases", xs, ys, Style::Markers);
            if let Some(f) = fit {
                c = c.power_law_fit(
                    &format!("fit: y = {:.3e} x^{:.3}, R² = {:.3}", f.a, f.b, f.r_squared),
                    f,
                );
            }
            c
        };
    let fit_of = |name: &str| match rep.stats.power_laws.get(name) {
        Some(Fitted::Fit(f)) => Some(*f),
        _ => None,
    };
    let xy: [Scatter; 5] = [
        Scatter {
            stem: "sigma_f_vs_d",
            title: "Breakage stress against loading distance",
            x_label: "d [m]",
            y_label: "σ_f [Pa]",
            x: |r| r.d,
            y: |r| r.sigma_f,
        },
        Scatter {
            stem: "sigma_f_vs_k_com",
            title: "Breakage stress against combined curvedness",
            x_label: "k_com [1/m]",
            y_label: "σ_f [Pa]",
            x: |r| r.k_com,
            y: |r| r.sigma_f,
        },
        Scatter {
            stem: "sigma_f_vs_r_star",
            title: "Breakage stress against relative contact radius",
            x_label: "R* [m]",
            y_label: "σ_f [Pa]",
            x: |r| r.r_star,
            y: |r| r.sigma_f,
        },
        Scatter {
            stem: "input_energy_vs_r_star",
            title: "Input energy at breakage against R*",
            x_label: "R* [m]",
            y_label: "E_W at breakage [J]",
            x: |r| r.r_star,
            y: |r| r.at_breakage.map(|e| e.e_w),
        },
        Scatter {
            stem: "input_energy_density_vs_r_star",
            title: "Input energy per unit volume against R*",
            x_label: "R* [m]",
            y_label: "E_W / V [J/m³]",
            x: |r| r.r_star,
            y: |r| Some(r.at_breakage?.e_w / r.volume?),
        },
    ];
    for Scatter {
        stem,
        title,
        x_label: xl,
        y_label: yl,
        x: gx,
        y: gy,
    } in xy
    {
        let (xs, ys) = pairs(&ok, gx, gy);
        // Charts of a quantity that does not vary (a study without tools of several radii,
        // without rotational cases) say nothing: skip them.
        let distinct = xs.iter().any(|x| (x - xs[0]).abs() > 1e-9 * xs[0].abs());
        if xs.len() < 2 || !distinct {
            continue;
        }
        let fit = fit_of(stem);
        put(
            stem,
            &format!("{title} (log-log) with the fitted power law."),
            Ok(scatter(title, xl, yl, &xs, &ys, fit.as_ref())),
        );
    }
    if let Some(Fitted::Fit(c)) = &rep.cheaper_models {
        put(
            "cheaper_models",
            "Breakage force predicted on the held-out half by each model against the FDEM F_max (log-log), with the 1:1 line.",
            super::cheaper::chart(c),
        );
    }
    out
}

fn opt(v: Option<f64>, prec: usize) -> String {
    match v {
        Some(x) => format!("{x:.prec$e}"),
        None => "n/a".into(),
    }
}

fn markdown(rep: &Report, charts: &[ChartResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Study report: {}\n", rep.study);
    if !rep.title.is_empty() {
        let _ = writeln!(s, "{}\n", rep.title);
    }
    let ok = rep.cases.iter().filter(|r| r.ok()).count();
    let damaged = rep
        .cases
        .iter()
        .filter(|r| r.status == CaseStatus::Damaged)
        .count();
    let failed = rep.cases.len() - ok - damaged;
    let damaged = if damaged > 0 {
        format!(", {damaged} damaged")
    } else {
        String::new()
    };
    let finished = rep.cases.len() + rep.elastic_cases.len();
    // Damaged twins are listed in the "Damaged cases" section with the FDEM cases, so the
    // headline counts them too (in the twins' clause): the two counts add up to the list.
    let damaged_twins = rep
        .elastic_cases
        .iter()
        .filter(|r| r.status == CaseStatus::Damaged)
        .count();
    let twins = match (rep.elastic_cases.len(), damaged_twins) {
        (0, _) => String::new(),
        (n, 0) => format!(", plus {n} elastic-only twin(s) (section \"Cheaper models\")"),
        (n, d) => {
            format!(", plus {n} elastic-only twin(s) ({d} damaged; section \"Cheaper models\")")
        }
    };
    let _ = writeln!(
        s,
        "{} finished cases ({ok} ok, {failed} failed{damaged}){twins}{}. Definitions: see the `fdem-core` `study::report` docs and docs/study.md (\"at breakage\" = the history row of F_max; σ_f = F_max/d²; R* from 1/R* = 2/d + 1/R_tool).\n",
        rep.cases.len(),
        match rep.planned_cases {
            Some(n) if n > finished => format!(" of {n} planned: {} still to run", n - finished),
            Some(n) => format!(" of {n} planned"),
            None => String::new(),
        }
    );
    if !rep.duplicate_directions.is_empty() {
        let _ = writeln!(
            s,
            "Directions left out because they load the same pair of contact vertices as a kept one: {}.\n",
            rep.duplicate_directions.join("; ")
        );
    }
    let _ = writeln!(s, "## Cases\n");
    let _ = writeln!(s, "| id | label | stop | d [m] | F_max [N] | σ_f [Pa] | k_com [1/m] | E_W at breakage [J] | max E_S+E_E [J] | failed CIEs | tension/shear/mixed | fragments | pattern | D_f (R²) |");
    let _ = writeln!(
        s,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for r in &rep.cases {
        let shares = r
            .failure_shares
            .map(|v| format!("{:.2}/{:.2}/{:.2}", v[0], v[1], v[2]))
            .unwrap_or_else(|| "n/a".into());
        let frac = match (r.fragments.fractal_dimension, r.fragments.fractal_r2) {
            (Some(d), Some(r2)) => format!("{d:.3} ({r2:.3})"),
            (Some(d), None) => format!("{d:.3}"),
            _ => "n/a".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.id,
            r.label,
            match r.status {
                CaseStatus::Ok => r.stop_reason.clone().unwrap_or_else(|| "ok".into()),
                CaseStatus::Failed => "**failed**".into(),
                CaseStatus::Damaged => "**damaged**".into(),
            },
            opt(r.d, 4),
            opt(r.f_max, 4),
            opt(r.sigma_f, 4),
            opt(r.k_com, 4),
            opt(r.at_breakage.map(|e| e.e_w), 3),
            opt(r.max_stored_elastic, 3),
            r.failed_cies
                .map(|v| format!("{v}"))
                .unwrap_or_else(|| "n/a".into()),
            shares,
            r.fragments
                .count
                .map(|v| format!("{v}"))
                .unwrap_or_else(|| "n/a".into()),
            r.fragments.pattern.clone().unwrap_or_else(|| "n/a".into()),
            frac
        );
    }
    let unbroken: Vec<&CaseRow> = rep.cases.iter().filter(|r| r.ok() && !r.broke()).collect();
    if !unbroken.is_empty() {
        let _ = writeln!(
            s,
            "\nNo CIE failed in {} finished case(s) ({}): the grain slipped out between the tools or the run ended before breakage; they are left out of the statistics below.",
            unbroken.len(),
            unbroken.iter().map(|r| format!("`{}`", r.id)).collect::<Vec<_>>().join(", ")
        );
    }
    let failed_rows: Vec<&CaseRow> = rep
        .cases
        .iter()
        .filter(|r| r.status == CaseStatus::Failed)
        .collect();
    // Damaged twins too: their outputs are lost as well.
    let damaged_rows: Vec<&CaseRow> = rep
        .cases
        .iter()
        .chain(&rep.elastic_cases)
        .filter(|r| r.status == CaseStatus::Damaged)
        .collect();
    for (heading, listed) in [
        ("Failed cases", failed_rows),
        (
            "Damaged cases (finished, but an output does not read: left out of everything below)",
            damaged_rows,
        ),
    ] {
        if listed.is_empty() {
            continue;
        }
        let _ = writeln!(s, "\n## {heading}\n");
        for r in listed {
            let _ = writeln!(
                s,
                "- `{}` ({}): {}",
                r.id,
                r.label,
                r.message.clone().unwrap_or_default().replace('\n', " ")
            );
        }
    }
    let _ = writeln!(s, "\n## Distributions over the cases that broke\n");
    let _ = writeln!(
        s,
        "| quantity | n | mean | CV | Weibull m | Weibull x0 | R² |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- |");
    for d in &rep.stats.distributions {
        let (m, x0, r2) = match &d.weibull {
            Fitted::Fit(w) => (
                format!("{:.3}", w.modulus),
                format!("{:.4e} {}", w.scale, d.unit),
                format!("{:.3}", w.r_squared),
            ),
            Fitted::NotAvailable { .. } => ("n/a".into(), "n/a".into(), "n/a".into()),
        };
        let _ = writeln!(
            s,
            "| {} [{}] | {} | {} | {} | {m} | {x0} | {r2} |",
            d.name,
            d.unit,
            d.n,
            opt(d.mean, 4),
            d.cv.map(|c| format!("{c:.3}"))
                .unwrap_or_else(|| "n/a".into())
        );
    }
    let _ = writeln!(s, "\n## Power laws y = a x^b\n");
    let _ = writeln!(s, "| relation | a | b | R² | n |");
    let _ = writeln!(s, "| --- | --- | --- | --- | --- |");
    for (name, f) in &rep.stats.power_laws {
        match f {
            Fitted::Fit(p) => {
                let _ = writeln!(
                    s,
                    "| {name} | {:.4e} | {:.4} | {:.4} | {} |",
                    p.a, p.b, p.r_squared, p.n
                );
            }
            Fitted::NotAvailable { not_available } => {
                let _ = writeln!(
                    s,
                    "| {name} | n/a | n/a | n/a | {} |",
                    not_available.replace('|', "/")
                );
            }
        }
    }
    let _ = writeln!(s, "\n## Average energy ratios\n");
    let _ = writeln!(s, "| ratio | mean over cases |\n| --- | --- |");
    for (k, v) in &rep.stats.energy_ratios {
        let _ = writeln!(
            s,
            "| {k} | {} |",
            v.map(|x| format!("{x:.4}")).unwrap_or_else(|| "n/a".into())
        );
    }
    let _ = writeln!(s, "\n## Breakage criteria compared\n");
    match &rep.stats.criteria {
        Fitted::Fit(cs) => {
            let _ = writeln!(s, "Scatter across cases (CV, Weibull modulus) and a split-half prediction: a Weibull fitted on the even-indexed cases predicts the odd-indexed ones (KS distance, smaller is better; mean log-likelihood of x/mean, higher is better).\n");
            let _ = writeln!(s, "| criterion | n | mean | CV | Weibull m | KS distance (5 % critical) | mean log-likelihood |");
            let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- |");
            for c in cs {
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.4e} {} | {:.3} | {:.3} | {:.3} ({:.3}) | {:.3} |",
                    c.name,
                    c.n,
                    c.mean,
                    c.unit,
                    c.cv,
                    c.weibull.modulus,
                    c.split_half.ks_distance,
                    c.split_half.ks_critical_95,
                    c.split_half.mean_log_likelihood
                );
            }
        }
        Fitted::NotAvailable { not_available } => {
            let _ = writeln!(s, "n/a: {not_available}");
        }
    }
    if let Some(c) = &rep.cheaper_models {
        s.push_str(&super::cheaper::markdown(c));
    }
    let _ = writeln!(s, "\n## Fracture patterns\n");
    let _ = writeln!(s, "| pattern | cases |\n| --- | --- |");
    for (p, n) in &rep.stats.patterns {
        let _ = writeln!(s, "| {p} | {n} |");
    }
    let _ = writeln!(s, "\n## Charts\n");
    for (stem, caption, r) in charts {
        match r {
            Ok(_) => {
                let _ = writeln!(
                    s,
                    "{caption} ([PNG](charts/{stem}.png))\n\n![{stem}](charts/{stem}.svg)\n"
                );
            }
            Err(e) => {
                let _ = writeln!(s, "- `{stem}` not drawn: {e}\n");
            }
        }
    }
    s
}

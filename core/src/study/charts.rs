//! Charts over a finished study: speed against accuracy, the stability map, mesh dependence.
//!
//! Every chart is written as SVG + PNG, with a CSV of the figures behind it, into an
//! output folder (default `<study>/charts/`). The pure parts (Pareto front, Richardson
//! extrapolation, initial stiffness, Hertz, classification) are public for tests.
//!
//! Definitions.
//! * **Element size** h = (6 sqrt 2 V / n_tets)^(1/3) \[m\]: the edge of a regular tet of the
//!   mean tet volume (from `summary.json["model"]`).
//! * **Initial stiffness** k_0 [N/m]: least-squares slope of the force against the tool
//!   approach over the history rows before the peak whose force lies in
//!   [0.1 F_max, 0.4 F_max] (past the first contact, before damage spreads).
//! * **Reference**: with at least 3 distinct element sizes, the Richardson extrapolation
//!   q(h) = q_inf + C h^p through the three finest sizes (sizes within 5 % count as one;
//!   each size represented by its case with the smallest time step); otherwise, or when
//!   the values are not monotone in h or q_inf has the other sign than the finest value
//!   (no physical limit), the finest case. Accuracy = relative
//!   error |q - q_ref| / |q_ref|.
//! * **Hertz** (a sphere between two rigid tools: both first tools platens or spheres, and
//!   the grain volume within 15 % of pi d^3 / 6: a coarse faceted sphere loses up to about
//!   13 %): two contacts in series, each F = (4/3) E* sqrt(R_i) D_i^1.5 with
//!   1/R_i = 2/d + 1/R_tool,i (0 for a platen), E* = E/(1 - nu^2), D = D_1 + D_2 the total
//!   approach; between platens F_H(D) = (sqrt 2 / 3) E* sqrt(d/2) D^1.5; error =
//!   |F(D_0.4) - F_H(D_0.4)| / F_H(D_0.4) at D_0.4 = the approach at 0.4 F_max (the end of
//!   the stiffness window).
//! * **Model variant** (from the scene as run): `continuum` (`cohesive.region = "none"`, the
//!   default), `extrinsic` (`cohesive.insertion = "extrinsic"`), `intrinsic` (CIEs on every
//!   interior facet, `region = "all"`) or `region-limited` (intrinsic CIEs in a box, sphere,
//!   element set or between two sets). Each chart draws one series per variant (and per
//!   `solver.safety_factor` when a variant has several), plus the Pareto front over all.
//! * **Reference model**: the peak-force reference is taken over the `intrinsic` cases
//!   (the full FDEM model) when there are any, else over all cases; with any case stopped
//!   by its breakage criteria, cases that ran to their travel bound instead have no
//!   breakage force and are left out of the peak-force figures. The initial-stiffness
//!   reference is taken over the `continuum` cases when there are any (before cracking
//!   the grain is elastic; intrinsic CIEs add a compliance that grows as h falls).
//! * **Continuum peak force** (the cheapest model, which cannot break): the energy
//!   criterion of the report's "Cheaper models" section, F_pred = the force at which
//!   the continuum's stored elastic energy E_S + E_E first reaches E_c, with E_c =
//!   max(E_S + E_E) of the reference model's finest case (smallest h, then smallest dt).
//!   Calibrated on that one case: an in-sample figure for it.
//! * **Stability classes**: `failed` (the solver stopped the run: non-finite values,
//!   inverted element, excessive penetration, or another error, the cause from the
//!   message); `energy_balance` (stopped by the energy-balance check, or its
//!   `max_balance_ratio` above `solver.energy_tolerance`); `quasi_static` (finished, but
//!   `max_quasi_static_ratio_before_peak` above 0.1, PHYSICS.md); `stable` otherwise.

use super::report::{collect, CaseRow};
use super::runner::CaseStatus;
use crate::analysis::chart::{Chart, Style};
use crate::error::{Error, Result};
use serde_json::Value as Json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Largest accepted E_K / internal energy before the peak (PHYSICS.md: 10 %).
pub const QUASI_STATIC_LIMIT: f64 = 0.1;
/// Force window of the initial stiffness, as fractions of F_max.
pub const STIFFNESS_WINDOW: (f64, f64) = (0.1, 0.4);

/// Indices of the Pareto-optimal points when both coordinates are minimised: no other
/// point is <= in both and < in one. Non-finite points are never on the front. Sorted by x.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let mut front: Vec<usize> = (0..points.len())
        .filter(|&i| ok(&points[i]))
        .filter(|&i| {
            let (xi, yi) = points[i];
            !points.iter().enumerate().any(|(j, &(xj, yj))| {
                j != i && ok(&(xj, yj)) && xj <= xi && yj <= yi && (xj < xi || yj < yi)
            })
        })
        .collect();
    front.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0));
    front
}

/// A Richardson extrapolation q(h) = q_inf + c h^p.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Richardson {
    /// Extrapolated value at h = 0 [unit of q].
    pub q_inf: f64,
    /// Observed order p [-].
    pub order: f64,
    /// Coefficient c [unit of q / m^p].
    pub c: f64,
}

/// Richardson extrapolation through three (h, q) pairs with distinct h > 0 (any order):
/// solves (q1 - q2)/(q2 - q3) = (h1^p - h2^p)/(h2^p - h3^p) for p in [0.05, 12] by
/// bisection (h1 < h2 < h3). `None` when the values are not monotone in h (no such p).
pub fn richardson(pts: [(f64, f64); 3]) -> Option<Richardson> {
    let mut p = pts;
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    let [(h1, q1), (h2, q2), (h3, q3)] = p;
    if !(h1 > 0.0 && h1 < h2 && h2 < h3) || q2 == q3 {
        return None;
    }
    let r = (q1 - q2) / (q2 - q3);
    // g(p) = (h1^p - h2^p)/(h2^p - h3^p) rises from 0+ to ... ; solve g(p) = r.
    let g = |e: f64| (h1.powf(e) - h2.powf(e)) / (h2.powf(e) - h3.powf(e)) - r;
    let (mut a, mut b) = (0.05, 12.0);
    let (ga, gb) = (g(a), g(b));
    if !(ga.is_finite() && gb.is_finite()) || ga * gb > 0.0 {
        return None;
    }
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if g(a) * g(m) <= 0.0 {
            b = m;
        } else {
            a = m;
        }
    }
    let order = 0.5 * (a + b);
    let c = (q1 - q2) / (h1.powf(order) - h2.powf(order));
    Some(Richardson {
        q_inf: q1 - c * h1.powf(order),
        order,
        c,
    })
}

/// Initial stiffness [N/m] of a force-approach curve (travel \[m\], force \[N\]): the
/// least-squares slope over the rows before the peak with force in
/// [`STIFFNESS_WINDOW`] x F_max. `None` with fewer than 2 such rows.
pub fn initial_stiffness(curve: &[(f64, f64)]) -> Option<f64> {
    let (ip, f_max) = peak(curve)?;
    let (lo, hi) = (STIFFNESS_WINDOW.0 * f_max, STIFFNESS_WINDOW.1 * f_max);
    let pts: Vec<(f64, f64)> = curve[..=ip]
        .iter()
        .copied()
        .filter(|p| p.1 >= lo && p.1 <= hi)
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Index and value of the first largest force.
fn peak(curve: &[(f64, f64)]) -> Option<(usize, f64)> {
    let mut ip = 0;
    for (i, p) in curve.iter().enumerate() {
        if p.1 > curve[ip].1 {
            ip = i;
        }
    }
    let f = curve.get(ip)?.1;
    (f > 0.0).then_some((ip, f))
}

/// The approach \[m\] at which the curve first reaches `force` \[N\] before its peak (linear
/// interpolation between rows).
pub fn approach_at_force(curve: &[(f64, f64)], force: f64) -> Option<f64> {
    let (ip, _) = peak(curve)?;
    for w in curve[..=ip].windows(2) {
        let ((x0, f0), (x1, f1)) = (w[0], w[1]);
        if f0 < force && f1 >= force {
            return Some(x0 + (force - f0) / (f1 - f0) * (x1 - x0));
        }
    }
    None
}

/// Hertz force \[N\] of an elastic sphere (radius `r` \[m\], Young's modulus `e` \[Pa\],
/// Poisson ratio `nu`) between two rigid platens at total approach `d` \[m\]:
/// F = (sqrt 2 / 3) E/(1 - nu^2) sqrt(R) D^1.5.
pub fn hertz_platens(e: f64, nu: f64, r: f64, d: f64) -> f64 {
    2f64.sqrt() / 3.0 * e / (1.0 - nu * nu) * r.sqrt() * d.max(0.0).powf(1.5)
}

/// Hertz force \[N\] of an elastic sphere (radius `r` \[m\], Young's modulus `e` \[Pa\],
/// Poisson ratio `nu`) between two rigid tools of curvatures `k_tools` [1/m] (0 for a
/// platen, 1/radius for a sphere) at total approach `d` \[m\]: the two contacts in series
/// of [`crate::analysis::hertz::HertzSeries`], equivalent radii 1/R_i = 1/r + k_i. Two
/// platens give [`hertz_platens`]. None for a non-physical input (see `HertzSeries`).
pub fn hertz_sphere(e: f64, nu: f64, r: f64, k_tools: [f64; 2], d: f64) -> Option<f64> {
    use crate::analysis::hertz::{equivalent_radius, rigid_contact_modulus, HertzSeries};
    let e_star = rigid_contact_modulus(e, nu).ok()?;
    let radii = [
        equivalent_radius(1.0 / r, k_tools[0]).ok()?,
        equivalent_radius(1.0 / r, k_tools[1]).ok()?,
    ];
    Some(HertzSeries::new(e_star, radii).ok()?.force(d))
}

/// Element size \[m\] from the grain volume [m^3] and the tet count: the edge of the
/// regular tet of the mean volume.
pub fn element_size(volume: f64, tets: f64) -> f64 {
    (6.0 * 2f64.sqrt() * volume / tets).cbrt()
}

/// Stability class of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum StabilityClass {
    /// Finished within every limit.
    Stable,
    /// E_K above [`QUASI_STATIC_LIMIT`] of the internal energy before the peak.
    QuasiStatic,
    /// The energy balance broke.
    EnergyBalance,
    /// The solver stopped the run for another cause.
    Failed,
}

impl StabilityClass {
    /// Short name used in the CSV and legends.
    pub fn name(self) -> &'static str {
        match self {
            StabilityClass::Stable => "stable",
            StabilityClass::QuasiStatic => "quasi_static_exceeded",
            StabilityClass::EnergyBalance => "energy_balance_broken",
            StabilityClass::Failed => "failed",
        }
    }
}

/// The cause named in a solver stop message.
pub fn stop_cause(message: &str) -> &'static str {
    let m = message.to_ascii_lowercase();
    if m.contains("energy balance") {
        "energy_balance"
    } else if m.contains("non-finite") {
        "non_finite"
    } else if m.contains("inverted element") {
        "inverted_element"
    } else if m.contains("excessive penetration") {
        "penetration"
    } else {
        "other"
    }
}

/// Classify a case from its status, its error message, `max_balance_ratio`,
/// `max_quasi_static_ratio_before_peak` and the energy tolerance (see the module docs).
pub fn classify(
    status: CaseStatus,
    message: Option<&str>,
    balance_ratio: Option<f64>,
    quasi_static_ratio: Option<f64>,
    energy_tolerance: f64,
) -> (StabilityClass, Option<&'static str>) {
    if status == CaseStatus::Damaged {
        // Its outputs do not read: nothing is known of its stability.
        return (StabilityClass::Failed, Some("damaged"));
    }
    if status == CaseStatus::Failed {
        let cause = stop_cause(message.unwrap_or(""));
        let class = if cause == "energy_balance" {
            StabilityClass::EnergyBalance
        } else {
            StabilityClass::Failed
        };
        return (class, Some(cause));
    }
    if balance_ratio.is_some_and(|b| b.is_nan() || b > energy_tolerance) {
        return (StabilityClass::EnergyBalance, None);
    }
    if quasi_static_ratio.is_some_and(|q| q.is_nan() || q > QUASI_STATIC_LIMIT) {
        return (StabilityClass::QuasiStatic, None);
    }
    (StabilityClass::Stable, None)
}

/// What the charts need of one case, beyond its report row.
#[derive(Debug, Clone)]
pub struct CaseData {
    /// The report row (status, message, f_max, sigma_f, curve, pattern, ...).
    pub row: CaseRow,
    /// Element size h \[m\] (see the module docs).
    pub h: Option<f64>,
    /// Tets.
    pub tets: Option<f64>,
    /// Time step used and its computed limit \[s\].
    pub dt: Option<(f64, f64)>,
    /// Largest |balance error| / E_W [-].
    pub balance_ratio: Option<f64>,
    /// Largest E_K / internal energy before the peak [-].
    pub quasi_static_ratio: Option<f64>,
    /// solver.energy_tolerance of the scene (default 0.05).
    pub energy_tolerance: f64,
    /// cohesive.law.k_n [Pa/m].
    pub k_n: Option<f64>,
    /// Young's modulus and Poisson ratio of a linear-elastic solid.
    pub elastic: Option<(f64, f64)>,
    /// contact.law.penalty_scale (default 1).
    pub penalty_scale: f64,
    /// Speed of tool 0 [m/s].
    pub tool_speed: Option<f64>,
    /// Curvatures 1/R [1/m] of the first two tools when both are platens (0) or spheres
    /// (caps, 1/radius); None otherwise (fewer tools, other shapes).
    pub tool_curvatures: Option<[f64; 2]>,
    /// The CIE model variant (see the module docs).
    pub variant: Variant,
    /// solver.safety_factor as run (summary `time_step.safety_factor`).
    pub safety_factor: Option<f64>,
}

/// The CIE model variant of a case (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Variant {
    /// Intrinsic CIEs on every interior facet.
    Intrinsic,
    /// Intrinsic CIEs on part of the interior facets.
    RegionLimited,
    /// Extrinsic insertion.
    Extrinsic,
    /// No CIEs.
    Continuum,
}

impl Variant {
    /// Short name used in the CSV and legends.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Intrinsic => "intrinsic",
            Variant::RegionLimited => "region-limited",
            Variant::Extrinsic => "extrinsic",
            Variant::Continuum => "continuum",
        }
    }

    /// The variant of a scene's `[cohesive]` table (`None`: no table, the continuum).
    pub fn of_scene(cohesive: Option<&toml::Value>) -> Variant {
        let Some(c) = cohesive else {
            return Variant::Continuum;
        };
        if c.get("insertion").and_then(|v| v.as_str()) == Some("extrinsic") {
            return Variant::Extrinsic;
        }
        match c.get("region") {
            None => Variant::Continuum,
            Some(toml::Value::String(r)) if r == "none" => Variant::Continuum,
            Some(toml::Value::String(r)) if r == "all" => Variant::Intrinsic,
            Some(_) => Variant::RegionLimited,
        }
    }
}

fn num(v: Option<&toml::Value>) -> Option<f64> {
    v.and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
}

/// Read every finished case of the study in `dir`.
pub fn load_cases(dir: &Path) -> Result<Vec<CaseData>> {
    let rows = collect(dir)?;
    let mut out = Vec::with_capacity(rows.len());
    for row in rows {
        let cdir = dir.join("cases").join(&row.id);
        let s: Option<Json> = std::fs::read_to_string(cdir.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let g = |path: &[&str]| {
            let mut v = s.as_ref()?;
            for k in path {
                v = v.get(*k)?;
            }
            v.as_f64()
        };
        let tets = g(&["model", "tets"]);
        let h = match (g(&["model", "volume"]), tets) {
            (Some(v), Some(n)) if v > 0.0 && n > 0.0 => Some(element_size(v, n)),
            _ => None,
        };
        let dt = g(&["time_step", "used"]).zip(g(&["time_step", "critical"]));
        // The scene as run (the case's own when the run did not start).
        let scene: Option<toml::Table> = ["scene.toml", "case.toml"].iter().find_map(|f| {
            std::fs::read_to_string(cdir.join(f))
                .ok()
                .and_then(|t| toml::from_str(&t).ok())
        });
        let at = |path: &[&str]| {
            let mut v: &toml::Value = scene.as_ref()?.get(path[0])?;
            for k in &path[1..] {
                v = v.get(*k)?;
            }
            Some(v)
        };
        let elastic = num(at(&["material", "solid", "youngs_modulus"])).zip(num(at(&[
            "material",
            "solid",
            "poisson_ratio",
        ])));
        let tools = at(&["tools"]).and_then(|t| t.as_array());
        let tool_speed = tools
            .and_then(|t| t.first())
            .and_then(|t| t.get("motion")?.get("velocity")?.as_array().cloned())
            .map(|v| {
                v.iter()
                    .map(|c| num(Some(c)).unwrap_or(0.0).powi(2))
                    .sum::<f64>()
                    .sqrt()
            });
        let curvature = |t: &toml::Value| -> Option<f64> {
            let shape = t.get("shape")?;
            match shape.get("type")?.as_str()? {
                "platen" => Some(0.0),
                "sphere" => num(shape.get("radius"))
                    .filter(|r| r.is_finite() && *r > 0.0)
                    .map(|r| 1.0 / r),
                _ => None,
            }
        };
        let tool_curvatures = tools
            .filter(|t| t.len() >= 2)
            .and_then(|t| Some([curvature(&t[0])?, curvature(&t[1])?]));
        out.push(CaseData {
            h,
            tets,
            dt,
            balance_ratio: g(&["max_balance_ratio"]),
            quasi_static_ratio: g(&["max_quasi_static_ratio_before_peak"]),
            energy_tolerance: num(at(&["solver", "energy_tolerance"])).unwrap_or(0.05),
            k_n: num(at(&["cohesive", "law", "k_n"])),
            elastic,
            penalty_scale: num(at(&["contact", "law", "penalty_scale"])).unwrap_or(1.0),
            tool_speed,
            tool_curvatures,
            variant: Variant::of_scene(at(&["cohesive"])),
            safety_factor: g(&["time_step", "safety_factor"]),
            row,
        });
    }
    Ok(out)
}

/// A CSV table: header and rows of cells.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, one cell per column.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    fn new(header: &[&str]) -> Self {
        Table {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }
    /// CSV text (cells with a comma or quote are quoted).
    pub fn to_csv(&self) -> String {
        let cell = |c: &str| {
            if c.contains(',') || c.contains('"') || c.contains('\n') {
                format!("\"{}\"", c.replace('"', "\"\""))
            } else {
                c.to_string()
            }
        };
        let mut s = String::new();
        let line = |v: &[String]| v.iter().map(|c| cell(c)).collect::<Vec<_>>().join(",");
        let _ = writeln!(s, "{}", line(&self.header));
        for r in &self.rows {
            let _ = writeln!(s, "{}", line(r));
        }
        s
    }
}

fn cell(v: Option<f64>) -> String {
    v.map(|x| format!("{x:e}")).unwrap_or_else(|| "n/a".into())
}

/// Files written by a chart command.
#[derive(Debug, Clone, Default)]
pub struct Written {
    /// CSV files.
    pub csv: Vec<PathBuf>,
    /// Chart stems (`<stem>.svg` and `<stem>.png`).
    pub charts: Vec<PathBuf>,
    /// Notes for the user (what reference was used, charts left out and why).
    pub notes: Vec<String>,
}

fn write_csv(out: &Path, name: &str, t: &Table, w: &mut Written) -> Result<()> {
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let p = out.join(name);
    crate::io::atomic_write(&p, t.to_csv().as_bytes())?;
    w.csv.push(p);
    Ok(())
}

fn write_chart(out: &Path, stem: &str, c: Chart, w: &mut Written) -> Result<()> {
    let base = out.join(stem);
    c.write(&base)?;
    w.charts.push(base);
    Ok(())
}

/// Per-case accuracy figures of the speed-accuracy chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Accuracy {
    /// Case id.
    pub id: String,
    /// Legend series: the variant, with the safety factor when the variant has several.
    pub series: String,
    /// Model variant.
    pub variant: Variant,
    /// Wall time \[s\].
    pub wall: f64,
    /// Element size \[m\].
    pub h: Option<f64>,
    /// F_max \[N\] of the run (for the continuum: the energy-criterion prediction).
    pub f_max: Option<f64>,
    /// Relative error of F_max against the reference [-].
    pub f_err: Option<f64>,
    /// Initial stiffness [N/m].
    pub k0: Option<f64>,
    /// Relative error of k_0 [-].
    pub k_err: Option<f64>,
    /// Relative error against Hertz at the end of the stiffness window [-].
    pub hertz_err: Option<f64>,
    /// At least one CIE failed (for the continuum: the prediction exists).
    pub broke: bool,
    /// Largest E_K / internal energy before the peak [-] (above
    /// [`QUASI_STATIC_LIMIT`]: the run was not quasi-static).
    pub quasi_static_ratio: Option<f64>,
}

/// The reference value of `q` over cases (h, dt, q): Richardson through the three finest
/// sizes when there are 3 or more (each size by its case of smallest dt), else the value
/// of the finest case (smallest h, then smallest dt). Returns the value and a note.
pub fn reference(values: &[(f64, f64, f64)]) -> Option<(f64, String)> {
    let by_h = by_size(values);
    let finest = *by_h.first()?;
    if by_h.len() >= 3 {
        let fit = richardson([
            (by_h[0].0, by_h[0].2),
            (by_h[1].0, by_h[1].2),
            (by_h[2].0, by_h[2].2),
        ]);
        if let Some(r) = fit.filter(|r| r.q_inf * finest.2 <= 0.0) {
            return Some((
                finest.2,
                format!(
                    "Richardson extrapolation over h = {:.4e}, {:.4e}, {:.4e} m (values {:.5e}, {:.5e}, {:.5e}) changes sign (q_inf = {:.4e}, p = {:.3}): rejected, the finest case is the reference",
                    by_h[0].0, by_h[1].0, by_h[2].0, by_h[0].2, by_h[1].2, by_h[2].2, r.q_inf, r.order
                ),
            ));
        }
        if let Some(r) = fit {
            return Some((
                r.q_inf,
                format!(
                    "Richardson extrapolation over h = {:.4e}, {:.4e}, {:.4e} m (values {:.5e}, {:.5e}, {:.5e}): q_inf = {:.6e}, observed order p = {:.3}",
                    by_h[0].0, by_h[1].0, by_h[2].0, by_h[0].2, by_h[1].2, by_h[2].2, r.q_inf, r.order
                ),
            ));
        }
        return Some((
            finest.2,
            format!(
                "{} element sizes but not monotone in h (values {}): the finest case (h = {:.4e} m) is the reference",
                by_h.len(),
                by_h.iter().map(|b| format!("{:.5e}", b.2)).collect::<Vec<_>>().join(", "),
                finest.0
            ),
        ));
    }
    Some((
        finest.2,
        format!(
            "fewer than 3 element sizes ({}): the finest case (h = {:.4e} m) is the reference, no extrapolation",
            by_h.len(),
            finest.0
        ),
    ))
}

/// One (h, dt, q) per element size (sizes within 5 % are one; the case of the smallest
/// dt represents it), sorted by h.
fn by_size(values: &[(f64, f64, f64)]) -> Vec<(f64, f64, f64)> {
    let mut by_h: Vec<(f64, f64, f64)> = Vec::new();
    for &(h, dt, q) in values.iter().filter(|v| v.2.is_finite() && v.0 > 0.0) {
        match by_h
            .iter_mut()
            .find(|b| (b.0 - h).abs() <= 0.05 * h.abs().max(b.0.abs()))
        {
            Some(b) if dt < b.1 => *b = (h, dt, q),
            Some(_) => {}
            None => by_h.push((h, dt, q)),
        }
    }
    by_h.sort_by(|a, b| a.0.total_cmp(&b.0));
    by_h
}

fn rel(q: Option<f64>, r: Option<f64>) -> Option<f64> {
    let (q, r) = (q?, r?);
    (r != 0.0).then(|| ((q - r) / r).abs())
}

/// Legend series of each case: its variant, with `, safety X` when cases of the same
/// variant ran with different safety factors.
pub fn series_names(cases: &[&CaseData]) -> Vec<String> {
    cases
        .iter()
        .map(|c| {
            let several = cases
                .iter()
                .any(|o| o.variant == c.variant && o.safety_factor != c.safety_factor);
            match (several, c.safety_factor) {
                (true, Some(sf)) => format!("{}, safety {sf}", c.variant.name()),
                _ => c.variant.name().to_string(),
            }
        })
        .collect()
}

/// Time step used \[s\] (infinite when unknown, so a known one is always preferred).
fn dt_of(c: &CaseData) -> f64 {
    c.dt.map(|d| d.0).unwrap_or(f64::INFINITY)
}

/// Peak force \[N\] of a continuum case by the energy criterion with critical stored
/// elastic energy `e_c` \[J\]: the force at which E_S + E_E first reaches it (`None` if
/// the history never does).
pub fn energy_criterion_force(row: &CaseRow, e_c: f64) -> Option<f64> {
    let level: Vec<f64> = row.energy_curve.iter().map(|p| p.1.e_s + p.1.e_e).collect();
    let force: Vec<f64> = row
        .energy_curve
        .iter()
        .zip(&row.curve)
        .map(|(_, c)| c.1)
        .collect();
    if level.len() != force.len() {
        return None;
    }
    crate::analysis::surrogate::force_at_level(&level, &force, e_c)
        .ok()
        .flatten()
}

/// The run stopped on its breakage criteria (summary `stop_reason = "breakage"`).
fn stopped_by_breakage(c: &CaseData) -> bool {
    c.row.stop_reason.as_deref() == Some("breakage")
}

/// Compute the accuracy of every finished case; notes say which references were used.
pub fn speed_accuracy(cases: &[CaseData]) -> (Vec<Accuracy>, Vec<String>) {
    let ok: Vec<&CaseData> = cases
        .iter()
        .filter(|c| c.row.status == CaseStatus::Ok)
        .collect();
    let series = series_names(&ok);
    let k0: Vec<Option<f64>> = ok.iter().map(|c| initial_stiffness(&c.row.curve)).collect();
    let mut notes = Vec::new();
    let has_intrinsic = ok.iter().any(|c| c.variant == Variant::Intrinsic);
    let in_ref = |c: &CaseData| !has_intrinsic || c.variant == Variant::Intrinsic;
    notes.push(if has_intrinsic {
        format!(
            "reference model: intrinsic ({} case(s)); the other variants are measured against it",
            ok.iter().filter(|c| in_ref(c)).count()
        )
    } else {
        "no intrinsic case: the reference is taken over all cases".into()
    });
    // With any case stopped by breakage, only those have a breakage force; the others
    // (stopped by the travel bound) are left out of the peak-force figures.
    let any_breakage = ok.iter().any(|c| stopped_by_breakage(c));
    let counts = |c: &CaseData| !any_breakage || stopped_by_breakage(c);
    let unbroken: Vec<&str> = ok
        .iter()
        .filter(|c| c.variant != Variant::Continuum && !counts(c))
        .map(|c| c.row.id.as_str())
        .collect();
    if !unbroken.is_empty() {
        notes.push(format!(
            "not broken within the travel (F_max is no breakage force, left out of the peak-force figures): {}",
            unbroken.join(", ")
        ));
    }
    let f_vals: Vec<(f64, f64, f64)> = ok
        .iter()
        .filter(|c| in_ref(c) && counts(c))
        .filter_map(|c| Some((c.h?, dt_of(c), c.row.f_max?)))
        .collect();
    // The stiffness before cracking is the elastic one: the continuum is its reference
    // model when present (intrinsic CIEs add a compliance that grows as h falls).
    let has_continuum = ok.iter().any(|c| c.variant == Variant::Continuum);
    let in_k_ref = |c: &CaseData| {
        if has_continuum {
            c.variant == Variant::Continuum
        } else {
            in_ref(c)
        }
    };
    if has_continuum {
        notes.push("initial stiffness reference model: continuum (the elastic stiffness)".into());
    }
    let k_vals: Vec<(f64, f64, f64)> = ok
        .iter()
        .zip(&k0)
        .filter(|(c, _)| in_k_ref(c))
        .filter_map(|(c, k)| Some((c.h?, dt_of(c), (*k)?)))
        .collect();
    let f_ref = reference(&f_vals).map(|(v, n)| {
        notes.push(format!("peak force: {n}"));
        v
    });
    let k_ref = reference(&k_vals).map(|(v, n)| {
        notes.push(format!("initial stiffness: {n}"));
        v
    });
    // Each variant's own mesh convergence, for the notes.
    for v in [
        Variant::Intrinsic,
        Variant::RegionLimited,
        Variant::Extrinsic,
        Variant::Continuum,
    ] {
        let vals: Vec<(f64, f64, f64)> = ok
            .iter()
            .filter(|c| c.variant == v && counts(c))
            .filter_map(|c| Some((c.h?, dt_of(c), c.row.f_max?)))
            .collect();
        if v != Variant::Continuum && !vals.is_empty() {
            if let Some((_, n)) = reference(&vals) {
                notes.push(format!("{} F_max over h (own convergence): {n}", v.name()));
            }
        }
    }
    // The energy criterion's E_c: the finest reference case.
    let finest = ok
        .iter()
        .filter(|c| in_ref(c) && counts(c) && c.h.is_some() && c.variant != Variant::Continuum)
        .min_by(|a, b| {
            let (ha, hb) = (a.h.unwrap_or(f64::INFINITY), b.h.unwrap_or(f64::INFINITY));
            ha.total_cmp(&hb).then(dt_of(a).total_cmp(&dt_of(b)))
        });
    let e_c = finest.and_then(|c| c.row.max_stored_elastic.map(|e| (e, c.row.id.clone())));
    let mut predicted = 0;
    let mut hertz_cases = 0;
    let acc = ok
        .iter()
        .zip(&k0)
        .zip(series)
        .map(|((c, &k), series)| {
            let hertz_err = (|| {
                let d = c.row.d?;
                let (e, nu) = c.elastic?;
                let v = c.row.volume?;
                let sphere = std::f64::consts::PI / 6.0 * d.powi(3);
                let k_tools = c.tool_curvatures?;
                if ((v - sphere) / sphere).abs() > 0.15 {
                    return None;
                }
                let (_, f_max) = peak(&c.row.curve)?;
                let f1 = STIFFNESS_WINDOW.1 * f_max;
                let d1 = approach_at_force(&c.row.curve, f1)?;
                let fh = hertz_sphere(e, nu, d / 2.0, k_tools, d1)?;
                (fh > 0.0).then(|| ((f1 - fh) / fh).abs())
            })();
            if hertz_err.is_some() {
                hertz_cases += 1;
            }
            let (f_max, broke) = if has_intrinsic && c.variant == Variant::Continuum {
                let f = e_c
                    .as_ref()
                    .and_then(|(e, _)| energy_criterion_force(&c.row, *e));
                if f.is_some() {
                    predicted += 1;
                }
                (f, f.is_some())
            } else if counts(c) {
                (c.row.f_max, c.row.broke())
            } else {
                (None, false)
            };
            Accuracy {
                id: c.row.id.clone(),
                series,
                variant: c.variant,
                wall: c.row.wall_seconds.unwrap_or(f64::NAN),
                h: c.h,
                f_max,
                f_err: rel(f_max, f_ref),
                k0: k,
                k_err: rel(k, k_ref),
                hertz_err,
                broke,
                quasi_static_ratio: c.quasi_static_ratio,
            }
        })
        .collect();
    let n_cont = ok
        .iter()
        .filter(|c| has_intrinsic && c.variant == Variant::Continuum)
        .count();
    if n_cont > 0 {
        notes.push(match &e_c {
            Some((e, id)) => format!(
                "continuum peak force: energy criterion, E_c = {e:.4e} J (max E_S + E_E of {id}); reached by {predicted} of {n_cont} continuum case(s)"
            ),
            None => "continuum peak force: no reference case with a stored elastic energy, no prediction".into(),
        });
    }
    if hertz_cases > 0 {
        notes.push(format!(
            "Hertz (sphere between two platens or rigid spheres) applies to {hertz_cases} case(s): force error at the approach of 0.4 F_max"
        ));
    } else {
        notes.push("Hertz does not apply to any case (needs a sphere between two platens or rigid spheres and a linear-elastic solid)".into());
    }
    (acc, notes)
}

/// Write the accuracy CSV and the accuracy-against-wall-time charts (peak force, initial
/// stiffness, Hertz where it applies), one series per model variant, each with its Pareto
/// front over all cases, into `out`.
pub fn write_speed_accuracy(study_dir: &Path, out: &Path) -> Result<Written> {
    let cases = load_cases(study_dir)?;
    let (acc, notes) = speed_accuracy(&cases);
    let mut w = Written {
        notes,
        ..Default::default()
    };
    type Metric = (&'static str, &'static str, fn(&Accuracy) -> Option<f64>);
    let metrics: [Metric; 3] = [
        ("peak_force", "peak force", |a| a.f_err),
        ("initial_stiffness", "initial stiffness", |a| a.k_err),
        ("hertz", "force against Hertz", |a| a.hertz_err),
    ];
    let fronts: Vec<Vec<usize>> = metrics
        .iter()
        .map(|(_, _, g)| {
            let pts: Vec<(f64, f64)> = acc
                .iter()
                .map(|a| (a.wall, g(a).unwrap_or(f64::NAN)))
                .collect();
            pareto_front(&pts)
        })
        .collect();
    let mut t = Table::new(&[
        "id",
        "h [m]",
        "wall [s]",
        "F_max [N]",
        "F_max rel. error [-]",
        "k0 [N/m]",
        "k0 rel. error [-]",
        "Hertz rel. error [-]",
        "pareto peak force",
        "pareto initial stiffness",
        "pareto hertz",
        "variant",
        "series",
        "broke",
        "max quasi-static ratio [-]",
    ]);
    for (i, a) in acc.iter().enumerate() {
        let mut r = vec![
            a.id.clone(),
            cell(a.h),
            cell(Some(a.wall)),
            cell(a.f_max),
            cell(a.f_err),
            cell(a.k0),
            cell(a.k_err),
            cell(a.hertz_err),
        ];
        for f in &fronts {
            r.push(if f.contains(&i) { "yes" } else { "no" }.into());
        }
        r.push(a.variant.name().into());
        r.push(a.series.clone());
        r.push(if a.broke { "yes" } else { "no" }.into());
        r.push(cell(a.quasi_static_ratio));
        t.rows.push(r);
    }
    write_csv(out, "speed_accuracy.csv", &t, &mut w)?;
    let mut names: Vec<(Variant, String)> =
        acc.iter().map(|a| (a.variant, a.series.clone())).collect();
    names.sort();
    names.dedup();
    for ((stem, what, g), front) in metrics.iter().zip(&fronts) {
        let shown = |a: &Accuracy| {
            let y = 100.0 * g(a)?;
            (a.wall > 0.0 && a.wall.is_finite() && y.is_finite()).then_some((a.wall, y))
        };
        let n = acc.iter().filter_map(shown).count();
        if n < 2 {
            w.notes.push(format!(
                "speed_accuracy_{stem} not drawn: {n} case(s) with a value"
            ));
            continue;
        }
        let mut c = Chart::new(
            &format!("Accuracy of the {what} against wall time"),
            "wall time [s]",
            &format!("relative error of the {what} [%]"),
        )
        .log_x()
        .log_y();
        for (_, name) in &names {
            let (xs, ys): (Vec<f64>, Vec<f64>) = acc
                .iter()
                .filter(|a| &a.series == name)
                .filter_map(shown)
                // A zero error (the reference case itself) cannot be drawn on a log axis.
                .map(|(x, y)| (x, y.max(1e-3)))
                .unzip();
            if !xs.is_empty() {
                c = c.series(name, &xs, &ys, Style::Markers);
            }
        }
        let (fx, fy): (Vec<f64>, Vec<f64>) = front
            .iter()
            .filter_map(|&i| shown(&acc[i]))
            .map(|(x, y)| (x, y.max(1e-3)))
            .unzip();
        c = c.series("Pareto front", &fx, &fy, Style::LineMarkers);
        write_chart(out, &format!("speed_accuracy_{stem}"), c, &mut w)?;
    }
    Ok(w)
}

/// Write the stability CSV (one row per case: features, class, cause) and one map per
/// varied feature (the feature on x, the health index on y, one marker per class).
/// Health index = max(balance ratio / energy tolerance, quasi-static ratio / 0.1): 1 is the
/// limit. Damaged cases (an output does not read) are left out.
pub fn write_stability(study_dir: &Path, out: &Path) -> Result<Written> {
    let cases = load_cases(study_dir)?;
    let mut w = Written::default();
    let mut t = Table::new(&[
        "id",
        "label",
        "dt/dt_crit [-]",
        "dt [s]",
        "k_n [Pa/m]",
        "k_n h/E [-]",
        "penalty_scale [-]",
        "tool speed [m/s]",
        "max balance ratio [-]",
        "max quasi-static ratio [-]",
        "health index [-]",
        "class",
        "cause",
        "message",
    ]);
    let mut classified = Vec::new();
    // A damaged case (an output does not read) says nothing of stability: left out.
    for c in cases.iter().filter(|c| c.row.status != CaseStatus::Damaged) {
        let (class, cause) = classify(
            c.row.status,
            c.row.message.as_deref(),
            c.balance_ratio,
            c.quasi_static_ratio,
            c.energy_tolerance,
        );
        let health = match (c.balance_ratio, c.quasi_static_ratio) {
            (None, None) => None,
            (b, q) => Some(
                (b.unwrap_or(0.0) / c.energy_tolerance).max(q.unwrap_or(0.0) / QUASI_STATIC_LIMIT),
            ),
        };
        let kn_rel = match (c.k_n, c.elastic, c.h) {
            (Some(k), Some((e, _)), Some(h)) => Some(k * h / e),
            _ => None,
        };
        let features = [
            c.dt.map(|(u, cr)| u / cr),
            c.k_n,
            Some(c.penalty_scale),
            c.tool_speed,
        ];
        t.rows.push(vec![
            c.row.id.clone(),
            c.row.label.clone(),
            cell(features[0]),
            cell(c.dt.map(|d| d.0)),
            cell(c.k_n),
            cell(kn_rel),
            cell(Some(c.penalty_scale)),
            cell(c.tool_speed),
            cell(c.balance_ratio),
            cell(c.quasi_static_ratio),
            cell(health),
            class.name().into(),
            cause.unwrap_or("").into(),
            c.row.message.clone().unwrap_or_default(),
        ]);
        // A stopped run's summary lacks the row that crossed the limit: draw it at >= 1.
        let health = if c.row.status == CaseStatus::Failed {
            Some(health.unwrap_or(1.0).max(1.0))
        } else {
            health
        };
        classified.push((features, health, class));
    }
    write_csv(out, "stability.csv", &t, &mut w)?;
    let names = [
        ("dt", "time step / computed limit dt/dt_crit [-]"),
        ("k_n", "CIE normal stiffness k_n [Pa/m]"),
        ("penalty", "contact penalty scale [-]"),
        ("speed", "tool speed [m/s]"),
    ];
    for (k, (stem, label)) in names.iter().enumerate() {
        let vals: Vec<f64> = classified.iter().filter_map(|c| c.0[k]).collect();
        let distinct = vals
            .iter()
            .any(|v| (v - vals[0]).abs() > 1e-9 * vals[0].abs());
        if vals.len() < 2 || !distinct {
            continue;
        }
        let c = Chart::new(
            &format!(
                "Stability map: {}",
                label.split(" [").next().unwrap_or(label)
            ),
            label,
            "health index max(balance/tol, E_K/E_int / 0.1) [-]",
        )
        .log_x()
        .log_y();
        let pts: Vec<(f64, f64, StabilityClass)> = classified
            .iter()
            .filter_map(|c| Some((c.0[k]?, c.1.unwrap_or(1.0).max(1e-4), c.2)))
            .filter(|p| p.0 > 0.0)
            .collect();
        let (c, any) = class_series(c, &pts);
        if any {
            write_chart(out, &format!("stability_{stem}"), c, &mut w)?;
        }
    }
    // Two-parameter maps, where the study varied two parameters jointly (a product axis).
    for k in 0..names.len() {
        for l in k + 1..names.len() {
            // Only what the log axes can show decides and is drawn.
            let pts: Vec<([f64; 2], StabilityClass)> = classified
                .iter()
                .filter_map(|c| Some(([c.0[k]?, c.0[l]?], c.2)))
                .filter(|(p, _)| p.iter().all(|v| v.is_finite() && *v > 0.0))
                .collect();
            if !varies_jointly(&pts.iter().map(|p| p.0).collect::<Vec<_>>()) {
                continue;
            }
            let (xl, yl) = (names[k].1, names[l].1);
            let c = Chart::new(
                &format!(
                    "Stability map: {} and {}",
                    xl.split(" [").next().unwrap_or(xl),
                    yl.split(" [").next().unwrap_or(yl)
                ),
                xl,
                yl,
            )
            .log_x()
            .log_y();
            let xy: Vec<(f64, f64, StabilityClass)> =
                pts.iter().map(|p| (p.0[0], p.0[1], p.1)).collect();
            let (c, _) = class_series(c, &xy);
            let stem = format!("stability_{}_{}", names[k].0, names[l].0);
            write_chart(out, &stem, c, &mut w)?;
        }
    }
    Ok(w)
}

/// One marker series per stability class (in the order stable, quasi-static, energy
/// balance, failed) of the points (x, y, class) on `c`; a class with no point gets no
/// series, and each class keeps its own colour and marker shape (its slot in that
/// order) on every map. Also returns whether any series was added.
fn class_series(mut c: Chart, pts: &[(f64, f64, StabilityClass)]) -> (Chart, bool) {
    let mut any = false;
    for (slot, class) in [
        StabilityClass::Stable,
        StabilityClass::QuasiStatic,
        StabilityClass::EnergyBalance,
        StabilityClass::Failed,
    ]
    .into_iter()
    .enumerate()
    {
        let (xs, ys): (Vec<f64>, Vec<f64>) = pts
            .iter()
            .filter(|p| p.2 == class)
            .map(|p| (p.0, p.1))
            .unzip();
        if !xs.is_empty() {
            c = c.series_in_slot(class.name(), &xs, &ys, Style::Markers, slot);
            any = true;
        }
    }
    (c, any)
}

/// Do the points (values of two parameters, one point per case) vary the two jointly?
/// True when each parameter takes at least two distinct values and the points are not a
/// cross: there is no reference (x0, y0) with every point at x0 or at y0. A one-at-a-time
/// sweep from a reference is a cross; a product of two or more values of each is not.
/// Neither the order of the points nor that of the two parameters matters. Values within
/// 1e-9 relative count as one; call it with finite values only.
pub fn varies_jointly(points: &[[f64; 2]]) -> bool {
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
    let distinct = |k: usize| {
        let mut d: Vec<f64> = Vec::new();
        for p in points {
            if !d.iter().any(|&u| same(u, p[k])) {
                d.push(p[k]);
            }
        }
        d
    };
    let (xs, ys) = (distinct(0), distinct(1));
    if xs.len() < 2 || ys.len() < 2 {
        return false;
    }
    let cross = |x0: f64, y0: f64| points.iter().all(|p| same(p[0], x0) || same(p[1], y0));
    !xs.iter().any(|&x0| ys.iter().any(|&y0| cross(x0, y0)))
}

/// Write the mesh-dependence CSV (h, sigma_f, fragments, pattern, variant per finished
/// case) and two charts against the element size, one series per model variant (the
/// continuum, which cannot break, is left out): `mesh_dependence` (sigma_f) and
/// `mesh_dependence_fragments` (fragment count). The notes give each variant's sigma_f
/// convergence over h (Richardson with 3 or more sizes, see [`reference`](fn@reference)) and its
/// pattern classes by size.
pub fn write_mesh_dependence(study_dir: &Path, out: &Path) -> Result<Written> {
    let cases = load_cases(study_dir)?;
    let mut w = Written::default();
    let mut t = Table::new(&[
        "id",
        "h [m]",
        "tets",
        "sigma_f [Pa]",
        "failed CIEs",
        "pattern",
        "fragments",
        "variant",
        "series",
        "broke",
        "wall [s]",
    ]);
    let ok: Vec<&CaseData> = cases
        .iter()
        .filter(|c| c.row.status == CaseStatus::Ok)
        .collect();
    let series = series_names(&ok);
    // As in `speed_accuracy`: with any case stopped by breakage, only those have a sigma_f.
    let any_breakage = ok.iter().any(|c| stopped_by_breakage(c));
    let counts = |c: &CaseData| !any_breakage || stopped_by_breakage(c);
    let pattern = |c: &CaseData| {
        c.row
            .fragments
            .pattern
            .clone()
            .unwrap_or_else(|| "n/a".into())
    };
    for (c, s) in ok.iter().zip(&series) {
        t.rows.push(vec![
            c.row.id.clone(),
            cell(c.h),
            cell(c.tets),
            cell(c.row.sigma_f),
            cell(c.row.failed_cies),
            pattern(c),
            cell(c.row.fragments.count),
            c.variant.name().into(),
            s.clone(),
            if c.variant != Variant::Continuum && counts(c) {
                "yes"
            } else {
                "no"
            }
            .into(),
            cell(c.row.wall_seconds),
        ]);
    }
    write_csv(out, "mesh_dependence.csv", &t, &mut w)?;
    let mut names: Vec<(Variant, String)> = ok
        .iter()
        .zip(&series)
        .filter(|(c, _)| c.variant != Variant::Continuum)
        .map(|(c, s)| (c.variant, s.clone()))
        .collect();
    names.sort();
    names.dedup();
    // The points of one series, sorted by h (so the line shows the trend).
    let points = |name: &str, y: &dyn Fn(&CaseData) -> Option<f64>| -> (Vec<f64>, Vec<f64>) {
        let mut p: Vec<(f64, f64)> = ok
            .iter()
            .zip(&series)
            .filter(|(c, s)| s.as_str() == name && c.variant != Variant::Continuum)
            .filter_map(|(c, _)| Some((c.h? * 1e3, y(c)?)))
            .collect();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        p.into_iter().unzip()
    };
    let sigma = |c: &CaseData| c.row.sigma_f.filter(|_| counts(c)).map(|s| s / 1e6);
    let count = |c: &CaseData| c.row.fragments.count;
    let mut drawn = [0usize; 2];
    let mut chart = Chart::new(
        "Breakage stress against element size",
        "element size h [mm]",
        "σ_f [MPa]",
    );
    let mut frag = Chart::new(
        "Fragments against element size",
        "element size h [mm]",
        "fragments [-]",
    );
    for (v, name) in &names {
        let (xs, ys) = points(name, &sigma);
        drawn[0] += xs.len();
        if !xs.is_empty() {
            chart = chart.series(name, &xs, &ys, Style::LineMarkers);
        }
        let (xs, ys) = points(name, &count);
        drawn[1] += xs.len();
        if !xs.is_empty() {
            frag = frag.series(name, &xs, &ys, Style::LineMarkers);
        }
        // Convergence and patterns of this series (the smallest dt per size).
        let vals: Vec<(f64, f64, f64)> = ok
            .iter()
            .zip(&series)
            .filter(|(c, s)| *s == name && c.variant == *v && counts(c))
            .filter_map(|(c, _)| Some((c.h?, dt_of(c), c.row.sigma_f?)))
            .collect();
        if let Some((_, n)) = reference(&vals) {
            w.notes.push(format!("{name} sigma_f over h: {n}"));
        }
        let mut pats: Vec<(f64, String, String)> = ok
            .iter()
            .zip(&series)
            .filter(|(_, s)| *s == name)
            .filter_map(|(c, _)| {
                let p = if counts(c) {
                    pattern(c)
                } else {
                    format!("{}, not broken", pattern(c))
                };
                let n = c.row.fragments.count.map_or("?".into(), |n| format!("{n}"));
                Some((c.h?, p, n))
            })
            .collect();
        pats.sort_by(|a, b| a.0.total_cmp(&b.0));
        w.notes.push(format!(
            "{name} pattern by h: {}",
            pats.iter()
                .map(|(h, p, n)| format!("{:.3} mm {p} ({n} fragments)", h * 1e3))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if drawn[0] >= 1 {
        write_chart(out, "mesh_dependence", chart, &mut w)?;
    } else {
        w.notes
            .push("mesh_dependence not drawn: no finished case with h and sigma_f".into());
    }
    if drawn[1] >= 1 {
        write_chart(out, "mesh_dependence_fragments", frag, &mut w)?;
    }
    Ok(w)
}

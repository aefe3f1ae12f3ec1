//! The report's "Cheaper models" section: each breakage criterion, calibrated on the FDEM
//! cases, predicts the breakage force F_max of the cases with cheaper models, compared with
//! the full FDEM result in accuracy and wall time (`[compare]`, see [`super::compare`]).
//!
//! **Cases and split.** The FDEM cases that broke ([`CaseRow::broke`]), in index order,
//! split as in `analysis::criteria`: even positions calibrate, odd positions are held out
//! and predicted ("held-out half"); the "all cases" calibration uses every case for both
//! (an in-sample figure, for reference). A critical value is the arithmetic mean of the
//! calibration cases' values.
//!
//! **Stress criterion** (sigma_c \[Pa\]): F = sigma_c d^2, d the case's loading distance.
//! Geometry only: no model run is needed, for any model.
//!
//! **Energy criterion** (E_c \[J\], the mean of max(E_S + E_E) of the FDEM calibration cases):
//!
//! * `FDEM`: the force on the case's own FDEM history where E_S + E_E first reaches E_c
//!   (the criterion applied with the full model);
//! * `elastic-only`: the same on the history of the case's elastic-only twin (no CIEs,
//!   so E_E = 0 and the stored energy is E_S);
//! * `Hertz`: F = (5 E_c / (2 C))^(3/5), the two cap contacts as Hertz contacts in series
//!   (`analysis::hertz`; grain radius 1 / k_C at each contact vertex, E* = E / (1 - nu^2)).
//!
//! A history that never reaches E_c (an FDEM case that broke below it, a twin whose travel
//! bound came first) is counted as "not reached" and left out of the errors. Relative
//! errors are |F_pred - F_max| / F_max; sigma_f = F / d^2 with the same d, so its relative
//! error is the same. Wall time per case: the FDEM and twin runs' `wall_seconds`; Hertz is
//! timed here (all its predictions, divided by the number of cases).

use super::compare::CompareSpec;
use super::report::CaseRow;
use crate::analysis::chart::{Chart, Style};
use crate::analysis::hertz::HertzSeries;
use crate::analysis::stats::mean;
use crate::analysis::surrogate::{force_at_level, prediction_score, split_half, PredictionScore};
use crate::error::{Error, Result};
use serde::Serialize;
use std::fmt::Write as _;

/// Wall time of one model over the cases \[s\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WallTime {
    /// Median per case \[s\].
    pub median: f64,
    /// Total over the cases \[s\].
    pub total: f64,
    /// Cases timed.
    pub n: usize,
}

/// One model's predictions of one criterion under one calibration.
#[derive(Debug, Clone, Serialize)]
pub struct ModelRow {
    /// `FDEM`, `elastic-only`, `Hertz`, or `σ_c d² (geometry only)`.
    pub model: String,
    /// `held-out half` or `all cases`.
    pub calibration: String,
    /// The critical value used [the criterion's unit].
    pub critical_value: f64,
    /// Errors and correlation of the predicted F against the FDEM F_max.
    pub score: PredictionScore,
    /// Wall time per case; `None` when no model run is needed.
    pub wall: Option<WallTime>,
}

/// One criterion's table.
#[derive(Debug, Clone, Serialize)]
pub struct CriterionTable {
    /// Criterion name.
    pub criterion: String,
    /// Unit of its critical value.
    pub unit: String,
    /// One row per model and calibration.
    pub rows: Vec<ModelRow>,
}

/// The predictions of one FDEM case \[N\].
#[derive(Debug, Clone, Serialize)]
pub struct CasePrediction {
    /// FDEM case index.
    pub index: usize,
    /// FDEM case id.
    pub id: String,
    /// Label.
    pub label: String,
    /// Held out (odd position) in the split-half calibration.
    pub held_out: bool,
    /// Loading distance d \[m\].
    pub d: f64,
    /// FDEM peak force \[N\].
    pub f_max: f64,
    /// FDEM wall time \[s\].
    pub fdem_wall_seconds: Option<f64>,
    /// Id of the elastic-only twin, if it finished ok.
    pub elastic_id: Option<String>,
    /// Wall time of the twin \[s\].
    pub elastic_wall_seconds: Option<f64>,
    /// CIEs in the twin's model (0 expected).
    pub elastic_cies: Option<f64>,
    /// Stored elastic energy E_S + E_E of the FDEM case at its F_max row \[J\].
    pub fdem_stored_at_f_max: Option<f64>,
    /// Stored elastic energy of the twin where its force first reaches the FDEM F_max \[J\]
    /// (`None`: the twin never carried that force).
    pub elastic_stored_at_f_max: Option<f64>,
    /// Equivalent Hertz radii of the two contacts \[m\].
    pub hertz_radii: Option<[f64; 2]>,
    /// Predictions with the split-half critical values: stress, FDEM, elastic-only, Hertz \[N\].
    pub split_half: [Option<f64>; 4],
    /// Predictions with the all-cases critical values, same order \[N\].
    pub all_cases: [Option<f64>; 4],
}

/// The whole section.
#[derive(Debug, Clone, Serialize)]
pub struct CheaperModels {
    /// FDEM cases that broke (the cases predicted).
    pub n_cases: usize,
    /// Calibration (even) and held-out (odd) cases.
    pub n_calibration: usize,
    /// Held-out cases.
    pub n_held_out: usize,
    /// sigma_c from the calibration half and from all cases \[Pa\].
    pub sigma_c: [f64; 2],
    /// E_c from the calibration half and from all cases \[J\].
    pub e_c: [f64; 2],
    /// Elastic-only twins found (finished ok) for the predicted cases.
    pub elastic_twins: usize,
    /// Twins that finished with a failure or are missing.
    pub elastic_missing: usize,
    /// Median over the cases of the FDEM stored energy at F_max divided by the twin's at
    /// the same force [-]: how much more compliant the FDEM body (CIE penalties) is than
    /// its continuum.
    pub median_stored_ratio_at_f_max: Option<f64>,
    /// Why Hertz is not available for some cases (first reason), if so.
    pub hertz_note: Option<String>,
    /// Per-criterion tables.
    pub tables: Vec<CriterionTable>,
    /// Per-case predictions.
    pub cases: Vec<CasePrediction>,
}

/// Names of the four predictions, in [`CasePrediction::split_half`] order.
pub const MODELS: [&str; 4] = ["σ_c d² (geometry only)", "FDEM", "elastic-only", "Hertz"];

fn stored(r: &CaseRow) -> (Vec<f64>, Vec<f64>) {
    let level = r.energy_curve.iter().map(|p| p.1.e_s + p.1.e_e).collect();
    let force = r.curve.iter().map(|p| p.1).collect();
    (level, force)
}

/// Median of `xs` (the mean of the middle two for an even count); `None` when empty.
fn median(xs: &[f64]) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    let mut s = xs.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    })
}

fn wall(xs: &[f64]) -> Option<WallTime> {
    Some(WallTime {
        median: median(xs)?,
        total: xs.iter().sum(),
        n: xs.len(),
    })
}

/// The section from the FDEM rows `fdem` and the elastic-only twins `elastic` of a study
/// with `[compare]` table `spec` (see the module doc).
///
/// Errors: fewer than 2 FDEM cases that broke (one to calibrate, one to predict).
pub fn cheaper_models(
    fdem: &[CaseRow],
    elastic: &[CaseRow],
    spec: &CompareSpec,
) -> Result<CheaperModels> {
    let rows: Vec<&CaseRow> = fdem
        .iter()
        .filter(|r| r.broke() && r.f_max.is_some() && r.d.is_some())
        .filter(|r| r.max_stored_elastic.is_some() && r.sigma_f.is_some())
        .collect();
    if rows.len() < 2 {
        return Err(Error::Other(format!(
            "cheaper models: {} FDEM case(s) broke; at least 2 are needed (one to calibrate the criteria, one to predict)",
            rows.len()
        )));
    }
    let (train, test) = split_half(rows.len());
    let pick = |idx: &[usize], g: fn(&CaseRow) -> Option<f64>| -> Vec<f64> {
        idx.iter().filter_map(|&i| g(rows[i])).collect()
    };
    let all: Vec<usize> = (0..rows.len()).collect();
    let sig = |r: &CaseRow| r.sigma_f;
    let en = |r: &CaseRow| r.max_stored_elastic;
    let sigma_c = [mean(&pick(&train, sig))?, mean(&pick(&all, sig))?];
    let e_c = [mean(&pick(&train, en))?, mean(&pick(&all, en))?];
    // Hertz contacts per case (timed with the predictions below).
    let t0 = std::time::Instant::now();
    let mut hertz_note = None;
    let hertz: Vec<Option<HertzSeries>> = rows
        .iter()
        .map(|r| {
            if !spec.hertz {
                return None;
            }
            let h = match (r.youngs_modulus, r.poisson_ratio, r.curvedness) {
                (Some(e), Some(nu), Some(k)) => HertzSeries::between_tools(e, nu, k, r.tool_radius),
                _ => Err(Error::Other(format!(
                    "case {}: no linear-elastic E, nu or contact curvedness",
                    r.id
                ))),
            };
            match h {
                Ok(h) => Some(h),
                Err(e) => {
                    hertz_note.get_or_insert_with(|| e.to_string());
                    None
                }
            }
        })
        .collect();
    let hertz_pred: Vec<[Option<f64>; 2]> = hertz
        .iter()
        .map(|h| e_c.map(|e| h.map(|h| h.force_at_energy(e))))
        .collect();
    let n_hertz = hertz.iter().filter(|h| h.is_some()).count();
    let hertz_seconds = t0.elapsed().as_secs_f64() / n_hertz.max(1) as f64;
    let mut cases = Vec::new();
    let (mut twins, mut missing) = (0, 0);
    for (k, r) in rows.iter().enumerate() {
        let twin = elastic.iter().find(|e| {
            e.twin_of.as_deref() == Some(r.id.as_str()) && e.status == super::runner::CaseStatus::Ok
        });
        if spec.elastic_only {
            if twin.is_some() {
                twins += 1;
            } else {
                missing += 1;
            }
        }
        let d = r.d.unwrap_or(f64::NAN);
        let (fl, ff) = stored(r);
        let el = twin.map(stored);
        let mut p = [[None; 4]; 2];
        for c in 0..2 {
            p[c][0] = Some(sigma_c[c] * d * d);
            p[c][1] = force_at_level(&fl, &ff, e_c[c])?;
            p[c][2] = match &el {
                Some((l, f)) => force_at_level(l, f, e_c[c])?,
                None => None,
            };
            p[c][3] = hertz_pred[k][c];
        }
        cases.push(CasePrediction {
            index: r.index,
            id: r.id.clone(),
            label: r.label.clone(),
            held_out: k % 2 == 1,
            d,
            f_max: r.f_max.unwrap_or(f64::NAN),
            fdem_wall_seconds: r.wall_seconds,
            elastic_id: twin.map(|t| t.id.clone()),
            elastic_wall_seconds: twin.and_then(|t| t.wall_seconds),
            elastic_cies: twin.and_then(|t| t.cies),
            fdem_stored_at_f_max: r.at_breakage.map(|e| e.e_s + e.e_e),
            elastic_stored_at_f_max: match (&el, r.f_max) {
                // The twin's stored energy as a function of its force: the same reading
                // with the roles of the two columns swapped.
                (Some((l, f)), Some(fm)) => force_at_level(f, l, fm)?,
                _ => None,
            },
            hertz_radii: hertz[k].map(|h| h.radii),
            split_half: p[0],
            all_cases: p[1],
        });
    }
    let fdem_wall: Vec<f64> = rows.iter().filter_map(|r| r.wall_seconds).collect();
    let el_wall: Vec<f64> = cases
        .iter()
        .filter_map(|c| c.elastic_wall_seconds)
        .collect();
    let walls = [
        None,
        wall(&fdem_wall),
        wall(&el_wall),
        (n_hertz > 0).then_some(WallTime {
            median: hertz_seconds,
            total: hertz_seconds * n_hertz as f64,
            n: n_hertz,
        }),
    ];
    let mut tables = vec![
        CriterionTable {
            criterion: "stress σ_f = F_max/d²".into(),
            unit: "Pa".into(),
            rows: Vec::new(),
        },
        CriterionTable {
            criterion: "max stored elastic energy".into(),
            unit: "J".into(),
            rows: Vec::new(),
        },
    ];
    for (c, (label, idx)) in [("held-out half", &test), ("all cases", &all)]
        .into_iter()
        .enumerate()
    {
        let reference: Vec<f64> = idx.iter().map(|&i| cases[i].f_max).collect();
        for m in 0..4 {
            if (m == 2 && !spec.elastic_only) || (m == 3 && !spec.hertz) {
                continue;
            }
            let pred: Vec<Option<f64>> = idx
                .iter()
                .map(|&i| {
                    if c == 0 {
                        cases[i].split_half[m]
                    } else {
                        cases[i].all_cases[m]
                    }
                })
                .collect();
            let row = ModelRow {
                model: MODELS[m].into(),
                calibration: label.into(),
                critical_value: if m == 0 { sigma_c[c] } else { e_c[c] },
                score: prediction_score(&pred, &reference)?,
                wall: walls[m],
            };
            tables[usize::from(m > 0)].rows.push(row);
        }
    }
    let ratios: Vec<f64> = cases
        .iter()
        .filter_map(|c| Some(c.fdem_stored_at_f_max? / c.elastic_stored_at_f_max?))
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    Ok(CheaperModels {
        median_stored_ratio_at_f_max: median(&ratios),
        n_cases: rows.len(),
        n_calibration: train.len(),
        n_held_out: test.len(),
        sigma_c,
        e_c,
        elastic_twins: twins,
        elastic_missing: missing,
        hertz_note,
        tables,
        cases,
    })
}

fn pct(v: Option<f64>) -> String {
    v.map(|x| format!("{:.1} %", 100.0 * x))
        .unwrap_or_else(|| "n/a".into())
}

fn secs(w: Option<WallTime>) -> (String, String) {
    match w {
        None => ("none (no model run)".into(), "0".into()),
        Some(w) if w.median < 1e-3 => (
            format!("{:.2} µs", w.median * 1e6),
            format!("{:.2} µs", w.total * 1e6),
        ),
        Some(w) => (format!("{:.2} s", w.median), format!("{:.1} s", w.total)),
    }
}

/// The "Cheaper models" section of report.md (or why it is not available).
pub fn markdown(c: &super::report::Fitted<CheaperModels>) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## Cheaper models\n");
    let c = match c {
        super::report::Fitted::Fit(c) => c,
        super::report::Fitted::NotAvailable { not_available } => {
            let _ = writeln!(s, "n/a: {not_available}");
            return s;
        }
    };
    let _ = writeln!(
        s,
        "Each criterion, calibrated on the FDEM cases that broke, predicts their F_max with cheaper models. \
         Split as in the criteria comparison: the {} even-positioned cases calibrate (σ_c = {:.4e} Pa, E_c = {:.4e} J, means), \
         the {} odd-positioned ones are held out; \"all cases\" calibrates on all {} (σ_c = {:.4e} Pa, E_c = {:.4e} J) and is in-sample. \
         Errors are |F_pred − F_max| / F_max against the FDEM F_max; σ_f = F/d² with the same d has the same relative error. \
         Correlation: Pearson's r of predicted and FDEM F_max. \"not reached\": the model's stored energy never reached E_c \
         (an FDEM case that broke below it, an elastic twin whose travel bound came first), left out of the errors.\n",
        c.n_calibration, c.sigma_c[0], c.e_c[0], c.n_held_out, c.n_cases, c.sigma_c[1], c.e_c[1]
    );
    for t in &c.tables {
        let _ = writeln!(s, "### Criterion: {}\n", t.criterion);
        let _ = writeln!(
            s,
            "| model | calibration | critical value | n | not reached | mean \\|rel. error\\| F_max | max \\|rel. error\\| F_max | correlation | wall time per case (median) | wall time (total) |"
        );
        let _ = writeln!(
            s,
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
        );
        for r in &t.rows {
            let (med, tot) = secs(r.wall);
            let _ = writeln!(
                s,
                "| {} | {} | {:.4e} {} | {} | {} | {} | {} | {} | {med} | {tot} |",
                r.model,
                r.calibration,
                r.critical_value,
                t.unit,
                r.score.n,
                r.score.missing,
                pct(r.score.mean_abs_rel_error),
                pct(r.score.max_abs_rel_error),
                r.score
                    .correlation
                    .map(|x| format!("{x:.3}"))
                    .unwrap_or_else(|| "n/a".into()),
            );
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "The stress criterion needs no model run (F = σ_c d², d from the geometry). FDEM: the force on the case's own history where E_S + E_E first reaches E_c. \
         Elastic-only: the same on its twin without CIEs ({} twin(s) ran, {} missing or failed). \
         Hertz: two Hertz contacts in series, grain radius 1/k_C at each contact vertex, E* = E/(1 − ν²), F = (5 E_c / (2 C))^(3/5); timed here.",
        c.elastic_twins, c.elastic_missing
    );
    if let Some(q) = c.median_stored_ratio_at_f_max {
        let _ = writeln!(
            s,
            "\nAt the same force (the FDEM F_max) the FDEM body stores {q:.3} times the elastic energy of its elastic-only twin (median over the cases): \
             a ratio far from 1 means the CIE penalties make the FDEM body much more compliant than its continuum, and an energy criterion calibrated \
             on FDEM then over-predicts the force of the stiffer models."
        );
    }
    if let Some(n) = &c.hertz_note {
        let _ = writeln!(s, "\nHertz not available for some cases: {n}");
    }
    let _ = writeln!(
        s,
        "\nPer-case predictions: `cheaper_models.csv`; all figures in `report.json` (`cheaper_models`)."
    );
    s
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:e}")).unwrap_or_else(|| "n/a".into())
}

/// `cheaper_models.csv`: one row per predicted FDEM case.
pub fn predictions_csv(c: &CheaperModels) -> String {
    let mut s = String::from(
        "index,id,held_out,d [m],F_max [N],fdem_wall_seconds [s],elastic_id,elastic_wall_seconds [s],elastic_cies,hertz_R1 [m],hertz_R2 [m]",
    );
    for cal in ["split", "all"] {
        for m in ["stress", "fdem", "elastic_only", "hertz"] {
            let _ = write!(s, ",F_{m}_{cal} [N]");
        }
    }
    s.push('\n');
    for p in &c.cases {
        let _ = write!(
            s,
            "{},{},{},{:e},{:e},{},{},{},{},{},{}",
            p.index,
            p.id,
            p.held_out,
            p.d,
            p.f_max,
            opt(p.fdem_wall_seconds),
            p.elastic_id.clone().unwrap_or_else(|| "n/a".into()),
            opt(p.elastic_wall_seconds),
            opt(p.elastic_cies),
            opt(p.hertz_radii.map(|r| r[0])),
            opt(p.hertz_radii.map(|r| r[1])),
        );
        for v in p.split_half.iter().chain(&p.all_cases) {
            let _ = write!(s, ",{}", opt(*v));
        }
        s.push('\n');
    }
    s
}

/// Predicted F (held-out half) against the FDEM F_max, log-log, one series per model,
/// with the 1:1 line.
pub fn chart(c: &CheaperModels) -> Result<Chart> {
    let held: Vec<&CasePrediction> = c.cases.iter().filter(|p| p.held_out).collect();
    let mut ch = Chart::new(
        "Predicted breakage force against FDEM (held-out half)",
        "F_max from FDEM [N]",
        "predicted F [N]",
    )
    .log_x()
    .log_y();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    let mut any = false;
    for (m, name) in MODELS.iter().enumerate() {
        let (xs, ys): (Vec<f64>, Vec<f64>) = held
            .iter()
            .filter_map(|p| Some((p.f_max, p.split_half[m]?)))
            .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
            .unzip();
        if xs.is_empty() {
            continue;
        }
        for v in xs.iter().chain(&ys) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        any = true;
        ch = ch.series(name, &xs, &ys, Style::Markers);
    }
    if !any {
        return Err(Error::Other(
            "cheaper models chart: no held-out case has a positive prediction".into(),
        ));
    }
    Ok(ch.series("1:1", &[lo, hi], &[lo, hi], Style::Dashed))
}

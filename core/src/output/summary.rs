//! The summary of a run: breakage measures, energies, time step and model facts.

use crate::model::BuildReport;
use crate::solver::{Energies, FailureShares, Simulation, StopReason, TimeStepReport};
use serde::Serialize;

/// One breakage criterion's verdict.
#[derive(Debug, Clone, Serialize)]
pub struct BreakageRecord {
    /// The criterion as configured (its `type` and parameters).
    pub criterion: serde_json::Value,
    /// Broken according to it.
    pub broken: bool,
    /// Critical value.
    pub critical_value: f64,
    /// Its name and unit.
    pub quantity: String,
    /// Time at the critical value \[s\].
    pub time: Option<f64>,
    /// Travel at the critical value \[m\].
    pub travel: Option<f64>,
}

/// What `summary.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Scene title.
    pub title: String,
    /// Why the run stopped.
    pub stop_reason: StopReason,
    /// Steps run.
    pub steps: u64,
    /// Simulated time \[s\].
    pub time: f64,
    /// Wall time \[s\].
    pub wall_seconds: f64,
    /// Peak loading force F_max \[N\], sampled at every step.
    pub f_max: f64,
    /// Tool approach at F_max \[m\].
    pub travel_at_f_max: f64,
    /// Time at F_max \[s\].
    pub time_at_f_max: f64,
    /// Loading distance d \[m\].
    pub loading_distance: f64,
    /// Breakage stress sigma_f = F_max / d^2 \[Pa\].
    pub sigma_f: f64,
    /// Maximum stored elastic energy E_S + E_E \[J\].
    pub max_stored_elastic: f64,
    /// Energies at the end.
    pub energies: Energies,
    /// Largest |balance error| / E_W seen over the history.
    pub max_balance_ratio: f64,
    /// Largest E_K / internal energy between the end of the tools' velocity ramps and the
    /// peak (before the ramps end, the grain is set in motion and the ratio is not a
    /// measure of quasi-static loading).
    pub max_quasi_static_ratio_before_peak: f64,
    /// Breakage criteria.
    pub breakage: Vec<BreakageRecord>,
    /// Failure modes of the failed CIEs.
    pub failures: FailureShares,
    /// CIEs inserted so far (extrinsic insertion only; intrinsic runs omit it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inserted_cies: Option<usize>,
    /// The time step and what limits it (with every spring the run can have, fragment
    /// contact included).
    pub time_step: TimeStepReport,
    /// The longer step the run used before fragment contact could act
    /// (`Simulation::dt_before_contact`; omitted when the run had one step).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_step_before_contact: Option<TimeStepReport>,
    /// The step at which the run switched from `time_step_before_contact` to
    /// `time_step` (0: fragment contact could act from the start; omitted when it never
    /// switched or had one step).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_step_switch_step: Option<u64>,
    /// Model facts.
    pub model: BuildReport,
    /// Fragments at the end: count, pattern, fractal dimension, largest, per tool.
    pub fragments: crate::fragments::FragmentSummary,
    /// Wall time per phase of the step \[s\] (this process's steps: a restarted run
    /// counts from its restart).
    pub timing: crate::solver::phase_times::PhaseTimes,
    /// The instruction set the hot loops ran in at the end (`crate::isa::active`:
    /// `"avx512"`, `"avx"` or `"baseline"`); all give the same bits, so this is for
    /// reading `timing`, not the results.
    pub hot_loops: &'static str,
}

/// Summarize a finished (or stopped) simulation from its kept history.
pub fn summarize(sim: &Simulation, reason: StopReason, wall_seconds: f64) -> Summary {
    let rows = &sim.rows;
    let h = &sim.hist;
    // The peak is sampled at every step (solver::peak), not at history rows.
    let peak = sim.peak;
    let f_max = peak.value();
    let d = sim.loading_distance;
    let max_stored = h.stored.iter().cloned().fold(0.0, f64::max);
    // Column indices follow Simulation::history_header.
    let ramp_end = sim
        .model
        .tools
        .iter()
        .map(|t| match &t.motion {
            crate::scene::Motion::Ramp { ramp_time, .. } => *ramp_time,
            _ => 0.0,
        })
        .fold(0.0, f64::max);
    let (mut max_bal, mut max_qs) = (0.0f64, 0.0f64);
    for r in rows.iter() {
        let ew = r[4].abs();
        if ew > sim.scene.solver.energy_check_floor {
            max_bal = max_bal.max(r[12].abs() / ew);
        }
        if r[1] <= peak.time && r[1] >= ramp_end {
            max_qs = max_qs.max(r[13]);
        }
    }
    let breakage = sim
        .breakage()
        .into_iter()
        .zip(&sim.scene.breakage.criteria)
        .map(|(b, c)| BreakageRecord {
            criterion: serde_json::to_value(c).unwrap_or(serde_json::Value::Null),
            broken: b.broken,
            critical_value: b.critical_value,
            quantity: b.quantity,
            time: b.row.map(|r| h.time[r]),
            travel: b.row.map(|r| h.travel[r]),
        })
        .collect();
    Summary {
        title: sim.scene.title.clone(),
        stop_reason: reason,
        steps: sim.step,
        time: sim.time,
        wall_seconds,
        f_max,
        travel_at_f_max: peak.travel,
        time_at_f_max: peak.time,
        loading_distance: d,
        sigma_f: f_max / (d * d),
        max_stored_elastic: max_stored,
        energies: sim.energies(),
        max_balance_ratio: max_bal,
        max_quasi_static_ratio_before_peak: max_qs,
        breakage,
        failures: FailureShares::of(&sim.ws.cie_slots),
        inserted_cies: sim.ws.extrinsic.as_ref().map(|e| e.inserted()),
        time_step: sim.dt_report.clone(),
        time_step_before_contact: sim.dt_before_contact.clone(),
        time_step_switch_step: sim.dt_before_contact.as_ref().and(sim.ws.dt_switch.at_step),
        model: sim.build.clone(),
        fragments: sim.fragment_summary(),
        timing: sim.timing,
        hot_loops: crate::isa::active(),
    }
}

//! What a run reports about its fragments: the `fragments` object of `summary.json`
//! (count, fracture pattern, fractal dimension, the largest fragments, the fragments
//! each tool touches) and the fragments CSV.

use super::FragmentProps;
use crate::analysis::fractal::fractal_dimension;
use crate::analysis::pattern::{classify, PatternClass, PatternRule};
use crate::scene::FragmentSettings;
use serde::Serialize;
use std::collections::BTreeMap;

/// Fewest fragments for a fractal fit: through two points a line always fits (R^2 = 1),
/// which says nothing about the distribution.
pub const MIN_FRACTAL_FRAGMENTS: usize = 3;

/// How many of the largest fragments the summary lists.
pub const LARGEST_LISTED: usize = 10;

/// One of the largest fragments, in the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LargestFragment {
    /// Fragment id.
    pub id: u32,
    /// Reference volume [m^3].
    pub volume: f64,
    /// Volume fraction of the grain V / V0 (dimensionless).
    pub volume_fraction: f64,
    /// Equivalent-volume diameter \[m\].
    pub diameter: f64,
}

/// The `fragments` object of `summary.json`. Key names are part of the output format:
/// `count`, `pattern`, `fractal_dimension`, `fractal_r2` are read by the study runner.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FragmentSummary {
    /// Number of fragments.
    pub count: usize,
    /// Fracture-pattern class label (e.g. "two main fragments"); null when it could not
    /// be classified (see `pattern_reason`).
    pub pattern: Option<String>,
    /// The class as a snake_case identifier (e.g. "two_main_fragments").
    pub pattern_class: Option<PatternClass>,
    /// Why `pattern` is null.
    pub pattern_reason: Option<String>,
    /// The rule the class was decided with (volume fractions).
    pub pattern_rule: PatternRule,
    /// Number of main fragments (fraction >= f_main).
    pub main_fragments: usize,
    /// Largest fragment's volume fraction f_1.
    pub largest_fraction: f64,
    /// Summed fraction of all fragments but the largest.
    pub detached_fraction: f64,
    /// Fractal dimension D_f of N(>=d) ~ d^-D_f over the largest fragments; null when
    /// there are too few (see `fractal_reason`).
    pub fractal_dimension: Option<f64>,
    /// R^2 of the log-log fit; null with `fractal_dimension`.
    pub fractal_r2: Option<f64>,
    /// Fragments in the fit (the `fractal_largest` largest, or all if fewer).
    pub fractal_fragments: usize,
    /// Why `fractal_dimension` is null.
    pub fractal_reason: Option<String>,
    /// Total reference volume of the grain V0 [m^3].
    pub grain_volume: f64,
    /// The largest fragments (at most [`LARGEST_LISTED`]), largest first.
    pub largest: Vec<LargestFragment>,
    /// For each tool (by name), the ids of the fragments it touches, ascending.
    pub tools: BTreeMap<String, Vec<u32>>,
}

/// Summarize the fragments `frags` of a grain of reference volume `grain_volume` [m^3]
/// with the rule and fit size of `settings`; `tool_names[i]` names tool i.
pub fn summarize_fragments(
    frags: &[FragmentProps],
    grain_volume: f64,
    settings: &FragmentSettings,
    tool_names: &[String],
) -> FragmentSummary {
    let volumes: Vec<f64> = frags.iter().map(|f| f.volume_ref).collect();
    let (mut pattern, mut pattern_class, mut pattern_reason) = (None, None, None);
    let (mut main, mut f1, mut fdet) = (0, 0.0, 0.0);
    match classify(&volumes, grain_volume, &settings.pattern) {
        Ok(r) => {
            pattern = Some(r.class.label().to_string());
            pattern_class = Some(r.class);
            main = r.n_main;
            f1 = r.largest_fraction;
            fdet = r.detached_fraction;
        }
        Err(e) => pattern_reason = Some(e.to_string()),
    }
    let kept = frags.len().min(settings.fractal_largest);
    let (mut d_f, mut r2, mut fractal_reason) = (None, None, None);
    if kept < MIN_FRACTAL_FRAGMENTS {
        fractal_reason = Some(format!(
            "{kept} fragment(s): a fit needs at least {MIN_FRACTAL_FRAGMENTS}"
        ));
    } else {
        match fractal_dimension(&volumes, Some(settings.fractal_largest)) {
            Ok(f) => {
                d_f = Some(f.d_f);
                r2 = Some(f.r_squared);
            }
            Err(e) => fractal_reason = Some(e.to_string()),
        }
    }
    let mut order: Vec<usize> = (0..frags.len()).collect();
    order.sort_by(|&a, &b| {
        frags[b]
            .volume_ref
            .total_cmp(&frags[a].volume_ref)
            .then(frags[a].id.cmp(&frags[b].id))
    });
    let largest = order
        .iter()
        .take(LARGEST_LISTED)
        .map(|&i| LargestFragment {
            id: frags[i].id,
            volume: frags[i].volume_ref,
            volume_fraction: frags[i].volume_ref / grain_volume,
            diameter: frags[i].diameter,
        })
        .collect();
    let mut tools: BTreeMap<String, Vec<u32>> =
        tool_names.iter().map(|n| (n.clone(), Vec::new())).collect();
    for f in frags {
        for &t in &f.tools {
            if let Some(list) = tool_names.get(t).and_then(|n| tools.get_mut(n)) {
                list.push(f.id);
            }
        }
    }
    FragmentSummary {
        count: frags.len(),
        pattern,
        pattern_class,
        pattern_reason,
        pattern_rule: settings.pattern,
        main_fragments: main,
        largest_fraction: f1,
        detached_fraction: fdet,
        fractal_dimension: d_f,
        fractal_r2: r2,
        fractal_fragments: kept,
        fractal_reason,
        grain_volume,
        largest,
        tools,
    }
}

/// A CSV field, quoted (RFC 4180) when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Header of the fragments CSV (units in brackets).
pub const CSV_HEADER: &str = "id,tets,time [s],volume_ref [m^3],volume [m^3],volume_fraction [-],\
mass [kg],x_c [m],y_c [m],z_c [m],v_x [m/s],v_y [m/s],v_z [m/s],\
I_1 [kg m^2],I_2 [kg m^2],I_3 [kg m^2],d_eq [m],tools";

/// The fragments CSV: one row per fragment (ascending id) at time `time` \[s\], volume
/// fractions of `grain_volume` [m^3], tools named by `tool_names` and separated by `;`
/// (the field quoted when a name holds a comma or a quote).
pub fn fragments_csv(
    frags: &[FragmentProps],
    time: f64,
    grain_volume: f64,
    tool_names: &[String],
) -> String {
    let mut s = String::with_capacity(200 * (frags.len() + 1));
    s.push_str(CSV_HEADER);
    s.push('\n');
    for f in frags {
        let tools: Vec<&str> = f
            .tools
            .iter()
            .filter_map(|&t| tool_names.get(t).map(|n| n.as_str()))
            .collect();
        let c = f.centre;
        let v = f.velocity;
        let i = f.principal_inertia;
        s.push_str(&format!(
            "{},{},{:.9e},{:.12e},{:.12e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{}\n",
            f.id,
            f.tets,
            time,
            f.volume_ref,
            f.volume,
            f.volume_ref / grain_volume,
            f.mass,
            c[0],
            c[1],
            c[2],
            v[0],
            v[1],
            v[2],
            i[0],
            i[1],
            i[2],
            f.diameter,
            csv_field(&tools.join(";"))
        ));
    }
    s
}

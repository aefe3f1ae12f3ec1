//! Axis ranges, tick positions and tick-label text for [`super`] charts.
//!
//! Charts draw in "plot space": the value itself on a linear axis, log10 of the value on a
//! logarithmic one. Ticks are chosen here (not by plotters) so that every axis, however
//! short or long its range, gets between 2 and `max` labelled ticks.

/// A padded plot-space range and its ticks.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct AxisTicks {
    /// Plot-space range, lo < hi.
    pub lo: f64,
    /// Plot-space range end.
    pub hi: f64,
    /// Labelled ticks (plot space), ascending, inside [lo, hi].
    pub major: Vec<f64>,
    /// Unlabelled light grid lines (plot space).
    pub minor: Vec<f64>,
    /// Tick labels, one per major tick.
    pub labels: Vec<String>,
}

/// Widen a data range (plot space) by `pad` of its span on each side; a zero-width range
/// becomes a range of width `unit` around its value. Returns None if not finite.
pub(crate) fn pad_range(lo: f64, hi: f64, pad: f64, unit: f64) -> Option<(f64, f64)> {
    if !(lo.is_finite() && hi.is_finite()) || lo > hi {
        return None;
    }
    let span = hi - lo;
    let (a, b) = if span <= f64::EPSILON * lo.abs().max(hi.abs()) {
        let half = if lo == 0.0 {
            0.5 * unit
        } else {
            0.5 * unit.max(0.1 * lo.abs())
        };
        (lo - half, hi + half)
    } else {
        (lo - pad * span, hi + pad * span)
    };
    (a.is_finite() && b.is_finite() && a < b).then_some((a, b))
}

/// The smallest "nice" step (1, 2, 2.5 or 5 times a power of ten) that puts at most
/// `max` ticks in a span.
fn nice_step(span: f64, max: usize) -> f64 {
    let raw = span / (max.max(2) - 1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    for m in [1.0, 2.0, 2.5, 5.0, 10.0] {
        let s = m * mag;
        if span / s < max as f64 {
            return s;
        }
    }
    10.0 * mag
}

/// Ticks k * step inside [lo, hi].
fn linear_ticks(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let k0 = (lo / step).ceil() as i64;
    let k1 = (hi / step).floor() as i64;
    (k0..=k1)
        .map(|k| {
            let v = k as f64 * step;
            if v.abs() < 1e-9 * step {
                0.0
            } else {
                v
            }
        })
        .collect()
}

/// Format `v` with resolution `res` (the size of the smallest digit that matters):
/// plain for 1e-3 <= |v| < 1e5, else scientific (`2.5e7`).
pub(crate) fn format_number(v: f64, res: f64) -> String {
    format_with(v, res, needs_sci(v))
}

fn needs_sci(v: f64) -> bool {
    v != 0.0 && !(-3..5).contains(&(v.abs().log10().floor() as i32))
}

/// Labels for tick values with their resolutions, all scientific if one needs it
/// (so an axis never mixes `0.001` and `1e-4`).
fn format_all(values: &[f64], res: impl Fn(f64) -> f64) -> Vec<String> {
    let sci = values.iter().any(|v| needs_sci(*v));
    values
        .iter()
        .map(|v| format_with(*v, res(*v), sci))
        .collect()
}

fn format_with(v: f64, res: f64, sci: bool) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let res = res.abs().max(f64::MIN_POSITIVE);
    let e = v.abs().log10().floor() as i32;
    let r = res.log10().floor() as i32;
    if sci {
        let digits = (e - r).clamp(0, 6) as usize;
        let mant = v / 10f64.powi(e);
        // Rounding may carry the mantissa to 10.
        let s = format!("{mant:.digits$}");
        let (s, e) = if s.trim_start_matches('-').starts_with("10") {
            (format!("{:.digits$}", mant / 10.0), e + 1)
        } else {
            (s, e)
        };
        let s = trim_zeros(&s);
        format!("{s}e{e}")
    } else {
        let decimals = (-r).clamp(0, 9) as usize;
        trim_zeros(&format!("{v:.decimals$}"))
    }
}

fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// Ticks of a linear axis over the padded range [lo, hi] (value space), at most `max`.
pub(crate) fn linear_axis(lo: f64, hi: f64, max: usize) -> AxisTicks {
    let step = nice_step(hi - lo, max);
    let major = linear_ticks(lo, hi, step);
    let minor = linear_ticks(lo, hi, step / 5.0);
    let res = resolution(step);
    let labels = format_all(&major, |_| res);
    AxisTicks {
        lo,
        hi,
        major,
        minor,
        labels,
    }
}

/// Ticks of a log axis over the padded plot-space range [lo, hi] (log10 of the values),
/// at most `max` labelled ticks: 1-2-5 or 1..9 mantissas when that gives 3 to `max`
/// ticks, else powers of ten (every k-th decade), else, for ranges under about a factor
/// of 3, nice linear values.
pub(crate) fn log_axis(lo: f64, hi: f64, max: usize) -> AxisTicks {
    let (k0, k1) = (lo.ceil() as i64, hi.floor() as i64);
    let decades = k1 - k0 + 1;
    // Light lines at every mantissa 1..9 when there are few decades.
    let mut minor = Vec::new();
    if hi - lo <= 8.0 {
        for k in (lo.floor() as i64)..=k1 {
            for m in 1..=9 {
                let v = k as f64 + (m as f64).log10();
                if v >= lo && v <= hi {
                    minor.push(v);
                }
            }
        }
    }
    for mantissas in [
        &[1.0f64, 2.0, 5.0][..],
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
    ] {
        let mut cand = Vec::new();
        for k in (lo.floor() as i64)..=(k1 + 1) {
            for m in mantissas {
                let v = k as f64 + m.log10();
                if v >= lo && v <= hi {
                    cand.push((v, m * 10f64.powi(k as i32)));
                }
            }
        }
        if cand.len() >= 3 && cand.len() <= max {
            let vals: Vec<f64> = cand.iter().map(|c| c.1).collect();
            return AxisTicks {
                lo,
                hi,
                major: cand.iter().map(|c| c.0).collect(),
                minor,
                labels: format_all(&vals, |v| v),
            };
        }
        if cand.len() > max {
            break;
        }
    }
    if decades >= 2 {
        let every = ((decades as f64) / max as f64).ceil().max(1.0) as i64;
        let mut major = Vec::new();
        let mut k = k0.div_euclid(every) * every;
        while k <= k1 {
            if k >= k0 {
                major.push(k as f64);
            }
            k += every;
        }
        if every > 1 {
            minor = (k0..=k1).map(|k| k as f64).collect();
        }
        let vals: Vec<f64> = major.iter().map(|v| 10f64.powf(*v)).collect();
        return AxisTicks {
            lo,
            hi,
            major,
            minor,
            labels: format_all(&vals, |v| v),
        };
    }
    // Less than about a factor of 3: nice linear values in value space.
    let (a, b) = (10f64.powf(lo), 10f64.powf(hi));
    let step = nice_step(b - a, max);
    let res = resolution(step);
    let vals: Vec<f64> = linear_ticks(a, b, step)
        .into_iter()
        .filter(|v| *v > 0.0)
        .collect();
    AxisTicks {
        lo,
        hi,
        major: vals.iter().map(|v| v.log10()).collect(),
        minor: Vec::new(),
        labels: format_all(&vals, |_| res),
    }
}

/// The resolution a label needs for ticks `step` apart (a 2.5 step needs one more digit).
fn resolution(step: f64) -> f64 {
    let mantissa = step / 10f64.powf(step.log10().floor());
    if (mantissa - 2.5).abs() < 1e-6 {
        step / 10.0
    } else {
        step
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_and_exact() {
        assert_eq!(format_number(2.5e7, 5e6), "2.5e7");
        assert_eq!(format_number(3e7, 5e6), "3e7");
        assert_eq!(format_number(0.25, 0.05), "0.25");
        assert_eq!(format_number(-1.5, 0.5), "-1.5");
        assert_eq!(format_number(100.0, 100.0), "100");
        assert_eq!(format_number(1e-5, 1e-5), "1e-5");
        assert_eq!(format_number(0.0, 1.0), "0");
        assert_eq!(format_number(9.99e6, 1e6), "1e7");
    }

    #[test]
    fn linear_ticks_stay_within_limits() {
        for (lo, hi) in [(0.0, 1.0), (-3.2, 7.9), (1e6, 1.0001e6), (2.4e7, 9.7e7)] {
            let t = linear_axis(lo, hi, 6);
            assert!(
                t.major.len() >= 2 && t.major.len() <= 6,
                "{lo}..{hi}: {t:?}"
            );
            assert!(t.major.iter().all(|v| *v >= lo && *v <= hi));
            // labels are distinct (no two ticks print the same)
            let mut l = t.labels.clone();
            l.dedup();
            assert_eq!(l.len(), t.labels.len(), "{t:?}");
        }
    }

    #[test]
    fn log_ticks_for_short_and_long_ranges() {
        // 12 decades, at most 6 labels.
        let t = log_axis(-6.1, 6.1, 6);
        assert!(t.major.len() >= 2 && t.major.len() <= 6, "{t:?}");
        // Less than a decade (2..8): still labelled ticks.
        let t = log_axis(2f64.log10(), 8f64.log10(), 6);
        assert!(t.major.len() >= 2, "{t:?}");
        // A factor of 1.2: linear values.
        let t = log_axis(1.0, 1.2f64.log10() + 1.0, 6);
        assert!(t.major.len() >= 2, "{t:?}");
        for v in &t.major {
            assert!(*v >= t.lo && *v <= t.hi);
        }
    }
}

//! The `[fragments]` section: how fragments are classified and reported.
//!
//! ```toml
//! [fragments]
//! fractal_largest = 20        # fragments kept in the N(>d) fit (default 20)
//! csv_at_times = [2e-5, 4e-5] # fragments CSV at the first step at or after each time [s]
//! csv_every = 10000           # ... and every this many steps (default: none)
//! [fragments.pattern]         # fracture-pattern rule (analysis::pattern), fractions of V0
//! f_main = 0.1                # a fragment is main when V / V0 >= f_main (default 0.1)
//! f_chip = 0.9                # one main fragment keeping >= f_chip: chipping (default 0.9)
//! f_debris = 1e-3             # detached fraction below this: intact (default 1e-3)
//! ```
//!
//! Every field is optional; the section may be omitted. The final `fragments.csv` and the
//! `fragments` object of `summary.json` are always written.

use crate::analysis::pattern::PatternRule;
use serde::{Deserialize, Serialize};

fn default_fractal_largest() -> usize {
    20
}

/// Fragment reporting settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FragmentSettings {
    /// How many of the largest fragments enter the fit of N(>d) against d (default 20:
    /// pieces of one or a few tets are set by the mesh, not by the physics). At least 2.
    #[serde(default = "default_fractal_largest")]
    pub fractal_largest: usize,
    /// Times \[s\] at which to write an intermediate fragments CSV (at the first step that
    /// reaches each); each > 0, increasing.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub csv_at_times: Vec<f64>,
    /// Write an intermediate fragments CSV every this many steps (>= 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub csv_every: Option<u64>,
    /// Fracture-pattern rule (volume fractions of the grain; see
    /// [`crate::analysis::pattern`]).
    #[serde(default)]
    pub pattern: PatternRule,
}

impl Default for FragmentSettings {
    fn default() -> Self {
        FragmentSettings {
            fractal_largest: default_fractal_largest(),
            csv_at_times: Vec::new(),
            csv_every: None,
            pattern: PatternRule::default(),
        }
    }
}

impl FragmentSettings {
    /// Whether the step `step` that advanced the time from `t0` to `t1` \[s\] is due an
    /// intermediate fragments CSV: a multiple of `csv_every`, or the first step reaching
    /// one of `csv_at_times` (t0 < t <= t1). Stateless, so a restarted run agrees.
    pub fn csv_due(&self, step: u64, t0: f64, t1: f64) -> bool {
        self.csv_every.is_some_and(|n| n > 0 && step % n == 0)
            || self.csv_at_times.iter().any(|&t| t0 < t && t <= t1)
    }

    /// Check the values: returns the offending key (for the line lookup) and a message
    /// naming the field and its value.
    pub fn check(&self) -> std::result::Result<(), (&'static str, String)> {
        if self.fractal_largest < 2 {
            return Err((
                "fractal_largest",
                format!(
                    "fragments.fractal_largest = {}: must be >= 2 (a line needs two points)",
                    self.fractal_largest
                ),
            ));
        }
        if let Some(i) = self
            .csv_at_times
            .iter()
            .position(|t| !(t.is_finite() && *t > 0.0))
        {
            return Err((
                "csv_at_times",
                format!(
                    "fragments.csv_at_times[{i}] = {}: must be a finite time > 0 [s]",
                    crate::error::Num(self.csv_at_times[i])
                ),
            ));
        }
        if let Some(i) = self.csv_at_times.windows(2).position(|w| w[1] <= w[0]) {
            return Err((
                "csv_at_times",
                format!(
                    "fragments.csv_at_times = {:?}: must increase strictly (entry {} is not after entry {i})",
                    self.csv_at_times,
                    i + 1
                ),
            ));
        }
        if self.csv_every == Some(0) {
            return Err((
                "csv_every",
                "fragments.csv_every = 0: the interval must be at least 1 step (omit it for none)"
                    .into(),
            ));
        }
        self.pattern.validate().map_err(|e| {
            let msg = match e {
                crate::Error::Other(m) => m,
                other => other.to_string(),
            };
            // The rule names the offending field in backticks: point at its line.
            let key = ["f_main", "f_chip", "f_debris"]
                .into_iter()
                .find(|k| msg.contains(&format!("`{k}`")))
                .unwrap_or("pattern");
            (key, format!("fragments.pattern: {msg}"))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// csv_due fires at multiples of csv_every and at the one step whose interval
    /// (t0, t1] holds a chosen time, whatever the step size.
    #[test]
    fn csv_due_at_intervals_and_at_the_first_step_reaching_each_time() {
        let s = FragmentSettings {
            csv_at_times: vec![0.25, 1.0],
            csv_every: Some(7),
            ..Default::default()
        };
        let dt = 0.1;
        let due: Vec<u64> = (1..=20u64)
            .filter(|&n| s.csv_due(n, (n - 1) as f64 * dt, n as f64 * dt))
            .collect();
        // 0.25 lies in (0.2, 0.3]: step 3; 1.0 in (0.9, 1.0]: step 10 (1.0 = 10 * 0.1
        // to round-off on either side: (0.9, 1.0] in floats still holds 1.0 or the next
        // step does). Multiples of 7: 7, 14.
        assert!(
            due.contains(&3) && due.contains(&7) && due.contains(&14),
            "{due:?}"
        );
        assert!(due.contains(&10) || due.contains(&11), "{due:?}");
        assert_eq!(due.len(), 4, "{due:?}");
        assert!(FragmentSettings::default().check().is_ok());
        assert!(!FragmentSettings::default().csv_due(5, 0.0, 1.0));
    }
}

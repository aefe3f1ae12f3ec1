//! The peak loading force, sampled at every step (not at history rows), so that F_max
//! and the travel and time at it do not depend on the output interval.

/// Running maximum of the loading force.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PeakForce {
    /// Largest loading force so far \[N\].
    pub force: f64,
    /// Tool approach when it was reached \[m\].
    pub travel: f64,
    /// Time when it was reached \[s\].
    pub time: f64,
    /// Step when it was reached.
    pub step: u64,
}

impl Default for PeakForce {
    fn default() -> Self {
        PeakForce {
            force: f64::NEG_INFINITY,
            travel: 0.0,
            time: 0.0,
            step: 0,
        }
    }
}

impl PeakForce {
    /// Take the sample (force \[N\], travel \[m\], time \[s\], step) if it exceeds the peak so
    /// far (the first of equal peaks is kept); non-finite forces are ignored (the health
    /// checks stop such runs).
    #[inline]
    pub fn update(&mut self, force: f64, travel: f64, time: f64, step: u64) {
        if force > self.force && force.is_finite() {
            *self = PeakForce {
                force,
                travel,
                time,
                step,
            };
        }
    }

    /// The peak force, 0 before any sample \[N\].
    pub fn value(&self) -> f64 {
        if self.force.is_finite() {
            self.force
        } else {
            0.0
        }
    }
}

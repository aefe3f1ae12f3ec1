//! Wall time spent in each phase of the step, summed over the steps of this process
//! (a restart starts from zero). It costs six clock reads per step (~0.1 us against a
//! step of ~1 ms on the reference sphere), and tells a user where a run's time goes:
//! for instance the share of the extrinsic insertion check (issue 8 asks for < 20 %).
//! With several threads each phase is timed on the calling thread, from its start to
//! the end of its parallel region.

use serde::Serialize;
use std::time::Instant;

/// Seconds per phase of [`super::Simulation::step`].
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct PhaseTimes {
    /// Steps timed.
    pub steps: u64,
    /// Velocity and position update, prescribed motions and tools \[s\]. In the solver's
    /// own loops (`Simulation::run`, `advance`) the update itself is computed by the
    /// previous step's force sum (`solver::Next`, timed in `assemble`), and this is only
    /// the buffer swap, the prescribed motions and the tools.
    pub integrate: f64,
    /// Extrinsic insertion check (0 for intrinsic runs) \[s\].
    pub insertion_check: f64,
    /// Solid, CIE and tool-contact forces (one parallel region) \[s\].
    pub element_forces: f64,
    /// Fragment contact: new crack faces, broad phase, contact forces \[s\].
    pub fragment_contact: f64,
    /// Tool reactions and the node force sum with accelerations, and in the solver's own
    /// loops the next step's velocities and positions \[s\].
    pub assemble: f64,
    /// The rest of the step: work of the tools and gravity, peak sampling \[s\].
    pub bookkeeping: f64,
}

impl PhaseTimes {
    /// Sum of all phases \[s\].
    pub fn total(&self) -> f64 {
        self.integrate
            + self.insertion_check
            + self.element_forces
            + self.fragment_contact
            + self.assemble
            + self.bookkeeping
    }
}

/// Adds the time since the last mark to a phase.
pub(crate) struct Lap(Instant);

impl Lap {
    pub(crate) fn start() -> Lap {
        Lap(Instant::now())
    }

    /// Add the time since the last mark to `slot` and mark now.
    #[inline]
    pub(crate) fn mark(&mut self, slot: &mut f64) {
        let now = Instant::now();
        *slot += (now - self.0).as_secs_f64();
        self.0 = now;
    }
}

//! What the Verlet lists of the step share (fragment contact's candidate pairs, the tools'
//! candidate nodes): a bound of how far things moved since a list was built, and the
//! slice of a sorted list that falls in a block.

/// An upper bound \[m\] of how far any node (and, for the tools, any tool) has moved since
/// a list was built. The solver adds each step's largest move ([`Drift::add`]); it is
/// infinite when unknown ([`Drift::forget`]). While it stays within a limit, nothing can
/// have moved further.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct Drift {
    /// The bound \[m\].
    bound: f64,
    /// Scale of the coordinates \[m\] (as set at a build, plus every move since): the
    /// rounding of a position update is at most a few ulps of it.
    scale: f64,
}

impl Default for Drift {
    fn default() -> Drift {
        Drift {
            bound: f64::INFINITY,
            scale: 0.0,
        }
    }
}

impl Drift {
    /// Unknown (infinite) until the first build.
    pub fn unknown() -> Drift {
        Drift::default()
    }

    /// A list was built: nothing has moved since. `scale` \[m\] bounds the coordinates.
    pub fn built(&mut self, scale: f64) {
        self.bound = 0.0;
        self.scale = scale;
    }

    /// Nothing moved by more than `bound` \[m\] since the build (a node-by-node check found
    /// it): the bound tightens to it, with room for the rounding of that check.
    pub fn tighten(&mut self, bound: f64) {
        self.bound = bound * (1.0 + 1e-9);
    }

    /// Nothing moved by more than `step` \[m\] over the last step; the rounding of the
    /// position update is added here. A move that is not finite (a NaN speed) makes the
    /// bound unknown.
    pub fn add(&mut self, step: f64) {
        if !step.is_finite() {
            self.bound = f64::INFINITY;
            return;
        }
        // The coordinates may grow by the move: so may their rounding.
        self.scale += step;
        self.bound += step * (1.0 + 1e-9) + 8.0 * f64::EPSILON * self.scale;
    }

    /// The positions may have changed in a way the solver did not bound.
    pub fn forget(&mut self) {
        self.bound = f64::INFINITY;
    }

    /// Is the bound within `limit` \[m\], with room for the rounding of squared distances
    /// compared against `limit^2`? An unknown bound is not.
    pub fn within(&self, limit: f64) -> bool {
        self.bound <= limit * (1.0 - 1e-9)
    }
}

/// The largest absolute coordinate of `x` \[m\] (for [`Drift::built`]).
pub fn coordinate_scale(x: &[[f64; 3]]) -> f64 {
    x.iter().flatten().fold(0.0, |a: f64, c| a.max(c.abs()))
}

/// The entries of the ascending list `list` that fall in `base..base + len`.
#[inline]
pub fn listed_in(list: &[u32], base: usize, len: usize) -> &[u32] {
    let lo = list.partition_point(|&i| (i as usize) < base);
    let hi = lo + list[lo..].partition_point(|&i| (i as usize) < base + len);
    &list[lo..hi]
}

//! Fracture-pattern classification from fragment volumes (PHYSICS.md section 7).
//!
//! The classes of single-grain crushing studies are decided on volume fractions
//! `f_i = V_i / V_0` of the fragments (V_0 the grain's volume before loading), sorted so
//! that `f_1` is the largest. A fragment is **main** when `f_i >= f_main`.
//!
//! | class | rule (checked in this order) | what the researcher sees |
//! | --- | --- | --- |
//! | [`PatternClass::NoMainFragment`] | `f_1 < f_main` | the grain was crushed to pieces none of which is main |
//! | [`PatternClass::ThreeOrMoreMainFragments`] | 3 or more main fragments | the grain split into several large pieces |
//! | [`PatternClass::TwoMainFragments`] | exactly 2 main fragments | the grain split in two (diametral splitting) |
//! | [`PatternClass::Intact`] | 1 main fragment, detached fraction `f_det < f_debris` | nothing but debris left the grain |
//! | [`PatternClass::Chipping`] | 1 main fragment, `f_det >= f_debris`, `f_1 >= f_chip` | the body is kept, small pieces broke off |
//! | [`PatternClass::NoMainFragment`] | 1 main fragment, `f_1 < f_chip` | local crushing / indentation: no main fragment split off, the body lost more than `1 - f_chip` of its volume to pieces each smaller than `f_main` |
//!
//! The detached fraction is the summed fraction of all fragments but the largest,
//! `f_det = sum_{i>=2} f_i`, so it does not depend on how well the fragment volumes add
//! up to V_0 (solids deform and a few elements may be deleted).
//!
//! Defaults and why (see [`PatternRule::default`]):
//! * `f_main = 0.1`: a tenth of the volume is an equivalent-volume diameter of
//!   0.46 of the grain's. Halves (0.5), thirds and orange-segment quarters (0.25) of a
//!   split grain are well above it; corner chips and contact fines (single elements are
//!   ~1e-4 of a 7,000-tet grain) are well below. It also keeps "two main fragments"
//!   possible for any split, since two fragments >= 0.1 need only 20 % of the volume.
//! * `f_chip = 0.9`: chipping keeps the grain's identity (>= 90 % of the volume, a
//!   diameter loss under 4 %); a body that lost more than 10 % of its volume to small
//!   pieces was crushed rather than chipped.
//! * `f_debris = 1e-3`: below 0.1 % detached volume (a handful of elements at the
//!   contacts) the grain counts as intact; this is the resolution of typical meshes, not
//!   a fracture.
//!
//! Intact is a sixth, practical class beyond the four of PHYSICS.md: a run stopped before
//! breakage, or one whose load drop came from the tools alone, must not be called chipping.

use super::err;
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// The fracture pattern of one broken grain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PatternClass {
    /// Nothing but debris (detached fraction below `f_debris`) left the grain.
    Intact,
    /// No main fragment split off: the grain was crushed locally (indentation) or
    /// entirely into small pieces.
    NoMainFragment,
    /// The body keeps at least `f_chip` of the volume, small pieces broke off.
    Chipping,
    /// Exactly two main fragments.
    TwoMainFragments,
    /// Three or more main fragments.
    ThreeOrMoreMainFragments,
}

impl PatternClass {
    /// A short, human-readable label for tables and charts.
    pub fn label(&self) -> &'static str {
        match self {
            PatternClass::Intact => "intact",
            PatternClass::NoMainFragment => "no main fragment",
            PatternClass::Chipping => "chipping",
            PatternClass::TwoMainFragments => "two main fragments",
            PatternClass::ThreeOrMoreMainFragments => "three or more main fragments",
        }
    }
}

impl std::fmt::Display for PatternClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

/// The thresholds of the classification, all volume fractions of the original grain
/// (dimensionless). Read from configs with serde; missing fields take the defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PatternRule {
    /// A fragment is main when its fraction is >= `f_main`. Default 0.1.
    pub f_main: f64,
    /// With one main fragment: chipping when it keeps >= `f_chip`, else local crushing
    /// (no main fragment split off). Default 0.9.
    pub f_chip: f64,
    /// Intact when the detached fraction is < `f_debris`. Default 1e-3.
    pub f_debris: f64,
}

impl Default for PatternRule {
    fn default() -> Self {
        PatternRule {
            f_main: 0.1,
            f_chip: 0.9,
            f_debris: 1e-3,
        }
    }
}

impl PatternRule {
    /// Check `0 < f_main <= 0.5`, `f_main < f_chip <= 1`, `0 <= f_debris < 1 - f_chip`
    /// (or `f_debris = 0` when `f_chip = 1`). The error names the field and its value.
    pub fn validate(&self) -> Result<()> {
        const WHAT: &str = "fracture-pattern rule";
        if !(self.f_main > 0.0 && self.f_main <= 0.5) {
            return Err(err(
                WHAT,
                format!(
                    "`f_main` = {}: must be in (0, 0.5] (two main fragments must fit in one grain)",
                    self.f_main
                ),
            ));
        }
        if !(self.f_chip > self.f_main && self.f_chip <= 1.0) {
            return Err(err(
                WHAT,
                format!(
                    "`f_chip` = {}: must be in (f_main = {}, 1]",
                    self.f_chip, self.f_main
                ),
            ));
        }
        let max_debris = 1.0 - self.f_chip;
        let ok = self.f_debris >= 0.0
            && (self.f_debris < max_debris || (self.f_debris == 0.0 && max_debris == 0.0));
        if !ok {
            return Err(err(
                WHAT,
                format!(
                    "`f_debris` = {}: must be in [0, 1 - f_chip = {max_debris})",
                    self.f_debris
                ),
            ));
        }
        Ok(())
    }
}

/// The classification of one grain and the numbers it was decided on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PatternReport {
    /// The class.
    pub class: PatternClass,
    /// Number of fragments.
    pub n_fragments: usize,
    /// Number of main fragments (fraction >= f_main).
    pub n_main: usize,
    /// Largest fragment's volume fraction f_1 (dimensionless).
    pub largest_fraction: f64,
    /// Summed fraction of all fragments but the largest (dimensionless).
    pub detached_fraction: f64,
    /// All fractions, sorted from the largest (dimensionless).
    pub fractions: Vec<f64>,
}

/// Classify the fracture pattern of a grain of volume `original_volume` [m^3] that left
/// the fragments of volumes `volumes` [m^3] (any order, any unit as long as both agree).
///
/// Errors: no fragment, a volume that is not a finite number > 0, an original volume that
/// is not > 0, an invalid `rule` ([`PatternRule::validate`]).
pub fn classify(
    volumes: &[f64],
    original_volume: f64,
    rule: &PatternRule,
) -> Result<PatternReport> {
    const WHAT: &str = "fracture pattern";
    rule.validate()?;
    if volumes.is_empty() {
        return Err(err(WHAT, "no fragment volumes given"));
    }
    if !(original_volume.is_finite() && original_volume > 0.0) {
        return Err(err(
            WHAT,
            format!("original volume {original_volume} must be a finite number > 0"),
        ));
    }
    if let Some(i) = volumes.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(err(
            WHAT,
            format!(
                "fragment volume[{i}] = {} must be a finite number > 0",
                volumes[i]
            ),
        ));
    }
    let mut fractions: Vec<f64> = volumes.iter().map(|v| v / original_volume).collect();
    fractions.sort_by(|a, b| b.total_cmp(a));
    let largest = fractions[0];
    let detached: f64 = fractions[1..].iter().sum();
    let n_main = fractions.iter().filter(|f| **f >= rule.f_main).count();
    let class = if n_main == 0 {
        PatternClass::NoMainFragment
    } else if n_main >= 3 {
        PatternClass::ThreeOrMoreMainFragments
    } else if n_main == 2 {
        PatternClass::TwoMainFragments
    } else if detached < rule.f_debris {
        PatternClass::Intact
    } else if largest >= rule.f_chip {
        PatternClass::Chipping
    } else {
        PatternClass::NoMainFragment
    };
    Ok(PatternReport {
        class,
        n_fragments: fractions.len(),
        n_main,
        largest_fraction: largest,
        detached_fraction: detached,
        fractions,
    })
}

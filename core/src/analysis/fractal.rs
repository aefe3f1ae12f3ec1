//! Fragment size distribution and its fractal dimension (PHYSICS.md section 7).
//!
//! Each fragment of volume V has the equivalent-volume diameter `d = (6 V / pi)^(1/3)`
//! (the diameter of the sphere of the same volume). The cumulative number `N(>=d)` of
//! fragments at least as large as d, plotted against d on log-log axes, follows
//! `N ~ d^(-D_f)` for a fractal fragmentation; D_f is the slope's negative.
//!
//! Only the largest fragments are meaningful: pieces of one or a few elements are
//! limited by the mesh, not by the physics, so [`fragment_size_distribution`] takes the
//! number of largest fragments to keep.

use super::stats::line_fit;
use super::{err, require_positive};
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// Equivalent-volume diameter `(6 V / pi)^(1/3)` \[m\] of a volume V [m^3].
pub fn equivalent_diameter(volume: f64) -> f64 {
    (6.0 * volume / std::f64::consts::PI).cbrt()
}

/// The cumulative fragment size distribution of the largest fragments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SizeDistribution {
    /// Distinct equivalent diameters d \[m\], descending.
    pub d: Vec<f64>,
    /// N(>=d): the number of kept fragments whose diameter is >= d (dimensionless).
    pub count: Vec<f64>,
}

/// The cumulative distribution N(>=d) of the `n_largest` largest fragments (all when
/// `None`). Fragments of equal diameter give one point with the count of all of them.
///
/// Errors: no volume, a volume that is not a finite number > 0, `n_largest = Some(0)`.
pub fn fragment_size_distribution(
    volumes: &[f64],
    n_largest: Option<usize>,
) -> Result<SizeDistribution> {
    const WHAT: &str = "fragment size distribution";
    if volumes.is_empty() {
        return Err(err(WHAT, "no fragment volumes given"));
    }
    require_positive(WHAT, "volume", volumes)?;
    if n_largest == Some(0) {
        return Err(err(WHAT, "`n_largest` = 0: keep at least one fragment"));
    }
    let mut ds: Vec<f64> = volumes.iter().map(|v| equivalent_diameter(*v)).collect();
    ds.sort_by(|a, b| b.total_cmp(a));
    ds.truncate(n_largest.unwrap_or(ds.len()));
    let mut d = Vec::new();
    let mut count = Vec::new();
    for (i, x) in ds.iter().enumerate() {
        // The last fragment of a run of equal diameters carries the count of all of them.
        if i + 1 == ds.len() || ds[i + 1] != *x {
            d.push(*x);
            count.push((i + 1) as f64);
        }
    }
    Ok(SizeDistribution { d, count })
}

/// A fitted fractal dimension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FractalFit {
    /// Fractal dimension D_f (dimensionless): N(>=d) ~ d^(-D_f).
    pub d_f: f64,
    /// Prefactor C of N = C d^(-D_f) [m^D_f].
    pub prefactor: f64,
    /// R^2 of ln N against ln d.
    pub r_squared: f64,
    /// The distribution that was fitted.
    pub distribution: SizeDistribution,
}

/// Fit `N(>=d) = C d^(-D_f)` by least squares on ln N against ln d, over the
/// `n_largest` largest fragments (all when `None`).
///
/// Errors: as [`fragment_size_distribution`], and fewer than two distinct diameters.
pub fn fractal_dimension(volumes: &[f64], n_largest: Option<usize>) -> Result<FractalFit> {
    const WHAT: &str = "fractal dimension";
    let distribution = fragment_size_distribution(volumes, n_largest)?;
    if distribution.d.len() < 2 {
        return Err(err(
            WHAT,
            format!(
                "needs at least 2 distinct fragment diameters, got {}",
                distribution.d.len()
            ),
        ));
    }
    let lx: Vec<f64> = distribution.d.iter().map(|d| d.ln()).collect();
    let ly: Vec<f64> = distribution.count.iter().map(|n| n.ln()).collect();
    let f = line_fit(&lx, &ly).map_err(|e| err(WHAT, e))?;
    Ok(FractalFit {
        d_f: -f.slope,
        prefactor: f.intercept.exp(),
        r_squared: f.r_squared,
        distribution,
    })
}

//! Descriptive statistics and fits: mean, standard deviation, coefficient of variation,
//! least-squares line, power law on log-log data, Weibull rank regression, empirical CDF.
//!
//! Every function keeps the units of its input (a mean of stresses in Pa is in Pa) unless
//! its doc says otherwise. Failures are errors, never NaN:
//! empty input, fewer values than a fit needs, non-finite values, non-positive values
//! where a logarithm is taken, and degenerate data (all x equal in a fit).

use super::{err, require_finite, require_positive};
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// Arithmetic mean of `xs` (same unit as `xs`).
///
/// Errors: empty input, a non-finite value.
pub fn mean(xs: &[f64]) -> Result<f64> {
    if xs.is_empty() {
        return Err(err("mean", "no values"));
    }
    require_finite("mean", "x", xs)?;
    Ok(xs.iter().sum::<f64>() / xs.len() as f64)
}

/// Sample standard deviation of `xs` with Bessel's correction (divides by n - 1),
/// in the unit of `xs`.
///
/// Errors: fewer than 2 values, a non-finite value.
pub fn std_dev(xs: &[f64]) -> Result<f64> {
    if xs.len() < 2 {
        return Err(err(
            "standard deviation",
            format!("needs at least 2 values, got {}", xs.len()),
        ));
    }
    let m = mean(xs)?;
    let ss: f64 = xs.iter().map(|x| (x - m) * (x - m)).sum();
    Ok((ss / (xs.len() - 1) as f64).sqrt())
}

/// Coefficient of variation `std_dev / |mean|` (dimensionless), with the sample standard
/// deviation of [`std_dev`].
///
/// Errors: fewer than 2 values, a non-finite value, a zero mean.
pub fn coefficient_of_variation(xs: &[f64]) -> Result<f64> {
    let s = std_dev(xs)?;
    let m = mean(xs)?;
    if m == 0.0 {
        return Err(err(
            "coefficient of variation",
            "the mean is 0, the ratio is undefined",
        ));
    }
    Ok(s / m.abs())
}

/// A least-squares line `y = slope x + intercept`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LineFit {
    /// Slope [unit of y / unit of x].
    pub slope: f64,
    /// Intercept [unit of y].
    pub intercept: f64,
    /// Coefficient of determination 1 - SS_res / SS_tot in [0, 1] (1 when all y are equal,
    /// since the fit then reproduces them exactly).
    pub r_squared: f64,
    /// Number of points used.
    pub n: usize,
}

impl LineFit {
    /// The fitted y at `x`.
    pub fn eval(&self, x: f64) -> f64 {
        self.slope * x + self.intercept
    }
}

/// Ordinary least-squares fit of `y = slope x + intercept` (y on x).
///
/// Errors: different lengths, fewer than 2 points, a non-finite value, all x equal.
pub fn line_fit(xs: &[f64], ys: &[f64]) -> Result<LineFit> {
    const WHAT: &str = "line fit";
    if xs.len() != ys.len() {
        return Err(err(
            WHAT,
            format!("{} x values but {} y values", xs.len(), ys.len()),
        ));
    }
    if xs.len() < 2 {
        return Err(err(
            WHAT,
            format!("needs at least 2 points, got {}", xs.len()),
        ));
    }
    require_finite(WHAT, "x", xs)?;
    require_finite(WHAT, "y", ys)?;
    let n = xs.len() as f64;
    let mx = xs.iter().sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in xs.iter().zip(ys) {
        let (dx, dy) = (x - mx, y - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if xs.iter().all(|x| *x == xs[0]) || sxx == 0.0 {
        return Err(err(
            WHAT,
            format!("all x values are equal ({}): the slope is undefined", xs[0]),
        ));
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ss_res: f64 = xs
        .iter()
        .zip(ys)
        .map(|(x, y)| {
            let r = y - (slope * x + intercept);
            r * r
        })
        .sum();
    let r_squared = if syy == 0.0 {
        1.0
    } else {
        (1.0 - ss_res / syy).clamp(0.0, 1.0)
    };
    Ok(LineFit {
        slope,
        intercept,
        r_squared,
        n: xs.len(),
    })
}

/// A power law `y = a x^b` fitted on log-log data.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PowerLawFit {
    /// Prefactor a [unit of y / (unit of x)^b].
    pub a: f64,
    /// Exponent b (dimensionless).
    pub b: f64,
    /// R^2 of the line fit of ln y on ln x (not of y on x).
    pub r_squared: f64,
    /// Number of points used.
    pub n: usize,
}

impl PowerLawFit {
    /// The fitted y at `x` (x > 0).
    pub fn eval(&self, x: f64) -> f64 {
        self.a * x.powf(self.b)
    }
}

/// Fit `y = a x^b` by least squares of `ln y = ln a + b ln x`.
///
/// Errors: as [`line_fit`], plus any x or y that is not > 0.
pub fn power_law_fit(xs: &[f64], ys: &[f64]) -> Result<PowerLawFit> {
    const WHAT: &str = "power-law fit";
    if xs.len() != ys.len() {
        return Err(err(
            WHAT,
            format!("{} x values but {} y values", xs.len(), ys.len()),
        ));
    }
    require_positive(WHAT, "x", xs)?;
    require_positive(WHAT, "y", ys)?;
    let lx: Vec<f64> = xs.iter().map(|x| x.ln()).collect();
    let ly: Vec<f64> = ys.iter().map(|y| y.ln()).collect();
    let f = line_fit(&lx, &ly).map_err(|e| err(WHAT, e))?;
    Ok(PowerLawFit {
        a: f.intercept.exp(),
        b: f.slope,
        r_squared: f.r_squared,
        n: f.n,
    })
}

/// Median ranks by Bernard's approximation: `P_i = (i - 0.3) / (n + 0.4)`, i = 1..n
/// (dimensionless, ascending, all strictly inside (0, 1)).
pub fn median_ranks(n: usize) -> Vec<f64> {
    let d = n as f64 + 0.4;
    (1..=n).map(|i| (i as f64 - 0.3) / d).collect()
}

/// A two-parameter Weibull distribution `P(x) = 1 - exp(-(x / x0)^m)` and the quality of
/// the rank regression that produced it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WeibullFit {
    /// Weibull modulus m (dimensionless, > 0): larger means less scatter.
    pub modulus: f64,
    /// Scale x0 [unit of x]: the value with P = 1 - 1/e = 63.2 %.
    pub scale: f64,
    /// R^2 of the regression line on the Weibull plot (ln(-ln(1-P)) against ln x).
    pub r_squared: f64,
    /// Number of values used.
    pub n: usize,
}

impl WeibullFit {
    /// Cumulative probability P(x) in [0, 1] (0 for x <= 0).
    pub fn cdf(&self, x: f64) -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        -(-(x / self.scale).powf(self.modulus)).exp_m1()
    }

    /// The value x with P(x) = p, for p in (0, 1) [unit of x]; `None` outside (0, 1).
    pub fn quantile(&self, p: f64) -> Option<f64> {
        weibull_quantile(p, self.modulus, self.scale)
    }

    /// Natural log of the probability density at x > 0 [ln(1 / unit of x)];
    /// `None` for x <= 0 or non-finite x, where the density is 0 (or undefined).
    pub fn ln_pdf(&self, x: f64) -> Option<f64> {
        if !(x.is_finite() && x > 0.0) {
            return None;
        }
        let (m, s) = (self.modulus, self.scale);
        let z = x / s;
        Some(m.ln() - s.ln() + (m - 1.0) * z.ln() - z.powf(m))
    }
}

/// The Weibull quantile `x0 (-ln(1 - p))^(1/m)` for p in (0, 1), m > 0, x0 > 0
/// [unit of x0]; `None` if an argument is out of range.
pub fn weibull_quantile(p: f64, modulus: f64, scale: f64) -> Option<f64> {
    if !(p > 0.0 && p < 1.0 && modulus > 0.0 && scale > 0.0 && modulus.is_finite()) {
        return None;
    }
    if !scale.is_finite() {
        return None;
    }
    Some(scale * (-(-p).ln_1p()).powf(1.0 / modulus))
}

/// Points of the Weibull probability plot of `xs`: the values sorted ascending and their
/// median ranks P_i ([`median_ranks`]). The plot's axes are ln x and ln(-ln(1 - P)).
///
/// Errors: empty input, a value that is not > 0 (a logarithm is taken).
pub fn weibull_plot_points(xs: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
    const WHAT: &str = "Weibull plot";
    if xs.is_empty() {
        return Err(err(WHAT, "no values"));
    }
    require_positive(WHAT, "x", xs)?;
    let mut s = xs.to_vec();
    s.sort_by(f64::total_cmp);
    let p = median_ranks(s.len());
    Ok((s, p))
}

/// Weibull fit by rank regression with median ranks: sort the values, give the i-th
/// smallest the probability P_i = (i - 0.3)/(n + 0.4), and fit the line
/// `ln(-ln(1 - P_i)) = m ln x_i - m ln x0` by least squares (ln(-ln(1-P)) on ln x, the
/// Weibull plot used for grain strengths). m is the slope, x0 = exp(-intercept / m).
///
/// Errors: fewer than 2 values, a value that is not > 0, all values equal.
pub fn weibull_fit(xs: &[f64]) -> Result<WeibullFit> {
    const WHAT: &str = "Weibull fit";
    if xs.len() < 2 {
        return Err(err(
            WHAT,
            format!("needs at least 2 values, got {}", xs.len()),
        ));
    }
    let (s, p) = weibull_plot_points(xs)?;
    let lx: Vec<f64> = s.iter().map(|x| x.ln()).collect();
    let ly: Vec<f64> = p.iter().map(|p| (-(-p).ln_1p()).ln()).collect();
    let f = line_fit(&lx, &ly).map_err(|e| err(WHAT, e))?;
    if f.slope.is_nan() || f.slope <= 0.0 {
        return Err(err(
            WHAT,
            format!("non-positive modulus {} from degenerate data", f.slope),
        ));
    }
    let scale = (-f.intercept / f.slope).exp();
    if !(scale.is_finite() && scale > 0.0) {
        return Err(err(
            WHAT,
            format!("scale {scale} is not a finite number > 0"),
        ));
    }
    Ok(WeibullFit {
        modulus: f.slope,
        scale,
        r_squared: f.r_squared,
        n: f.n,
    })
}

/// An empirical cumulative distribution: values sorted ascending, `p[i] = (i+1)/n`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ecdf {
    /// The values, sorted ascending [unit of the input].
    pub x: Vec<f64>,
    /// Fraction of values <= `x[i]` counting positions, `(i+1)/n` (dimensionless). With ties
    /// the staircase rises in several steps at the same x; [`Ecdf::eval`] gives the top.
    pub p: Vec<f64>,
}

impl Ecdf {
    /// Fraction of the values that are <= `t` (dimensionless, in [0, 1]).
    pub fn eval(&self, t: f64) -> f64 {
        let k = self.x.partition_point(|x| *x <= t);
        k as f64 / self.x.len() as f64
    }
}

/// The empirical cumulative distribution of `xs`.
///
/// Errors: empty input, a non-finite value.
pub fn ecdf(xs: &[f64]) -> Result<Ecdf> {
    if xs.is_empty() {
        return Err(err("empirical CDF", "no values"));
    }
    require_finite("empirical CDF", "x", xs)?;
    let mut x = xs.to_vec();
    x.sort_by(f64::total_cmp);
    let n = x.len() as f64;
    let p = (1..=x.len()).map(|i| i as f64 / n).collect();
    Ok(Ecdf { x, p })
}

//! Descriptive statistics and fits against closed forms and hand computations.

use fdem_core::analysis::stats::*;
use proptest::prelude::*;

/// Relative difference.
fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn mean_std_cv_by_hand() {
    // Sum 40, mean 5; squared deviations 9+1+1+1+0+0+4+16 = 32; sample variance 32/7.
    let x = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
    assert_eq!(mean(&x).unwrap(), 5.0);
    // 1e-15: a handful of additions and one sqrt, each rounding at 1 ulp.
    assert!(rel(std_dev(&x).unwrap(), (32.0f64 / 7.0).sqrt()) < 1e-15);
    assert!(
        rel(
            coefficient_of_variation(&x).unwrap(),
            (32.0f64 / 7.0).sqrt() / 5.0
        ) < 1e-15
    );
}

#[test]
fn descriptive_errors() {
    assert!(mean(&[]).is_err());
    assert!(mean(&[1.0, f64::NAN]).is_err());
    assert!(std_dev(&[1.0]).is_err());
    assert!(coefficient_of_variation(&[-1.0, 1.0]).is_err()); // mean 0
    let e = std_dev(&[1.0, f64::INFINITY]).unwrap_err();
    assert!(e.to_string().contains("x[1]"), "{e}");
}

#[test]
fn line_fit_exact_and_by_hand() {
    let x = [0.0, 1.0, 2.0, 3.0, 4.0];
    let y: Vec<f64> = x.iter().map(|x| 2.0 - 0.5 * x).collect();
    let f = line_fit(&x, &y).unwrap();
    // Exact data: round-off only.
    assert!((f.slope + 0.5).abs() < 1e-14 && (f.intercept - 2.0).abs() < 1e-14);
    assert!((f.r_squared - 1.0).abs() < 1e-14);
    assert_eq!(f.n, 5);

    // By hand: mean x = 3, mean y = 6, Sxx = 10, Sxy = 8 + 1.9 + 0 + 2.2 + 7.6 = 19.7,
    // Syy = 16 + 3.61 + 0.01 + 4.84 + 14.44 = 38.9; slope 1.97, intercept 6 - 5.91 = 0.09,
    // R^2 = slope Sxy / Syy = 38.809 / 38.9.
    let x = [1.0, 2.0, 3.0, 4.0, 5.0];
    let y = [2.0, 4.1, 5.9, 8.2, 9.8];
    let f = line_fit(&x, &y).unwrap();
    assert!((f.slope - 1.97).abs() < 1e-12);
    assert!((f.intercept - 0.09).abs() < 1e-12);
    assert!((f.r_squared - 38.809 / 38.9).abs() < 1e-12);
    assert!((f.eval(10.0) - (19.7 + 0.09)).abs() < 1e-12);
}

#[test]
fn line_fit_errors() {
    assert!(line_fit(&[1.0], &[1.0]).is_err());
    assert!(line_fit(&[1.0, 2.0], &[1.0]).is_err());
    assert!(line_fit(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).is_err());
    assert!(line_fit(&[0.1, 0.1, 0.1], &[1.0, 2.0, 3.0]).is_err());
    assert!(line_fit(&[1.0, f64::NAN], &[1.0, 2.0]).is_err());
    // Constant y: the horizontal line is exact, R^2 = 1 by convention (documented).
    let f = line_fit(&[1.0, 2.0, 3.0], &[4.0, 4.0, 4.0]).unwrap();
    assert_eq!((f.slope, f.intercept, f.r_squared), (0.0, 4.0, 1.0));
}

#[test]
fn power_law_is_exact_on_synthetic_data() {
    for (a, b) in [(2.5e3, -0.45), (1e-7, 3.0), (42.0, 0.5)] {
        let x: Vec<f64> = (0..12).map(|i| 1e-4 * 1.7f64.powi(i)).collect();
        let y: Vec<f64> = x.iter().map(|x| a * x.powf(b)).collect();
        let f = power_law_fit(&x, &y).unwrap();
        // 1e-12 (the brief's bound): logs of exact data, a 12-point sum; error ~1e-14.
        assert!((f.b - b).abs() < 1e-12, "b {} vs {b}", f.b);
        assert!(rel(f.a, a) < 1e-12, "a {} vs {a}", f.a);
        assert!((f.r_squared - 1.0).abs() < 1e-12);
        assert!(rel(f.eval(0.3), a * 0.3f64.powf(b)) < 1e-12);
    }
}

#[test]
fn power_law_rejects_non_positive() {
    let e = power_law_fit(&[1.0, 0.0], &[1.0, 2.0]).unwrap_err();
    assert!(e.to_string().contains("x[1]"), "{e}");
    assert!(power_law_fit(&[1.0, 2.0], &[-1.0, 2.0]).is_err());
    assert!(power_law_fit(&[1.0], &[1.0]).is_err());
}

#[test]
fn median_ranks_bernard() {
    let p = median_ranks(4);
    // (i - 0.3) / 4.4
    for (i, p) in p.iter().enumerate() {
        assert!((p - (i as f64 + 0.7) / 4.4).abs() < 1e-15);
    }
}

#[test]
fn weibull_recovers_exact_quantiles() {
    for (m, x0, n) in [(3.5, 25e6, 30), (8.0, 1.2e-3, 10), (1.2, 4.0, 5)] {
        let p = median_ranks(n);
        // Reverse order on input: the fit must sort.
        let x: Vec<f64> = p
            .iter()
            .rev()
            .map(|p| x0 * (-(1.0 - p).ln()).powf(1.0 / m))
            .collect();
        let f = weibull_fit(&x).unwrap();
        // The brief's 1 % bound; exact data give round-off only (checked at 1e-9 too).
        assert!(rel(f.modulus, m) < 0.01 && rel(f.scale, x0) < 0.01);
        assert!(rel(f.modulus, m) < 1e-9 && rel(f.scale, x0) < 1e-9, "{f:?}");
        assert!((f.r_squared - 1.0).abs() < 1e-12);
        assert_eq!(f.n, n);
        // At x0, P = 1 - 1/e by definition of the scale.
        assert!((f.cdf(x0) - (1.0 - (-1.0f64).exp())).abs() < 1e-9);
    }
}

#[test]
fn weibull_density_and_quantile() {
    let f = WeibullFit {
        modulus: 4.0,
        scale: 2.0,
        r_squared: 1.0,
        n: 2,
    };
    for x in [0.3, 1.0, 2.0, 3.7] {
        // Density against a central difference of the CDF (independent): h = 1e-5 gives
        // a truncation error ~h^2 f''' ~ 1e-10, round-off ~1e-16 / h ~ 1e-11.
        let h = 1e-5;
        let num = (f.cdf(x + h) - f.cdf(x - h)) / (2.0 * h);
        assert!(rel(f.ln_pdf(x).unwrap().exp(), num) < 1e-8, "x = {x}");
        let p = f.cdf(x);
        assert!(rel(f.quantile(p).unwrap(), x) < 1e-12);
    }
    assert_eq!(f.cdf(0.0), 0.0);
    assert_eq!(f.cdf(-1.0), 0.0);
    assert!(f.ln_pdf(0.0).is_none() && f.ln_pdf(f64::NAN).is_none());
    assert!(weibull_quantile(1.0, 2.0, 1.0).is_none());
    assert!(weibull_quantile(0.5, 0.0, 1.0).is_none());
}

#[test]
fn weibull_errors() {
    assert!(weibull_fit(&[1.0]).is_err());
    assert!(weibull_fit(&[2.0, 2.0, 2.0]).is_err());
    let e = weibull_fit(&[1.0, 2.0, 0.0]).unwrap_err();
    assert!(e.to_string().contains("x[2]"), "{e}");
    assert!(weibull_fit(&[1.0, f64::NAN]).is_err());
    assert!(weibull_plot_points(&[]).is_err());
}

#[test]
fn ecdf_counts() {
    let e = ecdf(&[3.0, 1.0, 2.0, 2.0]).unwrap();
    assert_eq!(e.x, vec![1.0, 2.0, 2.0, 3.0]);
    assert_eq!(e.p, vec![0.25, 0.5, 0.75, 1.0]);
    assert_eq!(e.eval(0.5), 0.0);
    assert_eq!(e.eval(2.0), 0.75);
    assert_eq!(e.eval(2.5), 0.75);
    assert_eq!(e.eval(3.0), 1.0);
    assert!(ecdf(&[]).is_err());
    assert!(ecdf(&[f64::NEG_INFINITY]).is_err());
}

proptest! {
    /// Scaling every value by c scales x0 by c and leaves m and R^2 unchanged (the rank
    /// regression is invariant in ln x up to a shift). 1e-9: round-off of ln/exp.
    #[test]
    fn weibull_scale_equivariance(
        xs in proptest::collection::vec(0.1f64..100.0, 3..30),
        c in 1e-6f64..1e6,
    ) {
        prop_assume!(xs.iter().any(|x| *x != xs[0]));
        let f = weibull_fit(&xs).unwrap();
        let scaled: Vec<f64> = xs.iter().map(|x| x * c).collect();
        let g = weibull_fit(&scaled).unwrap();
        prop_assert!(rel(g.modulus, f.modulus) < 1e-9);
        prop_assert!(rel(g.scale, c * f.scale) < 1e-9);
        prop_assert!((g.r_squared - f.r_squared).abs() < 1e-9);
        prop_assert!(f.r_squared >= 0.0 && f.r_squared <= 1.0);
    }
}

//! Breakage-criteria comparison on constructed data with closed-form scores.

use fdem_core::analysis::criteria::*;
use fdem_core::analysis::stats::{coefficient_of_variation, median_ranks, weibull_quantile};

/// Weibull pdf, written out: (m/x0) (x/x0)^(m-1) exp(-(x/x0)^m).
fn ln_pdf(x: f64, m: f64, x0: f64) -> f64 {
    (m / x0).ln() + (m - 1.0) * (x / x0).ln() - (x / x0).powf(m)
}

/// Cases 0, 2, 4...: exact median-rank quantiles of Weibull(m, x0), so the training fit
/// is exact; cases 1, 3, 5...: `shift` times the quantiles at q_j = (j - 1/2)/k.
fn cases(m: f64, x0: f64, k: usize, shift: f64) -> (Vec<f64>, Vec<f64>) {
    let train: Vec<f64> = median_ranks(k)
        .iter()
        .map(|p| weibull_quantile(*p, m, x0).unwrap())
        .collect();
    let q: Vec<f64> = (1..=k).map(|j| (j as f64 - 0.5) / k as f64).collect();
    let test: Vec<f64> = q
        .iter()
        .map(|q| shift * weibull_quantile(*q, m, x0).unwrap())
        .collect();
    let mut all = Vec::new();
    // Interleave with the training half reversed: order within a half does not matter.
    for j in 0..k {
        all.push(train[k - 1 - j]);
        all.push(test[j]);
    }
    (all, q)
}

#[test]
fn ks_distance_closed_form() {
    // One value at the median of U(0,1): the ECDF jumps 0 -> 1 there, D = 1/2.
    let d = ks_distance(&[0.5], |x| x.clamp(0.0, 1.0)).unwrap();
    assert!((d - 0.5).abs() < 1e-15);
    // Values at (j - 1/2)/k of U(0,1): D = 1/(2k).
    let x: Vec<f64> = (1..=8).map(|j| (j as f64 - 0.5) / 8.0).collect();
    let d = ks_distance(&x, |x| x).unwrap();
    assert!((d - 1.0 / 16.0).abs() < 1e-15);
    assert!(ks_distance(&[], |x| x).is_err());
}

#[test]
fn split_half_on_a_matching_distribution() {
    let (m, x0, k) = (5.0, 30e6, 10);
    let (v, _) = cases(m, x0, k, 1.0);
    let s = split_half_score(&v).unwrap();
    assert_eq!((s.n_train, s.n_test), (k, k));
    // The training fit is exact (round-off only).
    assert!((s.fit.modulus - m).abs() < 1e-9 * m && (s.fit.scale - x0).abs() < 1e-9 * x0);
    // Held-out values at P = (j - 1/2)/k of the same law: D = 1/(2k) exactly.
    assert!((s.ks_distance - 0.5 / k as f64).abs() < 1e-9);
    assert!((s.ks_critical_95 - 1.36 / (k as f64).sqrt()).abs() < 1e-15);
    // Log-likelihood of u = x / mean(train): ln f_x(x) + ln(mean(train)).
    let train: Vec<f64> = v.iter().step_by(2).copied().collect();
    let mean = train.iter().sum::<f64>() / k as f64;
    let expect: f64 = v
        .iter()
        .skip(1)
        .step_by(2)
        .map(|x| ln_pdf(*x, m, x0) + mean.ln())
        .sum::<f64>()
        / k as f64;
    assert!((s.mean_log_likelihood - expect).abs() < 1e-9 * expect.abs());
}

#[test]
fn split_half_penalises_a_wrong_prediction() {
    let (m, x0, k) = (5.0, 30e6, 10);
    let (good, _) = cases(m, x0, k, 1.0);
    let (bad, q) = cases(m, x0, k, 1.3);
    let g = split_half_score(&good).unwrap();
    let b = split_half_score(&bad).unwrap();
    // Closed form for the shifted half: P(1.3 x_q) = 1 - (1 - q)^(1.3^m); ECDF at the
    // j-th value is j/k, just before it (j-1)/k.
    let expect = q
        .iter()
        .enumerate()
        .map(|(i, q)| {
            let p = 1.0 - (1.0 - q).powf(1.3f64.powf(m));
            ((i + 1) as f64 / k as f64 - p)
                .abs()
                .max((p - i as f64 / k as f64).abs())
        })
        .fold(0.0, f64::max);
    assert!(
        (b.ks_distance - expect).abs() < 1e-9,
        "{} vs {expect}",
        b.ks_distance
    );
    assert!(b.ks_distance > g.ks_distance);
    assert!(b.mean_log_likelihood < g.mean_log_likelihood);
}

#[test]
fn scores_are_unit_free() {
    // The same criterion in Pa and in MPa scores the same; the modulus too.
    let (v, _) = cases(4.0, 25e6, 8, 1.1);
    let mpa: Vec<f64> = v.iter().map(|x| x * 1e-6).collect();
    let a = split_half_score(&v).unwrap();
    let b = split_half_score(&mpa).unwrap();
    assert!((a.ks_distance - b.ks_distance).abs() < 1e-9);
    assert!((a.mean_log_likelihood - b.mean_log_likelihood).abs() < 1e-9);
    assert!((a.fit.modulus - b.fit.modulus).abs() < 1e-9);
}

#[test]
fn compare_two_criteria() {
    let (stress, _) = cases(8.0, 30e6, 10, 1.0);
    let (energy, _) = cases(2.0, 1e-6, 10, 1.0);
    let r = compare_criteria(&[
        CriterionValues {
            name: "sigma_f".into(),
            unit: "Pa".into(),
            values: stress.clone(),
        },
        CriterionValues {
            name: "max E_S+E_E".into(),
            unit: "J".into(),
            values: energy.clone(),
        },
    ])
    .unwrap();
    assert_eq!(r.len(), 2);
    assert_eq!(r[0].n, 20);
    assert_eq!(r[0].cv, coefficient_of_variation(&stress).unwrap());
    assert_eq!(r[1].cv, coefficient_of_variation(&energy).unwrap());
    // Less scatter (m = 8) than the energy (m = 2): smaller CV, larger modulus. The
    // pooled set is not exactly on median ranks, so the moduli are only near 8 and 2:
    // the halves interleave, an error of a few per cent (bound 10 %).
    assert!(r[0].cv < r[1].cv);
    assert!(
        (r[0].weibull.modulus - 8.0).abs() < 0.8,
        "{}",
        r[0].weibull.modulus
    );
    assert!(
        (r[1].weibull.modulus - 2.0).abs() < 0.2,
        "{}",
        r[1].weibull.modulus
    );
    // Serialisable for the study report.
    let json = serde_json::to_string(&r).unwrap();
    assert!(json.contains("\"ks_distance\""));
}

#[test]
fn errors() {
    assert!(split_half_score(&[1.0, 2.0, 3.0]).is_err());
    assert!(split_half_score(&[1.0, 2.0, 3.0, -4.0]).is_err());
    // Training half all equal: no Weibull fit.
    assert!(split_half_score(&[2.0, 1.0, 2.0, 3.0, 2.0]).is_err());
    assert!(compare_criteria(&[]).is_err());
    let c = |n: usize| CriterionValues {
        name: format!("c{n}"),
        unit: "Pa".into(),
        values: (1..=n).map(|i| i as f64).collect(),
    };
    let e = compare_criteria(&[c(6), c(5)]).unwrap_err();
    assert!(e.to_string().contains("c5"), "{e}");
    let e = criterion_report(&CriterionValues {
        values: vec![1.0, 2.0, f64::NAN, 3.0],
        ..c(4)
    })
    .unwrap_err();
    assert!(
        e.to_string().contains("c4") && e.to_string().contains("value[2]"),
        "{e}"
    );
}

//! Fragment size distribution and fractal dimension on sets built from an exact power law.

use fdem_core::analysis::fractal::*;
use std::f64::consts::PI;

/// Volumes whose i-th largest diameter satisfies i = C d_i^(-D) exactly.
fn power_law_volumes(c: f64, d_f: f64, n: usize) -> Vec<f64> {
    (1..=n)
        .map(|i| {
            let d = (c / i as f64).powf(1.0 / d_f);
            PI / 6.0 * d * d * d
        })
        .collect()
}

#[test]
fn equivalent_diameter_of_a_sphere() {
    // A sphere of diameter 1 mm has V = pi/6 mm^3.
    let d = equivalent_diameter(PI / 6.0 * 1e-9);
    assert!((d - 1e-3).abs() < 1e-18);
}

#[test]
fn exact_power_law_recovers_d_f() {
    for (c, d_f) in [(5e-8, 2.5), (1e-9, 2.0), (3.0, 1.5)] {
        let mut v = power_law_volumes(c, d_f, 25);
        v.reverse(); // any order
        let f = fractal_dimension(&v, None).unwrap();
        // Round-off of cbrt/ln/exp over 25 points: 1e-10 relative is ample.
        assert!((f.d_f - d_f).abs() < 1e-10 * d_f, "{} vs {d_f}", f.d_f);
        assert!((f.prefactor - c).abs() < 1e-9 * c, "{} vs {c}", f.prefactor);
        assert!((f.r_squared - 1.0).abs() < 1e-12);
        assert_eq!(f.distribution.d.len(), 25);
        assert_eq!(f.distribution.count[0], 1.0);
        // Only the 10 largest: the same exact line.
        let g = fractal_dimension(&v, Some(10)).unwrap();
        assert!((g.d_f - d_f).abs() < 1e-10 * d_f);
        assert_eq!(
            g.distribution.count,
            (1..=10).map(|i| i as f64).collect::<Vec<_>>()
        );
    }
}

#[test]
fn ties_count_all_equal_fragments() {
    // Two unit-diameter fragments and one of diameter 0.5: N(>=1) = 2, N(>=0.5) = 3.
    let v1 = PI / 6.0;
    let v2 = PI / 6.0 * 0.125;
    let s = fragment_size_distribution(&[v2, v1, v1], None).unwrap();
    assert_eq!(s.count, vec![2.0, 3.0]);
    assert!((s.d[0] - 1.0).abs() < 1e-15 && (s.d[1] - 0.5).abs() < 1e-15);
    // Slope between the two points: D_f = ln(3/2) / ln(2).
    let f = fractal_dimension(&[v2, v1, v1], None).unwrap();
    assert!((f.d_f - (1.5f64).ln() / 2f64.ln()).abs() < 1e-12);
}

#[test]
fn errors() {
    assert!(fragment_size_distribution(&[], None).is_err());
    assert!(fragment_size_distribution(&[1.0], Some(0)).is_err());
    assert!(fragment_size_distribution(&[1.0, -1.0], None).is_err());
    assert!(fractal_dimension(&[1.0, f64::NAN], None).is_err());
    // One fragment, or all of one size: no slope.
    assert!(fractal_dimension(&[1.0], None).is_err());
    assert!(fractal_dimension(&[1.0, 1.0, 1.0], None).is_err());
}

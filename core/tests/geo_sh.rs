//! Spherical harmonics: basis identities, fits, descriptors, files and synthetic grains.

use fdem_core::geometry::icosphere::icosphere;
use fdem_core::geometry::sh::{fit_sh, index, legendre_normalized, real_basis, ShSurface};
use fdem_core::geometry::synthetic::{synthetic_grain, SyntheticSpectrum};
use std::f64::consts::PI;

#[test]
fn addition_theorem_to_degree_40() {
    // Σ_m Y_n^m(u)^2 = (2n+1)/(4π) for orthonormal harmonics, at any direction: an identity
    // that tests normalisation and the stability of the recursion at every degree.
    let mut s = Vec::new();
    let mut b = Vec::new();
    for u in icosphere(1)
        .points
        .iter()
        .chain([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8]].iter())
    {
        real_basis(40, u, &mut s, &mut b);
        for n in 0..=40usize {
            let sum: f64 = (index(n, -(n as isize))..=index(n, n as isize))
                .map(|i| b[i] * b[i])
                .sum();
            let exact = (2 * n + 1) as f64 / (4.0 * PI);
            assert!(
                (sum - exact).abs() < 1e-12 * exact,
                "n {n}: {sum} vs {exact}"
            );
        }
    }
}

#[test]
fn low_degree_closed_forms() {
    // P̄_2^0 = sqrt(5/(16π)) (3x² - 1), P̄_2^2 = sqrt(15/(32π)) (1 - x²), P̄_3^1 =
    // sqrt(21/(64π)) sinθ (5x² - 1)  (orthonormal, no Condon-Shortley phase, /√2 of the real
    // basis for m > 0); tolerance: rounding.
    let mut p = Vec::new();
    for x in [-0.9, -0.3, 0.0, 0.4, 0.95f64] {
        let st = (1.0 - x * x).sqrt();
        legendre_normalized(3, x, st, &mut p);
        let at = |n: usize, m: usize| p[n * (n + 1) / 2 + m];
        assert!((at(2, 0) - (5.0 / (16.0 * PI)).sqrt() * (3.0 * x * x - 1.0)).abs() < 1e-14);
        assert!((at(2, 2) - (15.0 / (32.0 * PI)).sqrt() * (1.0 - x * x)).abs() < 1e-14);
        assert!((at(3, 1) - (21.0 / (64.0 * PI)).sqrt() * st * (5.0 * x * x - 1.0)).abs() < 1e-14);
    }
}

#[test]
fn sphere_fit_has_a_single_coefficient() {
    let r = 0.5e-3;
    let pts: Vec<_> = icosphere(3)
        .points
        .iter()
        .map(|u| [1e-3 + r * u[0], r * u[1], -2e-3 + r * u[2]])
        .collect();
    let (sh, rep) = fit_sh(&pts, &[1e-3, 0.0, -2e-3], 8).unwrap();
    // a_0^0 = sqrt(4π) r; every other coefficient is zero to rounding (1e-12 of a_0^0).
    assert!((sh.coeffs[0] - (4.0 * PI).sqrt() * r).abs() < 1e-12 * r);
    for c in &sh.coeffs[1..] {
        assert!(c.abs() < 1e-12 * sh.coeffs[0]);
    }
    assert!(rep.max_abs < 1e-15);
}

fn ellipsoid_points(a: f64, b: f64, c: f64, k: u32) -> Vec<[f64; 3]> {
    icosphere(k)
        .points
        .iter()
        .map(|u| {
            let r = 1.0 / ((u[0] / a).powi(2) + (u[1] / b).powi(2) + (u[2] / c).powi(2)).sqrt();
            [r * u[0], r * u[1], r * u[2]]
        })
        .collect()
}

#[test]
fn ellipsoid_sh_volume_converges() {
    let (a, b, c) = (0.6e-3, 0.5e-3, 0.4e-3);
    let exact = 4.0 * PI * a * b * c / 3.0;
    let pts = ellipsoid_points(a, b, c, 4);
    let mut errs = Vec::new();
    for n in [2usize, 4, 6, 8, 10, 12] {
        let (sh, _) = fit_sh(&pts, &[0.0; 3], n).unwrap();
        errs.push(((sh.volume() - exact) / exact).abs());
    }
    println!("ellipsoid SH volume rel. errors at degrees 2..12: {errs:?}");
    // Brief: within 1e-4 at degree >= 10; and the error falls with degree.
    assert!(errs[4] < 1e-4 && errs[5] < 1e-4, "{errs:?}");
    assert!(errs[5] < errs[0]);
}

fn rotation(ax: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
    let n = (ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]).sqrt();
    let (x, y, z) = (ax[0] / n, ax[1] / n, ax[2] / n);
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

#[test]
fn descriptors_are_rotation_invariant() {
    // A band-limited analytic grain (degree 8) rotated by R: r'(u) = r(Rᵀu). Sampling r' on a
    // 2,562-direction icosphere and refitting to degree 8 recovers the rotated coefficients
    // exactly (up to rounding), so D_n must agree to 1e-9 relative.
    let spec = SyntheticSpectrum {
        degree: 8,
        ..Default::default()
    };
    let g = synthetic_grain(7, &spec).unwrap();
    let d0 = g.descriptors();
    let rot = rotation([0.3, -0.5, 0.8], 1.1);
    let pts: Vec<_> = icosphere(4)
        .points
        .iter()
        .map(|u| {
            let v = [
                rot[0][0] * u[0] + rot[1][0] * u[1] + rot[2][0] * u[2],
                rot[0][1] * u[0] + rot[1][1] * u[1] + rot[2][1] * u[2],
                rot[0][2] * u[0] + rot[1][2] * u[1] + rot[2][2] * u[2],
            ];
            let r = g.radius(&v);
            [r * u[0], r * u[1], r * u[2]]
        })
        .collect();
    let (fit, rep) = fit_sh(&pts, &[0.0; 3], 8).unwrap();
    assert!(rep.max_abs < 1e-15, "band-limited fit is exact: {rep:?}");
    let d1 = fit.descriptors();
    // The rotation really changes the coefficients (else the test would prove nothing).
    let change: f64 = fit
        .coeffs
        .iter()
        .zip(&g.coeffs)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(change > 1e-5 * g.coeffs[0]);
    for n in 0..=8 {
        // Relative 1e-9, plus an absolute floor of 1e-12 D_0 for the empty degree 1 (rounding
        // noise of a fit whose coefficients are of size D_0 is ~1e-16 D_0 per coefficient).
        assert!(
            (d0[n] - d1[n]).abs() <= 1e-9 * d0[n] + 1e-12 * d0[0],
            "n {n}: {} vs {}",
            d0[n],
            d1[n]
        );
    }
}

#[test]
fn synthetic_grain_hits_its_target_spectrum() {
    let spec = SyntheticSpectrum::default();
    for seed in [1u64, 2, 3] {
        let g = synthetic_grain(seed, &spec).unwrap();
        // Independent path: mesh the grain surface (level-4 icosphere, 2,562 vertices) and refit
        // the vertex positions; the spectrum from the refit must equal the target built from the
        // base D_0, D_2 (relative 1e-9: an exact refit of a degree-15 function).
        let surf = g.surface_mesh(4);
        let (fit, _) = fit_sh(&surf.points, &[0.0; 3], 15).unwrap();
        let d = fit.descriptors();
        let target = spec.target_descriptors(d[0], d[2]);
        for n in 0..=15 {
            assert!(
                (d[n] - target[n]).abs() <= 1e-9 * d[0],
                "seed {seed} n {n}: {} vs {}",
                d[n],
                target[n]
            );
        }
        // Closed-form decay of the target: D_8/D_4 = 2^-beta_roundness, D_15/D_10 = 1.5^-beta_roughness.
        assert!((d[8] / d[4] - 2f64.powf(-spec.beta_roundness)).abs() < 1e-8);
        assert!((d[15] / d[10] - 1.5f64.powf(-spec.beta_roughness)).abs() < 1e-8);
        // Equivalent diameter: the perturbation keeps the volume within 2 % of the base's
        // (the degree >= 3 terms are a few % of D_0 and enter the volume at second order).
        // Elongation and flatness measured on the surface (principal dimensions) are calibrated
        // to the targets to 0.002 (module docs); measured here on the same level-4 surface.
        let props = fdem_core::geometry::measures::surface_mass_properties(&surf);
        let f = fdem_core::geometry::measures::principal_frame(&props, &surf.points);
        let (ei, fi) = (
            f.dimensions[1] / f.dimensions[0],
            f.dimensions[2] / f.dimensions[1],
        );
        println!("seed {seed}: elongation {ei:.5}, flatness {fi:.5}");
        assert!((ei - spec.elongation).abs() < 2e-3 && (fi - spec.flatness).abs() < 2e-3);
        let deq = (6.0 * g.volume() / PI).cbrt();
        assert!((deq / spec.equivalent_diameter - 1.0).abs() < 0.02, "{deq}");
    }
    // Different seeds differ, the same seed repeats.
    let a = synthetic_grain(1, &spec).unwrap();
    let b = synthetic_grain(2, &spec).unwrap();
    assert_eq!(a, synthetic_grain(1, &spec).unwrap());
    assert!(a.coeffs != b.coeffs);
}

#[test]
fn coefficient_file_round_trip_and_convention() {
    let dir = std::env::temp_dir().join(format!("fdem-geo-sh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("grain.sh");
    let g = synthetic_grain(
        3,
        &SyntheticSpectrum {
            degree: 6,
            ..Default::default()
        },
    )
    .unwrap();
    g.write(&path).unwrap();
    let back = ShSurface::read(&path).unwrap();
    for (a, b) in g.coeffs.iter().zip(&back.coeffs) {
        // `{:e}` prints the shortest round-tripping decimal, so only the √2 scaling between the
        // real and complex sets rounds: a few ulps of the largest coefficient.
        assert!(
            (a - b).abs() <= 4.0 * f64::EPSILON * g.coeffs[0],
            "{a} vs {b}"
        );
    }
    assert_eq!(back.degree, g.degree);
    // Convention check against a hand-evaluated complex series: c_1^1 = 0.1 + 0.2i (and its
    // partner c_1^{-1} = -conj) in mm gives r = 2 Re(c Y_1^1), Y_1^1 = -sqrt(3/(8π)) sinθ e^{iφ}.
    let text = "# units: mm\n0 0 1.0 0\n1 1 0.1 0.2\n1 -1 -0.1 0.2\n";
    let s = ShSurface::parse(text, std::path::Path::new("inline")).unwrap();
    let (th, ph) = (0.7f64, 1.9f64);
    let y = -(3.0 / (8.0 * PI)).sqrt() * th.sin();
    let re = 0.1 * ph.cos() - 0.2 * ph.sin();
    let exact = 1e-3 * ((1.0 / (4.0 * PI)).sqrt() + 2.0 * y * re);
    assert!((s.radius_at(th, ph) - exact).abs() < 1e-15);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_coefficient_files_are_errors_with_lines() {
    let p = std::path::Path::new("g.sh");
    let cases = [
        ("0 0 1 0\n", "units"),
        ("# units: mm\n0 0 1\n", "line 2"),
        ("# units: mm\n0 0 1 0\n2 3 1 0\n", "line 3"),
        ("# units: mm\n0 0 x 0\n", "`re`"),
        ("# units: mm\n0 0 1 0.5\n", "im = 0"),
        (
            "# units: mm\n0 0 1 0\n1 1 0.1 0.2\n1 -1 0.1 0.2\n",
            "not be real",
        ),
        ("# units: furlong\n0 0 1 0\n", "furlong"),
    ];
    for (text, want) in cases {
        let e = ShSurface::parse(text, p).unwrap_err().to_string();
        assert!(e.contains(want), "{text:?}: {e}");
    }
}

#[test]
fn quadrature_projection_recovers_band_limited_coefficients() {
    use fdem_core::geometry::sh::project_sh;
    // r has degree 10; a 16-node Gauss rule in cos(theta) x 32 azimuths integrates r Y (degree
    // <= 20) exactly, so the projection returns the coefficients to rounding.
    let g = synthetic_grain(
        11,
        &SyntheticSpectrum {
            degree: 10,
            ..Default::default()
        },
    )
    .unwrap();
    let f = |u: &[f64; 3]| g.radius(u);
    let p = project_sh(&f, 10, 16, [0.0; 3]);
    for (a, b) in p.coeffs.iter().zip(&g.coeffs) {
        assert!((a - b).abs() < 1e-13 * g.coeffs[0], "{a} vs {b}");
    }
}

//! SH fit of scan surfaces about their mass centre: synthetic CT scans of known shapes
//! (sphere, ellipsoid, seeded SH grain) come back with the right size, shape and spectrum;
//! folded (non-star-shaped) surfaces are detected and reported with the values.

mod ct_common;

use ct_common::{rotation, scan};
use fdem_core::ct::{self, synthetic, CtOptions};
use fdem_core::geometry::radial::{default_quadrature, fit_surface_sh, RadialIndex};
use fdem_core::geometry::sh::{project_sh, ShSurface};
use fdem_core::geometry::{ellipsoid_surface, sphere_surface, synthetic_grain, SyntheticSpectrum};
use fdem_core::mesh::{Point, SurfaceMesh};
use fdem_core::model::grain_source::surface_centre;
use std::f64::consts::PI;

fn unit(p: &Point) -> Point {
    let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    [p[0] / n, p[1] / n, p[2] / n]
}

fn dirs(n: usize) -> Vec<Point> {
    // Fibonacci directions: an independent, quasi-uniform set (not the fit's grid).
    let g = PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let s = (1.0 - z * z).sqrt();
            let p = g * i as f64;
            [s * p.cos(), s * p.sin(), z]
        })
        .collect()
}

/// The ray caster against a brute-force loop over all triangles (the mesher's own
/// `ray_cast`): same farthest hit in every direction, on an off-centre ellipsoid surface.
#[test]
fn binned_rays_match_brute_force() {
    let mut s = ellipsoid_surface([2.6e-3, 1.3e-3, 0.65e-3], 4).unwrap();
    for p in &mut s.points {
        p[0] += 1e-3;
    }
    let c = [1.1e-3, 0.05e-3, -0.02e-3];
    let idx = RadialIndex::new(&s, c);
    for u in dirs(2000) {
        let a = idx.radius(&u);
        let b = fdem_core::mesh::mesher::ray_cast(&s, &c, &u);
        // Same triangle, same arithmetic up to rounding: 1e-12 relative.
        assert!((a - b).abs() <= 1e-12 * b, "{u:?}: {a} vs {b}");
    }
}

/// A 20,480-triangle icosphere of radius R: its vertices lie on the sphere and its flat
/// triangles inside it, the radius along any ray between R and the smallest distance from
/// the centre to a triangle's plane, `R - sag`. So the degree-0 radius is within `sag` of R,
/// every residual below `sag`, and every other coefficient below `sqrt(4π) sag` (its
/// projection of a function with values in [-sag, 0]).
#[test]
fn sphere_surface_fits_to_one_coefficient() {
    let r = 0.5e-3;
    let s = sphere_surface(2.0 * r, 5).unwrap();
    let sag = s
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| s.points[v]);
            let nrm = unit(&fdem_core::mesh::cross(
                &fdem_core::mesh::sub(&b, &a),
                &fdem_core::mesh::sub(&c, &a),
            ));
            r - fdem_core::mesh::dot(&nrm, &a).abs()
        })
        .fold(0.0, f64::max);
    assert!(sag < 3e-4 * r);
    let f = fit_surface_sh(&s, surface_centre(&s), 6, default_quadrature(6)).unwrap();
    assert!((f.mean_radius - r).abs() < sag, "{}", f.mean_radius / r);
    for (k, c) in f.sh.coeffs.iter().enumerate().skip(1) {
        assert!(c.abs() < (4.0 * PI).sqrt() * sag, "coefficient {k} = {c:e}");
    }
    assert_eq!(f.folded_directions, 0);
    assert!(f.max_abs < sag);
    f.check(0.01, "sphere").unwrap();
}

/// The exact ellipsoid radius `1 / sqrt(Σ (u_k / a_k)^2)` projected on the SH basis by a
/// 96-node product rule: the analytic fit the scan's fit is compared with.
fn analytic_ellipsoid_fit(a: [f64; 3], degree: usize) -> ShSurface {
    let r = move |u: &Point| {
        1.0 / ((u[0] / a[0]).powi(2) + (u[1] / a[1]).powi(2) + (u[2] / a[2]).powi(2)).sqrt()
    };
    project_sh(&r, degree, 96, [0.0; 3])
}

/// Ellipsoid 2.6 x 1.3 x 0.65 mm through the CT path at 10 um voxels (the thinnest axis
/// spans 65 voxels), rotated off the image axes, then fitted to degree 8: per-degree
/// descriptors within 2 % of the analytic fit's for every degree that carries shape (the
/// even ones; the odd ones vanish by central symmetry and stay below 0.3 % of D_0 here,
/// from the voxel noise); descriptors are rotation invariant, so the rotation does not
/// matter. Principal dimensions within 1 %.
#[test]
fn ellipsoid_scan_descriptors_match_the_analytic_fit() {
    let dims = [2.6e-3, 1.3e-3, 0.65e-3];
    let a = dims.map(|d| d / 2.0);
    let h = 10e-6;
    let n = [280, 150, 150];
    let c = [
        0.5 * n[0] as f64 * h,
        0.5 * n[1] as f64 * h,
        0.5 * n[2] as f64 * h,
    ];
    // Rotated mostly about z so the long axis stays inside the image.
    let (g, l) = synthetic::ellipsoid(c, a, rotation(0.3, 0.2));
    let vol = scan(n, h, g, l, 11);
    let sc = ct::process(&vol, &CtOptions::default()).unwrap();
    assert!(sc.warnings.is_empty(), "{:?}", sc.warnings);
    let grain = &sc.grains[0];
    let (pd, _) = grain.moments.principal_dimensions();
    for k in 0..3 {
        assert!((pd[k] / dims[k] - 1.0).abs() < 0.01, "{pd:?}");
    }
    let deg = 8;
    let f = fit_surface_sh(
        &grain.surface,
        surface_centre(&grain.surface),
        deg,
        default_quadrature(deg),
    )
    .unwrap();
    assert_eq!(f.folded_directions, 0);
    let got = f.sh.descriptors();
    let want = analytic_ellipsoid_fit(a, deg).descriptors();
    for n in 0..=deg {
        if n % 2 == 0 {
            let e = got[n] / want[n] - 1.0;
            assert!(
                e.abs() < 0.02,
                "D_{n}: {:e} vs analytic {:e} ({e:+.4})",
                got[n],
                want[n]
            );
        } else {
            assert!(got[n] < 3e-3 * want[0], "odd D_{n} = {:e}", got[n]);
        }
    }
}

/// Level function of a star-shaped SH grain, `g(x) = |x - c| / R(u) - 1`, and a Lipschitz
/// bound: `|∇g| <= sqrt(1 + (|∇_S R| / R)^2) / R_min`, with the angular gradient bounded by
/// finite differences over 20,000 directions (times 1.5 for the directions in between).
fn sh_level(sh: ShSurface) -> (impl Fn(Point) -> f64 + Sync, f64) {
    let ds = dirs(20000);
    let eps = 1e-4;
    let mut rmin = f64::INFINITY;
    let mut slope: f64 = 0.0;
    for u in &ds {
        let r = sh.radius(u);
        rmin = rmin.min(r);
        // Two tangents.
        let t1 = unit(&fdem_core::mesh::cross(
            u,
            &if u[2].abs() < 0.9 {
                [0.0, 0.0, 1.0]
            } else {
                [1.0, 0.0, 0.0]
            },
        ));
        let t2 = fdem_core::mesh::cross(u, &t1);
        let g: Vec<f64> = [t1, t2]
            .iter()
            .map(|t| {
                let v = unit(&[u[0] + eps * t[0], u[1] + eps * t[1], u[2] + eps * t[2]]);
                (sh.radius(&v) - r) / eps
            })
            .collect();
        slope = slope.max((g[0] * g[0] + g[1] * g[1]).sqrt() / r);
    }
    let l = (1.0 + (1.5 * slope).powi(2)).sqrt() / rmin;
    let g = move |p: Point| {
        let d = [
            p[0] - sh.centre[0],
            p[1] - sh.centre[1],
            p[2] - sh.centre[2],
        ];
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if r == 0.0 {
            return -1.0;
        }
        let u = [d[0] / r, d[1] / r, d[2] / r];
        r / sh.radius(&u) - 1.0
    };
    (g, l)
}

/// A seeded synthetic sand grain (degree 15, 1 mm) voxelised at 15 um (mean radius about
/// 33 voxels) with noise and blur, through the CT path, and fitted to degree 15: the fitted
/// radius is within two voxels of the true one in every one of 20,000 independent
/// directions, and the fit's own error against the extracted surface is below two voxels.
#[test]
fn seeded_sh_grain_round_trip_within_two_voxels() {
    let h = 15e-6;
    let mut sh = synthetic_grain(3, &SyntheticSpectrum::default()).unwrap();
    let rmax = dirs(5000).iter().map(|u| sh.radius(u)).fold(0.0, f64::max);
    let n = (2.0 * rmax / h).ceil() as usize + 10;
    sh.centre = [0.5 * n as f64 * h; 3];
    let (g, l) = sh_level(sh.clone());
    // As ct_common::scan, with 2^3 sub-samples (the SH level function is costly).
    let mut v = synthetic::phantom([n; 3], h, g, l, 2, ct_common::GREY_OUT, ct_common::GREY_IN);
    ct::gaussian_blur(&mut v, [0.6; 3]);
    synthetic::add_gaussian_noise(&mut v, 6.0, 5);
    synthetic::add_impulse_noise(&mut v, 0.01, 0.0, 255.0, 6);
    let vol = synthetic::quantise::<u8>(&v);
    let sc = ct::process(&vol, &CtOptions::default()).unwrap();
    assert!(sc.warnings.is_empty(), "{:?}", sc.warnings);
    let s: &SurfaceMesh = &sc.grains[0].surface;
    let f = fit_surface_sh(s, surface_centre(s), 15, default_quadrature(15)).unwrap();
    assert!(
        f.max_abs < 2.0 * h,
        "fit vs surface {} voxels",
        f.max_abs / h
    );
    f.check(0.1, "grain").unwrap();
    // The fit is about the extracted surface's mass centre, the truth about sh.centre:
    // compare points on both surfaces along the same direction from the true centre.
    let idx_fit = |u: &Point| {
        // Point of the fitted surface along u seen from the true centre: solve by fixed
        // point on the fitted radius about its own centre (a few iterations converge, the
        // centres differ by a small fraction of a voxel).
        let mut t = sh.radius(u);
        for _ in 0..6 {
            let p = [
                sh.centre[0] + t * u[0] - f.sh.centre[0],
                sh.centre[1] + t * u[1] - f.sh.centre[1],
                sh.centre[2] + t * u[2] - f.sh.centre[2],
            ];
            let rp = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            let v = [p[0] / rp, p[1] / rp, p[2] / rp];
            t += f.sh.radius(&v) - rp;
        }
        t
    };
    // The fit centre is the scanned grain's mass centre: within a quarter voxel of the true
    // grain's (from its 81,920-triangle SH surface), which differs from the SH centre.
    let truth = fdem_core::geometry::surface_mass_properties(&sh.surface_mesh(6)).centre;
    let off: f64 = (0..3)
        .map(|k| (f.sh.centre[k] - truth[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(off < 0.25 * h, "centre off by {} voxels", off / h);
    let worst = dirs(20000)
        .iter()
        .map(|u| (idx_fit(u) - sh.radius(u)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 2.0 * h, "worst radial error {} voxels", worst / h);
}

/// A mushroom: a ball joined by a stem to a cap (a spherical shell segment) beyond it. Rays
/// from the mass centre through the cap cross the surface three times (out of the ball, into
/// the cap, out of it): the folds are counted, and the check names them, the fold depth and
/// the limit.
#[test]
fn folded_surface_is_reported_as_not_star_shaped() {
    let h = 10e-6;
    let n = 100;
    let s = n as f64 * h;
    let c = [0.4 * s, 0.5 * s, 0.5 * s];
    // Union = min, intersection = max of 1-Lipschitz functions: 1-Lipschitz.
    let g = move |p: Point| {
        let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let ball = r - 0.2 * s;
        let cap = (r - 0.4 * s).max(0.3 * s - r).max(0.22 * s - d[0]);
        let stem = ((d[1] * d[1] + d[2] * d[2]).sqrt() - 0.05 * s)
            .max(-d[0])
            .max(d[0] - 0.35 * s);
        ball.min(cap).min(stem)
    };
    let vol = synthetic::quantise::<u8>(&synthetic::phantom([n; 3], h, g, 1.0, 2, 40.0, 200.0));
    let sc = ct::process(&vol, &CtOptions::default()).unwrap();
    assert_eq!(sc.grains.len(), 1);
    let surf = &sc.grains[0].surface;
    let f = fit_surface_sh(surf, surface_centre(surf), 8, default_quadrature(8)).unwrap();
    // The cap spans about 40 degrees about +x (x > 0.22 s at r = 0.3-0.4 s, seen from a
    // centre pulled towards it), a few % of all directions.
    let frac = f.folded_directions as f64 / f.directions as f64;
    assert!(frac > 0.02, "folded fraction {frac}");
    // Gap between ball (0.2 s) and cap (>= 0.3 s) plus the cap's thickness: the deepest
    // fold is at least 0.15 s against a mean radius below 0.3 s.
    assert!(f.fold_rel() > 0.4, "fold {}", f.fold_rel());
    let e = f.check(0.1, "mushroom grain").unwrap_err().to_string();
    assert!(
        e.contains("mushroom grain: not star-shaped about its mass centre"),
        "{e}"
    );
    assert!(e.contains("exceeds the limit 0.1"), "{e}");
    assert!(
        e.contains(&format!("{} of {} rays", f.folded_directions, f.directions)),
        "{e}"
    );
}

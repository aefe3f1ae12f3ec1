//! Synthetic SH grains from a seed and a target spectrum.
//!
//! # Construction (physically: an ellipsoidal grain with random angularity and roughness)
//! 1. **Base**: an ellipsoid with semi-axes `a >= b >= c` along x, y, z, with
//!    `b/a = elongation` (I/L), `c/b = flatness` (S/I) and equivalent-volume diameter
//!    `2 (abc)^(1/3) = equivalent_diameter`, projected on the SH basis to the target degree
//!    (quadrature projection, [`project_sh`]). An ellipsoidal base
//!    is used rather than a bare degree-2 term because a strongly elongated degree-2 shape
//!    `r = R0 + uᵀQu` is dented (concave) at its flat faces, which sand grains are not; the
//!    ellipsoid's higher even degrees keep the faces convex.
//! 2. **Spectrum**: degrees 0 and 2 keep the base coefficients (they carry size, elongation
//!    and flatness); degree 1 is zero (it would only shift the centre). For `n >= 3` the
//!    descriptor is set exactly to the target
//!    `D_n = D_ref (n/2)^(-beta_roundness)` for `3 <= n <= 8` and
//!    `D_n = D_8 (n/8)^(-beta_roughness)` for `n > 8`, with `D_ref = max(D_2, min_d2_ratio D_0)`
//!    (so a near-spherical base still gets angularity).
//! 3. **Phases**: the degree-n coefficient vector is the base's degree-n vector plus a
//!    seeded Gaussian random vector orthogonal to it, scaled so the norm is the target (if the
//!    base alone already exceeds the target it is scaled down). Odd degrees, absent from the
//!    centrally symmetric ellipsoid, are purely random.
//!
//! 4. **Calibration**: the perturbation changes the extents by a few % of the radius, so the
//!    elongation and flatness measured from the principal dimensions of the grain (on its
//!    level-4 icosphere surface, as [`super::measures::principal_frame`]) are driven to the
//!    targets by adjusting the base's `b/a` and `c/b` (secant steps, same random draws, at most
//!    10 rounds, to 0.002; the best round is kept), and the grain is scaled to the volume of
//!    the equivalent sphere.
//!
//! The result must be star-shaped: a grain whose radius is not positive everywhere (checked
//! on a level-5 icosphere) is an error.

use super::measures::{principal_frame, surface_mass_properties};
use super::rng::SplitMix64;
use super::sh::{coefficient_count, index, project_sh, ShSurface};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Target shape statistics of a synthetic grain.
/// In a config every field is optional and defaults to [`SyntheticSpectrum::default`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SyntheticSpectrum {
    /// Diameter of the sphere with the volume of the ellipsoidal base \[m\].
    pub equivalent_diameter: f64,
    /// Elongation I/L of the base, in (0, 1].
    pub elongation: f64,
    /// Flatness S/I of the base, in (0, 1].
    pub flatness: f64,
    /// Decay exponent of `D_n` over degrees 3..=8 (lower = more angular), in [0, 100].
    pub beta_roundness: f64,
    /// Decay exponent of `D_n` over degrees 9..=degree (lower = rougher), in [0, 100].
    pub beta_roughness: f64,
    /// Lower bound of the reference level `D_ref / D_0`.
    pub min_d2_ratio: f64,
    /// Largest degree N (at least 2, at most 40).
    pub degree: usize,
}

impl Default for SyntheticSpectrum {
    /// A "sub-angular, sand-like" grain of 1 mm: elongation and flatness 0.8, `D_n` falling
    /// as `n^-2` over 2..8 and as `n^-2.5` over 8..15, which gives `D_8/D_2 ≈ 0.06` and
    /// `D_15/D_8 ≈ 0.2`: the order of magnitude of published natural-sand spectra (a
    /// judgement, not a fit to one data set).
    fn default() -> Self {
        SyntheticSpectrum {
            equivalent_diameter: 1e-3,
            elongation: 0.8,
            flatness: 0.8,
            beta_roundness: 2.0,
            beta_roughness: 2.5,
            min_d2_ratio: 0.05,
            degree: 15,
        }
    }
}

impl SyntheticSpectrum {
    fn check(&self) -> Result<()> {
        let bad = |f: &str, v: f64, e: &str| {
            Err(Error::Model(format!(
                "synthetic grain: `spectrum.{f}` = {}: {e}",
                crate::error::Num(v)
            )))
        };
        if !(self.equivalent_diameter.is_finite() && self.equivalent_diameter > 0.0) {
            return bad(
                "equivalent_diameter",
                self.equivalent_diameter,
                "must be a finite length > 0 [m]",
            );
        }
        for (f, v) in [("elongation", self.elongation), ("flatness", self.flatness)] {
            if !(v > 0.0 && v <= 1.0) {
                return bad(f, v, "must be in (0, 1]");
            }
        }
        // The betas are the slopes of the log-log spectrum. Below 0, D_n would grow with
        // the degree (no grain's spectrum does, and the surface folds over). At 100 the
        // decayed degrees are negligible: the first of them is (3/2)^-100 ≈ 2.5e-18 of
        // D_ref (roundness) or (9/8)^-100 ≈ 7.7e-6 of D_8 <= D_ref (roughness), and D_ref is
        // at most of the order of D_0, so they move the surface by less than 1e-5 of the
        // radius, far below the finest mesh (surface edge ≈ 1 % of the radius at the
        // largest level): a larger beta gives the same grain, and above about 500 the
        // terms underflow to 0 (which gave a volume of NaN). The default spectrum has 2
        // and 2.5.
        let default = SyntheticSpectrum::default();
        for (f, v, what, default) in [
            (
                "beta_roundness",
                self.beta_roundness,
                "D_n = D_ref (n/2)^-beta_roundness for n = 3..8",
                default.beta_roundness,
            ),
            (
                "beta_roughness",
                self.beta_roughness,
                "D_n = D_8 (n/8)^-beta_roughness for n > 8",
                default.beta_roughness,
            ),
        ] {
            if !(v.is_finite() && (0.0..=MAX_BETA).contains(&v)) {
                return bad(
                    f,
                    v,
                    &format!(
                        "must be a finite number in [0, {MAX_BETA}]: the decay exponent of {what}; below 0 D_n would grow with the degree, and from {MAX_BETA} on the decayed degrees move the surface by less than 1e-5 of the radius (far below any mesh), so a larger value gives the same grain (default {})",
                        default
                    ),
                );
            }
        }
        if !(self.min_d2_ratio.is_finite() && self.min_d2_ratio >= 0.0) {
            return bad(
                "min_d2_ratio",
                self.min_d2_ratio,
                "must be a finite number >= 0",
            );
        }
        if !(2..=40).contains(&self.degree) {
            return bad("degree", self.degree as f64, "must be an integer in 2..=40");
        }
        Ok(())
    }

    /// Semi-axes `(a, b, c)` \[m\] of the uncalibrated ellipsoidal base (`b/a = elongation`,
    /// `c/b = flatness`, volume of the equivalent sphere).
    pub fn semi_axes(&self) -> [f64; 3] {
        axes_for(self.equivalent_diameter, self.elongation, self.flatness)
    }

    /// Target descriptors `D_n` \[m\] for `n >= 3` given the base's `D_0` and `D_2`
    /// (entries 0..=2 are returned as given, entry 1 as zero).
    pub fn target_descriptors(&self, d0: f64, d2: f64) -> Vec<f64> {
        let dref = d2.max(self.min_d2_ratio * d0);
        let d8 = dref * 4f64.powf(-self.beta_roundness);
        (0..=self.degree)
            .map(|n| match n {
                0 => d0,
                1 => 0.0,
                2 => d2,
                3..=8 => dref * (n as f64 / 2.0).powf(-self.beta_roundness),
                _ => d8 * (n as f64 / 8.0).powf(-self.beta_roughness),
            })
            .collect()
    }
}

/// SH projection (to `degree`) of the ellipsoid with semi-axes `axes` \[m\] along x, y, z
/// (quadrature projection, [`project_sh`] with 64 nodes: the series of this smooth function
/// is resolved far beyond degree 40).
pub fn ellipsoid_sh(axes: [f64; 3], degree: usize) -> ShSurface {
    let r = |u: &[f64; 3]| {
        1.0 / ((u[0] / axes[0]).powi(2) + (u[1] / axes[1]).powi(2) + (u[2] / axes[2]).powi(2))
            .sqrt()
    };
    project_sh(&r, degree, 64, [0.0; 3])
}

/// A synthetic grain centred at the origin from `seed` and `spec` (construction in the
/// module docs). The same seed and spectrum give the same grain on every machine.
pub fn synthetic_grain(seed: u64, spec: &SyntheticSpectrum) -> Result<ShSurface> {
    spec.check()?;
    // Calibrate x = (b/a, c/b) of the base so the measured (I/L, S/I) hit the targets:
    // per-component secant steps (ratio steps while no slope is known), keeping the best.
    let target = [spec.elongation, spec.flatness];
    let mut x = target;
    let mut prev: Option<([f64; 2], [f64; 2])> = None;
    let mut best: Option<(f64, ShSurface)> = None;
    for _ in 0..CALIBRATION_ROUNDS {
        let grain =
            perturbed_ellipsoid(seed, spec, axes_for(spec.equivalent_diameter, x[0], x[1]))?;
        let y = measured_shape(&grain);
        let err = (y[0] - target[0]).abs().max((y[1] - target[1]).abs());
        let done = err < CALIBRATION_TOL;
        if best.as_ref().is_none_or(|b| err < b.0) {
            best = Some((err, grain));
        }
        if done {
            break;
        }
        let mut next = x;
        for k in 0..2 {
            let slope = prev.map(|(px, py)| (y[k] - py[k]) / (x[k] - px[k]));
            next[k] = match slope {
                Some(sl) if sl.is_finite() && (0.2..=5.0).contains(&sl) => {
                    x[k] + (target[k] - y[k]) / sl
                }
                _ => x[k] * target[k] / y[k],
            };
            next[k] = next[k].clamp(0.5 * target[k], (2.0 * target[k]).min(1.5));
        }
        prev = Some((x, y));
        x = next;
    }
    let mut grain = match best {
        Some((_, g)) => g,
        None => {
            return Err(Error::Model(
                "synthetic grain: no calibration round ran".to_string(),
            ))
        }
    };
    // Scale to the volume of the equivalent sphere (all D_n scale alike, so the spectrum
    // keeps its shape and its relation to D_0 and D_2).
    let v_target = std::f64::consts::PI * spec.equivalent_diameter.powi(3) / 6.0;
    let v = grain.volume();
    if !(v.is_finite() && v > 0.0) {
        return Err(Error::Model(format!(
            "synthetic grain (seed {seed}): volume {v:e} m^3 is not positive"
        )));
    }
    let k = (v_target / v).cbrt();
    for c in &mut grain.coeffs {
        *c *= k;
    }
    let rmin = grain.min_radius(5);
    if rmin <= 0.0 {
        return Err(Error::Model(format!(
            "synthetic grain (seed {seed}) is not star-shaped: radius {rmin:e} m <= 0 in some direction; lower the amplitudes (a smaller spectrum.min_d2_ratio, larger betas)"
        )));
    }
    Ok(grain)
}

/// Largest `beta_roundness` and `beta_roughness` (see [`SyntheticSpectrum::check`]).
pub const MAX_BETA: f64 = 100.0;

/// Rounds of the elongation/flatness calibration.
const CALIBRATION_ROUNDS: usize = 10;

/// Measured `(I/L, S/I)` of a grain from the principal dimensions of its level-4 surface.
fn measured_shape(grain: &ShSurface) -> [f64; 2] {
    let surf = grain.surface_mesh(4);
    let props = surface_mass_properties(&surf);
    let d = principal_frame(&props, &surf.points).dimensions;
    [d[1] / d[0], d[2] / d[1]]
}
/// Accepted error of the measured elongation and flatness.
const CALIBRATION_TOL: f64 = 2e-3;

/// Semi-axes `(a, b, c)` \[m\] with `b/a = e`, `c/b = f` and `2 (abc)^(1/3) = d`.
fn axes_for(d: f64, e: f64, f: f64) -> [f64; 3] {
    let a = (d / 2.0) / (e * e * f).cbrt();
    [a, a * e, a * e * f]
}

/// Steps 1-3 of the module docs for the base ellipsoid `axes` \[m\]. Every degree draws its
/// random vector whether it uses it or not, so the draws do not depend on `axes`.
fn perturbed_ellipsoid(seed: u64, spec: &SyntheticSpectrum, axes: [f64; 3]) -> Result<ShSurface> {
    let base = ellipsoid_sh(axes, spec.degree);
    let bd = base.descriptors();
    let target = spec.target_descriptors(bd[0], bd[2]);
    let mut rng = SplitMix64::new(seed);
    let mut coeffs = vec![0.0; coefficient_count(spec.degree)];
    coeffs[0] = base.coeffs[0];
    let (lo2, hi2) = (index(2, -2), index(2, 2));
    coeffs[lo2..=hi2].copy_from_slice(&base.coeffs[lo2..=hi2]);
    for n in 3..=spec.degree {
        let lo = index(n, -(n as isize));
        let hi = index(n, n as isize);
        let mut w: Vec<f64> = (lo..=hi).map(|_| rng.normal()).collect();
        let mut e: Vec<f64> = base.coeffs[lo..=hi].to_vec();
        let mut en = e.iter().map(|v| v * v).sum::<f64>().sqrt();
        if en < 1e-12 * bd[0] {
            // Odd degrees of the centrally symmetric base are zero up to quadrature rounding;
            // orthogonalising against that noise would make the phases depend on it.
            e.iter_mut().for_each(|v| *v = 0.0);
            en = 0.0;
        }
        let t = target[n];
        // (`en > 0`: a zero target of a zero base block is zero, not 0/0.)
        let block: Vec<f64> = if en >= t && en > 0.0 {
            e.iter().map(|v| v * t / en).collect()
        } else {
            if en > 0.0 {
                let proj = w.iter().zip(&e).map(|(a, b)| a * b).sum::<f64>() / (en * en);
                for (wi, ei) in w.iter_mut().zip(&e) {
                    *wi -= proj * ei;
                }
            }
            let wn = w.iter().map(|v| v * v).sum::<f64>().sqrt();
            let s = (t * t - en * en).sqrt() / wn.max(f64::MIN_POSITIVE);
            e.iter().zip(&w).map(|(a, b)| a + s * b).collect()
        };
        coeffs[lo..=hi].copy_from_slice(&block);
    }
    Ok(ShSurface {
        centre: [0.0; 3],
        degree: spec.degree,
        coeffs,
    })
}

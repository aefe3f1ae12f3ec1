//! Isotropic elastic solids: small-strain linear elasticity and St Venant-Kirchhoff.

use fdem_core::error::{require_positive, ParamError};
use fdem_core::laws::{BuiltinLaw, Lanes, ParamDoc, SolidLaw, LANES};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// Reference quartz: E = 94.4 GPa.
pub const QUARTZ_E: f64 = 94.4e9;
/// Reference quartz: nu = 0.118.
pub const QUARTZ_NU: f64 = 0.118;

const PARAMS: &[ParamDoc] = &[
    ParamDoc {
        name: "youngs_modulus",
        unit: "Pa",
        doc: "Young's modulus E (> 0)",
    },
    ParamDoc {
        name: "poisson_ratio",
        unit: "-",
        doc: "Poisson's ratio nu, in (-1, 0.5)",
    },
];

fn lame(e: f64, nu: f64) -> (f64, f64) {
    let mu = e / (2.0 * (1.0 + nu));
    let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    (lambda, mu)
}

fn check(e: f64, nu: f64) -> Result<(), ParamError> {
    require_positive("youngs_modulus", e)?;
    if !(nu.is_finite() && nu > -1.0 && nu < 0.5) {
        return Err(ParamError::new(
            "poisson_ratio",
            nu,
            "must lie in (-1, 0.5)",
        ));
    }
    Ok(())
}

/// Small-strain isotropic linear elasticity: P = sigma = lambda tr(eps) I + 2 mu eps with
/// eps = sym(F - I), W = sigma : eps / 2.
///
/// Cheap and exact for small displacements, but not invariant under rigid rotation: a
/// rotation by angle theta produces spurious strains of order theta^2 (use
/// `st_venant_kirchhoff` when fragments rotate).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinearElastic {
    /// Young's modulus \[Pa\].
    pub youngs_modulus: f64,
    /// Poisson's ratio [-].
    pub poisson_ratio: f64,
}

impl Default for LinearElastic {
    fn default() -> Self {
        LinearElastic {
            youngs_modulus: QUARTZ_E,
            poisson_ratio: QUARTZ_NU,
        }
    }
}

impl BuiltinLaw for LinearElastic {
    const NAME: &'static str = "linear_elastic";
    const SUMMARY: &'static str = "small-strain isotropic linear elasticity (not rotation-exact)";
    const PARAMS: &'static [ParamDoc] = PARAMS;
}

#[typetag::serde(name = "linear_elastic")]
impl SolidLaw for LinearElastic {
    fn validate(&self) -> Result<(), ParamError> {
        check(self.youngs_modulus, self.poisson_ratio)
    }
    fn youngs_modulus(&self) -> f64 {
        self.youngs_modulus
    }
    fn wave_modulus(&self) -> f64 {
        let (l, m) = lame(self.youngs_modulus, self.poisson_ratio);
        l + 2.0 * m
    }
    #[inline]
    fn stress(&self, f: &Matrix3<f64>) -> (Matrix3<f64>, f64) {
        let (l, m) = lame(self.youngs_modulus, self.poisson_ratio);
        let g = f - Matrix3::identity();
        let eps = (g + g.transpose()) * 0.5;
        let tr = eps.trace();
        let sigma = eps * (2.0 * m) + Matrix3::identity() * (l * tr);
        let w = 0.5 * sigma.component_mul(&eps).sum();
        (sigma, w)
    }
    fn stress_lanes(&self, f: &[Lanes; 9], p: &mut [Lanes; 9], w: &mut Lanes, _n: usize) {
        let (l, m) = lame(self.youngs_modulus, self.poisson_ratio);
        if fdem_core::isa::baseline_only() {
            linear_lanes(l, m, f, p, w)
        } else {
            linear_lanes_simd(l, m, f, p, w)
        }
    }
}

/// [`linear_lanes`] compiled for the baseline instruction set, with AVX and with AVX-512,
/// picked at run time (`multiversion`); all give the same bits (no FMA contraction; see
/// `fdem_core::isa`).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx"))]
fn linear_lanes_simd(l: f64, m: f64, f: &[Lanes; 9], p: &mut [Lanes; 9], w: &mut Lanes) {
    linear_lanes(l, m, f, p, w)
}

/// [`LinearElastic::stress`] in every lane, operation for operation as `nalgebra`
/// evaluates it (the trace and the energy sum folded from zero, the identity's zeros
/// multiplied in), so the bits of the matrix form. Entry (r, c) at 3 c + r.
#[inline(always)]
fn linear_lanes(l: f64, m: f64, f: &[Lanes; 9], p: &mut [Lanes; 9], w: &mut Lanes) {
    let id = |r: usize, c: usize| if r == c { 1.0 } else { 0.0 };
    let two_m = 2.0 * m;
    for i in 0..LANES {
        let g = |r: usize, c: usize| f[3 * c + r][i] - id(r, c);
        let mut eps = [0.0; 9];
        for c in 0..3 {
            for r in 0..3 {
                eps[3 * c + r] = (g(r, c) + g(c, r)) * 0.5;
            }
        }
        let tr = 0.0 + eps[0] + eps[4] + eps[8];
        let ltr = l * tr;
        let mut e = 0.0;
        for c in 0..3 {
            for r in 0..3 {
                let k = 3 * c + r;
                let sigma = eps[k] * two_m + id(r, c) * ltr;
                p[k][i] = sigma;
                e += sigma * eps[k];
            }
        }
        w[i] = 0.5 * e;
    }
}

/// St Venant-Kirchhoff hyperelasticity: E = (F^T F - I)/2, S = lambda tr(E) I + 2 mu E,
/// P = F S, W = lambda tr(E)^2 / 2 + mu E : E.
///
/// Exact under any rigid rotation (zero stress), identical to linear elasticity to first
/// order in the strain. The P-wave modulus grows with tension; the reported bound
/// assumes Green strains below 5 %, far beyond the ~0.1 % at which quartz breaks.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StVenantKirchhoff {
    /// Young's modulus \[Pa\].
    pub youngs_modulus: f64,
    /// Poisson's ratio [-].
    pub poisson_ratio: f64,
}

impl Default for StVenantKirchhoff {
    fn default() -> Self {
        StVenantKirchhoff {
            youngs_modulus: QUARTZ_E,
            poisson_ratio: QUARTZ_NU,
        }
    }
}

impl BuiltinLaw for StVenantKirchhoff {
    const NAME: &'static str = "st_venant_kirchhoff";
    const SUMMARY: &'static str = "St Venant-Kirchhoff hyperelasticity, exact under rigid rotation";
    const PARAMS: &'static [ParamDoc] = PARAMS;
}

#[typetag::serde(name = "st_venant_kirchhoff")]
impl SolidLaw for StVenantKirchhoff {
    fn validate(&self) -> Result<(), ParamError> {
        check(self.youngs_modulus, self.poisson_ratio)
    }
    fn youngs_modulus(&self) -> f64 {
        self.youngs_modulus
    }
    fn wave_modulus(&self) -> f64 {
        let (l, m) = lame(self.youngs_modulus, self.poisson_ratio);
        // Tangent modulus at 5 % Green strain in uniaxial stretch, a safe upper bound.
        (l + 2.0 * m) * 1.15
    }
    #[inline]
    fn stress(&self, f: &Matrix3<f64>) -> (Matrix3<f64>, f64) {
        let (l, m) = lame(self.youngs_modulus, self.poisson_ratio);
        let e = (f.transpose() * f - Matrix3::identity()) * 0.5;
        let tr = e.trace();
        let s = e * (2.0 * m) + Matrix3::identity() * (l * tr);
        let w = 0.5 * l * tr * tr + m * e.component_mul(&e).sum();
        (f * s, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    /// The batch form (the trait's default, SIMD where the CPU has it) gives the
    /// single-point bits, for both laws, over deformations with stretch, shear and
    /// rotation.
    #[test]
    fn batch_equals_single_points() {
        let f: Vec<Matrix3<f64>> = (0..37)
            .map(|i| {
                let t = i as f64;
                let r = Rotation3::from_euler_angles(0.1 * t, -0.03 * t, 0.7 * t.sin());
                let u = Matrix3::new(
                    1e-3 * t.cos(),
                    2e-4 * t,
                    -3e-4,
                    1e-4,
                    -5e-4 * t.sin(),
                    7e-5 * t,
                    0.0,
                    4e-4,
                    2e-3 * (0.3 * t).cos(),
                );
                r.matrix() * (Matrix3::identity() + u)
            })
            .collect();
        let laws: [&dyn SolidLaw; 2] = [&LinearElastic::default(), &StVenantKirchhoff::default()];
        for law in laws {
            let mut p = vec![Matrix3::zeros(); f.len()];
            let mut w = vec![0.0; f.len()];
            law.stress_batch(&f, &mut p, &mut w);
            for (i, fi) in f.iter().enumerate() {
                let (pi, wi) = law.stress(fi);
                let bits = |m: &Matrix3<f64>| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&pi), bits(&p[i]), "{law:?} point {i}");
                assert_eq!(wi.to_bits(), w[i].to_bits(), "{law:?} point {i}");
            }
        }
    }

    /// The lane form (the linear law's own loop, the default per-point one for St
    /// Venant-Kirchhoff) gives the single-point bits at every point of a partial batch,
    /// with stale values in the lanes past it (tolerance zero: the same operations in the
    /// same order; the solver's digest and the restart tests rely on it).
    #[test]
    fn lanes_equal_single_points() {
        let n = 41;
        let f: Vec<Matrix3<f64>> = (0..n)
            .map(|i| {
                let t = i as f64;
                let r = Rotation3::from_euler_angles(0.2 * t.cos(), 0.05 * t, -0.4 * t);
                let u = Matrix3::from_fn(|a, b| 1e-3 * ((3 * a + b) as f64 + t).sin());
                // One point with exact zeros off the diagonal (signed zeros matter).
                if i == 7 {
                    Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0 - 1e-4, -0.0 + 1.0))
                } else {
                    r.matrix() * (Matrix3::identity() + u)
                }
            })
            .collect();
        let laws: [&dyn SolidLaw; 2] = [&LinearElastic::default(), &StVenantKirchhoff::default()];
        for law in laws {
            let mut fl = [[0.7; LANES]; 9];
            for (i, fi) in f.iter().enumerate() {
                for (e, fe) in fl.iter_mut().enumerate() {
                    fe[i] = fi[e];
                }
            }
            let (mut p, mut w) = ([[0.0; LANES]; 9], [0.0; LANES]);
            law.stress_lanes(&fl, &mut p, &mut w, n);
            for (i, fi) in f.iter().enumerate() {
                let (pi, wi) = law.stress(fi);
                for (e, pe) in p.iter().enumerate() {
                    assert_eq!(
                        pi[e].to_bits(),
                        pe[i].to_bits(),
                        "{law:?} point {i} entry {e}"
                    );
                }
                assert_eq!(wi.to_bits(), w[i].to_bits(), "{law:?} point {i}");
            }
        }
    }

    /// Uniaxial stress check: with sigma_xx from a strain state eps_xx = e, eps_yy = eps_zz
    /// = -nu e, the closed form is sigma_xx = E e, sigma_yy = 0.
    #[test]
    fn linear_uniaxial_stress() {
        let law = LinearElastic::default();
        let e = 1e-4;
        let f = Matrix3::from_diagonal(&nalgebra::Vector3::new(
            1.0 + e,
            1.0 - law.poisson_ratio * e,
            1.0 - law.poisson_ratio * e,
        ));
        let (p, w) = law.stress(&f);
        // Round-off only: relative 1e-12.
        assert!((p[(0, 0)] - law.youngs_modulus * e).abs() < 1e-12 * law.youngs_modulus * e);
        assert!(p[(1, 1)].abs() < 1e-9 * law.youngs_modulus * e);
        assert!((w - 0.5 * law.youngs_modulus * e * e).abs() < 1e-9 * w);
    }

    /// 90 degrees of rigid rotation: SVK gives zero stress to round-off; the linear law
    /// gives sigma of order E (the documented failure of small-strain elasticity).
    #[test]
    fn rigid_rotation() {
        let r =
            *Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), std::f64::consts::FRAC_PI_2)
                .matrix();
        let svk = StVenantKirchhoff::default();
        let (p, w) = svk.stress(&r);
        assert!(p.norm() < 1e-9 * svk.youngs_modulus * 1e-3, "{p}");
        assert!(w.abs() < 1e-9);
        let lin = LinearElastic::default();
        let (p, _) = lin.stress(&r);
        // eps = sym(R - I) = diag(-1, -1, 0): stresses of order E.
        assert!(p.norm() > 0.5 * lin.youngs_modulus);
    }

    /// P = dW/dF by central differences for SVK (hyperelastic consistency, which the
    /// energy ledger relies on). Step 1e-7 on strains ~1e-3: truncation ~1e-14, round-off
    /// ~1e-9 relative to P.
    #[test]
    fn svk_stress_is_energy_derivative() {
        let law = StVenantKirchhoff::default();
        let f = Matrix3::new(1.001, 2e-4, -1e-4, 3e-4, 0.9995, 5e-4, -2e-4, 1e-4, 1.0007);
        let (p, _) = law.stress(&f);
        let h = 1e-7;
        for i in 0..3 {
            for j in 0..3 {
                let mut fp = f;
                fp[(i, j)] += h;
                let mut fm = f;
                fm[(i, j)] -= h;
                let d = (law.stress(&fp).1 - law.stress(&fm).1) / (2.0 * h);
                assert!(
                    (d - p[(i, j)]).abs() < 1e-5 * p.norm(),
                    "{i}{j}: {d} vs {}",
                    p[(i, j)]
                );
            }
        }
    }
}

//! The stable time step of central differences: dt_crit = 2 / omega_max with
//! omega_max^2 = lambda_max(M^-1 K) of the assembled, linearised system.
//!
//! The simple estimate L_min sqrt(rho/E) is not safe (a regular tet's exact limit is
//! 0.618 h sqrt(rho/E)), so lambda_max is found by the Lanczos method on the assembled
//! operator with the lumped mass (M^-1/2 K M^-1/2), including:
//!
//! * the tets (their forces linearised by a finite difference about the reference
//!   configuration, which is exact for linear elasticity and works for any law);
//! * the CIE springs, each node pair an isotropic spring max(k_n, k_s, k_t) A / 3 (an
//!   upper bound of the diagonal interface stiffness in any frame);
//! * the contact penalties, an isotropic spring max(k_n, k_t) A to the rigid tool at
//!   every outer surface node (any of them may touch a tool), plus the fragment-contact
//!   springs of [`super::fragment_contact::potential_springs`] when that is on.
//!
//! The largest Ritz value approaches lambda_max from below (never slower than the power
//! iteration it replaced: 0.42 -> 0.09 s of set-up on the reference sphere, the
//! critical step unchanged to 1e-4); a 2 % margin is added before the safety factor. Each term is also iterated alone to report
//! which one limits the step.

use super::solid::{tet_forces, TetLanes};
use crate::laws::{CohesiveLaw, ContactLaw, SolidLaw};
use crate::model::Model;

/// Margin on the Lanczos eigenvalue (it converges from below).
pub const EIGEN_MARGIN: f64 = 1.02;

/// What bounds the step.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TimeStepReport {
    /// Critical step of the whole system, 2 / omega_max \[s\].
    pub critical: f64,
    /// Step used: safety factor x critical, or the user's explicit step \[s\].
    pub used: f64,
    /// Safety factor applied.
    pub safety_factor: f64,
    /// Critical step of the tets alone \[s\].
    pub solids: f64,
    /// Critical step of the CIE springs alone \[s\] (infinite without CIEs).
    pub cohesive: f64,
    /// Critical step of the contact penalties alone \[s\] (infinite without tools).
    pub contact: f64,
    /// The term with the smallest critical step.
    pub limited_by: String,
    /// The textbook estimate h_min sqrt(rho / (lambda + 2 mu)) \[s\], for comparison.
    pub textbook_estimate: f64,
    /// Lanczos iterations used for the whole system.
    pub iterations: usize,
    /// Mass scaling, when configured: the target, the mass added and where.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass_scaling: Option<super::mass_scaling::MassScalingReport>,
}

struct Operator<'a> {
    m: &'a Model,
    /// The solid law and the tets' Dm^-1 and V0 in lanes.
    solid: Option<(&'a dyn SolidLaw, &'a TetLanes)>,
    cie_k: f64,
    /// Springs to ground (node, stiffness N/m).
    contact_k: Vec<(u32, f64)>,
}

impl Operator<'_> {
    /// y = K u (linearised).
    fn apply(
        &self,
        u: &[[f64; 3]],
        y: &mut [[f64; 3]],
        xs: &mut [[f64; 3]],
        fe: &mut [[[f64; 3]; 4]],
        we: &mut [f64],
    ) {
        let m = self.m;
        y.iter_mut().for_each(|v| *v = [0.0; 3]);
        if let Some((law, lanes)) = self.solid {
            let umax = u
                .iter()
                .map(|v| v[0].abs().max(v[1].abs()).max(v[2].abs()))
                .fold(0.0, f64::max);
            let hmin = m.tet_height.iter().cloned().fold(f64::INFINITY, f64::min);
            let eps = if umax > 0.0 { 1e-7 * hmin / umax } else { 1.0 };
            for (i, x) in xs.iter_mut().enumerate() {
                for k in 0..3 {
                    x[k] = m.x0[i][k] + eps * u[i][k];
                }
            }
            tet_forces(law, lanes, m, xs, fe, we);
            for (e, tet) in m.tets.iter().enumerate() {
                for (k, &v) in tet.iter().enumerate() {
                    for d in 0..3 {
                        y[v as usize][d] -= fe[e][k][d] / eps;
                    }
                }
            }
        }
        if self.cie_k > 0.0 {
            for (c, nd) in m.cie_nodes.iter().enumerate() {
                let k = self.cie_k * m.cie_area[c] / 3.0;
                for p in 0..3 {
                    let (a, b) = (nd[p] as usize, nd[p + 3] as usize);
                    for d in 0..3 {
                        let f = k * (u[a][d] - u[b][d]);
                        y[a][d] += f;
                        y[b][d] -= f;
                    }
                }
            }
        }
        for &(v, k) in &self.contact_k {
            let v = v as usize;
            for d in 0..3 {
                y[v][d] += k * u[v][d];
            }
        }
    }

    /// Largest eigenvalue of M^-1 K by the Lanczos method on the symmetric
    /// M^-1/2 K M^-1/2; (lambda, iterations). Its Krylov space after j iterations holds
    /// the power iterate of j iterations, so its largest Ritz value is never below the
    /// power iteration's Rayleigh quotient: like it, it approaches lambda_max from below,
    /// but much faster (tens of iterations where the power iteration took hundreds on
    /// the reference sphere, whose top modes cluster). No reorthogonalization beyond one
    /// local pass: lost orthogonality only repeats converged Ritz values, which stay
    /// inside the spectrum.
    fn lambda_max(&self) -> (f64, usize) {
        let m = self.m;
        let n = m.n_nodes();
        let isq: Vec<f64> = m
            .mass
            .iter()
            .map(|&mi| if mi > 0.0 { 1.0 / mi.sqrt() } else { 0.0 })
            .collect();
        // Deterministic pseudo-random start (xorshift), never orthogonal to the top mode
        // in practice.
        let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut q: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let r = [rnd(), rnd(), rnd()];
                if isq[i] > 0.0 {
                    r
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        let norm = |v: &[[f64; 3]]| {
            v.iter()
                .map(|c| c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
                .sum::<f64>()
                .sqrt()
        };
        let dot = |a: &[[f64; 3]], b: &[[f64; 3]]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| x[0] * y[0] + x[1] * y[1] + x[2] * y[2])
                .sum::<f64>()
        };
        let s = 1.0 / norm(&q).max(1e-300);
        q.iter_mut()
            .for_each(|v| v.iter_mut().for_each(|c| *c *= s));
        let mut q_prev = vec![[0.0; 3]; n];
        let mut u = vec![[0.0; 3]; n];
        let mut y = vec![[0.0; 3]; n];
        let mut xs = vec![[0.0; 3]; n];
        let mut fe = vec![[[0.0; 3]; 4]; m.tets.len()];
        let mut we = vec![0.0; m.tets.len()];
        let (mut alpha, mut beta) = (Vec::new(), Vec::new());
        let mut theta = Vec::new();
        let max_iter = 300;
        for j in 0..max_iter {
            for ((ui, qi), &si) in u.iter_mut().zip(&q).zip(&isq) {
                *ui = qi.map(|c| c * si);
            }
            self.apply(&u, &mut y, &mut xs, &mut fe, &mut we);
            let b_prev = beta.last().copied().unwrap_or(0.0);
            // w = A q - beta_j q_prev, kept in y.
            for ((yi, &si), qp) in y.iter_mut().zip(&isq).zip(&q_prev) {
                for d in 0..3 {
                    yi[d] = yi[d] * si - b_prev * qp[d];
                }
            }
            let mut a = 0.0;
            for _pass in 0..2 {
                let c = dot(&q, &y);
                for (yi, qi) in y.iter_mut().zip(&q) {
                    for d in 0..3 {
                        yi[d] -= c * qi[d];
                    }
                }
                a += c;
            }
            alpha.push(a);
            let th = largest_tridiagonal_eigenvalue(&alpha, &beta);
            theta.push(th);
            let b = norm(&y);
            // An invariant subspace (exact), or a Ritz value that has settled: changed
            // by < 1e-7 over the last 10 iterations.
            if b <= 1e-12 * th.abs().max(a.abs()) {
                return (th, j + 1);
            }
            if j >= 20 && (th - theta[j - 10]).abs() <= 1e-7 * th.abs() {
                return (th, j + 1);
            }
            beta.push(b);
            std::mem::swap(&mut q_prev, &mut q);
            for (qi, yi) in q.iter_mut().zip(&y) {
                *qi = yi.map(|c| c / b);
            }
        }
        (theta.last().copied().unwrap_or(0.0), max_iter)
    }
}

/// Largest eigenvalue of the symmetric tridiagonal matrix with diagonal `a` and
/// off-diagonal `b` (`b[i]` couples `i` and `i + 1`), by bisection on the Sturm count
/// (the number of negative pivots of T - x I is the number of eigenvalues below x),
/// to a relative 1e-14; the upper end of the final interval is returned.
pub fn largest_tridiagonal_eigenvalue(a: &[f64], b: &[f64]) -> f64 {
    let k = a.len();
    if k == 0 {
        return 0.0;
    }
    let off =
        |i: usize| (if i > 0 { b[i - 1].abs() } else { 0.0 }) + b.get(i).map_or(0.0, |v| v.abs());
    let mut hi = (0..k)
        .map(|i| a[i] + off(i))
        .fold(f64::NEG_INFINITY, f64::max);
    let mut lo = (0..k).map(|i| a[i] - off(i)).fold(f64::INFINITY, f64::min);
    let below = |x: f64| {
        let mut count = 0;
        let mut d = 1.0;
        for i in 0..k {
            let c = if i > 0 { b[i - 1] * b[i - 1] } else { 0.0 };
            d = a[i] - x - if i > 0 { c / d } else { 0.0 };
            if d == 0.0 {
                d = -f64::EPSILON * (x.abs() + 1e-300);
            }
            if d < 0.0 {
                count += 1;
            }
        }
        count
    };
    for _ in 0..200 {
        if hi - lo <= 1e-14 * hi.abs().max(lo.abs()) {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if below(mid) == k {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

fn dt_of(lambda: f64) -> f64 {
    if lambda > 0.0 {
        2.0 / (lambda * EIGEN_MARGIN).sqrt()
    } else {
        f64::INFINITY
    }
}

/// Compute the stable step of `m` with the given laws.
pub fn stable_time_step(
    m: &Model,
    solid: &dyn SolidLaw,
    density: f64,
    cohesive: Option<&dyn CohesiveLaw>,
    contact: Option<&dyn ContactLaw>,
    safety_factor: f64,
    explicit: Option<f64>,
) -> TimeStepReport {
    stable_time_step_with(
        m,
        solid,
        density,
        cohesive,
        contact,
        &[],
        safety_factor,
        explicit,
    )
}

/// [`stable_time_step`] with further contact springs to ground `extra` [(node, N/m)]
/// (fragment contact).
#[allow(clippy::too_many_arguments)]
pub fn stable_time_step_with(
    m: &Model,
    solid: &dyn SolidLaw,
    density: f64,
    cohesive: Option<&dyn CohesiveLaw>,
    contact: Option<&dyn ContactLaw>,
    extra: &[(u32, f64)],
    safety_factor: f64,
    explicit: Option<f64>,
) -> TimeStepReport {
    let cie_k = match cohesive {
        Some(l) if !m.cie_nodes.is_empty() => {
            let k = l.max_stiffness();
            k[0].max(k[1]).max(k[2])
        }
        _ => 0.0,
    };
    stable_time_step_springs(
        m,
        solid,
        density,
        cie_k,
        contact,
        extra,
        safety_factor,
        explicit,
    )
}

/// [`stable_time_step_with`] given the isotropic CIE spring stiffness per area `cie_k`
/// [Pa/m] directly (each node pair a spring `cie_k A / 3`; 0: none). Extrinsic insertion
/// passes its law's compression penalty here, as if every CIE were inserted.
#[allow(clippy::too_many_arguments)]
pub fn stable_time_step_springs(
    m: &Model,
    solid: &dyn SolidLaw,
    density: f64,
    cie_k: f64,
    contact: Option<&dyn ContactLaw>,
    extra: &[(u32, f64)],
    safety_factor: f64,
    explicit: Option<f64>,
) -> TimeStepReport {
    let cie_k = if m.cie_nodes.is_empty() { 0.0 } else { cie_k };
    let mut contact_k: Vec<(u32, f64)> = match contact {
        Some(l) if !m.tools.is_empty() => (0..m.surface_nodes.len())
            .map(|i| {
                let (kn, kt) = l.stiffness(m.surface_penalty[i]);
                (m.surface_nodes[i], kn.max(kt) * m.surface_area[i])
            })
            .collect(),
        _ => Vec::new(),
    };
    contact_k.extend_from_slice(extra);
    let lanes = TetLanes::new(m);
    let full = Operator {
        m,
        solid: Some((solid, &lanes)),
        cie_k,
        contact_k: contact_k.clone(),
    };
    let (lam, iterations) = full.lambda_max();
    let solids = Operator {
        m,
        solid: Some((solid, &lanes)),
        cie_k: 0.0,
        contact_k: Vec::new(),
    }
    .lambda_max()
    .0;
    let cie = if cie_k > 0.0 {
        Operator {
            m,
            solid: None,
            cie_k,
            contact_k: Vec::new(),
        }
        .lambda_max()
        .0
    } else {
        0.0
    };
    // The contact term alone is diagonal: lambda = max (sum of k at a node) / m.
    let mut k_node = vec![0.0; m.n_nodes()];
    for &(v, k) in &contact_k {
        k_node[v as usize] += k;
    }
    let con = k_node
        .iter()
        .zip(&m.mass)
        .map(|(k, mi)| k / mi)
        .fold(0.0, f64::max);
    let critical = dt_of(lam);
    let terms = [
        ("solid elements", dt_of(solids)),
        ("cohesive springs", dt_of(cie)),
        ("contact penalties", dt_of(con)),
    ];
    let limited_by = terms
        .iter()
        .min_by(|a, b| a.1.partial_cmp(&b.1).unwrap_or(std::cmp::Ordering::Equal))
        .map(|t| t.0.to_string())
        .unwrap_or_default();
    let hmin = m.tet_height.iter().cloned().fold(f64::INFINITY, f64::min);
    TimeStepReport {
        critical,
        used: explicit.unwrap_or(safety_factor * critical),
        safety_factor,
        solids: terms[0].1,
        cohesive: terms[1].1,
        contact: terms[2].1,
        limited_by,
        textbook_estimate: hmin * (density / solid.wave_modulus()).sqrt(),
        iterations,
        mass_scaling: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Toeplitz tridiagonal matrix (2 on the diagonal, -1 beside it) of size k has
    /// eigenvalues 2 - 2 cos(j pi / (k + 1)); the largest is 2 + 2 cos(pi / (k + 1)).
    /// Bisection to 1e-14 relative: asserted to 1e-12 (a few ulps of Sturm-count
    /// rounding near the eigenvalue).
    #[test]
    fn tridiagonal_largest_eigenvalue_is_exact() {
        for k in [1usize, 2, 3, 7, 50, 300] {
            let a = vec![2.0; k];
            let b = vec![-1.0; k.saturating_sub(1)];
            let want = 2.0 + 2.0 * (std::f64::consts::PI / (k as f64 + 1.0)).cos();
            let got = largest_tridiagonal_eigenvalue(&a, &b);
            assert!(
                (got - want).abs() <= 1e-12 * want,
                "k = {k}: {got} vs {want}"
            );
        }
    }

    /// Lanczos on separate node pairs: 60 CIEs with random areas and node masses, each
    /// node pair an isotropic spring k = k_c A / 3, plus springs to ground on some
    /// nodes. The pairs do not couple, so lambda_max is the largest eigenvalue of one
    /// pair's 2 x 2 problem, max over pairs (closed form). Tolerance 1e-6 relative: the
    /// iteration stops once its Ritz value changes by < 1e-7 over 10 iterations, and
    /// it approaches from below (the 2 % margin of the step covers far more).
    #[test]
    fn lanczos_finds_the_largest_pair_mode() {
        let mut seed: u64 = 3;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut m = Model::default();
        let n_cie = 60;
        for c in 0..n_cie {
            let b = (6 * c) as u32;
            m.cie_nodes.push([b, b + 1, b + 2, b + 3, b + 4, b + 5]);
            m.cie_area.push(1e-8 * (0.5 + rnd()));
            for _ in 0..6 {
                m.mass.push(1e-9 * (0.2 + rnd()));
                m.x0.push([0.0; 3]);
            }
        }
        m.x = m.x0.clone();
        let cie_k = 1e14;
        let ground: Vec<(u32, f64)> = (0..m.mass.len() as u32)
            .filter(|v| v % 7 == 0)
            .map(|v| (v, 3e5 * (1.0 + rnd())))
            .collect();
        let mut kg = vec![0.0; m.mass.len()];
        for &(v, k) in &ground {
            kg[v as usize] = k;
        }
        let mut want = 0.0f64;
        for (c, nd) in m.cie_nodes.iter().enumerate() {
            let k = cie_k * m.cie_area[c] / 3.0;
            for p in 0..3 {
                let (a, b) = (nd[p] as usize, nd[p + 3] as usize);
                // M^-1 K of the pair: [[(k + ga)/ma, -k/ma], [-k/mb, (k + gb)/mb]].
                let (p11, p12) = ((k + kg[a]) / m.mass[a], -k / m.mass[a]);
                let (p21, p22) = (-k / m.mass[b], (k + kg[b]) / m.mass[b]);
                let tr = p11 + p22;
                let det = p11 * p22 - p12 * p21;
                want = want.max(0.5 * tr + (0.25 * tr * tr - det).sqrt());
            }
        }
        let op = Operator {
            m: &m,
            solid: None,
            cie_k,
            contact_k: ground,
        };
        let (got, iterations) = op.lambda_max();
        assert!(
            (got - want).abs() <= 1e-6 * want && got <= want * (1.0 + 1e-12),
            "lambda {got} vs {want} after {iterations} iterations"
        );
    }
}

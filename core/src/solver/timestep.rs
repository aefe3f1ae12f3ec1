//! The stable time step of central differences: dt_crit = 2 / omega_max with
//! omega_max^2 = lambda_max(M^-1 K) of the assembled, linearised system.
//!
//! The simple estimate L_min sqrt(rho/E) is not safe (a regular tet's exact limit is
//! 0.618 h sqrt(rho/E)), so lambda_max is found by power iteration on the assembled
//! operator with the lumped mass, including:
//!
//! * the tets (their forces linearised by a finite difference about the reference
//!   configuration, which is exact for linear elasticity and works for any law);
//! * the CIE springs, each node pair an isotropic spring max(k_n, k_s, k_t) A / 3 (an
//!   upper bound of the diagonal interface stiffness in any frame);
//! * the contact penalties, an isotropic spring max(k_n, k_t) A to the rigid tool at
//!   every outer surface node (any of them may touch a tool), plus the fragment-contact
//!   springs of [`super::fragment_contact::potential_springs`] when that is on.
//!
//! The power iteration's Rayleigh quotient approaches lambda_max from below; a 2 %
//! margin is added before the safety factor. Each term is also iterated alone to report
//! which one limits the step.

use super::solid::tet_forces;
use crate::laws::{CohesiveLaw, ContactLaw, SolidLaw};
use crate::model::Model;

/// Margin on the power-iteration eigenvalue (it converges from below).
pub const EIGEN_MARGIN: f64 = 1.02;

/// What bounds the step.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TimeStepReport {
    /// Critical step of the whole system, 2 / omega_max [s].
    pub critical: f64,
    /// Step used: safety factor x critical, or the user's explicit step [s].
    pub used: f64,
    /// Safety factor applied.
    pub safety_factor: f64,
    /// Critical step of the tets alone [s].
    pub solids: f64,
    /// Critical step of the CIE springs alone [s] (infinite without CIEs).
    pub cohesive: f64,
    /// Critical step of the contact penalties alone [s] (infinite without tools).
    pub contact: f64,
    /// The term with the smallest critical step.
    pub limited_by: String,
    /// The textbook estimate h_min sqrt(rho / (lambda + 2 mu)) [s], for comparison.
    pub textbook_estimate: f64,
    /// Power iterations used for the whole system.
    pub iterations: usize,
    /// Mass scaling, when configured: the target, the mass added and where.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass_scaling: Option<super::mass_scaling::MassScalingReport>,
}

struct Operator<'a> {
    m: &'a Model,
    solid: Option<&'a dyn SolidLaw>,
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
        if let Some(law) = self.solid {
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
            tet_forces(law, m, xs, fe, we);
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

    /// Largest eigenvalue of M^-1 K by power iteration; (lambda, iterations).
    fn lambda_max(&self) -> (f64, usize) {
        let m = self.m;
        let n = m.n_nodes();
        // Deterministic pseudo-random start (xorshift), never orthogonal to the top mode
        // in practice.
        let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut u: Vec<[f64; 3]> = (0..n).map(|_| [rnd(), rnd(), rnd()]).collect();
        let mut y = vec![[0.0; 3]; n];
        let mut xs = vec![[0.0; 3]; n];
        let mut fe = vec![[[0.0; 3]; 4]; m.tets.len()];
        let mut we = vec![0.0; m.tets.len()];
        let mut lambda = 0.0;
        let mut history = Vec::new();
        let max_iter = 400;
        for it in 0..max_iter {
            self.apply(&u, &mut y, &mut xs, &mut fe, &mut we);
            let mut num = 0.0;
            let mut den = 0.0;
            for i in 0..n {
                for d in 0..3 {
                    num += u[i][d] * y[i][d];
                    den += m.mass[i] * u[i][d] * u[i][d];
                }
            }
            lambda = if den > 0.0 { num / den } else { 0.0 };
            history.push(lambda);
            // Converged when the quotient changed by < 1e-5 over the last 20 iterations.
            if it >= 40 {
                let old = history[it - 20];
                if (lambda - old).abs() <= 1e-5 * lambda.abs() {
                    return (lambda, it + 1);
                }
            }
            let mut norm2 = 0.0;
            for i in 0..n {
                for d in 0..3 {
                    u[i][d] = y[i][d] / m.mass[i];
                    norm2 += u[i][d] * u[i][d];
                }
            }
            let s = 1.0 / norm2.sqrt().max(1e-300);
            u.iter_mut()
                .for_each(|v| v.iter_mut().for_each(|c| *c *= s));
        }
        (lambda, max_iter)
    }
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
    let full = Operator {
        m,
        solid: Some(solid),
        cie_k,
        contact_k: contact_k.clone(),
    };
    let (lam, iterations) = full.lambda_max();
    let solids = Operator {
        m,
        solid: Some(solid),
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

//! Mass scaling (optional, off by default): raise the stable step to a target by adding
//! mass only to the nodes of the tets whose own stable step is below it.
//!
//! # Rule
//! A tet's own stable step is dt_e = 2 / sqrt(lambda_max(K_e) / m_e), with K_e its 12 x 12
//! stiffness (linearised about the reference configuration) and m_e = rho V / 4 the mass
//! it gives to each of its nodes. By the element eigenvalue theorem (Irons), the assembled
//! solid system is at least as stable as its least stable element:
//! lambda_max(M^-1 K) <= max_e lambda_max(M_e^-1 K_e). A tet with
//! safety x dt_e < target therefore gets its density multiplied by
//!
//! ```text
//! s_e = (target sqrt(margin) / (safety f_bv dt_e))^2
//! ```
//!
//! (margin = the eigenvalue margin, 2 % [`super::timestep::EIGEN_MARGIN`], f_bv the bulk
//! viscosity's step factor, 1 without it); the added mass (s_e - 1) rho V / 4 goes to each
//! of its four nodes. Every other tet keeps its mass. The stable step of the scaled model is
//! then recomputed by the full eigenvalue iteration (tets, CIE springs, contact penalties); if
//! the CIE springs or the contact penalties still hold it below the target, the run is
//! refused with the term named (mass scaling of tets cannot lift their limit).
//!
//! # Energy
//! The solver integrates the scaled system, so the ledger is kept with the scaled masses:
//! E_K = sum 1/2 (m + dm) v^2, the reactions of prescribed nodes use m + dm, and the
//! balance closes as without scaling. The kinetic energy carried by the added mass,
//! E_K,added = sum 1/2 dm v^2, is part of E_K and is also reported on its own (history
//! column `E_K_added [J]`, `Energies::kinetic_added`): it is energy the real grain would not
//! hold, and a quasi-static run should keep it a small share of E_W.

use crate::laws::SolidLaw;
use crate::model::Model;
use nalgebra::{Matrix3, SMatrix};
use rayon::prelude::*;

/// What mass scaling did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MassScalingReport {
    /// Target step (the step used) \[s\].
    pub target_time_step: f64,
    /// Smallest own stable step of a tet before scaling \[s\].
    pub smallest_element_step: f64,
    /// Tets whose mass was raised.
    pub scaled_tets: usize,
    /// Mass added \[kg\].
    pub added_mass: f64,
    /// Added mass over the unscaled total mass [-].
    pub added_fraction: f64,
    /// Critical step of the whole scaled system \[s\].
    pub critical_after: f64,
}

/// 12 x 12 matrix.
type M12 = SMatrix<f64, 12, 12>;

/// Element forces \[N\] of one tet with inverse reference edge matrix `dm_inv` and
/// reference volume `v0` [m^3] at node positions `p` \[m\].
fn element_forces(
    law: &dyn SolidLaw,
    dm_inv: &Matrix3<f64>,
    v0: f64,
    p: &[[f64; 3]; 4],
) -> [f64; 12] {
    let ds = Matrix3::from_fn(|i, j| p[j + 1][i] - p[0][i]);
    let (pk, _) = law.stress(&(ds * dm_inv));
    let h = -(pk * dm_inv.transpose()) * v0;
    let mut f = [0.0; 12];
    for k in 0..3 {
        for d in 0..3 {
            f[3 * (k + 1) + d] = h[(d, k)];
            f[d] -= h[(d, k)];
        }
    }
    f
}

/// Own stable step of every tet with its lumped mass rho V / 4 per node \[s\], `density`
/// [kg/m^3]. The stiffness is the central difference of the element forces about the
/// reference configuration (exact for the linear law; a relative step of 1e-7 of the
/// element height otherwise).
pub fn element_steps(m: &Model, law: &dyn SolidLaw, density: f64) -> Vec<f64> {
    (0..m.tets.len())
        .into_par_iter()
        .map(|e| {
            let t = m.tets[e];
            let p0 = t.map(|v| m.x0[v as usize]);
            let eps = 1e-7 * m.tet_height[e];
            let mut k = M12::zeros();
            for j in 0..12 {
                let (mut pp, mut pm) = (p0, p0);
                pp[j / 3][j % 3] += eps;
                pm[j / 3][j % 3] -= eps;
                let fp = element_forces(law, &m.tet_dm_inv[e], m.tet_volume[e], &pp);
                let fm = element_forces(law, &m.tet_dm_inv[e], m.tet_volume[e], &pm);
                for i in 0..12 {
                    // K = -df/du.
                    k[(i, j)] = -(fp[i] - fm[i]) / (2.0 * eps);
                }
            }
            let k = (k + k.transpose()) * 0.5;
            let lmax = k.symmetric_eigenvalues().max();
            let me = 0.25 * density * m.tet_volume[e];
            if lmax > 0.0 {
                2.0 / (lmax / me).sqrt()
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

/// Add mass to the nodes of the tets whose own step `element_dt` \[s\] is below
/// `element_target` \[s\] (see the module docs for the factor); returns the mass added to
/// each node \[kg\] (the model's `mass` is updated) and the number of scaled tets.
pub fn scale_masses(
    m: &mut Model,
    element_dt: &[f64],
    density: f64,
    element_target: f64,
) -> (Vec<f64>, usize) {
    let mut added = vec![0.0; m.n_nodes()];
    let mut scaled = 0;
    for (e, &dt) in element_dt.iter().enumerate() {
        if dt < element_target {
            let s = (element_target / dt).powi(2);
            let dm = (s - 1.0) * 0.25 * density * m.tet_volume[e];
            for &v in &m.tets[e] {
                added[v as usize] += dm;
            }
            scaled += 1;
        }
    }
    for (mi, d) in m.mass.iter_mut().zip(&added) {
        *mi += d;
    }
    (added, scaled)
}

/// Kinetic energy of the added masses `added` \[kg\] at full-step velocities
/// v_n = v_{n-1/2} + dt/2 a_n \[J\].
pub fn added_kinetic(m: &Model, added: &[f64], dt: f64) -> f64 {
    let half = 0.5 * dt;
    added
        .iter()
        .enumerate()
        .filter(|(_, &d)| d > 0.0)
        .map(|(i, &d)| {
            let (v, a) = (m.v[i], m.a[i]);
            let vn = [v[0] + half * a[0], v[1] + half * a[1], v[2] + half * a[2]];
            0.5 * d * (vn[0] * vn[0] + vn[1] * vn[1] + vn[2] * vn[2])
        })
        .sum()
}

/// Apply `settings` to `m` given the unscaled step report `dt` (already reduced by the
/// bulk viscosity factor `f_bv`; `extra_springs` are the fragment-contact springs per
/// node, as in [`super::timestep::stable_time_step_with`]): scale the masses, recompute the stable step of the
/// scaled model and set `dt.used` to the target. Returns the report and the mass added
/// per node \[kg\]. Errors when the target cannot be reached by scaling tets (CIE springs
/// or contact penalties hold the step below it).
#[allow(clippy::too_many_arguments)]
pub fn apply(
    settings: &crate::scene::MassScaling,
    m: &mut Model,
    solid: &dyn SolidLaw,
    density: f64,
    cohesive: Option<&dyn crate::laws::CohesiveLaw>,
    contact: Option<&dyn crate::laws::ContactLaw>,
    extra_springs: &[(u32, f64)],
    f_bv: f64,
    dt: &mut super::TimeStepReport,
) -> crate::error::Result<(MassScalingReport, Vec<f64>)> {
    let target = match (settings.target_time_step, settings.factor) {
        (Some(t), _) => t,
        (None, Some(f)) => f * dt.used,
        (None, None) => dt.used,
    };
    let sf = dt.safety_factor;
    let unscaled_mass = m.total_mass();
    let steps = element_steps(m, solid, density);
    let smallest = steps.iter().cloned().fold(f64::INFINITY, f64::min);
    let element_target = target * super::timestep::EIGEN_MARGIN.sqrt() / (sf * f_bv);
    let (added, scaled) = scale_masses(m, &steps, density, element_target);
    let mut after = super::timestep::stable_time_step_with(
        m,
        solid,
        density,
        cohesive,
        contact,
        extra_springs,
        sf,
        None,
    );
    for t in [&mut after.critical, &mut after.solids] {
        *t *= f_bv;
    }
    if sf * after.critical < target * (1.0 - 1e-9) {
        return Err(crate::error::Error::Model(format!(
            "solver.mass_scaling: the target step {target:.3e} s is not reached by scaling tets: after scaling, the stable step is {:.3e} s (x safety {sf} = {:.3e} s), limited by the {} (solids alone {:.3e} s, CIE springs {:.3e} s, contact penalties {:.3e} s)",
            after.critical,
            sf * after.critical,
            after.limited_by,
            after.solids,
            after.cohesive,
            after.contact
        )));
    }
    let added_mass: f64 = added.iter().sum();
    let report = MassScalingReport {
        target_time_step: target,
        smallest_element_step: smallest,
        scaled_tets: scaled,
        added_mass,
        added_fraction: added_mass / unscaled_mass,
        critical_after: after.critical,
    };
    dt.used = target;
    dt.critical = after.critical;
    dt.solids = after.solids;
    dt.cohesive = after.cohesive;
    dt.contact = after.contact;
    dt.limited_by = after.limited_by;
    dt.mass_scaling = Some(report.clone());
    Ok((report, added))
}

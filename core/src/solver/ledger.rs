//! The energy ledger (PHYSICS.md section 6).
//!
//! E_W = E_K + E_S + E_E + E_D + E_F + E_contact + E_V, where E_W is the work of the tools,
//! of gravity and of the prescribed nodes (each integrated by the trapezoidal rule over
//! every step), E_K the kinetic energy at the full step, E_S the tets' strain energy,
//! E_E and E_D the CIEs' recoverable and dissipated energy (the work done on each CIE
//! point minus what it would give back), E_F friction and E_contact the energy held in
//! contact penalty springs, E_V the bulk-viscous dissipation. The balance error is what is left over.

use super::cohesive::CieSlot;
use super::Simulation;

/// Work terms integrated step by step.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct WorkTerms {
    /// Work of each tool on the grain \[J\].
    pub tools: Vec<f64>,
    /// Work of gravity \[J\].
    pub gravity: f64,
    /// Work of prescribed nodal motion \[J\].
    pub constraints: f64,
}

/// History columns a breakage criterion needs.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct HistoryColumns {
    /// Time \[s\].
    pub time: Vec<f64>,
    /// Travel \[m\].
    pub travel: Vec<f64>,
    /// Loading force \[N\].
    pub force: Vec<f64>,
    /// Stored elastic energy E_S + E_E \[J\].
    pub stored: Vec<f64>,
}

impl HistoryColumns {
    /// Append from a history row (step, time, travel, force, ...).
    pub fn push(&mut self, row: &[f64], stored: f64) {
        self.time.push(row[1]);
        self.travel.push(row[2]);
        self.force.push(row[3]);
        self.stored.push(stored);
    }
}

/// Every energy at one instant \[J\].
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Energies {
    /// External work E_W (tools + gravity + prescribed nodes).
    pub external_work: f64,
    /// Kinetic energy E_K.
    pub kinetic: f64,
    /// Strain energy of the tets E_S.
    pub strain: f64,
    /// Recoverable CIE energy E_E.
    pub cie_recoverable: f64,
    /// Damage-dissipated CIE energy E_D.
    pub cie_dissipated: f64,
    /// Friction dissipation E_F.
    pub friction: f64,
    /// Energy in contact penalty springs.
    pub contact: f64,
    /// Energy dissipated by bulk viscosity E_V.
    pub viscous: f64,
    /// Part of E_K carried by the mass added by mass scaling (0 without it).
    #[serde(default)]
    pub kinetic_added: f64,
    /// E_W minus everything else.
    pub balance_error: f64,
}

impl Energies {
    /// Kinetic over internal energy (quasi-static when below 0.1).
    pub fn quasi_static_ratio(&self) -> f64 {
        let internal = self.strain + self.cie_recoverable + self.cie_dissipated;
        if internal > 0.0 {
            self.kinetic / internal
        } else {
            0.0
        }
    }
}

/// Shares of failure modes among failed CIEs, from the mean mode mix chi of their
/// points: tension chi < 1/3, shear chi > 2/3, mixed otherwise.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct FailureShares {
    /// Failed CIEs.
    pub failed: usize,
    /// Fraction in tension.
    pub tension: f64,
    /// Fraction in shear.
    pub shear: f64,
    /// Fraction mixed.
    pub mixed: f64,
}

impl FailureShares {
    /// Classify the failed CIEs of `slots`.
    pub fn of(slots: &[CieSlot]) -> FailureShares {
        let (mut t, mut s, mut m) = (0usize, 0usize, 0usize);
        for sl in slots.iter().filter(|s| s.failed()) {
            let chi = sl.chi.iter().sum::<f64>() / 3.0;
            if chi < 1.0 / 3.0 {
                t += 1
            } else if chi > 2.0 / 3.0 {
                s += 1
            } else {
                m += 1
            }
        }
        let n = t + s + m;
        let f = |c: usize| if n > 0 { c as f64 / n as f64 } else { 0.0 };
        FailureShares {
            failed: n,
            tension: f(t),
            shear: f(s),
            mixed: f(m),
        }
    }
}

/// (damaged, failed) CIE counts.
pub fn cie_counts(slots: &[CieSlot]) -> (usize, usize) {
    let damaged = slots
        .iter()
        .filter(|s| s.damage.iter().any(|&d| d > 0.0))
        .count();
    let failed = slots.iter().filter(|s| s.failed()).count();
    (damaged, failed)
}

pub(super) fn energies(sim: &Simulation) -> Energies {
    debug_assert!(!sim.ws.next.a_pending, "accelerations not settled");
    let m = &sim.model;
    let ws = &sim.ws;
    let half = 0.5 * sim.dt;
    let mut kinetic = 0.0;
    for i in 0..m.n_nodes() {
        let v = m.v[i];
        let a = m.a[i];
        let vn = [v[0] + half * a[0], v[1] + half * a[1], v[2] + half * a[2]];
        kinetic += 0.5 * m.mass[i] * (vn[0] * vn[0] + vn[1] * vn[1] + vn[2] * vn[2]);
    }
    // Mass scaling: the share of E_K carried by the added masses (same velocities).
    let dm = &sim.added_mass;
    let mut kinetic_added = super::mass_scaling::added_kinetic(m, dm, sim.dt);
    // Prescribed components move exactly with their programs.
    let mut kinetic_fix = 0.0;
    for c in &m.constraints {
        let i = c.node as usize;
        let vp = crate::model::tools::velocity(&m.constraint_motions[c.motion], sim.time);
        let v = m.v[i];
        let a = m.a[i];
        for k in 0..3 {
            if c.components[k] {
                let vn = v[k] + half * a[k];
                kinetic_fix += 0.5 * m.mass[i] * (vp[k] * vp[k] - vn * vn);
                if let Some(&d) = dm.get(i) {
                    kinetic_added += 0.5 * d * (vp[k] * vp[k] - vn * vn);
                }
            }
        }
    }
    kinetic += kinetic_fix;
    let strain: f64 = ws.tet_energy.iter().sum();
    let mut recoverable = 0.0;
    let mut cie_work = 0.0;
    // A CIE that failed at this step still holds its compression energy until the next
    // one removes it, and fragment contact has already taken that energy over
    // (`FragmentContact::handed_over`): counted once, by the contact.
    let handed = ws.fragment_contact.is_some();
    for c in 0..ws.cie_slots.len() {
        // An intact CIE's slot is not kept up to date: its history is its elastic state.
        let s = sim.cie_slot(c);
        let held = !(handed && s.failed());
        for k in 0..3 {
            if held {
                recoverable += s.recoverable[k];
            }
            cie_work += s.work[k];
        }
    }
    let mut friction = 0.0;
    let mut contact = 0.0;
    for s in &ws.contact_slots {
        friction += s.dissipated;
        contact += s.stored;
    }
    // Fragment contact (friction and released penalty energy; penalty energy now).
    // The compression energy removed CIEs handed over to it leaves the CIE work.
    let mut handed_over = 0.0;
    if let Some(fc) = &ws.fragment_contact {
        let (f, e) = fc.energies();
        friction += f;
        contact += e;
        handed_over = fc.handed_over;
    }
    let viscous: f64 = ws.tet_viscous.iter().map(|s| s.dissipated).sum();
    let external_work =
        sim.work.tools.iter().sum::<f64>() + sim.work.gravity + sim.work.constraints;
    let dissipated = cie_work - recoverable - handed_over;
    Energies {
        external_work,
        kinetic,
        strain,
        cie_recoverable: recoverable,
        cie_dissipated: dissipated,
        friction,
        contact,
        viscous,
        kinetic_added,
        balance_error: external_work
            - (kinetic + strain + recoverable + dissipated + friction + contact + viscous),
    }
}

//! Contact between the grain's outer surface nodes and the rigid tools: node-to-analytic
//! surface, penalty normal force and the contact law's friction, per (node, tool) history.

use crate::laws::{ContactKinematics, ContactLaw};
use crate::model::Model;

/// Per (surface node, tool) running data.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct ContactSlot {
    /// Force on the node [N].
    pub force: [f64; 3],
    /// Friction dissipated so far [J].
    pub dissipated: f64,
    /// Penalty energy stored now [J].
    pub stored: f64,
    /// In contact at the last evaluation.
    pub active: bool,
}

/// Evaluate contact of the surface nodes `start..start + slots.len() / nt` against every
/// tool at positions `x` (their slots and `state` only: `n_state` values per (node,
/// tool), node-major), given the positions `x_prev` at the previous step and each tool's
/// displacement increment `dx_tool` over the step, on the calling thread: one element
/// block of the step (see `solver::blocks`). A (node, tool) pair out of contact costs
/// one gap test; its slot is written only when it leaves contact.
#[allow(clippy::too_many_arguments)]
pub fn tool_contact(
    law: &dyn ContactLaw,
    m: &Model,
    x: &[[f64; 3]],
    x_prev: &[[f64; 3]],
    dx_tool: &[[f64; 3]],
    start: usize,
    state: &mut [f64],
    slots: &mut [ContactSlot],
) {
    let nt = m.tools.len();
    if nt == 0 {
        return;
    }
    let n_state = law.n_state();
    let ns = n_state.max(1);
    for j in 0..slots.len() / nt {
        let i = start + j;
        let v = m.surface_nodes[i] as usize;
        let p = x[v];
        for (t, tool) in m.tools.iter().enumerate() {
            let (gap, normal) = tool.gap(&p);
            let s = &mut slots[j * nt + t];
            let o = (j * nt + t) * ns;
            let hist = &mut state[o..o + n_state];
            if gap >= 0.0 {
                if s.active {
                    law.release(hist);
                    s.active = false;
                    s.force = [0.0; 3];
                    s.stored = 0.0;
                }
                continue;
            }
            let q = x_prev[v];
            let rel = [
                (p[0] - q[0]) - dx_tool[t][0],
                (p[1] - q[1]) - dx_tool[t][1],
                (p[2] - q[2]) - dx_tool[t][2],
            ];
            let rn = rel[0] * normal[0] + rel[1] * normal[1] + rel[2] * normal[2];
            let slip = [
                rel[0] - rn * normal[0],
                rel[1] - rn * normal[1],
                rel[2] - rn * normal[2],
            ];
            let k = ContactKinematics {
                gap,
                normal,
                slip,
                area: m.surface_area[i],
                default_penalty: m.surface_penalty[i],
            };
            let r = law.evaluate(&k, hist);
            s.active = true;
            s.force = r.force;
            s.dissipated += r.dissipated;
            s.stored = r.stored;
        }
    }
}

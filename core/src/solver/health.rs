//! Solver health checks beyond non-finite values and the energy balance: inverted
//! elements and excessive penetration into a tool.
//!
//! Both run where the energy balance is checked, at every history row (not every step):
//! each is one pass over the tets (a 3x3 determinant per tet) or over the (surface node,
//! tool) pairs (one gap test each). Measured on the 10,616-tet Hertz sphere
//! (`tests/physics_hertz.rs`): 0.09 ms for both against 2.6 ms per step, i.e. 3.6 % of a
//! step per row, below 0.4 % of the run at a row every 10 steps or more (the default
//! interval gives about 1,000 rows per run, hundreds of steps apart on real runs).
//! An element that inverts and recovers between two rows goes unseen; a persistent
//! instability does not (it grows until the next row).
//!
//! * **Inverted element**: det F = V / V_0 <= 0 (or non-finite) in any tet. Central
//!   differences stay well defined, but the solid law is then evaluated on a folded
//!   element and the results mean nothing; it is the first symptom of a step above the
//!   stability limit or of a crushing load far beyond the law's range.
//! * **Excessive penetration**: a surface node deeper inside a tool than
//!   `solver.max_penetration` times the height of its smallest tet. A penalty contact
//!   always penetrates a little (about p h / (scale E) for a contact pressure p); a node
//!   that sinks by a sizeable fraction of its element has a penalty far too soft for the
//!   loading rate, and the contact force is then wrong.

use crate::model::Model;
use rayon::prelude::*;

/// A tet with det F <= 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InvertedTet {
    /// Tet index in the model's order (`Model::tet_input_id` maps it to the input mesh).
    pub tet: usize,
    /// det F = current volume / reference volume [-].
    pub det_f: f64,
}

/// The worst penetration of a surface node into a tool, relative to its element height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Penetration {
    /// Model node index.
    pub node: usize,
    /// Tool index.
    pub tool: usize,
    /// Depth inside the tool (positive) \[m\].
    pub depth: f64,
    /// The node's local element height (smallest height of its tets) \[m\].
    pub height: f64,
}

impl Penetration {
    /// depth / height [-].
    pub fn ratio(&self) -> f64 {
        self.depth / self.height
    }
}

/// The first tet (lowest index) whose deformation gradient has det F <= 0 or is not
/// finite, at positions `x` \[m\].
pub fn first_inverted(m: &Model, x: &[[f64; 3]]) -> Option<InvertedTet> {
    (0..m.tets.len()).into_par_iter().find_map_first(|e| {
        let t = m.tets[e];
        let p = t.map(|v| x[v as usize]);
        let d = |i: usize| [p[i][0] - p[0][0], p[i][1] - p[0][1], p[i][2] - p[0][2]];
        let (a, b, c) = (d(1), d(2), d(3));
        let six_v = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]);
        let det_f = six_v / (6.0 * m.tet_volume[e]);
        (det_f.is_nan() || det_f <= 0.0).then_some(InvertedTet { tet: e, det_f })
    })
}

/// Local element height of every outer surface node (in `Model::surface_nodes` order):
/// the smallest height of the tets that hold the node \[m\].
pub fn surface_heights(m: &Model) -> Vec<f64> {
    m.surface_nodes
        .iter()
        .map(|&v| {
            m.node_tets
                .of(v as usize)
                .iter()
                .map(|&e| m.tet_height[e as usize / 4])
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

/// The (surface node, tool) pair with the largest depth / height among those deeper
/// than `fraction` of the local height (ties: the lowest node, then tool, index), at
/// positions `x` \[m\]; `heights` from [`surface_heights`].
pub fn worst_penetration(
    m: &Model,
    x: &[[f64; 3]],
    heights: &[f64],
    fraction: f64,
) -> Option<Penetration> {
    if m.tools.is_empty() {
        return None;
    }
    let better = |a: Penetration, b: Penetration| {
        // Larger ratio wins; on a tie the earlier pair.
        if b.ratio() > a.ratio() || (b.ratio() == a.ratio() && (b.node, b.tool) < (a.node, a.tool))
        {
            b
        } else {
            a
        }
    };
    (0..m.surface_nodes.len())
        .into_par_iter()
        .filter_map(|i| {
            let v = m.surface_nodes[i] as usize;
            let mut worst: Option<Penetration> = None;
            for (t, tool) in m.tools.iter().enumerate() {
                let (gap, _) = tool.gap(&x[v]);
                let p = Penetration {
                    node: v,
                    tool: t,
                    depth: -gap,
                    height: heights[i],
                };
                if p.depth > fraction * p.height {
                    worst = Some(worst.map_or(p, |w| better(w, p)));
                }
            }
            worst
        })
        .reduce_with(better)
}

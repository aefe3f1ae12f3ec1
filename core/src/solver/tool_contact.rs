//! Contact between the grain's outer surface nodes and the rigid tools: node-to-analytic
//! surface, penalty normal force and the contact law's friction, per (node, tool) history.

use super::verlet::{coordinate_scale, listed_in, Drift};
use crate::laws::{ContactKinematics, ContactLaw};
use crate::model::tools::{platen_gap, sphere_gap, ToolGeometry};
use crate::model::Model;

/// Per (surface node, tool) running data.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct ContactSlot {
    /// Force on the node \[N\].
    pub force: [f64; 3],
    /// Friction dissipated so far \[J\].
    pub dissipated: f64,
    /// Penalty energy stored now \[J\].
    pub stored: f64,
    /// In contact at the last evaluation.
    pub active: bool,
}

/// The surface nodes that may touch each tool before the next build: a Verlet list. A node
/// left out of a tool's list had a gap of at least the skin at the build and no active
/// contact; while the nodes and the tools together have moved by less than half the skin
/// since (`drift`: the gaps of platens and spheres change by at most the node's move plus
/// the tool's), its gap is still positive, and its sweep would only have skipped it. So
/// the lists change which pairs are looked at, never a result, and need no place in
/// checkpoints (they are rebuilt at the first step of a restored run).
#[derive(Debug, Clone)]
pub struct ToolCandidates {
    /// Per tool, the surface indices (ascending) whose gap was below the skin (or not a
    /// number) or whose contact was active at the last build.
    pub lists: Vec<Vec<u32>>,
    /// Skin \[m\].
    pub skin: f64,
    /// How far nodes and tools together have moved since the last build, at most
    /// (the largest node move plus the largest tool move, step by step); unknown before
    /// the first build and after [`ToolCandidates::forget`] (a build at the next use).
    drift: Drift,
    /// Builds so far.
    pub builds: u64,
}

impl ToolCandidates {
    /// Lists with skin `skin` \[m\], built at the first use.
    pub fn new(skin: f64) -> ToolCandidates {
        ToolCandidates {
            lists: Vec::new(),
            skin,
            drift: Drift::unknown(),
            builds: 0,
        }
    }

    /// Over the last step no node moved by more than `node` and no tool by more than
    /// `tool` \[m\] ([`Drift::add`]).
    pub fn moved_by(&mut self, node: f64, tool: f64) {
        self.drift.add(node + tool);
    }

    /// The positions may have changed in a way the solver did not bound: build again at
    /// the next use.
    pub fn forget(&mut self) {
        self.drift.forget();
    }

    /// Build the lists at positions `x` \[m\] unless the drift since the last build is
    /// within half the skin (a NaN drift is not).
    pub fn update(&mut self, m: &Model, x: &[[f64; 3]], slots: &[ContactSlot]) {
        let nt = m.tools.len();
        if self.drift.within(0.5 * self.skin) && self.lists.len() == nt {
            return;
        }
        let skin = self.skin;
        self.lists = m
            .tools
            .iter()
            .enumerate()
            .map(|(t, tool)| {
                m.surface_nodes
                    .iter()
                    .enumerate()
                    .filter(|&(i, &v)| {
                        // A NaN gap is listed: the sweep sees the node as before.
                        let gap = tool.gap(&x[v as usize]).0;
                        slots[i * nt + t].active || gap < skin || gap.is_nan()
                    })
                    .map(|(i, _)| i as u32)
                    .collect()
            })
            .collect();
        self.drift.built(coordinate_scale(x) + skin);
        self.builds += 1;
    }
}

/// Evaluate contact of the surface nodes `start..start + slots.len() / nt` against every
/// tool at positions `x` (their slots and `state` only: `n_state` values per (node,
/// tool), node-major), given the positions `x_prev` at the previous step and each tool's
/// displacement increment `dx_tool` over the step, on the calling thread: one element
/// block of the step (see `solver::blocks`). Only the nodes of each tool's list in
/// `candidates` ([`ToolCandidates::lists`]) are looked at; a (node, tool) pair out of
/// contact costs one gap test; its slot is written only when it leaves contact.
///
/// The pairs go tool by tool, each tool's geometry matched once for its sweep over the
/// nodes; every pair has its own history and slot, so the order changes no result.
#[allow(clippy::too_many_arguments)]
pub fn tool_contact(
    law: &dyn ContactLaw,
    m: &Model,
    x: &[[f64; 3]],
    x_prev: &[[f64; 3]],
    dx_tool: &[[f64; 3]],
    candidates: &[Vec<u32>],
    start: usize,
    state: &mut [f64],
    slots: &mut [ContactSlot],
) {
    let nt = m.tools.len();
    if nt == 0 {
        return;
    }
    let n = slots.len() / nt;
    for (t, tool) in m.tools.iter().enumerate() {
        let mut pairs = Pairs {
            list: listed_in(&candidates[t], start, n),
            law,
            m,
            x,
            x_prev,
            dx: dx_tool[t],
            start,
            nodes: &m.surface_nodes[start..start + n],
            nt,
            t,
            state: &mut *state,
            slots: &mut *slots,
        };
        let u = &tool.displacement;
        match &tool.geometry {
            ToolGeometry::Platen { point, normal } => {
                sweep_pick(&mut pairs, |p| platen_gap(point, normal, u, p))
            }
            ToolGeometry::Sphere { centre, radius } => {
                sweep_pick(&mut pairs, |p| sphere_gap(centre, *radius, u, p))
            }
        }
    }
}

/// One tool's share of a [`tool_contact`] call.
struct Pairs<'a> {
    law: &'a dyn ContactLaw,
    m: &'a Model,
    x: &'a [[f64; 3]],
    x_prev: &'a [[f64; 3]],
    /// The tool's displacement increment over the step.
    dx: [f64; 3],
    /// First surface node of the block.
    start: usize,
    /// The block's surface nodes.
    nodes: &'a [u32],
    /// The tool's candidates in the block (surface indices, ascending).
    list: &'a [u32],
    nt: usize,
    /// The tool.
    t: usize,
    state: &'a mut [f64],
    slots: &'a mut [ContactSlot],
}

/// [`sweep`] in the instruction set of [`crate::isa`].
#[inline(always)]
fn sweep_pick<G: Fn(&[f64; 3]) -> (f64, [f64; 3])>(c: &mut Pairs<'_>, gap: G) {
    if crate::isa::baseline_only() {
        sweep(c, gap)
    } else {
        sweep_simd(c, gap)
    }
}

/// [`sweep`] compiled for the baseline instruction set, with AVX and with AVX-512, picked
/// at run time (`multiversion`), the same bits either way.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx"))]
fn sweep_simd<G: Fn(&[f64; 3]) -> (f64, [f64; 3])>(c: &mut Pairs<'_>, gap: G) {
    sweep(c, gap)
}

/// The pairs of one tool with the block's nodes, `gap` its
/// [`crate::model::tools::RigidTool::gap`].
#[inline(always)]
fn sweep<G: Fn(&[f64; 3]) -> (f64, [f64; 3])>(c: &mut Pairs<'_>, gap: G) {
    let n_state = c.law.n_state();
    let ns = n_state.max(1);
    let (nt, t) = (c.nt, c.t);
    for &i in c.list {
        let i = i as usize;
        let j = i - c.start;
        let v = c.nodes[j];
        let p = c.x[v as usize];
        let (gap, normal) = gap(&p);
        let q = j * nt + t;
        let s = &mut c.slots[q];
        if gap >= 0.0 {
            if s.active {
                c.law.release(&mut c.state[q * ns..q * ns + n_state]);
                s.active = false;
                s.force = [0.0; 3];
                s.stored = 0.0;
            }
            continue;
        }
        let pp = c.x_prev[v as usize];
        let dx = &c.dx;
        let rel = [
            (p[0] - pp[0]) - dx[0],
            (p[1] - pp[1]) - dx[1],
            (p[2] - pp[2]) - dx[2],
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
            area: c.m.surface_area[i],
            default_penalty: c.m.surface_penalty[i],
        };
        let r = c.law.evaluate(&k, &mut c.state[q * ns..q * ns + n_state]);
        s.active = true;
        s.force = r.force;
        s.dissipated += r.dissipated;
        s.stored = r.stored;
    }
}

//! The per-node gather plan of the force sum.
//!
//! In an FDEM body every node belongs to exactly one tet and to at most three CIEs (the
//! faces of its tet that meet at it). [`NodeGather`] stores those entries per node in a
//! fixed-size record, so the gather loop of [`super::Simulation`] reads one record instead
//! of walking two compressed lists; nodes with any other pattern (continuum bodies,
//! region-limited CIEs) keep the general lists. The entries are the same and in the same
//! order as in `Model::node_tets` and `Model::node_cies`, so the sums are bit for bit
//! those of the general path.

use crate::model::Model;

/// `n_cie` of a node that takes the general path.
pub const GENERAL: u32 = u32::MAX;

/// One node's force sources.
#[derive(Debug, Clone, Copy)]
pub struct FastNode {
    /// Flat tet-force entry (4 t + local node).
    pub tet: u32,
    /// Number of CIE entries used (0 to 3), or [`GENERAL`].
    pub n_cie: u32,
    /// CIE entries recoded as in `Workspace::cie_gather` (3 c + pair, with
    /// [`super::A_SIDE`] for a-side nodes).
    pub cie: [u32; 3],
}

/// Gather records of every node (static: built from the model, not checkpointed).
#[derive(Debug, Clone, Default)]
pub struct NodeGather {
    /// One record per node.
    pub nodes: Vec<FastNode>,
}

impl NodeGather {
    /// Records from the model's lists and the recoded CIE entries `cie_gather` (in
    /// `m.node_cies` order).
    pub fn new(m: &Model, cie_gather: &[u32]) -> NodeGather {
        let nodes = (0..m.n_nodes())
            .map(|v| {
                let tets = m.node_tets.of(v);
                let range = m.node_cies.ptr[v] as usize..m.node_cies.ptr[v + 1] as usize;
                let cies = &cie_gather[range];
                if tets.len() == 1 && cies.len() <= 3 {
                    let mut cie = [0; 3];
                    cie[..cies.len()].copy_from_slice(cies);
                    FastNode {
                        tet: tets[0],
                        n_cie: cies.len() as u32,
                        cie,
                    }
                } else {
                    FastNode {
                        tet: 0,
                        n_cie: GENERAL,
                        cie: [0; 3],
                    }
                }
            })
            .collect();
        NodeGather { nodes }
    }
}

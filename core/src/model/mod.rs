//! The model: everything the solver reads, as flat arrays (structure of arrays) built
//! once from a scene and a tet mesh.
//!
//! * nodes: reference and current positions, half-step velocities, forces, lumped masses
//!   (each tet gives rho V / 4 to each of its nodes);
//! * tets: node ids, reference volume, inverse reference edge matrix `Dm^-1` (so that
//!   F = Ds Dm^-1 and the shape-function gradients are the rows of `Dm^-1`);
//! * CIEs: 6 node ids (3 on side a, then the matching 3 on side b; the normal points from
//!   a to b), reference area, the two tets, per-integration-point history;
//! * the outer surface: nodes with tributary areas and default penalties;
//! * gather lists node -> (element, local slot), so forces are assembled per node in a
//!   fixed order: no atomics, no data races, and results independent of the thread count.

mod build;
pub mod grain_source;
pub mod tools;

pub use build::{build_model, grain_mesh, BuildReport};
pub use tools::{RigidTool, ToolGeometry};

use nalgebra::Matrix3;

/// Compressed lists: `idx[ptr[i]..ptr[i + 1]]` belong to item `i`.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Csr {
    /// Offsets, one more than items.
    pub ptr: Vec<u32>,
    /// Entries.
    pub idx: Vec<u32>,
}

impl Csr {
    /// Build from (item, entry) pairs, keeping entries in the order given.
    pub fn from_pairs(n_items: usize, pairs: &[(u32, u32)]) -> Csr {
        let mut count = vec![0u32; n_items + 1];
        for &(i, _) in pairs {
            count[i as usize + 1] += 1;
        }
        for i in 0..n_items {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut idx = vec![0u32; pairs.len()];
        for &(i, e) in pairs {
            idx[fill[i as usize] as usize] = e;
            fill[i as usize] += 1;
        }
        Csr { ptr: count, idx }
    }
    /// Entries of item `i`.
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.idx[self.ptr[i] as usize..self.ptr[i + 1] as usize]
    }
}

/// Prescribed motion of one node component set.
#[derive(Debug, Clone)]
pub struct NodeConstraint {
    /// Node id.
    pub node: u32,
    /// Which components are prescribed.
    pub components: [bool; 3],
    /// Index of the motion program in [`Model::constraint_motions`].
    pub motion: usize,
}

/// The flat-array model.
#[derive(Debug, Clone, Default)]
pub struct Model {
    // ---- nodes
    /// Reference positions \[m\].
    pub x0: Vec<[f64; 3]>,
    /// Current positions \[m\].
    pub x: Vec<[f64; 3]>,
    /// Velocities at the last half step [m/s].
    pub v: Vec<[f64; 3]>,
    /// Accelerations at the current step [m/s^2]. Current whenever the simulation is
    /// handed out (to an observer, or back to the caller); inside the solver's chained
    /// step loop they are filled in from `f` only when read (`solver::Next`).
    pub a: Vec<[f64; 3]>,
    /// Total force at the current step \[N\].
    pub f: Vec<[f64; 3]>,
    /// Lumped masses \[kg\].
    pub mass: Vec<f64>,
    /// Mesh node each node copies.
    pub node_origin: Vec<u32>,
    // ---- tets
    /// Node ids.
    pub tets: Vec<[u32; 4]>,
    /// Reference volumes [m^3].
    pub tet_volume: Vec<f64>,
    /// Inverse reference edge matrices.
    pub tet_dm_inv: Vec<Matrix3<f64>>,
    /// Smallest height 3V / A_max \[m\].
    pub tet_height: Vec<f64>,
    /// Region tag from the mesh.
    pub tet_tag: Vec<i64>,
    /// Id of each tet in the input mesh (the model's tets are in Morton order unless
    /// `grain.renumber = false`; see `mesh::reorder`).
    pub tet_input_id: Vec<u32>,
    /// node -> 4 t + k.
    pub node_tets: Csr,
    // ---- CIEs
    /// Node ids: a0 a1 a2 b0 b1 b2.
    pub cie_nodes: Vec<[u32; 6]>,
    /// Reference area [m^2].
    pub cie_area: Vec<f64>,
    /// The two tets (a side, b side).
    pub cie_tets: Vec<[u32; 2]>,
    /// node -> 6 c + k.
    pub node_cies: Csr,
    // ---- outer surface
    /// Boundary triangles (node ids), outward.
    pub surface_faces: Vec<[u32; 3]>,
    /// Nodes of the outer surface.
    pub surface_nodes: Vec<u32>,
    /// Tributary area of each surface node [m^2].
    pub surface_area: Vec<f64>,
    /// Default contact penalty per area E / h at each surface node [Pa/m].
    pub surface_penalty: Vec<f64>,
    // ---- boundary conditions
    /// Rigid tools.
    pub tools: Vec<RigidTool>,
    /// Prescribed nodes.
    pub constraints: Vec<NodeConstraint>,
    /// Motion programs of the constraints.
    pub constraint_motions: Vec<crate::scene::Motion>,
}

impl Model {
    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.x.len()
    }
    /// Total mass \[kg\].
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }
    /// Total reference volume [m^3].
    pub fn volume(&self) -> f64 {
        self.tet_volume.iter().sum()
    }
    /// Mass centre of the reference configuration \[m\].
    pub fn mass_centre(&self) -> [f64; 3] {
        let mut c = [0.0; 3];
        let mut m = 0.0;
        for (x, &mi) in self.x0.iter().zip(&self.mass) {
            for k in 0..3 {
                c[k] += mi * x[k];
            }
            m += mi;
        }
        c.map(|v| v / m)
    }
}

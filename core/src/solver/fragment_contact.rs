//! Contact between fragments, between the crack faces of one fragment, and between
//! separate bodies of one mesh: node-to-face penalty contact with the scene's
//! [`ContactLaw`] (PHYSICS.md section 5).
//!
//! **Contact surface.** The outer surface faces ([`Model::surface_faces`]) from the
//! start, plus both facets of every CIE once it has failed (all three points at D = 1,
//! [`CieSlot::failed`]), added at the step it fails. Every face is stored oriented
//! outward from its own tet (checked against the tet's fourth node). The contact nodes
//! are the corners of the contact faces. Before a CIE fails, its compression penalty
//! keeps its faces apart (PHYSICS.md section 4); after, this module does.
//!
//! **Exclusion rule.** The copies of one mesh node (same `node_origin`) fall into
//! *bond clusters*: copies joined by the node pair of an intact CIE, directly or through
//! other copies, are one cluster; a node shared by several tets is its own cluster.
//! A node `v` is never tested against a face with a corner in `v`'s cluster. That
//! excludes the faces of `v`'s own tet (which contain `v`), the faces of its twins
//! across intact CIEs, and the faces around the same mesh node in a body with shared
//! nodes. All of them touch `v` and stay bonded to it, so their gap is 0 up to the
//! CIE's elastic opening and the projection sits on a corner: a penalty there would
//! fight the solid and the CIEs instead of modelling contact. Twins whose CIEs have all
//! failed are in different clusters: the two faces of a crack press on each other
//! from the moment it opens. The one exception to the rule: the two facets of a failed
//! CIE may always touch each other, also while other CIEs around the same mesh nodes
//! still bond its twins into one cluster (a CIE failing in shear under compression
//! among intact neighbours): they are crack faces, and their contact takes over the
//! CIE's compression. A node can also touch any other face, including faces of
//! its own fragment (a crack that closes) a few elements away; a face that does not
//! touch `v` is about an element size away from it in a valid mesh, beyond the depth
//! limit. Clusters are recomputed when CIEs fail.
//!
//! **Narrow phase.** For node p and face (a, b, c) with unit outward normal n: the gap
//! g = (p - a) . n; the node penetrates when -depth < g < 0, depth = [`DEPTH_FRACTION`]
//! of the face's tet height, and p projects onto the face or into a narrow band around
//! it (smallest barycentric coordinate s of the projection > -[`EDGE_BAND`]). In the
//! band the penalty is tapered smoothly to zero ([`edge_taper`]), with the matching
//! tangential force, so the contact energy is continuous (a potential) when a node
//! leaves a face across a free edge, and nodes lying on the edge lines of the other
//! surface (matching crack faces) no longer switch on and off at finite penetration.
//! The two surfaces must face each other: the
//! node's own normal (area-weighted sum of its contact faces' normals) and n point in
//! opposite directions (negative dot product); this drops the faces of the node's own
//! body at convex edges and corners. Of the valid faces the one with the largest taper
//! wins (a face the node projects into, taper 1, over a band), then the one with the
//! smallest penetration |g| (the surface the node crossed last; ties: lowest face
//! index). Across an edge shared by two faces of one surface the node hands over from
//! the face it leaves (taper still ~1 at its edge) to the one it enters, at equal gap
//! for coplanar faces.
//! The reaction acts at the exact closest point of the triangle, shared by its corners
//! with the closest point's barycentric weights: the node gets F, corner i gets
//! -w_i F, so linear momentum is conserved exactly.
//!
//! **Energy-continuous starts, switches and the CIE hand-over.** A contact starts, or
//! moves to another face, only when that keeps its penalty energy continuous (the
//! `admissible` rule in [`FragmentContact::update`]); crack faces press with half the
//! CIE law's compression stiffness, and a removed CIE's compression energy is handed
//! over to their contact ([`FragmentContact::handed_over`], see [`FragmentContact::new`]).
//! The contact area is the node's tributary area projected on the face it touches.
//! The outer surface presses on itself with the default penalty E / h; a node at the
//! mouth of a crack presses on an outer face with E / h over the area of its outer
//! faces and with the crack penalty over that of its crack faces ([`mixed_penalty`]).
//!
//! **Slip and history.** The slip increment is the node's motion minus the closest
//! point's motion over the step (x - x_prev), projected on the face's tangent plane.
//! History (the law's state, e.g. the stick force) is kept per node, so it survives
//! every rebuild of the candidate list. It is carried over when the node moves to a
//! face adjacent to its previous one (sharing a mesh node: sliding across an edge), and
//! reset when it jumps to a non-adjacent face or leaves contact (as for tool contact,
//! the penalty energy of the last step in contact is dropped: it was mostly given back
//! by that step's force; counting it as dissipated double-counted it).
//!
//! **Broad phase.** [`super::broad_phase`]: a hashed uniform grid with a Verlet margin.
//! Candidate pairs are those within reach = depth + margin (+ the edge tolerance) at
//! the last build; they stay complete until some contact node has moved more than half
//! the margin since that build (a node and a face corner can then close by at most one
//! margin), or new faces appear.
//!
//! **Determinism.** Each node's contact is evaluated by one task that writes only that
//! node's slot; the forces are then scattered in ascending node order, on one thread.

use super::broad_phase::{candidates, Aabb};
use super::cohesive::CieSlot;
use super::verlet::{coordinate_scale, listed_in, Drift};
use crate::laws::{ContactKinematics, ContactLaw};
use crate::model::{Csr, Model};
use rayon::prelude::*;

/// Depth limit of a face as a fraction of its tet's smallest height [-]. Real contacts
/// penetrate by about strain x h (the default penalty is E / h per unit area), three
/// orders below this; nodes of the same body that are not excluded stay farther away.
pub const DEPTH_FRACTION: f64 = 0.5;

/// Width of the edge taper of a face in barycentric units [-]: a node whose projection
/// falls outside a face by up to this much (smallest barycentric coordinate between
/// -EDGE_BAND and 0) still touches it, with the penalty scaled down smoothly to 0 (see
/// [`edge_taper`]). This makes the penalty energy continuous where a node leaves a face
/// across a free edge (no other face takes over) instead of dropping at finite
/// penetration.
pub const EDGE_BAND: f64 = 0.02;

/// Edge taper phi(s) and d phi / d s for the smallest barycentric coordinate s of a
/// node's projection on a face [-]: 1 for s >= 0, a C1 smooth step down to 0 at
/// s = -[`EDGE_BAND`], 0 beyond. The normal penalty energy of the contact is
/// phi(s) U(g), U the law's energy at gap g; its gradient along the face,
/// -U phi'(s) grad s, is applied so that the contact force derives from that energy.
pub fn edge_taper(s: f64) -> (f64, f64) {
    if s >= 0.0 {
        return (1.0, 0.0);
    }
    let t = 1.0 + s / EDGE_BAND;
    if t <= 0.0 {
        return (0.0, 0.0);
    }
    (t * t * (3.0 - 2.0 * t), 6.0 * t * (1.0 - t) / EDGE_BAND)
}

/// A candidate face of one node: (taper, penetration, face, unit normal, gap,
/// d taper / d p).
type Candidate = (f64, f64, u32, [f64; 3], f64, [f64; 3]);

/// Default Verlet margin as a fraction of the smallest tet height [-].
pub const DEFAULT_MARGIN_FRACTION: f64 = 0.25;

/// Marker of "no face".
pub const NO_FACE: u32 = u32::MAX;

/// Running data of one node's contact.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct FaceContactSlot {
    /// Face the node touches, or [`NO_FACE`].
    pub face: u32,
    /// Barycentric weights of the contact point on that face.
    pub weights: [f64; 3],
    /// Force on the node \[N\] (the face's corners take -w_i times it).
    pub force: [f64; 3],
    /// Normal force magnitude \[N\].
    pub normal_force: f64,
    /// Friction dissipated so far \[J\].
    pub dissipated: f64,
    /// Penalty energy stored now \[J\].
    pub stored: f64,
    /// Contact area of this contact [m^2]: the node's tributary area projected on the
    /// face, fixed when the contact starts (see [`FragmentContact::update`]); 0 when not
    /// in contact.
    pub area: f64,
    /// The part of `area` from the node's outer surface faces [m^2] (the rest is from
    /// its crack faces): pressing on an outer face, the node's outer area takes the
    /// default penalty E / h and its crack area the crack penalty
    /// ([`mixed_penalty`]).
    pub outer_area: f64,
}

impl Default for FaceContactSlot {
    fn default() -> Self {
        FaceContactSlot {
            face: NO_FACE,
            weights: [0.0; 3],
            force: [0.0; 3],
            normal_force: 0.0,
            dissipated: 0.0,
            stored: 0.0,
            area: 0.0,
            outer_area: 0.0,
        }
    }
}

/// Facts about the broad phase, for benchmarks and logs.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SearchStats {
    /// Candidate-list builds so far.
    pub builds: u64,
    /// Node-by-node checks of the moves since the last build so far (the drift bound
    /// skips the others).
    pub move_checks: u64,
    /// Candidate (node, face) pairs in the current list.
    pub pairs: usize,
    /// Nodes in contact at the last evaluation.
    pub active: usize,
}

/// Fragment contact: the contact surface, the broad phase and per-node histories. All of
/// it goes into checkpoints (the candidate list too: a restart must not rebuild it at a
/// different step than the uninterrupted run would).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct FragmentContact {
    /// Contact faces (node ids), outward from their own tet.
    pub faces: Vec<[u32; 3]>,
    /// Mesh nodes (`node_origin`) of each face's corners.
    face_origin: Vec<[u32; 3]>,
    /// Bond cluster of each node (see the module docs): the smallest node id in it.
    pub cluster: Vec<u32>,
    /// Penetration depth limit of each face \[m\].
    pub face_depth: Vec<f64>,
    /// Reference area of each face [m^2].
    pub face_area: Vec<f64>,
    /// The failed CIE each face is a facet of, or [`NO_CIE`] (outer faces).
    face_cie: Vec<u32>,
    /// Faces that come from the outer surface (the first ones).
    pub n_surface_faces: usize,
    /// CIEs whose facets have joined the contact surface.
    cie_added: Vec<bool>,
    /// How many of `cie_added` are set (recounted after every scan; 0 after a restart,
    /// which forces one scan).
    #[serde(skip)]
    n_added: usize,
    /// Contact nodes, ascending.
    pub nodes: Vec<u32>,
    /// Is node i a contact node?
    is_node: Vec<bool>,
    /// Default penalty per unit area E / h of each node [Pa/m].
    pub penalty: Vec<f64>,
    /// Penalty per unit area between two crack faces [Pa/m]: half the compression
    /// stiffness of the CIE law (see [`FragmentContact::new`]); None without CIEs.
    pub crack_penalty: Option<f64>,
    /// Is node i a corner of an outer surface face?
    outer_node: Vec<bool>,
    /// Recoverable energy the CIEs held when they were removed \[J\]: compression energy
    /// handed over to the contact of their faces (the ledger takes it out of E_D).
    pub handed_over: f64,
    /// Compression opening \[m\] of the CIE points removed at this step, per node (0 for
    /// others): the depth at which their hand-over contact may start.
    handover_depth: Vec<f64>,
    /// Nodes with a non-zero `handover_depth`.
    handover_nodes: Vec<u32>,
    /// Verlet margin \[m\].
    pub margin: f64,
    /// Node positions at the last build \[m\].
    x_build: Vec<[f64; 3]>,
    /// How far any node has moved since the last build, at most: the solver adds each
    /// step's bound ([`FragmentContact::moved_by`]); unknown after
    /// [`FragmentContact::forget_drift`], which makes the next update check every node.
    /// While it is within half the margin no node can be, and the check is skipped.
    drift: Drift,
    /// Candidate faces per node.
    cand: Csr,
    /// Contact faces around each node (for the node normal).
    node_faces: Csr,
    /// The candidate list must be rebuilt.
    dirty: bool,
    /// Per-node contact, indexed by node id.
    pub slots: Vec<FaceContactSlot>,
    /// Law history, `max(n_state, 1)` per node.
    state: Vec<f64>,
    /// Net contact force on each node (own contact plus reactions) \[N\]; zero but at
    /// the nodes of `FragmentContact::touched`.
    pub force: Vec<[f64; 3]>,
    /// Nodes in contact at the last update, ascending (scratch).
    #[serde(skip)]
    active: Vec<u32>,
    /// Nodes whose `force` the last update wrote (the contact nodes and the corners of
    /// their faces; may repeat). Empty: every force is zero.
    touched: Vec<u32>,
    /// Broad-phase counters.
    pub stats: SearchStats,
    /// Scratch: each face's plane at the current step (unit normal, offset, twice the
    /// area), recomputed by every update.
    #[serde(skip)]
    planes: Vec<[f64; 5]>,
    /// The nodes an update must visit, ascending: those with a candidate face or a
    /// contact (any other contact node has nothing to find and nothing to release).
    /// Derived from `cand` and `slots` after every build (and after a restart, where
    /// `visit_ready` is false), so it needs no place in checkpoints.
    #[serde(skip)]
    visit: Vec<u32>,
    /// The faces whose planes the visited nodes read (their candidates and their own
    /// faces), ascending.
    #[serde(skip)]
    plane_faces: Vec<u32>,
    /// `visit` and `plane_faces` match the current candidate list.
    #[serde(skip)]
    visit_ready: bool,
}

/// Entries per parallel task when an update walks a sorted subset of the nodes or faces.
const SUBSET_CHUNK: usize = 512;

#[inline]
fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Barycentric coordinates of the projection of `p` onto the plane of triangle `t` with
/// unit normal `n`, given its gap `gap` = (p - t0) . n and `len` = twice its area.
#[inline]
fn projected_barycentrics(
    p: &[f64; 3],
    t: &[[f64; 3]; 3],
    n: &[f64; 3],
    gap: f64,
    len: f64,
) -> [f64; 3] {
    let q = [p[0] - gap * n[0], p[1] - gap * n[1], p[2] - gap * n[2]];
    let l0 = dot(&cross(&sub(&t[1], &q), &sub(&t[2], &q)), n) / len;
    let l1 = dot(&cross(&sub(&t[2], &q), &sub(&t[0], &q)), n) / len;
    [l0, l1, 1.0 - l0 - l1]
}

/// Barycentric weights of the exact closest point of triangle (a, b, c) to p
/// (Ericson, Real-Time Collision Detection, 5.1.5): non-negative, summing to 1.
pub fn closest_point_weights(p: &[f64; 3], a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]) -> [f64; 3] {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(&ab, &ap);
    let d2 = dot(&ac, &ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = sub(p, b);
    let d3 = dot(&ab, &bp);
    let d4 = dot(&ac, &bp);
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cp = sub(p, c);
    let d5 = dot(&ab, &cp);
    let d6 = dot(&ac, &cp);
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    [1.0 - v - w, v, w]
}

/// The tet holding all three nodes of `tri`, with its fourth node.
fn face_tet(m: &Model, tri: &[u32; 3]) -> Option<(usize, u32)> {
    for &e in m.node_tets.of(tri[0] as usize) {
        let t = (e / 4) as usize;
        let tet = m.tets[t];
        if tet.contains(&tri[1]) && tet.contains(&tri[2]) {
            let opp = tet.iter().copied().find(|v| !tri.contains(v))?;
            return Some((t, opp));
        }
    }
    None
}

/// Number of separate bodies: connected components of nodes linked by tets and by
/// the node pairs of CIEs.
pub fn count_bodies(m: &Model) -> usize {
    let n = m.n_nodes();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut i: u32) -> u32 {
        while p[i as usize] != i {
            p[i as usize] = p[p[i as usize] as usize];
            i = p[i as usize];
        }
        i
    }
    let union = |p: &mut Vec<u32>, a: u32, b: u32| {
        let (ra, rb) = (find(p, a), find(p, b));
        if ra != rb {
            p[ra.max(rb) as usize] = ra.min(rb);
        }
    };
    for t in &m.tets {
        for k in 1..4 {
            union(&mut parent, t[0], t[k]);
        }
    }
    for c in &m.cie_nodes {
        for k in 0..3 {
            union(&mut parent, c[k], c[k + 3]);
        }
    }
    let used: Vec<bool> = {
        let mut u = vec![false; n];
        for t in &m.tets {
            for &v in t {
                u[v as usize] = true;
            }
        }
        u
    };
    (0..n as u32)
        .filter(|&i| used[i as usize] && find(&mut parent, i) == i)
        .count()
}

/// Bond cluster of every node: the smallest node id among the copies of its mesh node
/// joined to it through node pairs of CIEs that have not failed (`failed[c]`).
pub fn bond_clusters(m: &Model, failed: &[bool]) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..m.n_nodes() as u32).collect();
    fn find(p: &mut [u32], mut i: u32) -> u32 {
        while p[i as usize] != i {
            p[i as usize] = p[p[i as usize] as usize];
            i = p[i as usize];
        }
        i
    }
    for (c, nd) in m.cie_nodes.iter().enumerate() {
        if failed.get(c).copied().unwrap_or(false) {
            continue;
        }
        for k in 0..3 {
            let (ra, rb) = (find(&mut parent, nd[k]), find(&mut parent, nd[k + 3]));
            if ra != rb {
                parent[ra.max(rb) as usize] = ra.min(rb);
            }
        }
    }
    (0..m.n_nodes() as u32)
        .map(|i| find(&mut parent, i))
        .collect()
}

/// Is fragment contact on for this model? `setting` is `[contact] fragments`; omitted,
/// it is on when the mesh holds more than one body or has CIEs (whose failure makes
/// fragments and crack faces).
pub fn enabled(setting: Option<bool>, m: &Model) -> bool {
    setting.unwrap_or_else(|| !m.cie_nodes.is_empty() || count_bodies(m) > 1)
}

/// Default penalty per unit area of each node: max over its tets of E / h [Pa/m].
fn node_penalty(m: &Model, youngs_modulus: f64) -> Vec<f64> {
    (0..m.n_nodes())
        .map(|v| {
            m.node_tets
                .of(v)
                .iter()
                .map(|&e| youngs_modulus / m.tet_height[(e / 4) as usize])
                .fold(0.0, f64::max)
        })
        .collect()
}

fn reference_area(m: &Model, tri: &[u32; 3]) -> f64 {
    let p = tri.map(|v| m.x0[v as usize]);
    let n = cross(&sub(&p[1], &p[0]), &sub(&p[2], &p[0]));
    0.5 * dot(&n, &n).sqrt()
}

/// The two facets of CIE `c`, each as its own tet's face: (a0 a1 a2), (b0 b1 b2).
fn cie_facets(m: &Model, c: usize) -> [[u32; 3]; 2] {
    let n = m.cie_nodes[c];
    [[n[0], n[1], n[2]], [n[3], n[4], n[5]]]
}

/// Penalty per unit area [Pa/m] of a node with contact area `area`, `outer_area` of it
/// from outer surface faces, pressing on an outer face: the area-weighted mean of the
/// default penalty `outer` (E / h) over its outer part and the crack penalty `crack`
/// over the rest, so that a law linear in the penalty gives the stiffness
/// `outer` x outer area + `crack` x crack area. A node at the mouth of a crack thus
/// presses with its crack faces as the nodes inside the crack do, not with E / h
/// over them (before session 16 it did: up to 106 times the crack penalty on the reference mesh, and
/// the stiffest spring of the stable-step bound).
pub fn mixed_penalty(outer: f64, crack: f64, area: f64, outer_area: f64) -> f64 {
    if outer_area >= area {
        // No crack face (or no area): the default penalty, bit for bit.
        outer
    } else if outer_area <= 0.0 {
        crack
    } else {
        (outer * outer_area + crack * (area - outer_area)) / area
    }
}

/// Does `law`'s stiffness depend affinely on the default penalty (k(p) = a + b p, as for
/// every built-in law)? Checked at three penalties: then the stiffness of a node pressing
/// with the [`mixed_penalty`] is at most the sum of its outer and crack parts, which
/// [`potential_springs`] bounds separately.
fn stiffness_is_affine(law: &dyn ContactLaw) -> bool {
    let (p0, p1) = (1e10, 1e16);
    let (a, b, c) = (
        law.stiffness(p0),
        law.stiffness(p1),
        law.stiffness(0.5 * (p0 + p1)),
    );
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs());
    close(c.0, 0.5 * (a.0 + b.0)) && close(c.1, 0.5 * (a.1 + b.1))
}

/// `face_cie` of an outer face.
pub const NO_CIE: u32 = u32::MAX;

/// Is node `v` on the other facet of the failed CIE `cie` that face `tri` is a facet of?
/// The two facets of a failed CIE are crack faces that press on each other, also while
/// other CIEs around the same mesh nodes still bond its twins into one cluster (so the
/// exclusion rule exempts them): without that, a CIE failing under compression among
/// intact neighbours left its faces free to overlap, and its compression energy, booked
/// as handed over to their contact, was lost from the balance.
fn facing_twin(m: &Model, tri: [u32; 3], cie: u32, v: usize) -> bool {
    if cie == NO_CIE {
        return false;
    }
    let nd = m.cie_nodes[cie as usize];
    let (own, other) = if nd[..3].contains(&tri[0]) {
        (&nd[..3], &nd[3..])
    } else {
        (&nd[3..], &nd[..3])
    };
    debug_assert!(tri.iter().all(|u| own.contains(u)));
    other.contains(&(v as u32))
}

/// Is node i a corner of an outer surface face?
fn outer_nodes(m: &Model) -> Vec<bool> {
    let mut outer = vec![false; m.n_nodes()];
    for f in &m.surface_faces {
        for &v in f {
            outer[v as usize] = true;
        }
    }
    outer
}

/// Springs to ground bounding the fragment-contact stiffness in the stable step
/// [(node, stiffness N/m)]. Every node that can ever touch (outer surface and CIE
/// nodes) has its own node-to-face spring k_v = max(k_n, k_t) A_v (A_v its tributary
/// area once every CIE around it has failed), and other nodes press on the faces around
/// it with weights up to 1. By Gershgorin its row of M^-1 K is at most
/// (2 k_v + 2 k_max) / m_v: k_v (1 + sum w_i) = 2 k_v for its own spring and, for a node
/// of stiffness up to k_max pressing on one of its corners, 2 k_max. The bound holds
/// for non-matching meshes (a large node pressing on a small corner node), which a
/// purely local bound does not; it is conservative when element sizes vary a lot.
/// The penalties follow [`FragmentContact::update`]: E / h only between the outer
/// surface and the outer faces of its own nodes, the crack penalty k_n / 2
/// (`cie_compression` = k_n) everywhere else ([`mixed_penalty`]). So a node inside the
/// body (on crack faces only) has k_v and k_max from the crack penalty, and an
/// outer-surface node carries E / h on its outer area only: on the reference sphere
/// that lengthens the critical step with fragment contact from 1.54e-9 to 1.93e-9 s
/// (1.98e-9 s without fragment contact).
pub fn potential_springs(
    m: &Model,
    law: &dyn ContactLaw,
    youngs_modulus: f64,
    cie_compression: Option<f64>,
) -> Vec<(u32, f64)> {
    let n = m.n_nodes();
    // Tributary areas from the outer faces and from the CIE facets.
    let (mut outer_area, mut crack_area) = (vec![0.0; n], vec![0.0; n]);
    for f in &m.surface_faces {
        let a = reference_area(m, f);
        for &v in f {
            outer_area[v as usize] += a / 3.0;
        }
    }
    for c in 0..m.cie_nodes.len() {
        for f in cie_facets(m, c) {
            for &v in &f {
                crack_area[v as usize] += m.cie_area[c] / 3.0;
            }
        }
    }
    let pen = node_penalty(m, youngs_modulus);
    let outer = outer_nodes(m);
    let affine = stiffness_is_affine(law);
    let stiff = |p: f64, a: f64| {
        let (kn, kt) = law.stiffness(p);
        kn.max(kt) * a
    };
    // Own spring with the stiffest penalty the node can see, and the crack-penalty spring.
    let own: Vec<(u32, f64, f64)> = (0..n)
        .filter(|&v| outer_area[v] + crack_area[v] > 0.0)
        .map(|v| {
            let area = outer_area[v] + crack_area[v];
            let k_crack = cie_compression.map_or(0.0, |k| stiff(0.5 * k, area));
            // On an outer face: E / h over the outer area, the crack penalty over the
            // crack area (`mixed_penalty`); a law not affine in the penalty is bounded
            // with E / h over all of it.
            let k_outer = match cie_compression {
                _ if !outer[v] => 0.0,
                Some(k) if affine => stiff(pen[v], outer_area[v]) + stiff(0.5 * k, crack_area[v]),
                _ => stiff(pen[v], area),
            };
            (v as u32, k_outer.max(k_crack), k_crack)
        })
        .collect();
    let k_max = own.iter().map(|e| e.1).fold(0.0, f64::max);
    let k_max_crack = own.iter().map(|e| e.2).fold(0.0, f64::max);
    own.into_iter()
        .map(|(v, kv, _)| {
            let pressing = if outer[v as usize] {
                k_max
            } else {
                k_max_crack
            };
            (v, 2.0 * kv + 2.0 * pressing)
        })
        .collect()
}

/// Normals at a candidate build, with bounds on how far they can turn before the next
/// build, to drop candidate pairs that cannot pass the facing test of
/// [`FragmentContact::update`] until then (mostly the faces of a node's own convex
/// surface around it, a node's largest share of candidates in the intact state).
///
/// Until the next build every contact node stays within `delta` (half the Verlet
/// margin) of its position at the build. Face (a, b, c) has the normal vector
/// N = (b - a) x (c - a); corner moves of at most `delta` change it by at most
/// |dN| <= 2 delta (|b - a| + |c - a|) + 4 delta^2 (each edge vector changes by at
/// most 2 delta), so its direction turns by at most beta_f, sin beta_f = |dN| / |N|.
/// A node's normal is the sum S of its faces' N, which changes by at most the sum of
/// their |dN|: it turns by at most beta_v, sin beta_v = sum |dN| / |S|. A pair whose
/// unit normals make an angle below 90 deg - beta_v - beta_f at the build keeps a
/// positive dot product until the next build: the facing test rejects it at every
/// step, so dropping it changes nothing (the results are bit-identical).
struct TurnBounds {
    /// Per face: unit normal, sin beta_f, cos beta_f.
    face: Vec<([f64; 3], f64, f64)>,
    /// Per node: unit normal, sin beta_v, cos beta_v (sin = 1: no bound, keep all).
    node: Vec<([f64; 3], f64, f64)>,
}

impl TurnBounds {
    fn at(x: &[[f64; 3]], faces: &[[u32; 3]], node_faces: &Csr, delta: f64) -> TurnBounds {
        // (N, |dN| bound) per face.
        let raw: Vec<([f64; 3], f64)> = faces
            .par_iter()
            .map(|t| {
                let (a, b, c) = (x[t[0] as usize], x[t[1] as usize], x[t[2] as usize]);
                let (e1, e2) = (sub(&b, &a), sub(&c, &a));
                let dn = 2.0 * delta * (dot(&e1, &e1).sqrt() + dot(&e2, &e2).sqrt())
                    + 4.0 * delta * delta;
                (cross(&e1, &e2), dn)
            })
            .collect();
        let unit = |v: [f64; 3], bound: f64| {
            let len = dot(&v, &v).sqrt();
            let s = if len > 0.0 {
                (bound / len).min(1.0)
            } else {
                1.0
            };
            let n = if len > 0.0 {
                v.map(|k| k / len)
            } else {
                [0.0; 3]
            };
            (n, s, (1.0 - s * s).max(0.0).sqrt())
        };
        let face = raw.par_iter().map(|&(n, dn)| unit(n, dn)).collect();
        let node = (0..node_faces.ptr.len().saturating_sub(1))
            .into_par_iter()
            .map(|v| {
                let (mut s, mut bound) = ([0.0; 3], 0.0);
                for &f in node_faces.of(v) {
                    let (n, dn) = raw[f as usize];
                    s = [s[0] + n[0], s[1] + n[1], s[2] + n[2]];
                    bound += dn;
                }
                unit(s, bound)
            })
            .collect();
        TurnBounds { face, node }
    }

    /// Can node `v` and face `f` not face each other (negative dot product of their
    /// normals) before the next build?
    fn never_facing(&self, v: usize, f: usize) -> bool {
        let (nv, sv, cv) = self.node[v];
        let (nf, sf, cf) = self.face[f];
        if sv >= 1.0 || sf >= 1.0 {
            return false;
        }
        // cos(angle) > cos(90 deg - beta_v - beta_f) = sin(beta_v + beta_f), with
        // beta_v + beta_f < 90 deg (both cosines of the sum positive).
        let (sin_sum, cos_sum) = (sv * cf + cv * sf, cv * cf - sv * sf);
        cos_sum > 0.0 && dot(&nv, &nf) > sin_sum
    }
}

impl FragmentContact {
    /// Set up on the outer surface of `m`. `margin` is the Verlet margin \[m\] (omitted:
    /// [`DEFAULT_MARGIN_FRACTION`] of the smallest tet height); `youngs_modulus` \[Pa\]
    /// gives the default penalty E / h. `cie_compression` is the CIE law's normal
    /// stiffness in compression k_n [Pa/m] (None without CIEs): two crack faces press
    /// on each other with the default penalty k_n / 2 per unit area, so that the node
    /// pair of a removed CIE (node a on face b and node b on face a, two springs in
    /// parallel) carries the same force as the CIE's compression penalty did: the
    /// hand-over at removal is continuous in force and in energy.
    pub fn new(
        m: &Model,
        law: &dyn ContactLaw,
        youngs_modulus: f64,
        margin: Option<f64>,
        cie_compression: Option<f64>,
    ) -> FragmentContact {
        let n = m.n_nodes();
        let hmin = m.tet_height.iter().cloned().fold(f64::INFINITY, f64::min);
        let ns = law.n_state().max(1);
        let mut fc = FragmentContact {
            cie_added: vec![false; m.cie_nodes.len()],
            is_node: vec![false; n],
            penalty: node_penalty(m, youngs_modulus),
            crack_penalty: cie_compression.map(|k| 0.5 * k),
            outer_node: outer_nodes(m),
            handover_depth: vec![0.0; n],
            margin: margin.unwrap_or(DEFAULT_MARGIN_FRACTION * hmin),
            x_build: m.x.clone(),
            drift: Drift::unknown(),
            cand: Csr {
                ptr: vec![0; n + 1],
                idx: Vec::new(),
            },
            dirty: true,
            slots: vec![FaceContactSlot::default(); n],
            state: vec![0.0; n * ns],
            force: vec![[0.0; 3]; n],
            ..Default::default()
        };
        for f in &m.surface_faces {
            fc.add_face(m, *f, NO_CIE);
        }
        fc.n_surface_faces = fc.faces.len();
        fc.collect_nodes();
        fc
    }

    /// Add one face, oriented outward from its own tet: an outer face (`cie` =
    /// [`NO_CIE`]) or a facet of the failed CIE `cie`.
    fn add_face(&mut self, m: &Model, tri: [u32; 3], cie: u32) {
        let Some((t, opp)) = face_tet(m, &tri) else {
            return;
        };
        let p = tri.map(|v| m.x0[v as usize]);
        let nrm = cross(&sub(&p[1], &p[0]), &sub(&p[2], &p[0]));
        let tri = if dot(&sub(&m.x0[opp as usize], &p[0]), &nrm) > 0.0 {
            [tri[0], tri[2], tri[1]]
        } else {
            tri
        };
        let a = reference_area(m, &tri);
        self.face_area.push(a);
        for &v in &tri {
            self.is_node[v as usize] = true;
        }
        self.face_origin
            .push(tri.map(|v| m.node_origin[v as usize]));
        self.face_depth.push(DEPTH_FRACTION * m.tet_height[t]);
        self.face_cie.push(cie);
        self.faces.push(tri);
        self.dirty = true;
    }

    /// Add the facets of CIEs that failed since the last call; true when any did.
    pub fn add_failed_cies(&mut self, m: &Model, cie_slots: &[CieSlot]) -> bool {
        if !cie_slots
            .par_iter()
            .zip(self.cie_added.par_iter())
            .any(|(s, &added)| !added && s.failed())
        {
            return false;
        }
        for (c, slot) in cie_slots.iter().enumerate() {
            if !self.cie_added[c] && slot.failed() {
                self.cie_added[c] = true;
                // Its compression energy now (the step it reached D = 1): the contact
                // of its faces takes it over (with the matching penalty), also where
                // other CIEs around the same mesh nodes still bond its twins (the
                // exclusion rule lets a failed CIE's facets touch each other).
                self.handed_over += slot.recoverable.iter().sum::<f64>();
                let nd = m.cie_nodes[c];
                for k in 0..3 {
                    let closing = (-slot.delta[k][0]).max(0.0);
                    for v in [nd[k], nd[k + 3]] {
                        let h = &mut self.handover_depth[v as usize];
                        if closing > *h {
                            if *h == 0.0 {
                                self.handover_nodes.push(v);
                            }
                            *h = closing;
                        }
                    }
                }
                for f in cie_facets(m, c) {
                    self.add_face(m, f, c as u32);
                }
            }
        }
        self.collect_nodes();
        true
    }

    fn collect_nodes(&mut self) {
        self.nodes = (0..self.is_node.len() as u32)
            .filter(|&v| self.is_node[v as usize])
            .collect();
    }

    /// Rebuild the candidate pairs at positions `x` \[m\].
    pub fn rebuild(&mut self, m: &Model, x: &[[f64; 3]]) {
        let margin = self.margin;
        let boxes: Vec<Aabb> = self
            .faces
            .par_iter()
            .zip(self.face_depth.par_iter())
            .map(|(f, &d)| {
                let p = f.map(|v| x[v as usize]);
                let edge = (0..3)
                    .map(|k| {
                        let e = sub(&p[(k + 1) % 3], &p[k]);
                        dot(&e, &e).sqrt()
                    })
                    .fold(0.0, f64::max);
                Aabb::of_triangle(&p, 1.01 * d + margin + 2.0 * EDGE_BAND * edge)
            })
            .collect();
        self.cluster = bond_clusters(m, &self.cie_added);
        let pairs: Vec<(u32, u32)> = self
            .faces
            .iter()
            .enumerate()
            .flat_map(|(f, t)| t.iter().map(move |&v| (v, f as u32)))
            .collect();
        self.node_faces = Csr::from_pairs(m.n_nodes(), &pairs);
        let cl = &self.cluster;
        let fcl: Vec<[u32; 3]> = self
            .faces
            .iter()
            .map(|f| f.map(|v| cl[v as usize]))
            .collect();
        let turn = TurnBounds::at(x, &self.faces, &self.node_faces, 0.5 * margin);
        let (faces, face_cie) = (&self.faces, &self.face_cie);
        self.cand = candidates(x, &self.is_node, &boxes, |v, f| {
            (!fcl[f].contains(&cl[v]) || facing_twin(m, faces[f], face_cie[f], v))
                && !turn.never_facing(v, f)
        });
        self.x_build.copy_from_slice(x);
        self.drift.built(coordinate_scale(x) + margin);
        self.dirty = false;
        self.visit_ready = false;
        self.stats.builds += 1;
        self.stats.pairs = self.cand.idx.len();
    }

    /// The nodes with a candidate face or a contact, and the faces whose planes they
    /// read (see [`FragmentContact::visit`]).
    fn prepare_visit(&mut self) {
        let (cand, slots, node_faces) = (&self.cand, &self.slots, &self.node_faces);
        self.visit.clear();
        self.visit.extend(
            self.nodes
                .iter()
                .copied()
                .filter(|&v| !cand.of(v as usize).is_empty() || slots[v as usize].face != NO_FACE),
        );
        let mut used = vec![false; self.faces.len()];
        for &v in &self.visit {
            for &f in cand.of(v as usize).iter().chain(node_faces.of(v as usize)) {
                used[f as usize] = true;
            }
        }
        self.plane_faces.clear();
        self.plane_faces
            .extend((0..used.len() as u32).filter(|&f| used[f as usize]));
        self.visit_ready = true;
    }

    /// The nodes moved by at most `step` \[m\] each over the last step (the step's
    /// largest |v| dt; [`Drift::add`]).
    pub fn moved_by(&mut self, step: f64) {
        self.drift.add(step);
    }

    /// The positions may have changed in a way the solver did not bound (a caller's own
    /// loop, a restart): the next update checks every node.
    pub fn forget_drift(&mut self) {
        self.drift.forget();
    }

    /// Has any contact node moved more than half the margin since the last build? Decided
    /// node by node as always (so the builds fall on the same steps), but only when the
    /// drift bound leaves it open; a check that finds none tightens the bound to the
    /// largest move it saw.
    fn moved_too_far(&mut self, x: &[[f64; 3]]) -> bool {
        let lim2 = 0.25 * self.margin * self.margin;
        // Within half the margin no node can pass the test.
        if self.drift.within(0.5 * self.margin) {
            return false;
        }
        self.stats.move_checks += 1;
        let x_build = &self.x_build;
        // (largest d^2, any NaN): a NaN move passes no test, as it never did, and leaves
        // the bound unknown.
        let (largest, nan) = self
            .nodes
            .par_iter()
            .with_min_len(1024)
            .map(|&v| {
                let d = sub(&x[v as usize], &x_build[v as usize]);
                let d2 = dot(&d, &d);
                if d2.is_nan() {
                    (0.0, true)
                } else {
                    (d2, false)
                }
            })
            .reduce(|| (0.0, false), |a, b| (a.0.max(b.0), a.1 || b.1));
        if largest > lim2 {
            return true;
        }
        if nan {
            self.drift.forget();
        } else {
            self.drift.tighten(largest.sqrt());
        }
        false
    }

    /// Contact forces at positions `x` \[m\], given the positions `x_prev` \[m\] one step
    /// before, after the CIEs of this step were evaluated (`cie_slots`). Fills
    /// [`FragmentContact::force`] for every contact node. `failed` is the number of
    /// CIEs failed by now when known (from [`super::cohesive::cie_forces`]): when it
    /// equals the number whose faces were added already, the scan of the slots for new
    /// failures is skipped (failure is irreversible, so equal counts mean no new ones);
    /// `None` always scans.
    pub fn update(
        &mut self,
        law: &dyn ContactLaw,
        m: &Model,
        x: &[[f64; 3]],
        x_prev: &[[f64; 3]],
        cie_slots: &[CieSlot],
        failed: Option<usize>,
    ) {
        if failed != Some(self.n_added) {
            self.add_failed_cies(m, cie_slots);
            self.n_added = self.cie_added.iter().filter(|&&a| a).count();
        }
        if self.dirty || self.moved_too_far(x) {
            self.rebuild(m, x);
        }
        let n_state = law.n_state();
        let ns = n_state.max(1);
        if !self.visit_ready {
            self.prepare_visit();
        }
        if self.visit.is_empty() && self.touched.is_empty() && self.handover_nodes.is_empty() {
            // Nothing to find, release or clear (an intact convex grain between builds).
            self.active.clear();
            self.stats.active = 0;
            return;
        }
        // The plane at x of each face a visited node reads: unit normal, offset n . a,
        // and twice its area (the others are stale and never read).
        self.planes.resize(self.faces.len(), [0.0; 5]);
        let (faces, plane_faces) = (&self.faces, &self.plane_faces);
        self.planes
            .par_chunks_mut(SUBSET_CHUNK)
            .enumerate()
            .for_each(|(ci, pls)| {
                let base = ci * SUBSET_CHUNK;
                for &f in listed_in(plane_faces, base, pls.len()) {
                    let t = faces[f as usize];
                    let (a, b, c) = (x[t[0] as usize], x[t[1] as usize], x[t[2] as usize]);
                    let nr = cross(&sub(&b, &a), &sub(&c, &a));
                    let len = dot(&nr, &nr).sqrt();
                    pls[f as usize - base] = if len > 0.0 {
                        let n = nr.map(|k| k / len);
                        [n[0], n[1], n[2], dot(&n, &a), len]
                    } else {
                        [0.0; 5]
                    };
                }
            });
        let planes = &self.planes;
        let (faces, fo, depth) = (&self.faces, &self.face_origin, &self.face_depth);
        let (cand, is_node, penalty) = (&self.cand, &self.is_node, &self.penalty);
        let (crack_penalty, outer_node) = (self.crack_penalty, &self.outer_node);
        let (n_surface, face_area) = (self.n_surface_faces, &self.face_area);
        let node_faces = &self.node_faces;
        let handover = &self.handover_depth;
        // Penalty per unit area of node v on face f [Pa/m], given the node's contact
        // area and its outer part: E / h between the outer surface and the outer faces
        // of a node of it; on a crack face, from a node's crack faces and for a node
        // inside the body, the CIE's compression penalty continues (see `new`).
        let contact_penalty = |v: usize, f: u32, area: f64, outer_area: f64| match crack_penalty {
            Some(k) if (f as usize) < n_surface && outer_node[v] => {
                mixed_penalty(penalty[v], k, area, outer_area)
            }
            Some(k) => k,
            None => penalty[v],
        };
        // May node v switch its contact to face `tri` (at gap `gap` < 0 now)? Only if the
        // switch keeps the contact energy continuous: the penalty energy it would have
        // had with that face one step before, phi U(g) at x_prev, may not exceed the
        // energy of its contact then (`e_cur`; 0 when it had none) by more than 25 %
        // (`kn_area` the normal stiffness [N/m] of its contact). A new contact thus starts
        // only when the node was in front of the face (it crossed it during this step)
        // or outside the face's edge band (it came in from the side, where the taper
        // starts the force at 0); a node sliding across an edge between coplanar faces
        // hands over at equal energy, while at a convex ridge it keeps its face instead
        // of jumping to the other face's plane (deep behind it, though outside the
        // body). The one exception is the hand-over at a CIE's removal: its nodes start
        // in contact at the CIE's compression opening (up to twice `hd`, the opening
        // measured in the CIE frame, for the node-to-face gap), which carries the
        // CIE's compression energy over. Without this rule a node that reaches the back
        // of a face through the inside of the body is pushed out at finite depth,
        // creating energy.
        let admissible = |v: usize, tri: &[u32; 3], gap: f64, hd: f64, e_cur: f64, kn_area: f64| {
            if hd > 0.0 && -gap <= 2.0 * hd {
                return true;
            }
            let t = tri.map(|i| x_prev[i as usize]);
            let nr = cross(&sub(&t[1], &t[0]), &sub(&t[2], &t[0]));
            let len2 = dot(&nr, &nr);
            if len2 <= 0.0 {
                return false;
            }
            let len = len2.sqrt();
            let n = nr.map(|k| k / len);
            let p = x_prev[v];
            let g = dot(&sub(&p, &t[0]), &n);
            if g >= 0.0 {
                return true;
            }
            let l = projected_barycentrics(&p, &t, &n, g, len);
            let (phi, _) = edge_taper(l[0].min(l[1]).min(l[2]));
            if e_cur <= 0.0 {
                // Coming in from the side: only shallow. In the band the taper adds a
                // stiffness of about U phi'' |grad s|^2 ~ 3 k A g^2 |grad s|^2 /
                // EDGE_BAND^2, which stays below the penalty's own k A (the one the
                // stable step bounds) only for |g| <= EDGE_BAND / (sqrt(3) |grad s|);
                // |grad s| <= longest edge / (2 area).
                let e_max = (0..3)
                    .map(|k| {
                        let e = sub(&t[(k + 1) % 3], &t[k]);
                        dot(&e, &e)
                    })
                    .fold(0.0, f64::max)
                    .sqrt();
                phi <= 0.0 && -gap * 3f64.sqrt() * e_max <= EDGE_BAND * len
            } else {
                0.5 * kn_area * phi * g * g <= 1.25 * e_cur
            }
        };
        // Area-weighted outward normal of node v's own contact faces (not normalised).
        let node_normal = |v: usize| {
            let mut s = [0.0; 3];
            for &f in node_faces.of(v) {
                let [n0, n1, n2, _, len] = planes[f as usize];
                s[0] += len * n0;
                s[1] += len * n1;
                s[2] += len * n2;
            }
            s
        };
        // One visited node: its best admissible face, and its contact force.
        let visit_node = |v: usize, s: &mut FaceContactSlot, st: &mut [f64]| {
            debug_assert!(is_node[v]);
            let hist = &mut st[..n_state];
            let p = x[v];
            let mut best: Option<Candidate> = None;
            let mut nv: Option<[f64; 3]> = None;
            for &f in cand.of(v) {
                // Most candidates fail the gap test: one dot product on the face's
                // plane of this step.
                let [n0, n1, n2, d, len] = planes[f as usize];
                if len <= 0.0 {
                    continue;
                }
                let n = [n0, n1, n2];
                let gap = dot(&p, &n) - d;
                if !(gap < 0.0 && gap > -depth[f as usize]) {
                    continue;
                }
                // The surfaces must face each other (this drops the faces of the
                // node's own convex surface around it, which it lies behind).
                let nvv = *nv.get_or_insert_with(|| node_normal(v));
                if dot(&nvv, &n) >= 0.0 {
                    continue;
                }
                let tri = faces[f as usize];
                let t3 = [x[tri[0] as usize], x[tri[1] as usize], x[tri[2] as usize]];
                let l = projected_barycentrics(&p, &t3, &n, gap, len);
                let k_min = (0..3).fold(0, |m, k| if l[k] < l[m] { k } else { m });
                let (phi, dphi) = edge_taper(l[k_min]);
                if phi <= 0.0 {
                    continue;
                }
                if best.is_some_and(|bb| phi < bb.0 || (phi == bb.0 && -gap >= bb.1)) {
                    continue;
                }
                // Energy continuity of a new contact or a switch: see `admissible`.
                if s.face != f && {
                    let (e_cur, kn_area) = if s.face == NO_FACE {
                        (0.0, 0.0)
                    } else {
                        (
                            s.stored,
                            law.stiffness(contact_penalty(v, s.face, s.area, s.outer_area))
                                .0
                                * s.area,
                        )
                    };
                    !admissible(v, &tri, gap, handover[v], e_cur, kn_area)
                } {
                    continue;
                }
                // d lambda_k / d p (in the face plane): n x (v2 - v1) / (2 area).
                let e = sub(&t3[(k_min + 2) % 3], &t3[(k_min + 1) % 3]);
                let g = cross(&n, &e).map(|c| c * dphi / len);
                best = Some((phi, -gap, f, n, gap, g));
            }
            let release = |s: &mut FaceContactSlot, hist: &mut [f64]| {
                s.stored = 0.0;
                s.area = 0.0;
                s.outer_area = 0.0;
                s.force = [0.0; 3];
                s.normal_force = 0.0;
                s.face = NO_FACE;
                law.release(hist);
            };
            let Some((phi, _, f, n, gap, dphi_dp)) = best else {
                if s.face != NO_FACE {
                    release(s, hist);
                }
                return;
            };
            if s.face != NO_FACE && s.face != f {
                let (o_old, o_new) = (fo[s.face as usize], fo[f as usize]);
                if !o_old.iter().any(|o| o_new.contains(o)) {
                    release(s, hist);
                }
            }
            if s.face == NO_FACE || handover[v] > 0.0 {
                // A new contact, or one whose node has just gained crack faces from a
                // removed CIE (its compression passes to this contact, as it would to
                // a new one): its area is node v's tributary area projected on
                // the face it touches, sum over v's faces of A_f / 3 max(0, -n_f . n)
                // (a node at an edge presses with the faces that face the other
                // surface only), fixed for the contact's life so the penalty
                // stays a potential; its outer part likewise.
                let (mut a, mut a_outer) = (0.0, 0.0);
                for &g in node_faces.of(v) {
                    let [n0, n1, n2, _, _] = planes[g as usize];
                    let c = -dot(&[n0, n1, n2], &n);
                    let share = face_area[g as usize] / 3.0 * c.max(0.0);
                    a += share;
                    if (g as usize) < n_surface {
                        a_outer += share;
                    }
                }
                s.area = a;
                s.outer_area = a_outer;
            }
            let pen = contact_penalty(v, f, s.area, s.outer_area);
            let tri = faces[f as usize];
            let t = tri.map(|i| x[i as usize]);
            let w = closest_point_weights(&p, &t[0], &t[1], &t[2]);
            let mut rel = sub(&p, &x_prev[v]);
            for k in 0..3 {
                let (xi, pi) = (x[tri[k] as usize], x_prev[tri[k] as usize]);
                for d in 0..3 {
                    rel[d] -= w[k] * (xi[d] - pi[d]);
                }
            }
            let rn = dot(&rel, &n);
            let kin = ContactKinematics {
                gap,
                normal: n,
                slip: [rel[0] - rn * n[0], rel[1] - rn * n[1], rel[2] - rn * n[2]],
                area: phi * s.area,
                default_penalty: pen,
            };
            let mut r = law.evaluate(&kin, hist);
            // Taper force -U_n grad(phi), U_n the untapered normal penalty energy
            // (1/2 F_n |g| / phi: exact for a linear penalty).
            if phi < 1.0 {
                let u_n = 0.5 * r.normal_force * (-gap) / phi;
                for (fd, gd) in r.force.iter_mut().zip(dphi_dp) {
                    *fd -= u_n * gd;
                }
            }
            s.face = f;
            s.weights = w;
            s.force = r.force;
            s.normal_force = r.normal_force;
            s.dissipated += r.dissipated;
            s.stored = r.stored;
        };
        let visit = &self.visit;
        self.slots
            .par_chunks_mut(SUBSET_CHUNK)
            .zip(self.state.par_chunks_mut(SUBSET_CHUNK * ns))
            .enumerate()
            .for_each(|(ci, (sl, stc))| {
                let base = ci * SUBSET_CHUNK;
                for &v in listed_in(visit, base, sl.len()) {
                    let i = v as usize - base;
                    visit_node(v as usize, &mut sl[i], &mut stc[i * ns..(i + 1) * ns]);
                }
            });
        // Scatter in ascending node order (one thread: fixed summation order), over the
        // nodes in contact only, found in parallel (the collect keeps their order); only
        // the entries the last scatter wrote are cleared first.
        let slots = &self.slots;
        self.active.clear();
        self.active.par_extend(
            self.visit
                .par_iter()
                .with_min_len(1024)
                .filter(|&&v| slots[v as usize].face != NO_FACE)
                .copied(),
        );
        for &v in &self.touched {
            self.force[v as usize] = [0.0; 3];
        }
        self.touched.clear();
        for &v in &self.active {
            let s = &self.slots[v as usize];
            let fv = s.force;
            let tri = self.faces[s.face as usize];
            let nf = &mut self.force;
            for d in 0..3 {
                nf[v as usize][d] += fv[d];
            }
            for k in 0..3 {
                for d in 0..3 {
                    nf[tri[k] as usize][d] -= s.weights[k] * fv[d];
                }
            }
            self.touched.push(v);
            self.touched.extend_from_slice(&tri);
        }
        self.stats.active = self.active.len();
        // The hand-over window is this step only.
        for v in self.handover_nodes.drain(..) {
            self.handover_depth[v as usize] = 0.0;
        }
    }

    /// Can fragment contact act from the next step on: has a CIE failed (its faces joined
    /// the contact surface), or does any node have a candidate face or a contact? While
    /// it cannot, no fragment-contact spring exists, and the stable step need not count
    /// them (`Simulation::dt_before_contact`). Valid after [`FragmentContact::update`].
    pub fn can_act(&self) -> bool {
        self.n_added > 0
            || !self.visit.is_empty()
            || !self.touched.is_empty()
            || !self.handover_nodes.is_empty()
    }

    /// Is any contact force non-zero (did the last update write any)?
    pub fn has_forces(&self) -> bool {
        !self.touched.is_empty()
    }

    /// (friction dissipated so far, penalty energy stored now) \[J\], summed in node order.
    pub fn energies(&self) -> (f64, f64) {
        let mut f = 0.0;
        let mut e = 0.0;
        for s in &self.slots {
            f += s.dissipated;
            e += s.stored;
        }
        (f, e)
    }

    /// Total normal force of the contacts now \[N\].
    pub fn total_normal_force(&self) -> f64 {
        self.nodes
            .iter()
            .map(|&v| self.slots[v as usize].normal_force)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The turn bounds drop only pairs the facing test rejects at every step until the
    /// next build: on a fan of faces around a node of a curved cap (radius 10 element
    /// sizes, like the own surface of a grain) and further cap faces, every dropped pair
    /// keeps a positive dot product of node and face normals under 4,000 random moves
    /// of every corner by up to `delta` (the Verlet half-margin, 1/8 of the element
    /// size; each corner at exactly `delta` half of the time, where the extremes lie).
    /// No tolerance: the bound is a strict inequality. Faces of an opposite-facing
    /// surface are never dropped, and the rule does drop most same-side cap faces
    /// (else it would be useless).
    #[test]
    fn turn_bounds_drop_only_pairs_that_never_face() {
        let (r, h) = (10.0, 1.0);
        let cap = |u: f64, w: f64| {
            let z = (r * r - u * u - w * w).sqrt();
            [u, w, z]
        };
        // Node 0 at the pole, a ring of 6 around it, then further cap points.
        let mut x = vec![cap(0.0, 0.0)];
        for k in 0..6 {
            let a = k as f64 * std::f64::consts::PI / 3.0;
            x.push(cap(h * a.cos(), h * a.sin()));
        }
        let mut faces: Vec<[u32; 3]> = (0..6).map(|k| [0, 1 + k, 1 + (k + 1) % 6]).collect();
        for k in 0..6u32 {
            let a = (k as f64 + 0.5) * std::f64::consts::PI / 3.0;
            x.push(cap(2.0 * h * a.cos(), 2.0 * h * a.sin()));
            faces.push([1 + k, 7 + k, 1 + (k + 1) % 6]);
        }
        // An opposite surface above the cap (normals down), one face.
        let b = x.len() as u32;
        x.extend([[0.0, 0.0, r + 0.3], [0.0, h, r + 0.3], [h, 0.0, r + 0.3]]);
        faces.push([b, b + 1, b + 2]);
        let normal_of = |x: &[[f64; 3]], t: &[u32; 3]| {
            let (a, b, c) = (x[t[0] as usize], x[t[1] as usize], x[t[2] as usize]);
            cross(&sub(&b, &a), &sub(&c, &a))
        };
        for t in &faces[..12] {
            assert!(normal_of(&x, t)[2] > 0.0, "cap faces point outward");
        }
        assert!(
            normal_of(&x, &faces[12])[2] < 0.0,
            "the opposite face points down"
        );
        let pairs: Vec<(u32, u32)> = faces
            .iter()
            .enumerate()
            .flat_map(|(f, t)| t.iter().map(move |&v| (v, f as u32)))
            .collect();
        let node_faces = Csr::from_pairs(x.len(), &pairs);
        let delta = h / 8.0;
        let tb = TurnBounds::at(&x, &faces, &node_faces, delta);
        let dropped: Vec<usize> = (0..faces.len())
            .filter(|&f| tb.never_facing(0, f))
            .collect();
        assert!(!dropped.contains(&12), "the facing surface is kept");
        assert!(
            dropped.len() >= 10,
            "most own-cap faces dropped: {dropped:?}"
        );
        let mut seed: u64 = 11;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..4000 {
            let y: Vec<[f64; 3]> = x
                .iter()
                .map(|p| {
                    let d = [rnd() - 0.5, rnd() - 0.5, rnd() - 0.5];
                    let l = dot(&d, &d).sqrt().max(1e-300);
                    let len = if trial % 2 == 0 { delta } else { delta * rnd() };
                    [0, 1, 2].map(|k| p[k] + d[k] / l * len)
                })
                .collect();
            let mut s = [0.0; 3];
            for &f in node_faces.of(0) {
                let n = normal_of(&y, &faces[f as usize]);
                s = [s[0] + n[0], s[1] + n[1], s[2] + n[2]];
            }
            for &f in &dropped {
                let n = normal_of(&y, &faces[f]);
                assert!(
                    dot(&s, &n) > 0.0,
                    "trial {trial}: dropped face {f} faces node 0"
                );
            }
        }
    }

    /// The edge taper is C1: 1 with zero slope on the face, 0 with zero slope at the
    /// band's outer edge, monotone in between, and its reported slope matches a
    /// central difference (error O(step^2) ~ 1e-12 relative for step 1e-6 EDGE_BAND).
    #[test]
    fn edge_taper_is_smooth_and_consistent() {
        assert_eq!(edge_taper(0.0), (1.0, 0.0));
        assert_eq!(edge_taper(0.3), (1.0, 0.0));
        assert_eq!(edge_taper(-EDGE_BAND), (0.0, 0.0));
        assert_eq!(edge_taper(-2.0 * EDGE_BAND), (0.0, 0.0));
        let (p_in, d_in) = edge_taper(-1e-12);
        assert!((1.0 - p_in) < 1e-9 && d_in.abs() < 1e-6 / EDGE_BAND);
        let (p_out, d_out) = edge_taper(-EDGE_BAND + 1e-12);
        assert!(p_out < 1e-9 && d_out.abs() < 1e-6 / EDGE_BAND);
        let h = 1e-6 * EDGE_BAND;
        let mut last = 0.0;
        for i in 1..100 {
            let s = -EDGE_BAND + EDGE_BAND * i as f64 / 100.0;
            let (p, d) = edge_taper(s);
            assert!(p > last, "not increasing at {s}");
            last = p;
            let fd = (edge_taper(s + h).0 - edge_taper(s - h).0) / (2.0 * h);
            assert!(
                (fd - d).abs() < 1e-6 * (1.0 / EDGE_BAND),
                "{fd} vs {d} at {s}"
            );
        }
    }

    /// The closest point from the weights is never farther than any point of a dense
    /// barycentric sampling of the triangle, and no sample is closer by more than the
    /// sampling resolution allows (h^2 with h the sample spacing times the edge).
    #[test]
    fn closest_point_beats_sampling() {
        let tri = [[0.1, -0.2, 0.05], [1.3, 0.1, -0.2], [0.2, 0.9, 0.4]];
        let mut seed: u64 = 99;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
        };
        let k = 200;
        for _ in 0..200 {
            let p = [rnd(), rnd(), rnd()];
            let w = closest_point_weights(&p, &tri[0], &tri[1], &tri[2]);
            assert!(w.iter().all(|&c| c >= -1e-15) && (w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            let at = |w: [f64; 3]| {
                [0, 1, 2].map(|d| w[0] * tri[0][d] + w[1] * tri[1][d] + w[2] * tri[2][d])
            };
            let c = at(w);
            let dc = sub(&p, &c);
            let d_best = dot(&dc, &dc).sqrt();
            let mut d_min = f64::INFINITY;
            for i in 0..=k {
                for j in 0..=(k - i) {
                    let (u, v) = (i as f64 / k as f64, j as f64 / k as f64);
                    let q = at([1.0 - u - v, u, v]);
                    let d = sub(&p, &q);
                    d_min = d_min.min(dot(&d, &d).sqrt());
                }
            }
            // Never beaten by a sample; a sample lies within 1.5 edge / k of the exact
            // point, so d_min <= d_best + that (triangle inequality).
            assert!(d_best <= d_min + 1e-12, "{d_best} > {d_min}");
            assert!(
                d_min <= d_best + 1.5 * 1.5 / k as f64,
                "{d_min} vs {d_best}"
            );
        }
    }
}

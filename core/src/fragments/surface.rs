//! The closed surface of each fragment, for STL export and inspection.
//!
//! A tet face belongs to its fragment's surface unless it is bonded: joined to another
//! tet either by a CIE that has not failed, or by shared nodes (the same three model
//! nodes on two tets of a continuum region). Failed-CIE facets therefore appear on both
//! sides of a crack, outward from their own tet, as do the grain's outer faces. The
//! result of a fragment is a closed, consistently oriented triangle surface whose
//! enclosed volume is the fragment's current volume (divergence theorem), which the tests
//! use as the independent check.

use super::FragmentTracker;
use crate::mesh::topology::LOCAL_FACES;
use crate::mesh::SurfaceMesh;
use crate::model::Model;
use crate::solver::cohesive::CieSlot;
use std::collections::HashMap;

/// Local face of tet `t` whose three nodes are `nodes` (the vertex not among them).
fn local_face(tet: &[u32; 4], nodes: &[u32]) -> Option<usize> {
    (0..4).find(|&k| !nodes.contains(&tet[k]))
}

/// `bonded[4 t + k]`: face k of tet t is joined to a neighbour (intact CIE or shared
/// nodes).
pub fn bonded_faces(model: &Model, slots: &[CieSlot]) -> Vec<bool> {
    let nt = model.tets.len();
    let mut bonded = vec![false; 4 * nt];
    for (c, (nodes, tets)) in model.cie_nodes.iter().zip(&model.cie_tets).enumerate() {
        if slots.get(c).is_some_and(|s| s.failed()) {
            continue;
        }
        for (side, &t) in tets.iter().enumerate() {
            let t = t as usize;
            let own = &nodes[3 * side..3 * side + 3];
            if let Some(k) = local_face(&model.tets[t], own) {
                bonded[4 * t + k] = true;
            }
        }
    }
    // Shared-node faces (continuum regions): the same sorted triple on two tets.
    let mut seen: HashMap<[u32; 3], usize> = HashMap::new();
    for (t, tet) in model.tets.iter().enumerate() {
        for (k, f) in LOCAL_FACES.iter().enumerate() {
            let mut key = [tet[f[0]], tet[f[1]], tet[f[2]]];
            key.sort_unstable();
            if let Some(&other) = seen.get(&key) {
                bonded[other] = true;
                bonded[4 * t + k] = true;
            } else {
                seen.insert(key, 4 * t + k);
            }
        }
    }
    bonded
}

/// The surface of every fragment at positions `x` \[m\], in ascending fragment id: the
/// fragment id and its triangles (vertices compacted, outward orientation).
pub fn fragment_surfaces(
    tracker: &FragmentTracker,
    model: &Model,
    slots: &[CieSlot],
    x: &[[f64; 3]],
) -> Vec<(u32, SurfaceMesh)> {
    let bonded = bonded_faces(model, slots);
    let labels = tracker.labels();
    let mut by_id: std::collections::BTreeMap<u32, (SurfaceMesh, HashMap<u32, usize>)> =
        Default::default();
    for (t, tet) in model.tets.iter().enumerate() {
        let entry = by_id.entry(labels[t]).or_default();
        for (k, f) in LOCAL_FACES.iter().enumerate() {
            if bonded[4 * t + k] {
                continue;
            }
            let (mesh, index) = &mut *entry;
            let tri = [f[0], f[1], f[2]].map(|j| {
                let v = tet[j];
                *index.entry(v).or_insert_with(|| {
                    mesh.points.push(x[v as usize]);
                    mesh.points.len() - 1
                })
            });
            mesh.triangles.push(tri);
        }
    }
    by_id.into_iter().map(|(id, (m, _))| (id, m)).collect()
}

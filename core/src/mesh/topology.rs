//! Facets of a tet mesh and FDEM node splitting.
//!
//! * [`Facets::of`] finds interior facets (shared by two tets) and boundary facets;
//! * [`boundary_surface`] is the outer surface as a triangle mesh of its own;
//! * [`split_nodes`] gives every group of tets that stays connected around a node through
//!   un-cracked facets its own copy of that node: with every interior facet cracked each
//!   tet owns its 4 nodes (the FDEM body), with none the mesh keeps shared nodes (a
//!   continuum body), and anything in between models CIEs only inside a region.

use super::{SurfaceMesh, TetMesh};
use std::collections::HashMap;

/// Local vertex ids of the face opposite vertex `i`, ordered so the face normal
/// `(p1-p0)×(p2-p0)` points out of a positively oriented tet.
pub const LOCAL_FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// The outer surface of a tet mesh (its boundary facets, outward), with its own compact
/// vertex numbering. Errors as [`Facets::of`].
pub fn boundary_surface(mesh: &TetMesh) -> crate::error::Result<SurfaceMesh> {
    let facets = Facets::of(mesh).map_err(crate::error::Error::Model)?;
    let mut map = vec![usize::MAX; mesh.points.len()];
    let mut s = SurfaceMesh::default();
    for &(t, f) in &facets.boundary {
        let tri = LOCAL_FACES[f].map(|l| mesh.tets[t][l]);
        let tri = tri.map(|v| {
            if map[v] == usize::MAX {
                map[v] = s.points.len();
                s.points.push(mesh.points[v]);
            }
            map[v]
        });
        s.triangles.push(tri);
    }
    Ok(s)
}

/// A facet shared by two tets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InteriorFacet {
    /// First tet (the CIE normal points out of it).
    pub tet_a: usize,
    /// Local face index in `tet_a` (the vertex it is opposite to).
    pub face_a: usize,
    /// Second tet.
    pub tet_b: usize,
    /// Local face index in `tet_b`.
    pub face_b: usize,
}

/// The facets of a mesh.
#[derive(Debug, Clone, Default)]
pub struct Facets {
    /// Facets shared by two tets, ordered by (tet_a, face_a).
    pub interior: Vec<InteriorFacet>,
    /// Facets on the boundary: (tet, local face), outward orientation via [`LOCAL_FACES`].
    pub boundary: Vec<(usize, usize)>,
}

impl Facets {
    /// Classify every tet face. Errors if a facet is shared by more than two tets
    /// (a non-manifold mesh), naming the tets.
    pub fn of(mesh: &TetMesh) -> Result<Facets, String> {
        let mut seen: HashMap<[usize; 3], (usize, usize)> =
            HashMap::with_capacity(mesh.tets.len() * 2);
        let mut out = Facets::default();
        for (t, tet) in mesh.tets.iter().enumerate() {
            for (f, lf) in LOCAL_FACES.iter().enumerate() {
                let mut key = [tet[lf[0]], tet[lf[1]], tet[lf[2]]];
                key.sort_unstable();
                match seen.remove(&key) {
                    Some((ta, fa)) => out.interior.push(InteriorFacet {
                        tet_a: ta,
                        face_a: fa,
                        tet_b: t,
                        face_b: f,
                    }),
                    None => {
                        seen.insert(key, (t, f));
                    }
                }
            }
        }
        // Any key seen a third time would have been re-inserted; detect by counting.
        let mut count: HashMap<[usize; 3], usize> = HashMap::new();
        for tet in &mesh.tets {
            for lf in LOCAL_FACES {
                let mut key = [tet[lf[0]], tet[lf[1]], tet[lf[2]]];
                key.sort_unstable();
                *count.entry(key).or_insert(0) += 1;
            }
        }
        if let Some((k, c)) = count.iter().find(|(_, &c)| c > 2) {
            return Err(format!(
                "facet with nodes {k:?} is shared by {c} tets (non-manifold mesh)"
            ));
        }
        out.boundary = seen.into_values().collect();
        out.boundary.sort_unstable();
        out.interior
            .sort_unstable_by_key(|f| (f.tet_a, f.face_a, f.tet_b, f.face_b));
        Ok(out)
    }
}

/// Nodes after FDEM splitting.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitNodes {
    /// For each new node, the original mesh node it copies.
    pub origin: Vec<usize>,
    /// Tets in new node ids (same order and orientation as the mesh).
    pub tets: Vec<[usize; 4]>,
}

impl SplitNodes {
    /// The copy of original node `orig` used by tet `t`.
    pub fn copy_in_tet(&self, mesh: &TetMesh, t: usize, orig: usize) -> usize {
        let k = mesh.tets[t]
            .iter()
            .position(|&v| v == orig)
            .expect("node belongs to tet");
        self.tets[t][k]
    }
}

fn find(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

/// Split nodes so that tets joined only through cracked facets own separate copies.
///
/// `cracked[i]` tells whether `facets.interior[i]` carries a CIE. Around each node, the
/// incident tets are grouped by union-find over the un-cracked facets that contain the
/// node; each group gets one copy. Copies are numbered in order of first use by tet id,
/// so the numbering is deterministic.
pub fn split_nodes(mesh: &TetMesh, facets: &Facets, cracked: &[bool]) -> SplitNodes {
    assert_eq!(cracked.len(), facets.interior.len());
    // Union-find over (tet, local vertex) slots: slot = 4 t + k.
    let nslots = mesh.tets.len() * 4;
    let mut parent: Vec<usize> = (0..nslots).collect();
    for (fi, f) in facets.interior.iter().enumerate() {
        if cracked[fi] {
            continue;
        }
        let ta = &mesh.tets[f.tet_a];
        let tb = &mesh.tets[f.tet_b];
        for &la in &LOCAL_FACES[f.face_a] {
            let node = ta[la];
            let lb = tb
                .iter()
                .position(|&v| v == node)
                .expect("shared facet node");
            let a = find(&mut parent, 4 * f.tet_a + la);
            let b = find(&mut parent, 4 * f.tet_b + lb);
            if a != b {
                let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                parent[hi] = lo;
            }
        }
    }
    let mut new_id = vec![usize::MAX; nslots];
    let mut origin = Vec::new();
    let mut tets = vec![[0usize; 4]; mesh.tets.len()];
    for (t, (tet, out)) in mesh.tets.iter().zip(tets.iter_mut()).enumerate() {
        for (k, (&v, slot)) in tet.iter().zip(out.iter_mut()).enumerate() {
            let r = find(&mut parent, 4 * t + k);
            if new_id[r] == usize::MAX {
                new_id[r] = origin.len();
                origin.push(v);
            }
            *slot = new_id[r];
        }
    }
    SplitNodes { origin, tets }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_tets() -> TetMesh {
        TetMesh {
            points: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
                [0.0, 0.0, -1.0],
            ],
            tets: vec![[0, 1, 2, 3], [0, 2, 1, 4]],
            ..Default::default()
        }
    }

    #[test]
    fn local_faces_point_outward() {
        let m = two_tets();
        for t in 0..2 {
            assert!(m.volume_of(t) > 0.0);
            let tet = m.tets[t];
            let c: Vec<f64> = (0..3)
                .map(|k| tet.iter().map(|&v| m.points[v][k]).sum::<f64>() / 4.0)
                .collect();
            for lf in LOCAL_FACES {
                let p: Vec<_> = lf.iter().map(|&l| m.points[tet[l]]).collect();
                let n = super::super::cross(
                    &super::super::sub(&p[1], &p[0]),
                    &super::super::sub(&p[2], &p[0]),
                );
                let to_c = super::super::sub(&[c[0], c[1], c[2]], &p[0]);
                assert!(super::super::dot(&n, &to_c) < 0.0);
            }
        }
    }

    #[test]
    fn facets_and_splitting() {
        let m = two_tets();
        let f = Facets::of(&m).unwrap();
        assert_eq!(f.interior.len(), 1);
        assert_eq!(f.boundary.len(), 6);
        let shared = split_nodes(&m, &f, &[false]);
        assert_eq!(shared.origin.len(), 5);
        let split = split_nodes(&m, &f, &[true]);
        assert_eq!(split.origin.len(), 8);
        assert_eq!(split.tets[1], [4, 5, 6, 7]);
    }
}

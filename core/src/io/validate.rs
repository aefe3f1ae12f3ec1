//! Checks applied to every mesh after parsing: indices, coordinates, orientation,
//! degenerate elements, unreferenced nodes; and the surface report (open and non-manifold
//! edges).

use super::cursor::list_ids;
use crate::error::{Error, Result};
use crate::mesh::{cross, norm, sub, SurfaceMesh, TetMesh};
use std::collections::HashMap;
use std::path::Path;

/// Tets whose |volume| is at most this fraction of the mean |volume| are degenerate.
/// 1e-10 flags flat or collapsed tets (repeated nodes give exactly 0) while leaving any
/// usable sliver (a 1e-10 relative volume would need a time step ~1e-3 of the mean).
pub const DEGENERATE_REL_VOLUME: f64 = 1e-10;

/// A parsed mesh before validation, with the element ids as written in the file.
pub(crate) struct RawMesh {
    pub mesh: TetMesh,
    /// File id of each tet (for messages); same length as `mesh.tets`.
    pub tet_ids: Vec<i64>,
    pub warnings: Vec<String>,
}

impl RawMesh {
    pub fn new() -> Self {
        RawMesh {
            mesh: TetMesh::default(),
            tet_ids: Vec::new(),
            warnings: Vec::new(),
        }
    }
}

fn file_ids(raw: &RawMesh, ids: &[usize]) -> String {
    let f: Vec<usize> = ids
        .iter()
        .map(|&i| raw.tet_ids.get(i).map_or(i, |&v| v.max(0) as usize))
        .collect();
    list_ids(&f)
}

/// Validate and scale a parsed mesh; returns the mesh and the warnings.
///
/// `scale` multiplies every coordinate (e.g. 1e-3 for a mesh written in mm).
pub(crate) fn finish(path: &Path, mut raw: RawMesh, scale: f64) -> Result<(TetMesh, Vec<String>)> {
    let bad = |m: String| Error::mesh(path, None, m);
    if !(scale.is_finite() && scale > 0.0) {
        return Err(bad(format!(
            "scale = {}, expected a finite number > 0",
            crate::error::Num(scale)
        )));
    }
    let m = &mut raw.mesh;
    if m.tets.is_empty() {
        return Err(bad(
            "no tetrahedra in the file; expected a volume mesh of 4-node tets".into(),
        ));
    }
    if !m.tet_tags.is_empty() && m.tet_tags.len() != m.tets.len() {
        return Err(bad(format!(
            "{} tet tags for {} tets",
            m.tet_tags.len(),
            m.tets.len()
        )));
    }
    if !m.triangle_tags.is_empty() && m.triangle_tags.len() != m.triangles.len() {
        return Err(bad(format!(
            "{} triangle tags for {} triangles",
            m.triangle_tags.len(),
            m.triangles.len()
        )));
    }
    m.check_indices().map_err(bad)?;
    let n = m.points.len();
    for (name, set) in &m.node_sets {
        if let Some(&v) = set.iter().find(|&&v| v >= n) {
            return Err(bad(format!(
                "node set `{name}` refers to node {v}, but there are {n} nodes"
            )));
        }
    }
    let nt = m.tets.len();
    for (name, set) in &m.element_sets {
        if let Some(&v) = set.iter().find(|&&v| v >= nt) {
            return Err(bad(format!(
                "element set `{name}` refers to tet {v}, but there are {nt} tets"
            )));
        }
    }
    m.scale(scale);
    let (inverted, degenerate) = m.bad_tets(DEGENERATE_REL_VOLUME);
    if !degenerate.is_empty() {
        let raw = &raw;
        return Err(bad(format!(
            "{} degenerate tet(s) (zero or non-finite volume), element ids {}",
            degenerate.len(),
            file_ids(raw, &degenerate)
        )));
    }
    if !inverted.is_empty() {
        let msg = format!(
            "{} inverted tet(s) re-oriented (two nodes swapped), element ids {}",
            inverted.len(),
            file_ids(&raw, &inverted)
        );
        raw.mesh.reorient();
        raw.warnings.push(msg);
    }
    let dropped = raw.mesh.drop_unreferenced_nodes();
    if dropped > 0 {
        raw.warnings
            .push(format!("{dropped} node(s) used by no tet were dropped"));
    }
    for w in &raw.warnings {
        log::warn!("{}: {w}", path.display());
    }
    Ok((raw.mesh, raw.warnings))
}

/// Check a parsed surface: indices in range, finite coordinates, at least one triangle;
/// then scale it.
pub(crate) fn finish_surface(path: &Path, mut s: SurfaceMesh, scale: f64) -> Result<SurfaceMesh> {
    let bad = |m: String| Error::mesh(path, None, m);
    if !(scale.is_finite() && scale > 0.0) {
        return Err(bad(format!(
            "scale = {}, expected a finite number > 0",
            crate::error::Num(scale)
        )));
    }
    if s.triangles.is_empty() {
        return Err(bad(
            "no triangles in the file; expected a triangulated surface".into(),
        ));
    }
    let n = s.points.len();
    if let Some(i) = s
        .points
        .iter()
        .position(|p| p.iter().any(|c| !c.is_finite()))
    {
        return Err(bad(format!(
            "vertex {i} has a non-finite coordinate {:?}",
            s.points[i]
        )));
    }
    for (i, t) in s.triangles.iter().enumerate() {
        if let Some(&v) = t.iter().find(|&&v| v >= n) {
            return Err(bad(format!(
                "triangle {i} refers to vertex {v}, but there are {n} vertices"
            )));
        }
    }
    for p in &mut s.points {
        for c in p.iter_mut() {
            *c *= scale;
        }
    }
    Ok(s)
}

/// Edge statistics of a triangulated surface.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SurfaceCheck {
    /// Edges used by exactly one triangle (holes), as sorted vertex pairs.
    pub open_edges: Vec<[usize; 2]>,
    /// Edges used by three or more triangles.
    pub nonmanifold_edges: Vec<[usize; 2]>,
    /// Manifold edges whose two triangles traverse them in the same direction
    /// (inconsistent orientation).
    pub misoriented_edges: Vec<[usize; 2]>,
    /// Triangles with repeated vertices or zero area.
    pub degenerate_triangles: Vec<usize>,
}

impl SurfaceCheck {
    /// True for a closed, consistently oriented 2-manifold without degenerate triangles.
    pub fn is_watertight(&self) -> bool {
        self.open_edges.is_empty()
            && self.nonmanifold_edges.is_empty()
            && self.misoriented_edges.is_empty()
            && self.degenerate_triangles.is_empty()
    }
}

/// Count open, non-manifold and misoriented edges and degenerate triangles of `s`.
/// Indices must be in range (as after [`super::read_surface`]).
pub fn surface_report(s: &SurfaceMesh) -> SurfaceCheck {
    // edge (lo, hi) -> (uses, sum of directions: +1 for lo->hi, -1 for hi->lo)
    let mut edges: HashMap<[usize; 2], (u32, i32)> = HashMap::with_capacity(s.triangles.len() * 2);
    let mut out = SurfaceCheck::default();
    for (i, t) in s.triangles.iter().enumerate() {
        let area2 = match (s.points.get(t[0]), s.points.get(t[1]), s.points.get(t[2])) {
            (Some(a), Some(b), Some(c)) => norm(&cross(&sub(b, a), &sub(c, a))),
            _ => 0.0,
        };
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || area2 <= 0.0 {
            out.degenerate_triangles.push(i);
        }
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a == b {
                continue;
            }
            let (key, dir) = if a < b { ([a, b], 1) } else { ([b, a], -1) };
            let e = edges.entry(key).or_insert((0, 0));
            e.0 += 1;
            e.1 += dir;
        }
    }
    for (key, (uses, dirs)) in edges {
        match uses {
            1 => out.open_edges.push(key),
            2 if dirs != 0 => out.misoriented_edges.push(key),
            2 => {}
            _ => out.nonmanifold_edges.push(key),
        }
    }
    out.open_edges.sort_unstable();
    out.nonmanifold_edges.sort_unstable();
    out.misoriented_edges.sort_unstable();
    out
}

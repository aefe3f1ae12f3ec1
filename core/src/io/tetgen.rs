//! TetGen `.node` / `.ele` reader (0- or 1-based, as given by the first node id). The first
//! region attribute of `.ele`, when present, becomes the tet tag.

use super::cursor::Cursor;
use super::validate::RawMesh;
use crate::error::Result;
use std::path::Path;

/// Parse a `.node` and its `.ele` (the paths only name the files in messages).
pub(crate) fn parse(node_path: &Path, node: &[u8], ele_path: &Path, ele: &[u8]) -> Result<RawMesh> {
    let mut raw = RawMesh::new();
    let mut c = Cursor::new(node_path, node).with_comment(b'#');
    let n = c.count("number of points")?;
    let dim = c.count("dimension")?;
    if dim != 3 {
        return Err(c.err(format!("dimension = {dim}, expected 3")));
    }
    let attrs = c.count("number of point attributes")?;
    let markers = c.count("number of boundary markers (0 or 1)")?;
    if markers > 1 {
        return Err(c.err(format!("boundary markers = {markers}, expected 0 or 1")));
    }
    if n.saturating_mul(4 + attrs) > node.len() {
        return Err(c.err(format!(
            "{n} points with {attrs} attributes cannot fit in {} bytes",
            node.len()
        )));
    }
    let mut base = 0i64;
    raw.mesh.points.reserve(n);
    for i in 0..n {
        let id: i64 = c.parse("point id")?;
        if i == 0 {
            if id != 0 && id != 1 {
                return Err(c.err(format!("first point id = {id}, expected 0 or 1")));
            }
            base = id;
        } else if id != base + i as i64 {
            return Err(c.err(format!(
                "point id = {id}, expected {} (consecutive ids)",
                base + i as i64
            )));
        }
        raw.mesh
            .points
            .push([c.float("x")?, c.float("y")?, c.float("z")?]);
        for _ in 0..attrs + markers {
            c.float("point attribute or marker")?;
        }
    }
    let mut c = Cursor::new(ele_path, ele).with_comment(b'#');
    let nt = c.count("number of tetrahedra")?;
    let per = c.count("nodes per tetrahedron")?;
    if per != 4 {
        return Err(c.err(format!("nodes per tetrahedron = {per}, expected 4")));
    }
    let region = c.count("number of region attributes")?;
    if nt.saturating_mul(5 + region) > ele.len() {
        return Err(c.err(format!("{nt} tets cannot fit in {} bytes", ele.len())));
    }
    raw.mesh.tets.reserve(nt);
    for _ in 0..nt {
        let id: i64 = c.parse("tetrahedron id")?;
        let mut t = [0usize; 4];
        for v in t.iter_mut() {
            let i: i64 = c.parse("node index")?;
            let k = i - base;
            if k < 0 || k as usize >= n {
                return Err(c.err(format!(
                    "tetrahedron {id} refers to node {i}, expected {base}..={}",
                    n as i64 - 1 + base
                )));
            }
            *v = k as usize;
        }
        for a in 0..region {
            let v = c.float("region attribute")?;
            if a == 0 {
                raw.mesh.tet_tags.push(v as i64);
            }
        }
        raw.mesh.tets.push(t);
        raw.tet_ids.push(id);
    }
    Ok(raw)
}

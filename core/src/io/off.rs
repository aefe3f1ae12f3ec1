//! OFF (Object File Format) reader; polygons are fan-triangulated.

use super::cursor::{clip, Cursor};
use crate::error::Result;
use crate::mesh::SurfaceMesh;
use std::path::Path;

/// Parse OFF bytes (`path` only names the file in messages).
pub(crate) fn parse(path: &Path, data: &[u8]) -> Result<SurfaceMesh> {
    let mut c = Cursor::new(path, data).with_comment(b'#');
    let head = c.expect("`OFF`")?;
    if head != "OFF" {
        return Err(c.err(format!("expected `OFF`, found `{}`", clip(head))));
    }
    let nv = c.count("number of vertices")?;
    let nf = c.count("number of faces")?;
    c.count("number of edges")?;
    if nv.saturating_add(nf).saturating_mul(2) > data.len() {
        return Err(c.err(format!(
            "{nv} vertices and {nf} faces cannot fit in {} bytes",
            data.len()
        )));
    }
    let mut s = SurfaceMesh {
        points: Vec::with_capacity(nv),
        triangles: Vec::with_capacity(nf),
    };
    for _ in 0..nv {
        s.points.push([c.float("x")?, c.float("y")?, c.float("z")?]);
    }
    let mut poly = Vec::new();
    for f in 0..nf {
        let k = c.count("face vertex count")?;
        if k < 3 || k > data.len() {
            return Err(c.err(format!("face {f} has {k} vertices, expected at least 3")));
        }
        poly.clear();
        for _ in 0..k {
            let v = c.count("vertex index")?;
            if v >= nv {
                return Err(c.err(format!("face {f} refers to vertex {v}, but there are {nv}")));
            }
            poly.push(v);
        }
        // Optional colour values up to the end of the line are ignored.
        c.rest_of_line()?;
        for j in 1..k - 1 {
            s.triangles.push([poly[0], poly[j], poly[j + 1]]);
        }
    }
    Ok(s)
}

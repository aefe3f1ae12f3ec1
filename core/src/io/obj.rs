//! Wavefront OBJ reader: `v` and `f` records (polygons fan-triangulated; `v/vt/vn` and
//! negative, i.e. relative, indices accepted); other records ignored.

use super::cursor::clip;
use crate::error::{Error, Location, Result};
use crate::mesh::SurfaceMesh;
use std::path::Path;

/// Parse OBJ bytes (`path` only names the file in messages).
pub(crate) fn parse(path: &Path, data: &[u8]) -> Result<SurfaceMesh> {
    let text = std::str::from_utf8(data).map_err(|e| {
        Error::mesh(
            path,
            Some(Location::Byte(e.valid_up_to())),
            "expected text, found non-UTF-8 bytes",
        )
    })?;
    let err = |ln: usize, m: String| Error::mesh(path, Some(Location::Line(ln)), m);
    let mut s = SurfaceMesh::default();
    let mut poly = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        let line = line.split('#').next().unwrap_or("");
        let mut it = line.split_ascii_whitespace();
        match it.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for (k, c) in p.iter_mut().enumerate() {
                    let t = it.next().ok_or_else(|| {
                        err(ln, format!("vertex has {k} coordinates, expected 3"))
                    })?;
                    *c = t.parse::<f64>().map_err(|_| {
                        err(ln, format!("expected a coordinate, found `{}`", clip(t)))
                    })?;
                    if !c.is_finite() {
                        return Err(err(ln, format!("non-finite vertex coordinate `{t}`")));
                    }
                }
                s.points.push(p);
            }
            Some("f") => {
                poly.clear();
                for t in it {
                    let first = t.split('/').next().unwrap_or("");
                    let v: i64 = first.parse().map_err(|_| {
                        err(ln, format!("expected a vertex index, found `{}`", clip(t)))
                    })?;
                    let n = s.points.len() as i64;
                    let idx = if v > 0 { v - 1 } else { n + v };
                    if v == 0 || idx < 0 || idx >= n {
                        return Err(err(
                            ln,
                            format!(
                                "face refers to vertex {v}, but {n} vertices are defined so far"
                            ),
                        ));
                    }
                    poly.push(idx as usize);
                }
                if poly.len() < 3 {
                    return Err(err(
                        ln,
                        format!("face has {} vertices, expected at least 3", poly.len()),
                    ));
                }
                for k in 1..poly.len() - 1 {
                    s.triangles.push([poly[0], poly[k], poly[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(s)
}

//! Medit `.mesh` reader (ascii): `Vertices`, `Tetrahedra`, `Triangles`; the element
//! reference numbers become tags. Other known sections are skipped.

use super::cursor::{clip, Cursor};
use super::validate::RawMesh;
use crate::error::Result;
use std::path::Path;

/// Values per entry of the sections we skip.
fn skip_width(section: &str) -> Option<usize> {
    Some(match section {
        "Edges" => 3,
        "Quadrilaterals" => 5,
        "Hexahedra" => 9,
        "Prisms" => 7,
        "Pyramids" => 6,
        "Corners" | "Ridges" | "RequiredVertices" | "RequiredEdges" | "RequiredTriangles" => 1,
        "Normals" | "Tangents" => 3,
        "NormalAtVertices" | "TangentAtEdges" => 2,
        _ => return None,
    })
}

/// Read `count` elements of `N` 1-based vertex ids plus a reference.
fn elements<const N: usize>(
    c: &mut Cursor,
    what: &str,
    n_vert: usize,
) -> Result<(Vec<[usize; N]>, Vec<i64>)> {
    let count = c.count(&format!("number of {what}"))?;
    let mut out = Vec::with_capacity(count.min(c.rest().len() / 2));
    let mut refs = Vec::with_capacity(out.capacity());
    for e in 0..count {
        let mut t = [0usize; N];
        for v in t.iter_mut() {
            let i = c.count(&format!("vertex index of {what} {}", e + 1))?;
            if i == 0 || i > n_vert {
                return Err(c.err(format!(
                    "{what} {} refers to vertex {i}, expected 1..={n_vert}",
                    e + 1
                )));
            }
            *v = i - 1;
        }
        refs.push(c.parse(&format!("reference of {what} {}", e + 1))?);
        out.push(t);
    }
    Ok((out, refs))
}

/// Parse Medit bytes (`path` only names the file in messages).
pub(crate) fn parse(path: &Path, data: &[u8]) -> Result<RawMesh> {
    let mut c = Cursor::new(path, data).with_comment(b'#');
    let mut raw = RawMesh::new();
    c.keyword("MeshVersionFormatted")?;
    let v: i64 = c.parse("format version")?;
    if !(1..=2).contains(&v) {
        return Err(c.err(format!("MeshVersionFormatted {v}; expected 1 or 2 (ascii)")));
    }
    let mut any_ref = false;
    while let Some(kw) = c.token()? {
        match kw {
            "Dimension" => {
                let d = c.count("dimension")?;
                if d != 3 {
                    return Err(c.err(format!("Dimension {d}, expected 3")));
                }
            }
            "Vertices" => {
                let n = c.count("number of vertices")?;
                raw.mesh.points.reserve(n.min(c.rest().len() / 6));
                for _ in 0..n {
                    let p = [c.float("x")?, c.float("y")?, c.float("z")?];
                    let _: i64 = c.parse("vertex reference")?;
                    raw.mesh.points.push(p);
                }
            }
            "Tetrahedra" => {
                let (t, r) = elements::<4>(&mut c, "tetrahedron", raw.mesh.points.len())?;
                let start = raw.mesh.tets.len() as i64;
                raw.tet_ids
                    .extend((0..t.len() as i64).map(|i| start + i + 1));
                any_ref |= r.iter().any(|&x| x != 0);
                raw.mesh.tets.extend(t);
                raw.mesh.tet_tags.extend(r);
            }
            "Triangles" => {
                let (t, r) = elements::<3>(&mut c, "triangle", raw.mesh.points.len())?;
                raw.mesh.triangles.extend(t);
                raw.mesh.triangle_tags.extend(r);
            }
            "End" => break,
            s => match skip_width(s) {
                Some(w) => {
                    let n = c.count(&format!("number of {s}"))?;
                    if n.saturating_mul(w) > c.rest().len() {
                        return Err(c.err(format!(
                            "{s}: {n} entries cannot fit in the rest of the file"
                        )));
                    }
                    for _ in 0..n * w {
                        c.expect(&format!("a value of {s}"))?;
                    }
                    raw.warnings.push(format!("skipped {n} {s}"));
                }
                None => return Err(c.err(format!("unknown Medit keyword `{}`", clip(s)))),
            },
        }
    }
    if !any_ref {
        raw.mesh.tet_tags.clear();
    }
    if raw.mesh.triangle_tags.iter().all(|&r| r == 0) {
        raw.mesh.triangle_tags.clear();
    }
    Ok(raw)
}

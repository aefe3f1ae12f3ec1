//! STL reader (ascii and binary; coincident vertices merged) and binary writer.

use super::cursor::{clip, Cursor};
use crate::error::{Error, Result};
use crate::mesh::{cross, norm, sub, Point, SurfaceMesh};
use std::collections::HashMap;
use std::path::Path;

/// Merges vertices with bit-identical coordinates (STL stores each triangle's corners).
#[derive(Default)]
struct Welder {
    map: HashMap<[u64; 3], usize>,
    mesh: SurfaceMesh,
}

impl Welder {
    fn vertex(&mut self, p: Point) -> usize {
        // +0.0 and -0.0 are the same point.
        let key = p.map(|c| if c == 0.0 { 0 } else { c.to_bits() });
        let n = self.mesh.points.len();
        *self.map.entry(key).or_insert_with(|| {
            self.mesh.points.push(p);
            n
        })
    }
    fn triangle(&mut self, t: [Point; 3]) {
        let ids = t.map(|p| self.vertex(p));
        self.mesh.triangles.push(ids);
    }
}

/// Parse STL bytes (`path` only names the file in messages).
pub(crate) fn parse(path: &Path, data: &[u8]) -> Result<SurfaceMesh> {
    let binary_size = |n: u32| 84 + 50 * n as usize;
    let is_binary = data.len() >= 84 && {
        let n = u32::from_le_bytes([data[80], data[81], data[82], data[83]]);
        binary_size(n) == data.len()
    };
    if is_binary || !data.trim_ascii_start().starts_with(b"solid") {
        parse_binary(path, data)
    } else {
        parse_ascii(path, data)
    }
}

fn parse_binary(path: &Path, data: &[u8]) -> Result<SurfaceMesh> {
    let mut c = Cursor::new(path, data);
    c.take(80, "the 80-byte STL header")?;
    let n = c.u32_bin(false, "triangle count")? as usize;
    let need = 84 + 50 * n;
    if data.len() < need {
        return Err(Error::mesh(
            path,
            Some(crate::error::Location::Byte(80)),
            format!(
                "binary STL announces {n} triangles ({need} bytes), the file has {} bytes",
                data.len()
            ),
        ));
    }
    let mut w = Welder::default();
    for _ in 0..n {
        c.take(12, "facet normal")?;
        let mut t = [[0.0; 3]; 3];
        for p in t.iter_mut() {
            let at = c.pos();
            for v in p.iter_mut() {
                *v = f64::from(c.f32_bin(false, "vertex coordinate")?);
            }
            if p.iter().any(|v| !v.is_finite()) {
                return Err(c.err_at_byte(at, format!("vertex has a non-finite coordinate {p:?}")));
            }
        }
        c.take(2, "attribute byte count")?;
        w.triangle(t);
    }
    Ok(w.mesh)
}

fn parse_ascii(path: &Path, data: &[u8]) -> Result<SurfaceMesh> {
    let mut c = Cursor::new(path, data);
    c.keyword("solid")?;
    c.rest_of_line()?;
    let mut w = Welder::default();
    loop {
        let t = c.expect("`facet` or `endsolid`")?;
        match t {
            "endsolid" => break,
            "facet" => {}
            t => {
                return Err(c.err(format!(
                    "expected `facet` or `endsolid`, found `{}`",
                    clip(t)
                )))
            }
        }
        c.keyword("normal")?;
        for _ in 0..3 {
            let _: f64 = c.parse("normal component")?;
        }
        c.keyword("outer")?;
        c.keyword("loop")?;
        let mut tri = [[0.0; 3]; 3];
        for p in tri.iter_mut() {
            c.keyword("vertex")?;
            *p = [c.float("x")?, c.float("y")?, c.float("z")?];
        }
        c.keyword("endloop")?;
        c.keyword("endfacet")?;
        w.triangle(tri);
    }
    Ok(w.mesh)
}

/// Write `surface` as binary STL at `path` (atomically), coordinates as f32 in the
/// surface's units; facet normals from the right-hand rule.
pub fn write_stl(path: &Path, surface: &SurfaceMesh) -> Result<()> {
    let n = surface.points.len();
    if let Some(&v) = surface.triangles.iter().flatten().find(|&&v| v >= n) {
        return Err(Error::mesh(
            path,
            None,
            format!("a triangle refers to vertex {v}, but there are {n}"),
        ));
    }
    let count = u32::try_from(surface.triangles.len())
        .map_err(|_| Error::mesh(path, None, "more than 2^32 triangles do not fit in STL"))?;
    let mut b = Vec::with_capacity(84 + 50 * surface.triangles.len());
    let mut head = [b' '; 80];
    let tag = b"fdem binary STL";
    head[..tag.len()].copy_from_slice(tag);
    b.extend_from_slice(&head);
    b.extend_from_slice(&count.to_le_bytes());
    for t in &surface.triangles {
        let [a, p, q] = t.map(|i| surface.points[i]);
        let nrm = cross(&sub(&p, &a), &sub(&q, &a));
        let l = norm(&nrm);
        let nrm = if l > 0.0 {
            nrm.map(|c| c / l)
        } else {
            [0.0; 3]
        };
        for v in [nrm, a, p, q] {
            for c in v {
                b.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    super::atomic_write_with(path, |w| w.write_all(&b))
}

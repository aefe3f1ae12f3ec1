//! Gmsh MSH reader (2.2 ascii and binary, 4.1 ascii and binary); the writer is in
//! `gmsh_write.rs`.
//!
//! Physical tags become `tet_tags` / `triangle_tags`; `$PhysicalNames` of dimension 3
//! become element sets (tet ids) and of dimension 2 node sets (nodes of those triangles).
//! Lines, points and quads are skipped with a warning; other volume elements are an error.

use super::cursor::{clip, Cursor};
use super::validate::RawMesh;
use crate::error::{Error, Result};
use crate::mesh::TetMesh;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

/// Nodes per element and dimension for the Gmsh element types we know.
fn element_info(t: i32) -> Option<(usize, u8, &'static str)> {
    Some(match t {
        1 => (2, 1, "line"),
        2 => (3, 2, "triangle"),
        3 => (4, 2, "quadrangle"),
        4 => (4, 3, "tetrahedron"),
        5 => (8, 3, "hexahedron"),
        6 => (6, 3, "prism"),
        7 => (5, 3, "pyramid"),
        8 => (3, 1, "line3"),
        9 => (6, 2, "triangle6"),
        10 => (9, 2, "quadrangle9"),
        11 => (10, 3, "tetrahedron10"),
        12 => (27, 3, "hexahedron27"),
        13 => (18, 3, "prism18"),
        14 => (14, 3, "pyramid14"),
        15 => (1, 0, "point"),
        16 => (8, 2, "quadrangle8"),
        17 => (20, 3, "hexahedron20"),
        18 => (15, 3, "prism15"),
        19 => (13, 3, "pyramid13"),
        20 => (9, 2, "triangle9"),
        21 => (10, 2, "triangle10"),
        26 => (4, 1, "line4"),
        29 => (20, 3, "tetrahedron20"),
        _ => return None,
    })
}

struct Builder {
    raw: RawMesh,
    nodes: HashMap<i64, usize>,
    skipped: BTreeMap<&'static str, usize>,
    any_tag: bool,
    names: Vec<(i64, i64, String)>,
    /// (dim, entity tag) -> first physical tag (4.1 `$Entities`).
    entities: HashMap<(i32, i32), i64>,
}

impl Builder {
    fn add_node(&mut self, c: &Cursor, tag: i64, p: [f64; 3]) -> Result<()> {
        if p.iter().any(|v| !v.is_finite()) {
            return Err(c.err(format!("node {tag} has a non-finite coordinate {p:?}")));
        }
        let i = self.raw.mesh.points.len();
        if self.nodes.insert(tag, i).is_some() {
            return Err(c.err(format!("node tag {tag} appears twice")));
        }
        self.raw.mesh.points.push(p);
        Ok(())
    }

    fn node(&self, c: &Cursor, elem: i64, tag: i64) -> Result<usize> {
        self.nodes.get(&tag).copied().ok_or_else(|| {
            c.err(format!(
                "element {elem} refers to node tag {tag}, which is not in $Nodes"
            ))
        })
    }

    /// Record one element of Gmsh type `ty` with node tags `nt` and physical tag `phys`.
    fn add_element(&mut self, c: &Cursor, ty: i32, elem: i64, nt: &[i64], phys: i64) -> Result<()> {
        let (_, dim, name) = element_info(ty)
            .ok_or_else(|| c.err(format!("unknown Gmsh element type {ty} (element {elem})")))?;
        match ty {
            4 => {
                let mut t = [0; 4];
                for k in 0..4 {
                    t[k] = self.node(c, elem, nt[k])?;
                }
                self.raw.mesh.tets.push(t);
                self.raw.mesh.tet_tags.push(phys);
                self.raw.tet_ids.push(elem);
            }
            2 => {
                let mut t = [0; 3];
                for k in 0..3 {
                    t[k] = self.node(c, elem, nt[k])?;
                }
                self.raw.mesh.triangles.push(t);
                self.raw.mesh.triangle_tags.push(phys);
            }
            _ if dim == 3 => {
                return Err(c.err(format!(
                    "element {elem} has type {ty} ({name}); fdem supports only 4-node tetrahedra (type 4)"
                )))
            }
            _ => *self.skipped.entry(name).or_insert(0) += 1,
        }
        Ok(())
    }

    fn finish(mut self) -> RawMesh {
        let m: &mut TetMesh = &mut self.raw.mesh;
        if !self.any_tag {
            m.tet_tags.clear();
            m.triangle_tags.clear();
        }
        for (dim, tag, name) in &self.names {
            match dim {
                3 => {
                    let ids: Vec<usize> = (0..m.tet_tags.len())
                        .filter(|&i| m.tet_tags[i] == *tag)
                        .collect();
                    m.element_sets.insert(name.clone(), ids);
                }
                2 => {
                    let nodes: BTreeSet<usize> = (0..m.triangle_tags.len())
                        .filter(|&i| m.triangle_tags[i] == *tag)
                        .flat_map(|i| m.triangles[i])
                        .collect();
                    m.node_sets
                        .insert(name.clone(), nodes.into_iter().collect());
                }
                _ => {}
            }
        }
        for (name, n) in &self.skipped {
            self.raw
                .warnings
                .push(format!("skipped {n} element(s) of type {name}"));
        }
        self.raw
    }
}

/// Parse MSH bytes (`path` is only used in messages).
pub(crate) fn parse(path: &Path, data: &[u8]) -> Result<RawMesh> {
    let mut c = Cursor::new(path, data);
    c.keyword("$MeshFormat")?;
    let version = c.expect("MSH version")?;
    let v4 = match version {
        "2.2" | "2.1" | "2" => false,
        "4.1" => true,
        v => {
            return Err(c.err(format!(
                "MSH version `{}` is not supported; expected 2.2 or 4.1",
                clip(v)
            )))
        }
    };
    let binary = match c.count("file type (0 ascii, 1 binary)")? {
        0 => false,
        1 => true,
        v => return Err(c.err(format!("file type = {v}, expected 0 (ascii) or 1 (binary)"))),
    };
    let ds = c.count("data size")?;
    if ds != 8 && !(ds == 4 && binary) {
        return Err(c.err(format!("data size = {ds}, expected 8")));
    }
    let mut big = false;
    if binary {
        c.skip_line();
        let at = c.pos();
        let one = c.i32_bin(false, "endianness marker")?;
        if one != 1 {
            if one.swap_bytes() == 1 {
                big = true;
            } else {
                return Err(c.err_at_byte(at, format!("endianness marker = {one}, expected 1")));
            }
        }
    }
    c.keyword("$EndMeshFormat")?;
    let mut b = Builder {
        raw: RawMesh::new(),
        nodes: HashMap::new(),
        skipped: BTreeMap::new(),
        any_tag: false,
        names: Vec::new(),
        entities: HashMap::new(),
    };
    let bin = Bin { binary, big, ds };
    let mut saw_nodes = false;
    let mut saw_elements = false;
    while let Some(section) = c.token()? {
        match section {
            "$PhysicalNames" => physical_names(&mut c, &mut b)?,
            "$Entities" if v4 => entities(&mut c, &mut b, &bin)?,
            "$Nodes" => {
                saw_nodes = true;
                if v4 {
                    nodes41(&mut c, &mut b, &bin)?
                } else {
                    nodes22(&mut c, &mut b, &bin)?
                }
            }
            "$Elements" => {
                saw_elements = true;
                if v4 {
                    elements41(&mut c, &mut b, &bin)?
                } else {
                    elements22(&mut c, &mut b, &bin)?
                }
            }
            s if s.starts_with('$') && !s.starts_with("$End") => skip_section(&mut c, &s[1..])?,
            s => {
                return Err(c.err(format!(
                    "expected a section such as `$Nodes`, found `{}`",
                    clip(s)
                )))
            }
        }
    }
    if !saw_nodes || !saw_elements {
        return Err(c.err("file has no $Nodes or no $Elements section"));
    }
    Ok(b.finish())
}

struct Bin {
    binary: bool,
    big: bool,
    ds: usize,
}

impl Bin {
    fn size(&self, c: &mut Cursor, what: &str) -> Result<u64> {
        if self.ds == 8 {
            c.u64_bin(self.big, what)
        } else {
            c.u32_bin(self.big, what).map(u64::from)
        }
    }
    fn int(&self, c: &mut Cursor, what: &str) -> Result<i32> {
        c.i32_bin(self.big, what)
    }
    fn f64(&self, c: &mut Cursor, what: &str) -> Result<f64> {
        c.f64_bin(self.big, what)
    }
}

/// Turn a count read from the file into a `usize` bounded by what the remaining bytes can
/// hold (`min_bytes` per item), so garbage counts fail fast instead of allocating.
fn bounded(c: &Cursor, v: u64, min_bytes: usize, what: &str) -> Result<usize> {
    let left = c.rest().len() as u64;
    if v.saturating_mul(min_bytes.max(1) as u64) > left {
        return Err(c.err_at_byte(
            c.pos(),
            format!("{what} = {v}, more than the {left} remaining bytes can hold"),
        ));
    }
    Ok(v as usize)
}

fn end(c: &mut Cursor, name: &str) -> Result<()> {
    c.keyword(&format!("$End{name}"))
}

fn skip_section(c: &mut Cursor, name: &str) -> Result<()> {
    let pat = format!("$End{name}");
    let rest = c.rest();
    match rest.windows(pat.len()).position(|w| w == pat.as_bytes()) {
        Some(i) => {
            c.advance(i + pat.len());
            Ok(())
        }
        None => Err(c.err(format!("section ${name} has no {pat}"))),
    }
}

fn physical_names(c: &mut Cursor, b: &mut Builder) -> Result<()> {
    let n = c.count("number of physical names")?;
    for _ in 0..n {
        let dim: i64 = c.parse("physical dimension")?;
        let tag: i64 = c.parse("physical tag")?;
        let name = c.rest_of_line()?.trim();
        let name = name
            .strip_prefix('"')
            .and_then(|s| s.strip_suffix('"'))
            .unwrap_or(name);
        b.names.push((dim, tag, name.to_string()));
    }
    end(c, "PhysicalNames")
}

fn entities(c: &mut Cursor, b: &mut Builder, bin: &Bin) -> Result<()> {
    let mut counts = [0usize; 4];
    if bin.binary {
        c.skip_line();
        for (d, n) in counts.iter_mut().enumerate() {
            let v = bin.size(c, "number of entities")?;
            *n = bounded(c, v, 4, &format!("number of dimension-{d} entities"))?;
        }
    } else {
        for n in counts.iter_mut() {
            *n = c.count("number of entities")?;
        }
    }
    for (dim, &n) in counts.iter().enumerate() {
        for _ in 0..n {
            let (tag, phys) = if bin.binary {
                let tag = bin.int(c, "entity tag")?;
                let nbox = if dim == 0 { 3 } else { 6 };
                c.take(8 * nbox, "entity bounding box")?;
                let np = bin.size(c, "number of physical tags")?;
                let np = bounded(c, np, 4, "number of physical tags")?;
                let mut first = 0i64;
                for k in 0..np {
                    let p = bin.int(c, "physical tag")?;
                    if k == 0 {
                        first = i64::from(p);
                    }
                }
                if dim > 0 {
                    let nb = bin.size(c, "number of bounding entities")?;
                    let nb = bounded(c, nb, 4, "number of bounding entities")?;
                    c.take(4 * nb, "bounding entity tags")?;
                }
                (tag, first)
            } else {
                let tag: i32 = c.parse("entity tag")?;
                for _ in 0..(if dim == 0 { 3 } else { 6 }) {
                    let _: f64 = c.parse("entity bounding box coordinate")?;
                }
                let np = c.count("number of physical tags")?;
                let mut first = 0i64;
                for k in 0..np {
                    let p: i64 = c.parse("physical tag")?;
                    if k == 0 {
                        first = p;
                    }
                }
                if dim > 0 {
                    let nb = c.count("number of bounding entities")?;
                    for _ in 0..nb {
                        let _: i64 = c.parse("bounding entity tag")?;
                    }
                }
                (tag, first)
            };
            b.entities.insert((dim as i32, tag), phys);
        }
    }
    end(c, "Entities")
}

fn nodes22(c: &mut Cursor, b: &mut Builder, bin: &Bin) -> Result<()> {
    let n = c.count("number of nodes")?;
    if bin.binary {
        c.skip_line();
        let n = bounded(c, n as u64, 28, "number of nodes")?;
        b.raw.mesh.points.reserve(n);
        for _ in 0..n {
            let at = c.pos();
            let tag = i64::from(bin.int(c, "node tag")?);
            let p = [bin.f64(c, "x")?, bin.f64(c, "y")?, bin.f64(c, "z")?];
            b.add_node(c, tag, p).map_err(|e| rebyte(e, c, at))?;
        }
    } else {
        b.raw.mesh.points.reserve(n.min(c.rest().len() / 8));
        for _ in 0..n {
            let tag: i64 = c.parse("node tag")?;
            let p = [c.float("x")?, c.float("y")?, c.float("z")?];
            b.add_node(c, tag, p)?;
        }
    }
    end(c, "Nodes")
}

/// Re-locate an error raised through a line-based helper to byte offset `at`.
fn rebyte(e: Error, c: &Cursor, at: usize) -> Error {
    match e {
        Error::Mesh { message, .. } => c.err_at_byte(at, message),
        e => e,
    }
}

fn elements22(c: &mut Cursor, b: &mut Builder, bin: &Bin) -> Result<()> {
    let n = c.count("number of elements")?;
    let mut nt = Vec::with_capacity(32);
    if bin.binary {
        c.skip_line();
        let mut done = 0usize;
        while done < n {
            let at = c.pos();
            let ty = bin.int(c, "element type")?;
            let follow = bin.int(c, "number of elements in block")?;
            let ntags = bin.int(c, "number of tags")?;
            let (nn, _, _) = element_info(ty)
                .ok_or_else(|| c.err_at_byte(at, format!("unknown Gmsh element type {ty}")))?;
            if follow <= 0 || ntags < 0 || follow as usize > n - done {
                return Err(c.err_at_byte(
                    at,
                    format!("element block of {follow} elements with {ntags} tags; expected at most {} elements", n - done),
                ));
            }
            for _ in 0..follow {
                let at = c.pos();
                let id = i64::from(bin.int(c, "element id")?);
                let mut phys = 0;
                for k in 0..ntags {
                    let t = bin.int(c, "element tag")?;
                    if k == 0 {
                        phys = i64::from(t);
                    }
                }
                nt.clear();
                for _ in 0..nn {
                    nt.push(i64::from(bin.int(c, "element node")?));
                }
                b.any_tag |= ntags > 0;
                b.add_element(c, ty, id, &nt, phys)
                    .map_err(|e| rebyte(e, c, at))?;
            }
            done += follow as usize;
        }
    } else {
        for _ in 0..n {
            // One element per line: id type ntags tag... node...
            let id: i64 = c.parse("element id")?;
            let line = c.rest_of_line()?;
            let mut f = line.split_ascii_whitespace();
            let mut int = |what: &str| -> Result<i64> {
                let t = f
                    .next()
                    .ok_or_else(|| c.err(format!("element {id}: line ends, expected {what}")))?;
                t.parse().map_err(|_| {
                    c.err(format!(
                        "element {id}: expected {what}, found `{}`",
                        clip(t)
                    ))
                })
            };
            let ty = int("element type")?;
            let ntags = int("number of tags")?;
            let ty = i32::try_from(ty)
                .map_err(|_| c.err(format!("unknown Gmsh element type {ty} (element {id})")))?;
            let (nn, dim, name) = element_info(ty)
                .ok_or_else(|| c.err(format!("unknown Gmsh element type {ty} (element {id})")))?;
            if !(0..=64).contains(&ntags) {
                return Err(c.err(format!("element {id}: {ntags} tags, expected 0..=64")));
            }
            let mut phys = 0;
            for k in 0..ntags {
                let t = int("element tag")?;
                if k == 0 {
                    phys = t;
                }
            }
            nt.clear();
            for t in f {
                nt.push(t.parse().map_err(|_| {
                    c.err(format!(
                        "element {id}: expected a node tag, found `{}`",
                        clip(t)
                    ))
                })?);
            }
            // Other volume types are rejected by add_element whatever their node count.
            if (dim < 3 || ty == 4) && nt.len() != nn {
                return Err(c.err(format!(
                    "element {id} ({name}) has {} nodes, expected {nn}",
                    nt.len()
                )));
            }
            b.any_tag |= ntags > 0;
            b.add_element(c, ty, id, &nt, phys)?;
        }
    }
    end(c, "Elements")
}

fn nodes41(c: &mut Cursor, b: &mut Builder, bin: &Bin) -> Result<()> {
    let (blocks, total) = if bin.binary {
        c.skip_line();
        let nb = bin.size(c, "number of node blocks")?;
        let nn = bin.size(c, "number of nodes")?;
        bin.size(c, "min node tag")?;
        bin.size(c, "max node tag")?;
        (
            bounded(c, nb, 20, "number of node blocks")?,
            bounded(c, nn, 32, "number of nodes")?,
        )
    } else {
        let nb = c.count("number of node blocks")?;
        let nn = c.count("number of nodes")?;
        c.count("min node tag")?;
        c.count("max node tag")?;
        (nb, nn)
    };
    b.raw.mesh.points.reserve(total.min(c.rest().len() / 8));
    let mut tags: Vec<i64> = Vec::new();
    let mut read = 0usize;
    for _ in 0..blocks {
        let (dim, param, n) = if bin.binary {
            let dim = bin.int(c, "entity dimension")?;
            bin.int(c, "entity tag")?;
            let param = bin.int(c, "parametric flag")?;
            let n = bin.size(c, "nodes in block")?;
            (dim, param, bounded(c, n, 32, "nodes in block")?)
        } else {
            let dim: i32 = c.parse("entity dimension")?;
            let _: i32 = c.parse("entity tag")?;
            let param: i32 = c.parse("parametric flag")?;
            (dim, param, c.count("nodes in block")?)
        };
        let extra = if param != 0 {
            dim.clamp(0, 3) as usize
        } else {
            0
        };
        tags.clear();
        for _ in 0..n {
            let t = if bin.binary {
                bin.size(c, "node tag")? as i64
            } else {
                c.parse("node tag")?
            };
            tags.push(t);
        }
        for &tag in &tags {
            if bin.binary {
                let at = c.pos();
                let p = [bin.f64(c, "x")?, bin.f64(c, "y")?, bin.f64(c, "z")?];
                for _ in 0..extra {
                    bin.f64(c, "parametric coordinate")?;
                }
                b.add_node(c, tag, p).map_err(|e| rebyte(e, c, at))?;
            } else {
                let p = [c.float("x")?, c.float("y")?, c.float("z")?];
                for _ in 0..extra {
                    c.float("parametric coordinate")?;
                }
                b.add_node(c, tag, p)?;
            }
        }
        read += n;
    }
    if read != total {
        return Err(c.err(format!(
            "$Nodes announces {total} nodes, the blocks hold {read}"
        )));
    }
    end(c, "Nodes")
}

fn elements41(c: &mut Cursor, b: &mut Builder, bin: &Bin) -> Result<()> {
    let (blocks, total) = if bin.binary {
        c.skip_line();
        let nb = bin.size(c, "number of element blocks")?;
        let ne = bin.size(c, "number of elements")?;
        bin.size(c, "min element tag")?;
        bin.size(c, "max element tag")?;
        (
            bounded(c, nb, 20, "number of element blocks")?,
            bounded(c, ne, 16, "number of elements")?,
        )
    } else {
        let nb = c.count("number of element blocks")?;
        let ne = c.count("number of elements")?;
        c.count("min element tag")?;
        c.count("max element tag")?;
        (nb, ne)
    };
    let mut nt = Vec::with_capacity(32);
    let mut read = 0usize;
    for _ in 0..blocks {
        let (dim, etag, ty, n) = if bin.binary {
            let dim = bin.int(c, "entity dimension")?;
            let etag = bin.int(c, "entity tag")?;
            let ty = bin.int(c, "element type")?;
            let n = bin.size(c, "elements in block")?;
            (dim, etag, ty, bounded(c, n, 16, "elements in block")?)
        } else {
            let dim: i32 = c.parse("entity dimension")?;
            let etag: i32 = c.parse("entity tag")?;
            let ty: i32 = c.parse("element type")?;
            (dim, etag, ty, c.count("elements in block")?)
        };
        let (nn, _, _) = element_info(ty).ok_or_else(|| {
            c.err(format!(
                "unknown Gmsh element type {ty} in an element block"
            ))
        })?;
        let phys = b.entities.get(&(dim, etag)).copied();
        b.any_tag |= phys.is_some();
        let phys = phys.unwrap_or(0);
        for _ in 0..n {
            let at = c.pos();
            nt.clear();
            let id = if bin.binary {
                let id = bin.size(c, "element tag")? as i64;
                for _ in 0..nn {
                    nt.push(bin.size(c, "element node tag")? as i64);
                }
                id
            } else {
                let id: i64 = c.parse("element tag")?;
                for _ in 0..nn {
                    nt.push(c.parse("element node tag")?);
                }
                id
            };
            let r = b.add_element(c, ty, id, &nt, phys);
            if bin.binary {
                r.map_err(|e| rebyte(e, c, at))?;
            } else {
                r?;
            }
        }
        read += n;
    }
    if read != total {
        return Err(c.err(format!(
            "$Elements announces {total} elements, the blocks hold {read}"
        )));
    }
    end(c, "Elements")
}

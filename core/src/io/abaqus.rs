//! Abaqus `.inp` reader (`*NODE`, `*ELEMENT` C3D4 and 3-node surface types, `*NSET`,
//! `*ELSET`, with `GENERATE`); the FDEM model writer is in `abaqus_write.rs`.

use super::cursor::clip;
use super::validate::RawMesh;
use crate::error::{Error, Location, Result};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Tet,
    Tri,
    Skip(usize),
}

fn element_kind(ty: &str) -> Option<Kind> {
    Some(match ty {
        "C3D4" | "C3D4H" | "C3D4T" => Kind::Tet,
        "S3" | "S3R" | "S3RS" | "M3D3" | "R3D3" | "STRI3" | "SFM3D3" | "DS3" => Kind::Tri,
        "T3D2" | "B31" | "B21" | "T2D2" => Kind::Skip(2),
        "CPS3" | "CPE3" => Kind::Skip(3),
        "COH3D6" => Kind::Skip(6),
        "COH3D8" => Kind::Skip(8),
        _ => return None,
    })
}

enum Mode {
    None,
    Node,
    Element {
        kind: Kind,
        tag: i64,
        name: String,
    },
    Set {
        node: bool,
        name: String,
        generate: bool,
    },
}

/// Keyword line split into upper-case name and `KEY=value` parameters (keys upper-case).
fn keyword(line: &str) -> (String, HashMap<String, String>) {
    let mut parts = line[1..].split(',');
    let name = parts.next().unwrap_or("").trim().to_ascii_uppercase();
    let mut params = HashMap::new();
    for p in parts {
        let mut kv = p.splitn(2, '=');
        let k = kv.next().unwrap_or("").trim().to_ascii_uppercase();
        let v = kv.next().unwrap_or("").trim().trim_matches('"').to_string();
        if !k.is_empty() {
            params.insert(k, v);
        }
    }
    (name, params)
}

struct Elem {
    id: i64,
    line: usize,
    kind: Kind,
    tag: i64,
    nodes: Vec<i64>,
}

/// Parse `.inp` bytes (`path` only names the file in messages).
pub(crate) fn parse(path: &Path, data: &[u8]) -> Result<RawMesh> {
    let text = std::str::from_utf8(data).map_err(|e| {
        Error::mesh(
            path,
            Some(Location::Byte(e.valid_up_to())),
            "expected text, found non-UTF-8 bytes",
        )
    })?;
    let err = |line: usize, m: String| Error::mesh(path, Some(Location::Line(line)), m);
    let mut raw = RawMesh::new();
    let mut node_ids: HashMap<i64, usize> = HashMap::new();
    let mut elems: Vec<Elem> = Vec::new();
    let mut nsets: BTreeMap<String, Vec<(i64, usize)>> = BTreeMap::new();
    let mut elsets: BTreeMap<String, Vec<(i64, usize)>> = BTreeMap::new();
    let mut set_order: Vec<String> = Vec::new();
    let mut mode = Mode::None;
    let mut skipped: BTreeMap<String, usize> = BTreeMap::new();
    let mut any_tag = false;
    // Element whose node list continues on the next line (trailing comma).
    let mut open: Option<Elem> = None;
    for (li, line) in text.lines().enumerate() {
        let ln = li + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with("**") {
            continue;
        }
        if line.starts_with('*') {
            if let Some(e) = open.take() {
                return Err(err(
                    e.line,
                    format!(
                        "element {} has {} nodes, the line ends with `,` but no more follow",
                        e.id,
                        e.nodes.len()
                    ),
                ));
            }
            let (name, params) = keyword(line);
            mode = match name.as_str() {
                "NODE" => Mode::Node,
                "ELEMENT" => {
                    let ty = params
                        .get("TYPE")
                        .map(|t| t.to_ascii_uppercase())
                        .unwrap_or_default();
                    let kind = element_kind(&ty).ok_or_else(|| err(ln, format!("element TYPE=`{}` is not supported; expected C3D4 (tets) or a 3-node surface type (S3, M3D3, R3D3, ...)", clip(&ty))))?;
                    if let Kind::Skip(_) = kind {
                        *skipped.entry(ty).or_insert(0) += 1;
                    }
                    let name = params.get("ELSET").cloned().unwrap_or_default();
                    let tag = if name.is_empty() {
                        0
                    } else {
                        any_tag = true;
                        match set_order.iter().position(|s| *s == name) {
                            Some(i) => i as i64 + 1,
                            None => {
                                set_order.push(name.clone());
                                set_order.len() as i64
                            }
                        }
                    };
                    Mode::Element { kind, tag, name }
                }
                "NSET" | "ELSET" => {
                    let node = name == "NSET";
                    let set = params
                        .get(if node { "NSET" } else { "ELSET" })
                        .cloned()
                        .filter(|s| !s.is_empty());
                    let set =
                        set.ok_or_else(|| err(ln, format!("*{name} without a {name}= name")))?;
                    Mode::Set {
                        node,
                        name: set,
                        generate: params.contains_key("GENERATE"),
                    }
                }
                "INCLUDE" => {
                    return Err(err(
                        ln,
                        "*INCLUDE is not supported; merge the included file first".into(),
                    ))
                }
                _ => Mode::None,
            };
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        match &mode {
            Mode::None => {}
            Mode::Node => {
                if fields.len() < 4 {
                    return Err(err(
                        ln,
                        format!(
                            "node line has {} field(s), expected `id, x, y, z`",
                            fields.len()
                        ),
                    ));
                }
                let id: i64 = fields[0].parse().map_err(|_| {
                    err(
                        ln,
                        format!("expected a node id, found `{}`", clip(fields[0])),
                    )
                })?;
                let mut p = [0.0; 3];
                for k in 0..3 {
                    let v: f64 = fields[k + 1].parse().map_err(|_| {
                        err(
                            ln,
                            format!(
                                "expected coordinate {} of node {id}, found `{}`",
                                k + 1,
                                clip(fields[k + 1])
                            ),
                        )
                    })?;
                    if !v.is_finite() {
                        return Err(err(
                            ln,
                            format!("node {id} has a non-finite coordinate {v}"),
                        ));
                    }
                    p[k] = v;
                }
                if node_ids.insert(id, raw.mesh.points.len()).is_some() {
                    return Err(err(ln, format!("node {id} is defined twice")));
                }
                raw.mesh.points.push(p);
            }
            Mode::Element { kind, tag, name } => {
                let need = match kind {
                    Kind::Tet => 4,
                    Kind::Tri => 3,
                    Kind::Skip(n) => *n,
                };
                let mut e = match open.take() {
                    Some(e) => e,
                    None => {
                        let id: i64 = fields[0].parse().map_err(|_| {
                            err(
                                ln,
                                format!("expected an element id, found `{}`", clip(fields[0])),
                            )
                        })?;
                        Elem {
                            id,
                            line: ln,
                            kind: *kind,
                            tag: *tag,
                            nodes: Vec::with_capacity(need),
                        }
                    }
                };
                let start = if e.nodes.is_empty() && e.line == ln {
                    1
                } else {
                    0
                };
                for f in &fields[start..] {
                    if f.is_empty() {
                        continue;
                    }
                    let v: i64 = f.parse().map_err(|_| {
                        err(
                            ln,
                            format!(
                                "expected a node id in element {}, found `{}`",
                                e.id,
                                clip(f)
                            ),
                        )
                    })?;
                    e.nodes.push(v);
                }
                if e.nodes.len() > need {
                    return Err(err(
                        ln,
                        format!(
                            "element {} has {} nodes, expected {need}",
                            e.id,
                            e.nodes.len()
                        ),
                    ));
                }
                if e.nodes.len() < need {
                    if line.ends_with(',') {
                        open = Some(e);
                        continue;
                    }
                    return Err(err(
                        ln,
                        format!(
                            "element {} has {} nodes, expected {need}",
                            e.id,
                            e.nodes.len()
                        ),
                    ));
                }
                if !name.is_empty() && e.kind == Kind::Tet {
                    elsets.entry(name.clone()).or_default().push((e.id, ln));
                }
                elems.push(e);
            }
            Mode::Set {
                node,
                name,
                generate,
            } => {
                let set = if *node {
                    nsets.entry(name.clone()).or_default()
                } else {
                    elsets.entry(name.clone()).or_default()
                };
                let vals: Vec<&str> = fields.into_iter().filter(|f| !f.is_empty()).collect();
                if *generate {
                    let nums: std::result::Result<Vec<i64>, _> =
                        vals.iter().map(|v| v.parse::<i64>()).collect();
                    let nums = nums.map_err(|_| {
                        err(ln, "GENERATE expects `first, last[, step]` integers".into())
                    })?;
                    let (a, b, s) = match nums.as_slice() {
                        [a, b] => (*a, *b, 1),
                        [a, b, s] => (*a, *b, *s),
                        _ => {
                            return Err(err(
                                ln,
                                format!(
                                    "GENERATE expects `first, last[, step]`, found {} values",
                                    nums.len()
                                ),
                            ))
                        }
                    };
                    if s <= 0 || b < a {
                        return Err(err(ln, format!("GENERATE range {a}, {b}, {s} is invalid (need first <= last, step > 0)")));
                    }
                    // Each id needs a definition of at least one byte elsewhere in the file.
                    if (b.saturating_sub(a) / s) as u64 > data.len() as u64 {
                        return Err(err(ln, format!("GENERATE range {a}, {b}, {s} holds more ids than the file can define")));
                    }
                    let mut v = a;
                    while v <= b {
                        set.push((v, ln));
                        v += s;
                    }
                } else {
                    let mut refs = Vec::new();
                    for v in vals {
                        match v.parse::<i64>() {
                            Ok(i) => set.push((i, ln)),
                            Err(_) => refs.push(v.to_string()),
                        }
                    }
                    for r in refs {
                        let src = if *node { nsets.get(&r) } else { elsets.get(&r) };
                        let src = src.cloned().ok_or_else(|| {
                            err(
                                ln,
                                format!("`{}` is neither an id nor a defined set", clip(&r)),
                            )
                        })?;
                        let set = if *node {
                            nsets.entry(name.clone()).or_default()
                        } else {
                            elsets.entry(name.clone()).or_default()
                        };
                        set.extend(src);
                    }
                }
            }
        }
    }
    if let Some(e) = open {
        return Err(err(e.line, format!("file ends inside element {}", e.id)));
    }
    let mut tet_index: HashMap<i64, usize> = HashMap::new();
    for e in &elems {
        let mut idx = [0usize; 4];
        if let Kind::Skip(_) = e.kind {
            continue;
        }
        for (k, &v) in e.nodes.iter().enumerate() {
            idx[k] = *node_ids.get(&v).ok_or_else(|| {
                err(
                    e.line,
                    format!(
                        "element {} refers to node {v}, which no *NODE defines",
                        e.id
                    ),
                )
            })?;
        }
        match e.kind {
            Kind::Tet => {
                if tet_index.insert(e.id, raw.mesh.tets.len()).is_some() {
                    return Err(err(e.line, format!("element {} is defined twice", e.id)));
                }
                raw.mesh.tets.push(idx);
                raw.mesh.tet_tags.push(e.tag);
                raw.tet_ids.push(e.id);
            }
            Kind::Tri => {
                raw.mesh.triangles.push([idx[0], idx[1], idx[2]]);
                raw.mesh.triangle_tags.push(e.tag);
            }
            Kind::Skip(_) => {}
        }
    }
    if !any_tag {
        raw.mesh.tet_tags.clear();
        raw.mesh.triangle_tags.clear();
    }
    let elem_ids: BTreeSet<i64> = elems.iter().map(|e| e.id).collect();
    for (name, members) in nsets {
        let mut ids = Vec::with_capacity(members.len());
        for (v, ln) in members {
            ids.push(*node_ids.get(&v).ok_or_else(|| {
                err(
                    ln,
                    format!("node set `{name}` refers to node {v}, which no *NODE defines"),
                )
            })?);
        }
        ids.sort_unstable();
        ids.dedup();
        raw.mesh.node_sets.insert(name, ids);
    }
    for (name, members) in elsets {
        let mut ids = Vec::with_capacity(members.len());
        for (v, ln) in members {
            match tet_index.get(&v) {
                Some(&i) => ids.push(i),
                None if elem_ids.contains(&v) => {}
                None => {
                    return Err(err(
                        ln,
                        format!(
                            "element set `{name}` refers to element {v}, which no *ELEMENT defines"
                        ),
                    ))
                }
            }
        }
        ids.sort_unstable();
        ids.dedup();
        raw.mesh.element_sets.insert(name, ids);
    }
    for (ty, n) in skipped {
        raw.warnings
            .push(format!("skipped {n} *ELEMENT block(s) of type {ty}"));
    }
    Ok(raw)
}

//! Abaqus `.inp` writer for FDEM models: C3D4 solids and COH3D6 cohesive interfaces.

use crate::error::{Error, Result};
use crate::mesh::Point;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// Write an FDEM model as Abaqus `.inp` at `path` (atomically): nodes (coordinates in m),
/// C3D4 solids in element set `SOLIDS` (ids `1..=tets.len()`), COH3D6 interface elements in
/// element set `COHESIVE` (ids following the solids), and the given node sets.
///
/// Each `cohesive` entry is `[b0, b1, b2, t0, t1, t2]`: the bottom face's three nodes, then
/// the top face's three nodes in the same order (`t_k` is the twin of `b_k`), as Abaqus
/// expects; the bottom face's normal (right-hand rule) points towards the top side.
pub fn write_inp_fdem(
    path: &Path,
    points: &[Point],
    tets: &[[usize; 4]],
    cohesive: &[[usize; 6]],
    node_sets: &BTreeMap<String, Vec<usize>>,
) -> Result<()> {
    let n = points.len();
    let bad = |m: String| Error::mesh(path, None, m);
    if let Some(i) = points.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(bad(format!(
            "node {i} has a non-finite coordinate {:?}",
            points[i]
        )));
    }
    let idx = tets
        .iter()
        .flatten()
        .chain(cohesive.iter().flatten())
        .chain(node_sets.values().flatten());
    if let Some(v) = idx.copied().find(|&v| v >= n) {
        return Err(bad(format!(
            "an element or node set refers to node {v}, but there are {n} nodes"
        )));
    }
    let mut s = String::with_capacity(48 * (n + tets.len() + cohesive.len()) + 256);
    let _ = writeln!(
        s,
        "*HEADING\nfdem FDEM model: {n} nodes, {} C3D4, {} COH3D6",
        tets.len(),
        cohesive.len()
    );
    s.push_str("*NODE\n");
    for (i, p) in points.iter().enumerate() {
        let _ = writeln!(s, "{}, {:e}, {:e}, {:e}", i + 1, p[0], p[1], p[2]);
    }
    s.push_str("*ELEMENT, TYPE=C3D4, ELSET=SOLIDS\n");
    for (i, t) in tets.iter().enumerate() {
        let _ = writeln!(
            s,
            "{}, {}, {}, {}, {}",
            i + 1,
            t[0] + 1,
            t[1] + 1,
            t[2] + 1,
            t[3] + 1
        );
    }
    if !cohesive.is_empty() {
        s.push_str("*ELEMENT, TYPE=COH3D6, ELSET=COHESIVE\n");
        for (i, c) in cohesive.iter().enumerate() {
            let _ = write!(s, "{}", tets.len() + i + 1);
            for v in c {
                let _ = write!(s, ", {}", v + 1);
            }
            s.push('\n');
        }
    }
    for (name, ids) in node_sets {
        let _ = writeln!(s, "*NSET, NSET={name}");
        for chunk in ids.chunks(16) {
            let line: Vec<String> = chunk.iter().map(|v| (v + 1).to_string()).collect();
            let _ = writeln!(s, "{}", line.join(", "));
        }
    }
    super::atomic_write_with(path, |w| w.write_all(s.as_bytes()))
}

//! Gmsh MSH 4.1 ascii writer.

use crate::error::Result;
use crate::mesh::TetMesh;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::Path;

/// Write `mesh` as Gmsh MSH 4.1 ascii to `path` (atomically). Coordinates in the mesh's
/// units (m). Each distinct tet tag becomes a volume entity with that physical tag, each
/// distinct triangle tag a surface entity. An element set that is exactly the tets of one
/// tag is written as that tag's `$PhysicalNames` entry (so names read from Gmsh survive a
/// round trip); other sets are not written.
pub fn write_msh41(path: &Path, mesh: &TetMesh) -> Result<()> {
    let mut s = String::with_capacity(64 * (mesh.points.len() + mesh.tets.len()) + 256);
    let vol_tags = distinct(&mesh.tet_tags, mesh.tets.len());
    let surf_tags = distinct(&mesh.triangle_tags, mesh.triangles.len());
    s.push_str("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
    let names = physical_names(mesh);
    if !names.is_empty() {
        let _ = writeln!(s, "$PhysicalNames\n{}", names.len());
        for (tag, name) in &names {
            let _ = writeln!(s, "3 {tag} \"{}\"", name.replace('"', "'"));
        }
        s.push_str("$EndPhysicalNames\n");
    }
    s.push_str("$Entities\n");
    let _ = writeln!(s, "0 0 {} {}", surf_tags.len(), vol_tags.len());
    let (lo, hi) = mesh.bounding_box();
    let bbox = format!(
        "{:e} {:e} {:e} {:e} {:e} {:e}",
        lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
    );
    for (dim_tags, _) in [(&surf_tags, 2), (&vol_tags, 3)] {
        for (e, &t) in dim_tags.iter().enumerate() {
            let phys = if t != 0 { format!("1 {t}") } else { "0".into() };
            let _ = writeln!(s, "{} {bbox} {phys} 0", e + 1);
        }
    }
    s.push_str("$EndEntities\n$Nodes\n");
    let n = mesh.points.len();
    let _ = writeln!(s, "1 {n} 1 {n}\n3 1 0 {n}");
    for i in 1..=n {
        let _ = writeln!(s, "{i}");
    }
    for p in &mesh.points {
        let _ = writeln!(s, "{:e} {:e} {:e}", p[0], p[1], p[2]);
    }
    s.push_str("$EndNodes\n$Elements\n");
    let nel = mesh.tets.len() + mesh.triangles.len();
    let _ = writeln!(s, "{} {nel} 1 {nel}", vol_tags.len() + surf_tags.len());
    let mut id = 1usize;
    for (e, &t) in surf_tags.iter().enumerate() {
        let sel: Vec<usize> = (0..mesh.triangles.len())
            .filter(|&i| mesh.triangle_tags.get(i).copied().unwrap_or(0) == t)
            .collect();
        let _ = writeln!(s, "2 {} 2 {}", e + 1, sel.len());
        for i in sel {
            let [a, b, c] = mesh.triangles[i];
            let _ = writeln!(s, "{id} {} {} {}", a + 1, b + 1, c + 1);
            id += 1;
        }
    }
    for (e, &t) in vol_tags.iter().enumerate() {
        let sel: Vec<usize> = (0..mesh.tets.len())
            .filter(|&i| mesh.tet_tags.get(i).copied().unwrap_or(0) == t)
            .collect();
        let _ = writeln!(s, "3 {} 4 {}", e + 1, sel.len());
        for i in sel {
            let [a, b, c, d] = mesh.tets[i];
            let _ = writeln!(s, "{id} {} {} {} {}", a + 1, b + 1, c + 1, d + 1);
            id += 1;
        }
    }
    s.push_str("$EndElements\n");
    super::atomic_write_with(path, |w| w.write_all(s.as_bytes()))
}

/// (tag, name) for every element set holding exactly the tets of one non-zero tag.
fn physical_names(mesh: &TetMesh) -> Vec<(i64, String)> {
    let mut out = Vec::new();
    if mesh.tet_tags.len() != mesh.tets.len() {
        return out;
    }
    for (name, set) in &mesh.element_sets {
        let Some(&first) = set.first() else { continue };
        let Some(&tag) = mesh.tet_tags.get(first) else {
            continue;
        };
        let mut ids: Vec<usize> = set.clone();
        ids.sort_unstable();
        ids.dedup();
        let want: Vec<usize> = (0..mesh.tets.len())
            .filter(|&i| mesh.tet_tags[i] == tag)
            .collect();
        if tag != 0 && ids == want && !out.iter().any(|(t, _)| *t == tag) {
            out.push((tag, name.clone()));
        }
    }
    out
}

/// Distinct tag values (0 standing for "no tag" when `tags` is empty), sorted.
fn distinct(tags: &[i64], n: usize) -> Vec<i64> {
    if n == 0 {
        return Vec::new();
    }
    if tags.is_empty() {
        return vec![0];
    }
    let set: BTreeSet<i64> = tags.iter().copied().collect();
    set.into_iter().collect()
}

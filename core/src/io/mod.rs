//! Mesh file formats (meshio-compatible) and result output.
//!
//! Readers: [`read_mesh`] (Gmsh `.msh` 2.2/4.1, `.vtu`, Abaqus `.inp`, Medit `.mesh`,
//! TetGen `.node`/`.ele`) to a validated [`TetMesh`]; [`read_surface`] (STL, OBJ, PLY, OFF)
//! to a [`SurfaceMesh`], with [`surface_report`] for open and non-manifold edges.
//! Writers: [`write_vtu`] with [`VtuData`], [`PvdWriter`], [`write_msh41`],
//! [`write_inp_fdem`], [`write_stl`].
//!
//! Every writer goes through [`atomic_write`]: a run that dies mid-write never leaves a
//! half-written file under the final name. Every reader returns [`Error::Mesh`] naming the
//! file and the line or byte offset on bad input; none panics.

mod abaqus;
mod abaqus_write;
mod atomic;
mod base64;
mod cursor;
mod gmsh;
mod gmsh_write;
mod medit;
mod obj;
mod off;
mod ply;
mod pvd;
mod stl;
mod tetgen;
mod validate;
mod vtu;
mod vtu_binary;
mod vtu_read;
mod xml;

pub use abaqus_write::write_inp_fdem;
pub use atomic::{atomic_write, atomic_write_with};
pub use gmsh_write::write_msh41;
pub use pvd::PvdWriter;
pub use stl::write_stl;
pub use validate::{surface_report, SurfaceCheck, DEGENERATE_REL_VOLUME};
pub use vtu::{vtu_bytes, write_vtu, DataArray, Values, VtuData, VtuFormat};
pub use vtu_read::read_vtu;

use crate::error::{Error, Result};
use crate::mesh::{SurfaceMesh, TetMesh};
use std::path::{Path, PathBuf};

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// Read a tetrahedral mesh, chosen by extension: `.msh`, `.vtu`, `.inp`, `.mesh`, `.node`
/// or `.ele` (TetGen: the sibling file with the other extension is read too).
///
/// `scale` multiplies every coordinate (1e-3 for a mesh in mm; 1 for one in m). The mesh
/// is validated: out-of-range indices, non-finite coordinates and degenerate tets are
/// errors; inverted tets are re-oriented and unreferenced nodes dropped, each with a
/// warning in the returned list.
pub fn read_mesh(path: &Path, scale: f64) -> Result<(TetMesh, Vec<String>)> {
    let ext = extension(path);
    if ext == "node" || ext == "ele" {
        let node = path.with_extension("node");
        let ele = path.with_extension("ele");
        let raw = tetgen::parse(&node, &read_bytes(&node)?, &ele, &read_bytes(&ele)?)?;
        return validate::finish(path, raw, scale);
    }
    parse_mesh(path, &read_bytes(path)?, scale)
}

/// Parse mesh bytes as [`read_mesh`] would read the file `name` (format chosen by its
/// extension; TetGen needs two files and is not handled here).
pub fn parse_mesh(name: &Path, data: &[u8], scale: f64) -> Result<(TetMesh, Vec<String>)> {
    let raw = match extension(name).as_str() {
        "msh" => gmsh::parse(name, data)?,
        "vtu" => vtu_read::parse(name, data)?,
        "inp" => abaqus::parse(name, data)?,
        "mesh" => medit::parse(name, data)?,
        e => return Err(unknown(name, e, "msh, vtu, inp, mesh, node, ele")),
    };
    validate::finish(name, raw, scale)
}

/// Parse a TetGen `.node` / `.ele` pair given as bytes (paths name them in messages);
/// `scale` as in [`read_mesh`].
pub fn parse_tetgen(
    node: (&Path, &[u8]),
    ele: (&Path, &[u8]),
    scale: f64,
) -> Result<(TetMesh, Vec<String>)> {
    let raw = tetgen::parse(node.0, node.1, ele.0, ele.1)?;
    validate::finish(ele.0, raw, scale)
}

fn unknown(path: &Path, ext: &str, known: &str) -> Error {
    Error::mesh(
        PathBuf::from(path),
        None,
        format!("unknown mesh extension `.{ext}`; expected one of {known}"),
    )
}

/// Read a triangulated surface by extension: `.stl` (ascii or binary), `.obj`, `.ply`
/// (ascii or binary), `.off`. `scale` multiplies every coordinate. Indices and coordinates
/// are checked; open or non-manifold edges are logged as warnings (see [`surface_report`]).
pub fn read_surface(path: &Path, scale: f64) -> Result<SurfaceMesh> {
    let s = parse_surface(path, &read_bytes(path)?, scale)?;
    let r = surface_report(&s);
    if !r.is_watertight() {
        log::warn!(
            "{}: surface has {} open, {} non-manifold and {} misoriented edges, {} degenerate triangles",
            path.display(),
            r.open_edges.len(),
            r.nonmanifold_edges.len(),
            r.misoriented_edges.len(),
            r.degenerate_triangles.len()
        );
    }
    Ok(s)
}

/// Parse surface bytes as [`read_surface`] would read the file `name`.
pub fn parse_surface(name: &Path, data: &[u8], scale: f64) -> Result<SurfaceMesh> {
    let s = match extension(name).as_str() {
        "stl" => stl::parse(name, data)?,
        "obj" => obj::parse(name, data)?,
        "ply" => ply::parse(name, data)?,
        "off" => off::parse(name, data)?,
        e => return Err(unknown(name, e, "stl, obj, ply, off")),
    };
    validate::finish_surface(name, s, scale)
}

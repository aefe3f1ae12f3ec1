//! Meshing a closed surface with Gmsh, run as a separate process (optional).
//!
//! Gmsh (GPL) is never linked: fdem writes the surface as binary STL and a small `.geo`
//! script into a fresh temporary folder, runs Gmsh on it and reads the MSH 4.1 file back
//! with [`crate::io::read_mesh`] (which validates and re-orients). The surface
//! triangulation is kept as the boundary of the tet mesh; `h` caps the interior element
//! size. Any closed, manifold surface works, star-shaped or not.
//!
//! Gmsh is found, in this order, as ([`find_gmsh`]):
//! 1. the program named by the environment variable `FDEM_GMSH`;
//! 2. a `gmsh` program on `PATH` that answers `gmsh --version`;
//! 3. the Python package `gmsh` (PyPI wheel), imported by the interpreter named by
//!    `FDEM_PYTHON`, else `python3`, else `python` on `PATH`.

use super::{SurfaceMesh, TetMesh};
use crate::error::{Error, Result};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

/// How to run Gmsh.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Gmsh {
    /// The `gmsh` program.
    Program(PathBuf),
    /// A Python interpreter that can `import gmsh`.
    Python(PathBuf),
}

/// The message when Gmsh cannot be found (tests match on its start).
pub const NOT_INSTALLED: &str = "gmsh is not installed";

fn runs(cmd: &Path, args: &[&str]) -> bool {
    Command::new(cmd)
        .args(args)
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

fn on_path(name: &str, path_var: Option<&OsString>) -> Option<PathBuf> {
    let pv = path_var?;
    std::env::split_paths(pv)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// Find Gmsh with an explicit environment (`fdem_gmsh` = `FDEM_GMSH`, `path_var` = `PATH`,
/// `fdem_python` = `FDEM_PYTHON`), in the order of the module docs. Fails with a message
/// starting with [`NOT_INSTALLED`] that says what was tried.
pub fn find_gmsh_in(
    fdem_gmsh: Option<OsString>,
    path_var: Option<OsString>,
    fdem_python: Option<OsString>,
) -> Result<Gmsh> {
    let mut tried = Vec::new();
    if let Some(p) = fdem_gmsh {
        let p = PathBuf::from(p);
        if runs(&p, &["--version"]) {
            return Ok(Gmsh::Program(p));
        }
        tried.push(format!("FDEM_GMSH = {} (does not run)", p.display()));
    }
    match on_path("gmsh", path_var.as_ref()) {
        Some(p) if runs(&p, &["--version"]) => return Ok(Gmsh::Program(p)),
        Some(p) => tried.push(format!("{} (does not run `--version`)", p.display())),
        None => tried.push("no `gmsh` program on PATH".into()),
    }
    let mut pythons: Vec<PathBuf> = Vec::new();
    if let Some(p) = fdem_python {
        pythons.push(PathBuf::from(p));
    }
    for name in ["python3", "python"] {
        if let Some(p) = on_path(name, path_var.as_ref()) {
            pythons.push(p);
        }
    }
    for py in pythons {
        if runs(&py, &["-c", "import gmsh"]) {
            return Ok(Gmsh::Python(py));
        }
        tried.push(format!("{} cannot `import gmsh`", py.display()));
    }
    Err(Error::Other(format!(
        "{NOT_INSTALLED}: mesher = \"gmsh\" needs the `gmsh` program on PATH (or named by \
         FDEM_GMSH) or the Python package (`pip install gmsh`, used through FDEM_PYTHON or \
         python3); tried: {}. Use mesher = \"builtin\" for star-shaped grains",
        tried.join("; ")
    )))
}

/// Find Gmsh from the process environment (see the module docs).
pub fn find_gmsh() -> Result<Gmsh> {
    find_gmsh_in(
        std::env::var_os("FDEM_GMSH"),
        std::env::var_os("PATH"),
        std::env::var_os("FDEM_PYTHON"),
    )
}

fn geo_script(stl: &str, h: f64) -> String {
    format!(
        "// written by fdem: tet mesh of a closed surface\n\
         Merge \"{stl}\";\n\
         Surface Loop(1) = {{1}};\n\
         Volume(1) = {{1}};\n\
         Physical Surface(1) = {{1}};\n\
         Physical Volume(1) = {{1}};\n\
         Mesh.MeshSizeMax = {h:e};\n\
         Mesh.Optimize = 1;\n\
         Mesh.MshFileVersion = 4.1;\n\
         Mesh.Binary = 0;\n"
    )
}

static COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Tet mesh \[m\] of the body enclosed by the closed surface `surface` \[m\], by Gmsh with
/// interior element size at most `h` \[m\]. Gmsh's log is kept in the error on failure.
pub fn mesh_with_gmsh(surface: &SurfaceMesh, h: f64, gmsh: &Gmsh) -> Result<TetMesh> {
    if !(h.is_finite() && h > 0.0) {
        return Err(Error::Model(format!(
            "mesh.h = {}: must be a finite length > 0 [m]",
            crate::error::Num(h)
        )));
    }
    let dir = std::env::temp_dir().join(format!(
        "fdem-gmsh-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let result = run_in(&dir, surface, h, gmsh);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn run_in(dir: &Path, surface: &SurfaceMesh, h: f64, gmsh: &Gmsh) -> Result<TetMesh> {
    let stl = dir.join("surface.stl");
    crate::io::write_stl(&stl, surface)?;
    let geo = dir.join("grain.geo");
    crate::io::atomic_write(&geo, geo_script("surface.stl", h).as_bytes())?;
    let msh = dir.join("grain.msh");
    let out = match gmsh {
        Gmsh::Program(p) => Command::new(p)
            .current_dir(dir)
            .args(["grain.geo", "-3", "-o", "grain.msh"])
            .output(),
        Gmsh::Python(py) => Command::new(py)
            .current_dir(dir)
            .args([
                "-c",
                "import gmsh, sys\n\
                 gmsh.initialize()\n\
                 gmsh.option.setNumber('General.Terminal', 1)\n\
                 gmsh.open('grain.geo')\n\
                 gmsh.model.mesh.generate(3)\n\
                 gmsh.write('grain.msh')\n\
                 gmsh.finalize()\n",
            ])
            .output(),
    }
    .map_err(|e| Error::Other(format!("cannot start gmsh ({gmsh:?}): {e}")))?;
    let log =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    let tail: String = {
        let lines: Vec<&str> = log.lines().collect();
        lines[lines.len().saturating_sub(12)..].join("\n")
    };
    if !out.status.success() || !msh.is_file() {
        return Err(Error::Other(format!(
            "gmsh ({gmsh:?}) failed to mesh the surface ({} triangles, h = {h:e} m), exit {}; \
             its last output:\n{tail}",
            surface.triangles.len(),
            out.status
        )));
    }
    let (mesh, warnings) = crate::io::read_mesh(&msh, 1.0)?;
    for w in warnings {
        log::warn!("gmsh mesh: {w}");
    }
    if mesh.tets.is_empty() {
        return Err(Error::Other(format!(
            "gmsh ({gmsh:?}) produced no tetrahedra (is the surface closed?); its last \
             output:\n{tail}"
        )));
    }
    Ok(mesh)
}

//! Interoperability with the real meshio (5.3.5) and VTK's own XML readers, through
//! `scripts/meshio_check.py`, run with the Python named by `FDEM_PYTHON` (a venv with
//! meshio and vtk). Without `FDEM_PYTHON` the tests skip with a notice, except under CI
//! (env `CI` set), where they fail.
//!
//! Coordinates are compared exactly: fdem writes binary f64 or shortest round-trip text,
//! meshio writes binary f64 or `%.16e` (17 significant digits, which round-trips every f64).

use fdem_core::io::{self, Values, VtuData, VtuFormat};
use fdem_core::mesh::TetMesh;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

fn python() -> Option<PathBuf> {
    match std::env::var_os("FDEM_PYTHON") {
        Some(p) => Some(PathBuf::from(p)),
        None if std::env::var_os("CI").is_some() => panic!(
            "FDEM_PYTHON is not set: CI must provide a Python with meshio and vtk \
             (pip install meshio==5.3.5 vtk) and set FDEM_PYTHON to it"
        ),
        None => {
            eprintln!("skipping meshio/VTK interop test: FDEM_PYTHON is not set");
            None
        }
    }
}

fn script(py: &Path, args: &[&str]) -> Value {
    let s = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/meshio_check.py");
    let out = Command::new(py)
        .arg(&s)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{}: {e}", py.display()));
    assert!(
        out.status.success(),
        "meshio_check.py {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let last = text.lines().last().unwrap_or("{}");
    serde_json::from_str(last).unwrap_or_else(|e| panic!("{e}: {last}"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fdem-io-meshio-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn sphere(name: &str) -> TetMesh {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/meshes")
        .join(name);
    io::read_mesh(&p, 1.0).unwrap().0
}

fn floats(v: &Value) -> Vec<f64> {
    let mut out = Vec::new();
    fn walk(v: &Value, out: &mut Vec<f64>) {
        match v {
            Value::Array(a) => a.iter().for_each(|x| walk(x, out)),
            Value::Number(n) => out.push(n.as_f64().unwrap()),
            // The script writes floats as Python reprs: Rust's parser is exact.
            Value::String(s) => out.push(s.parse().unwrap_or_else(|_| panic!("not a float: {s}"))),
            _ => panic!("not a number: {v}"),
        }
    }
    walk(v, &mut out);
    out
}

/// Assert equal sequences, reporting the first difference only (the arrays are long).
#[track_caller]
fn same<T: PartialEq + std::fmt::Debug>(a: &[T], b: &[T], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    if let Some(i) = (0..a.len()).find(|&i| a[i] != b[i]) {
        panic!("{what}: first difference at {i}: {:?} vs {:?}", a[i], b[i]);
    }
}

fn ints(v: &Value) -> Vec<usize> {
    floats(v).into_iter().map(|x| x as usize).collect()
}

/// The cell block of `ty` in a `read` answer.
fn block<'a>(r: &'a Value, ty: &str) -> (usize, &'a Value) {
    let cells = r["cells"].as_array().unwrap();
    let i = cells
        .iter()
        .position(|c| c["type"] == ty)
        .unwrap_or_else(|| panic!("no {ty} block in {cells:?}"));
    (i, &cells[i]["data"])
}

fn sample_data(m: &TetMesh) -> VtuData {
    let mut d = VtuData::from_mesh(m);
    let n = m.points.len();
    let c = d.num_cells();
    d.point_array(
        "displacement",
        3,
        Values::F64((0..3 * n).map(|i| (i as f64 * 0.37).cos() * 1e-6).collect()),
    );
    d.point_array(
        "node_id",
        1,
        Values::I64((0..n as i64).map(|i| i * 1_000_000_007).collect()),
    );
    d.cell_array(
        "damage",
        1,
        Values::F64((0..c).map(|i| (i % 7) as f64 / 7.0).collect()),
    );
    d.cell_array(
        "stress_diag",
        3,
        Values::F64((0..3 * c).map(|i| -(i as f64) * 1.5e6).collect()),
    );
    d.cell_array(
        "grain",
        1,
        Values::I32((0..c as i32).map(|i| i % 5 - 2).collect()),
    );
    d
}

fn values(a: &Values) -> Vec<f64> {
    (0..a.len()).map(|i| a.get_f64(i)).collect()
}

#[test]
fn fdem_vtu_is_read_by_meshio_and_vtk() {
    let Some(py) = python() else { return };
    let m = sphere("sphere_h150um.msh");
    let d = sample_data(&m);
    for fmt in [VtuFormat::Binary, VtuFormat::Ascii] {
        let p = tmp(&format!("fdem_{fmt:?}.vtu"));
        io::write_vtu(&p, &d, fmt).unwrap();
        let ps = p.to_str().unwrap();
        let r = script(&py, &["read", ps]);
        same(
            &floats(&r["points"]),
            &d.points.iter().flatten().copied().collect::<Vec<_>>(),
            "floats &r[points]",
        );
        let (it, tets) = block(&r, "tetra");
        same(
            &ints(tets),
            &d.tets.iter().flatten().copied().collect::<Vec<_>>(),
            "ints tets",
        );
        let (itri, tris) = block(&r, "triangle");
        same(
            &ints(tris),
            &d.triangles.iter().flatten().copied().collect::<Vec<_>>(),
            "ints tris",
        );
        let nt = d.tets.len();
        for a in &d.cell_data {
            let v = values(&a.values);
            let c = a.components;
            same(&floats(&r["cell_data"][&a.name][it]), &v[..c * nt], &a.name);
            same(
                &floats(&r["cell_data"][&a.name][itri]),
                &v[c * nt..],
                &a.name,
            );
        }
        for a in &d.point_data {
            same(
                &floats(&r["point_data"][&a.name]),
                &values(&a.values),
                &a.name,
            );
        }
        // VTK's own reader: same points, cells in file order, arrays with their types.
        let v = script(&py, &["vtk-read", ps]);
        same(
            &floats(&v["points"]),
            &floats(&r["points"]),
            "floats &v[points]",
        );
        let cells = v["cells"].as_array().unwrap();
        assert_eq!(cells.len(), d.num_cells());
        for (k, t) in d.tets.iter().enumerate() {
            assert_eq!(cells[k]["type"], 10);
            same(
                &ints(&cells[k]["points"]),
                t.as_ref(),
                "ints &cells[k][points]",
            );
        }
        for (k, t) in d.triangles.iter().enumerate() {
            assert_eq!(cells[nt + k]["type"], 5);
            same(
                &ints(&cells[nt + k]["points"]),
                t.as_ref(),
                "ints &cells[nt + k][points]",
            );
        }
        for (arrays, key) in [(&d.point_data, "point_data"), (&d.cell_data, "cell_data")] {
            for a in arrays.iter() {
                let got = &v[key][&a.name];
                assert_eq!(got["components"], a.components, "{}", a.name);
                same(&floats(&got["values"]), &values(&a.values), &a.name);
                let ty = got["vtk_type"].as_str().unwrap();
                let want: &[&str] = match a.values {
                    Values::F64(_) => &["double"],
                    Values::I64(_) => &["long long", "long", "vtkIdType"],
                    Values::I32(_) => &["int"],
                };
                assert!(want.contains(&ty), "{}: {ty}", a.name);
            }
        }
    }
}

#[test]
fn fdem_pvd_series_is_read_by_vtk() {
    let Some(py) = python() else { return };
    let m = sphere("sphere_h150um.msh");
    let dir = tmp("series");
    let mut pvd = io::PvdWriter::new(dir.join("run.pvd"));
    let times = [0.0, 2.5e-7, 5e-7];
    for (k, t) in times.iter().enumerate() {
        let mut d = VtuData::new(m.points.clone(), m.tets[..100 * (k + 1)].to_vec());
        d.point_array("t", 1, Values::F64(vec![*t; m.points.len()]));
        let f = dir.join(format!("snap_{k:04}.vtu"));
        io::write_vtu(&f, &d, VtuFormat::Binary).unwrap();
        pvd.add(*t, &f).unwrap();
        // After every add the series on disk is complete and readable.
        let r = script(&py, &["vtk-pvd", dir.join("run.pvd").to_str().unwrap()]);
        let steps = r["steps"].as_array().unwrap();
        assert_eq!(steps.len(), k + 1);
        for (j, s) in steps.iter().enumerate() {
            assert_eq!(s["time"].as_f64().unwrap(), times[j]);
            assert_eq!(s["num_points"], m.points.len());
            assert_eq!(s["num_cells"], 100 * (j + 1));
        }
    }
}

#[test]
fn fdem_msh41_and_inp_are_read_by_meshio() {
    let Some(py) = python() else { return };
    let mut m = sphere("sphere_h150um.msh");
    // Two regions: tag 1 and 2 by the sign of x, so the entity split is exercised.
    for i in 0..m.tets.len() {
        let x = m.tets[i].iter().map(|&v| m.points[v][0]).sum::<f64>();
        m.tet_tags[i] = if x < 0.0 { 2 } else { 1 };
    }
    let p = tmp("fdem.msh");
    io::write_msh41(&p, &m).unwrap();
    let r = script(&py, &["read", p.to_str().unwrap()]);
    same(
        &floats(&r["points"]),
        &m.points.iter().flatten().copied().collect::<Vec<_>>(),
        "floats &r[points]",
    );
    // meshio returns one tetra block per entity (tag 1, then tag 2), in the file's order.
    let cells = r["cells"].as_array().unwrap();
    let mut got_tets = Vec::new();
    let mut got_tags = Vec::new();
    for (i, c) in cells.iter().enumerate() {
        if c["type"] == "tetra" {
            got_tets.extend(ints(&c["data"]));
            got_tags.extend(
                floats(&r["cell_data"]["gmsh:physical"][i])
                    .into_iter()
                    .map(|x| x as i64),
            );
        }
    }
    let mut want: Vec<(i64, [usize; 4])> = m
        .tet_tags
        .iter()
        .copied()
        .zip(m.tets.iter().copied())
        .collect();
    want.sort_by_key(|w| w.0);
    assert_eq!(got_tets, want.iter().flat_map(|w| w.1).collect::<Vec<_>>());
    assert_eq!(got_tags, want.iter().map(|w| w.0).collect::<Vec<_>>());
    let (_, tris) = block(&r, "triangle");
    same(
        &ints(tris),
        &m.triangles.iter().flatten().copied().collect::<Vec<_>>(),
        "ints tris",
    );

    // Abaqus FDEM model: a cohesive element on each of the first 20 interior facets of
    // the mesh, between its nodes and fresh duplicates (indices only matter here).
    let n = m.points.len();
    let mut pts = m.points.clone();
    let mut coh = Vec::new();
    for (k, t) in m.tets.iter().take(20).enumerate() {
        let _ = k;
        let top: Vec<usize> = (0..3)
            .map(|j| {
                pts.push(m.points[t[j]]);
                pts.len() - 1
            })
            .collect();
        coh.push([t[0], t[1], t[2], top[0], top[1], top[2]]);
    }
    let mut sets = std::collections::BTreeMap::new();
    sets.insert("SURF".to_string(), m.node_sets["surface"].clone());
    let p = tmp("fdem.inp");
    io::write_inp_fdem(&p, &pts, &m.tets, &coh, &sets).unwrap();
    let r = script(&py, &["read", p.to_str().unwrap()]);
    same(
        &floats(&r["points"]),
        &pts.iter().flatten().copied().collect::<Vec<_>>(),
        "floats &r[points]",
    );
    let (_, tets) = block(&r, "tetra");
    same(
        &ints(tets),
        &m.tets.iter().flatten().copied().collect::<Vec<_>>(),
        "ints tets",
    );
    let (iw, wedges) = block(&r, "wedge");
    same(
        &ints(wedges),
        &coh.iter().flatten().copied().collect::<Vec<_>>(),
        "ints wedges",
    );
    same(
        &ints(&r["cell_sets"]["COHESIVE"][iw]),
        &(0..coh.len()).collect::<Vec<_>>(),
        "ints &r[cell_sets][COHESIVE][iw]",
    );
    same(
        &ints(&r["point_sets"]["SURF"]),
        &m.node_sets["surface"],
        "ints &r[point_sets][SURF]",
    );
    assert!(n < pts.len());
}

/// The sphere as a meshio spec: triangles, tets, physical tags (tets: 1 + id % 3).
fn spec(m: &TetMesh, with_tris: bool, tag_name: &str) -> Value {
    let tet_tags: Vec<i64> = (0..m.tets.len() as i64).map(|i| 1 + i % 3).collect();
    let mut cells = vec![];
    let mut data = vec![];
    if with_tris {
        cells.push(json!({"type": "triangle", "data": m.triangles}));
        data.push(json!(vec![7; m.triangles.len()]));
    }
    cells.push(json!({"type": "tetra", "data": m.tets}));
    data.push(json!(tet_tags));
    let mut cd = serde_json::Map::new();
    if !tag_name.is_empty() {
        cd.insert(tag_name.into(), Value::Array(data.clone()));
        if tag_name == "gmsh:physical" {
            cd.insert("gmsh:geometrical".into(), Value::Array(data));
        }
    }
    json!({"points": m.points, "cells": cells, "cell_data": cd})
}

#[test]
fn meshio_files_are_read_by_fdem() {
    let Some(py) = python() else { return };
    for name in ["sphere_h150um.msh", "sphere_h75um.msh"] {
        let m = sphere(name);
        let tags: Vec<i64> = (0..m.tets.len() as i64).map(|i| 1 + i % 3).collect();
        let dir = tmp(name.trim_end_matches(".msh"));
        std::fs::create_dir_all(&dir).unwrap();
        let d = dir.to_str().unwrap();
        // (spec, jobs, expect triangles, expect tags)
        let groups: [(Value, Vec<&str>, bool, bool); 4] = [
            (
                spec(&m, true, "gmsh:physical"),
                vec![
                    "vtu:ascii:a.vtu",
                    "vtu:binary:zlib.vtu",
                    "vtu:binary-raw:raw32.vtu",
                    "vtu:binary-u64:raw64.vtu",
                    "gmsh22:ascii:a22.msh",
                    "gmsh22:binary:b22.msh",
                ],
                true,
                true,
            ),
            // meshio's 4.1 writer needs one cell type unless nodes carry entity tags.
            (
                spec(&m, false, "gmsh:physical"),
                vec!["gmsh:ascii:a41.msh", "gmsh:binary:b41.msh"],
                false,
                false,
            ),
            (
                spec(&m, true, "medit:ref"),
                vec!["medit:ascii:m.mesh"],
                true,
                true,
            ),
            (
                spec(&m, false, ""),
                vec!["abaqus:ascii:a.inp", "tetgen:ascii:t.node"],
                false,
                false,
            ),
        ];
        for (k, (sp, jobs, tris, tagged)) in groups.iter().enumerate() {
            let sp_path = dir.join(format!("spec{k}.json"));
            std::fs::write(&sp_path, sp.to_string()).unwrap();
            let mut args = vec!["write-many", sp_path.to_str().unwrap(), d];
            args.extend(jobs.iter().copied());
            script(&py, &args);
            for job in jobs {
                let file = dir.join(job.rsplit(':').next().unwrap());
                let file = if file.extension().unwrap() == "node" {
                    file.with_extension("ele")
                } else {
                    file
                };
                let (r, w) = io::read_mesh(&file, 1.0).unwrap_or_else(|e| panic!("{job}: {e}"));
                assert!(w.is_empty(), "{job}: {w:?}");
                if job.starts_with("vtu:ascii") {
                    // meshio writes ascii VTU with `%.11e` (12 significant digits): the
                    // rounding error is at most half a unit of the 12th digit, 5e-12 relative.
                    for (a, b) in r.points.iter().flatten().zip(m.points.iter().flatten()) {
                        assert!((a - b).abs() <= 5e-12 * b.abs(), "{job}: {a} vs {b}");
                    }
                } else {
                    assert_eq!(r.points, m.points, "{name} {job}");
                }
                assert_eq!(r.tets, m.tets, "{name} {job}");
                assert_eq!(
                    r.triangles.len(),
                    if *tris { m.triangles.len() } else { 0 },
                    "{job}"
                );
                if *tris {
                    assert_eq!(r.triangles, m.triangles, "{job}");
                }
                if *tagged {
                    assert_eq!(r.tet_tags, tags, "{name} {job}");
                }
            }
        }
    }
}

//! Readers against fixtures written by independent writers (meshio 5.3.5 and VTK 9.7, see
//! `scripts/meshio_check.py fixtures`), against the repo's reference spheres, and
//! round trips through fdem's own writers.

use fdem_core::io::{self, Values, VtuData, VtuFormat};
use fdem_core::mesh::{SurfaceMesh, TetMesh};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn sphere(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/meshes")
        .join(name)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fdem-io-readers-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// The unit cube the fixtures describe (cube.json, written by the same script).
struct Cube {
    points: Vec<[f64; 3]>,
    tets: Vec<[usize; 4]>,
    triangles: Vec<[usize; 3]>,
    tet_tags: Vec<i64>,
    tri_tags: Vec<i64>,
}

fn cube() -> Cube {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data("cube.json")).unwrap()).unwrap();
    let arr = |v: &serde_json::Value| -> Vec<Vec<f64>> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|r| {
                r.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect()
    };
    let points = arr(&v["points"])
        .into_iter()
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    let tris = arr(&v["cells"][0]["data"]);
    let tets = arr(&v["cells"][1]["data"]);
    let tags = arr(&v["cell_data"]["gmsh:physical"]);
    Cube {
        points,
        tets: tets
            .iter()
            .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize, t[3] as usize])
            .collect(),
        triangles: tris
            .iter()
            .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
            .collect(),
        tri_tags: tags[0].iter().map(|&x| x as i64).collect(),
        tet_tags: tags[1].iter().map(|&x| x as i64).collect(),
    }
}

fn read(name: &str) -> (TetMesh, Vec<String>) {
    io::read_mesh(&data(name), 1.0).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn every_fixture_reads_as_the_cube() {
    let c = cube();
    // (file, has triangles, tet tags expected, triangle tags expected)
    type Case = (&'static str, bool, Option<Vec<i64>>, Option<Vec<i64>>);
    let cases: &[Case] = &[
        (
            "cube_22_ascii.msh",
            true,
            Some(c.tet_tags.clone()),
            Some(c.tri_tags.clone()),
        ),
        (
            "cube_22_bin.msh",
            true,
            Some(c.tet_tags.clone()),
            Some(c.tri_tags.clone()),
        ),
        // meshio's 4.1 writer puts every tet on one volume entity with physical tag 1 (its
        // $Entities lists only that volume), so that is what the file says.
        ("cube_41_ascii.msh", true, Some(vec![1; 6]), None),
        ("cube_41_bin.msh", true, Some(vec![1; 6]), None),
        (
            "cube_ascii.vtu",
            true,
            Some(c.tet_tags.clone()),
            Some(c.tri_tags.clone()),
        ),
        (
            "cube_zlib.vtu",
            true,
            Some(c.tet_tags.clone()),
            Some(c.tri_tags.clone()),
        ),
        (
            "cube_raw32.vtu",
            true,
            Some(c.tet_tags.clone()),
            Some(c.tri_tags.clone()),
        ),
        (
            "cube_raw64.vtu",
            true,
            Some(c.tet_tags.clone()),
            Some(c.tri_tags.clone()),
        ),
        (
            "cube_vtk_appended-raw.vtu",
            true,
            Some(c.tet_tags.clone()),
            Some(c.tri_tags.clone()),
        ),
        (
            "cube_vtk_appended-base64.vtu",
            true,
            Some(c.tet_tags.clone()),
            Some(c.tri_tags.clone()),
        ),
        (
            "cube_vtk_appended-zlib.vtu",
            true,
            Some(c.tet_tags.clone()),
            Some(c.tri_tags.clone()),
        ),
        (
            "cube_vtk_binary-zlib.vtu",
            true,
            Some(c.tet_tags.clone()),
            Some(c.tri_tags.clone()),
        ),
        (
            "cube.mesh",
            true,
            Some(c.tet_tags.clone()),
            Some(c.tri_tags.clone()),
        ),
        ("cube.inp", false, None, None),
        ("cube.node", false, None, None),
        ("cube.ele", false, None, None),
    ];
    for (name, tris, tet_tags, tri_tags) in cases {
        let (m, warnings) = read(name);
        assert_eq!(m.points, c.points, "{name}: points");
        assert_eq!(m.tets, c.tets, "{name}: tets");
        assert!(warnings.is_empty(), "{name}: {warnings:?}");
        // Six Kuhn tets tile the unit cube: total volume 1 (exact up to rounding).
        assert!(
            (m.volume() - 1.0).abs() < 1e-14,
            "{name}: volume {}",
            m.volume()
        );
        if *tris {
            assert_eq!(m.triangles, c.triangles, "{name}: triangles");
        } else {
            assert!(m.triangles.is_empty(), "{name}");
        }
        match tet_tags {
            Some(t) => assert_eq!(&m.tet_tags, t, "{name}: tet tags"),
            None => assert!(m.tet_tags.is_empty(), "{name}: no tags expected"),
        }
        if let Some(t) = tri_tags {
            assert_eq!(&m.triangle_tags, t, "{name}: triangle tags");
        }
    }
}

#[test]
fn scale_multiplies_coordinates() {
    let (m, _) = io::read_mesh(&data("cube_22_ascii.msh"), 1e-3).unwrap();
    // Volume scales with the cube of the factor: 1 mm^3 = 1e-9 m^3.
    assert!((m.volume() - 1e-9).abs() < 1e-23);
    assert!(io::read_mesh(&data("cube_22_ascii.msh"), -1.0).is_err());
}

/// Volume of the polyhedral sphere mesh against 4/3 pi r^3. With every boundary node on
/// the sphere, the mesh is inscribed: the deficit is positive. Per boundary triangle i
/// (area A, circumradius a, plane at distance d = sqrt(r^2 - a^2) from the centre), the
/// sphere sector over it has volume Omega r^3 / 3 with Omega <= A / d^2 (central projection
/// of a plane triangle at distance >= d onto the unit sphere), and the mesh holds the
/// pyramid A d / 3; so the deficit is at most sum A (r^3 - d^3) / (3 d^2), a rigorous bound
/// computed from the mesh itself (here about 1.35 times the actual deficit).
fn check_sphere(m: &TetMesh) {
    use fdem_core::mesh::{cross, norm, sub};
    let r = 0.5e-3;
    let exact = 4.0 / 3.0 * PI * r * r * r;
    let deficit = exact - m.volume();
    let mut bound = 0.0;
    for t in &m.triangles {
        let [p, q, s] = t.map(|i| m.points[i]);
        for v in [p, q, s] {
            // Boundary nodes on the sphere to the file's 16 significant digits.
            assert!((norm(&v) - r).abs() < 1e-12 * r);
        }
        let area = 0.5 * norm(&cross(&sub(&q, &p), &sub(&s, &p)));
        let a = norm(&sub(&q, &p)) * norm(&sub(&s, &q)) * norm(&sub(&p, &s)) / (4.0 * area);
        let d = (r * r - a * a).sqrt();
        bound += area * (r * r * r - d * d * d) / (3.0 * d * d);
    }
    assert!(
        deficit > 0.0 && deficit < bound,
        "deficit {deficit}, bound {bound}"
    );
    eprintln!(
        "sphere volume deficit {:.4} %, bound {:.4} %",
        100.0 * deficit / exact,
        100.0 * bound / exact
    );
    // Every node inside the sphere (1e-12 relative: the file's 16 digits).
    for p in &m.points {
        assert!(fdem_core::mesh::norm(p) <= r * (1.0 + 1e-12));
    }
    // The listed triangles form a closed, consistently oriented surface of genus 0
    // (Euler: V - E + F = 2).
    let s = boundary(m);
    let rep = io::surface_report(&s);
    assert!(rep.is_watertight(), "{rep:?}");
    let used: std::collections::BTreeSet<usize> = s.triangles.iter().flatten().copied().collect();
    let f = s.triangles.len() as i64;
    assert_eq!(used.len() as i64 - 3 * f / 2 + f, 2);
}

fn boundary(m: &TetMesh) -> SurfaceMesh {
    SurfaceMesh {
        points: m.points.clone(),
        triangles: m.triangles.clone(),
    }
}

#[test]
fn reference_sphere_h150() {
    let (m, w) = io::read_mesh(&sphere("sphere_h150um.msh"), 1.0).unwrap();
    assert_eq!(
        (m.points.len(), m.tets.len(), m.triangles.len()),
        (258, 898, 380)
    );
    assert!(w.is_empty(), "{w:?}");
    check_sphere(&m);
    // $PhysicalNames: 3 "body" (tag 1) holds every tet, 2 "surface" the boundary nodes.
    assert_eq!(m.element_sets["body"].len(), 898);
    let used: std::collections::BTreeSet<usize> = m.triangles.iter().flatten().copied().collect();
    assert_eq!(m.node_sets["surface"], used.into_iter().collect::<Vec<_>>());
}

#[test]
fn reference_sphere_h75() {
    let (m, _) = io::read_mesh(&sphere("sphere_h75um.msh"), 1.0).unwrap();
    check_sphere(&m);
    // Halving h should roughly multiply the tet count by 8; at least by 4.
    assert!(m.tets.len() > 4 * 898);
}

/// The sphere through every fdem writer and back through the matching reader.
#[test]
fn sphere_round_trips_through_fdem_writers() {
    let (m, _) = io::read_mesh(&sphere("sphere_h150um.msh"), 1.0).unwrap();
    // MSH 4.1 ascii: Rust's `{:e}` prints the shortest representation that parses back
    // to the same f64, so the round trip is exact.
    let p = tmp("sphere.msh");
    io::write_msh41(&p, &m).unwrap();
    let (m2, _) = io::read_mesh(&p, 1.0).unwrap();
    assert_eq!(m2.points, m.points);
    assert_eq!(m2.tets, m.tets);
    assert_eq!(m2.tet_tags, m.tet_tags);
    assert_eq!(m2.element_sets["body"], m.element_sets["body"]);
    assert_eq!(m2.triangles.len(), m.triangles.len());
    // VTU binary and ascii, with point and cell arrays of each kind.
    let mut d = VtuData::from_mesh(&m);
    let n = m.points.len();
    d.point_array(
        "u",
        3,
        Values::F64((0..3 * n).map(|i| i as f64 * 1e-7 - 3e-5).collect()),
    );
    d.point_array("id", 1, Values::I64((0..n as i64).collect()));
    d.cell_array(
        "damage",
        1,
        Values::F64((0..d.num_cells()).map(|i| (i as f64).sin()).collect()),
    );
    d.cell_array("grain", 1, Values::I32((0..d.num_cells() as i32).collect()));
    for fmt in [VtuFormat::Binary, VtuFormat::Ascii] {
        let p = tmp(&format!("sphere_{fmt:?}.vtu"));
        io::write_vtu(&p, &d, fmt).unwrap();
        assert_eq!(io::read_vtu(&p).unwrap(), d, "{fmt:?}");
        let (m3, _) = io::read_mesh(&p, 1.0).unwrap();
        assert_eq!(
            (m3.points, m3.tets, m3.tet_tags),
            (m.points.clone(), m.tets.clone(), m.tet_tags.clone())
        );
    }
    // Abaqus: solids and node sets come back.
    let p = tmp("sphere.inp");
    io::write_inp_fdem(&p, &m.points, &m.tets, &[], &m.node_sets).unwrap();
    let (m4, _) = io::read_mesh(&p, 1.0).unwrap();
    assert_eq!((&m4.points, &m4.tets), (&m.points, &m.tets));
    assert_eq!(m4.node_sets["surface"], m.node_sets["surface"]);
    assert_eq!(m4.element_sets["SOLIDS"].len(), m.tets.len());
    // STL stores f32: coordinates come back within f32 rounding (2^-24 relative), and the
    // welded vertices are exactly the surface nodes.
    let p = tmp("sphere.stl");
    let s = boundary(&m);
    io::write_stl(&p, &s).unwrap();
    let s2 = io::read_surface(&p, 1.0).unwrap();
    assert_eq!(s2.triangles.len(), s.triangles.len());
    let used: std::collections::BTreeSet<usize> = s.triangles.iter().flatten().copied().collect();
    assert_eq!(s2.points.len(), used.len());
    for (t2, t) in s2.triangles.iter().zip(&s.triangles) {
        for k in 0..3 {
            let (a, b) = (s2.points[t2[k]], m.points[t[k]]);
            for j in 0..3 {
                assert!((a[j] - b[j]).abs() <= 6e-8 * 0.5e-3, "{a:?} vs {b:?}");
            }
        }
    }
    assert!(io::surface_report(&s2).is_watertight());
}

#[test]
fn cohesive_elements_written_after_solids() {
    // Two tets sharing face (1,2,3), split: nodes 1,2,3 duplicated as 5,6,7 for the upper tet.
    let pts = vec![
        [0.0, 0.0, -1.0],
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let tets = vec![[0, 1, 3, 2], [4, 5, 6, 7]];
    let coh = vec![[1, 2, 3, 5, 6, 7]];
    let p = tmp("coh.inp");
    io::write_inp_fdem(&p, &pts, &tets, &coh, &Default::default()).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(
        text.contains("*ELEMENT, TYPE=COH3D6, ELSET=COHESIVE\n3, 2, 3, 4, 6, 7, 8\n"),
        "{text}"
    );
    // Our reader keeps the solids and reports the skipped cohesive block.
    let (m, w) = io::read_mesh(&p, 1.0).unwrap();
    assert_eq!(m.tets.len(), 2);
    assert!(w.iter().any(|w| w.contains("COH3D6")), "{w:?}");
    // Volume: two tets of 1/6 each (closed form).
    assert!((m.volume() - 1.0 / 3.0).abs() < 1e-15);
    assert!(
        io::write_inp_fdem(&p, &pts, &tets, &[[1, 2, 3, 5, 6, 99]], &Default::default()).is_err()
    );
}

/// Signed volume enclosed by a closed surface (divergence theorem).
fn enclosed_volume(s: &SurfaceMesh) -> f64 {
    s.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| s.points[i]);
            fdem_core::mesh::dot(&a, &fdem_core::mesh::cross(&b, &c)) / 6.0
        })
        .sum()
}

#[test]
fn surface_fixtures_are_the_unit_cube() {
    for name in ["cube.obj", "cube.off", "cube_ascii.ply", "cube_ascii.stl"] {
        let s = io::read_surface(&data(name), 2.0).unwrap();
        assert_eq!((s.points.len(), s.triangles.len()), (8, 12), "{name}");
        let r = io::surface_report(&s);
        assert!(r.is_watertight(), "{name}: {r:?}");
        // Outward orientation and scale 2: volume 2^3 = 8 exactly.
        assert!(
            (enclosed_volume(&s) - 8.0).abs() < 1e-12,
            "{name}: {}",
            enclosed_volume(&s)
        );
    }
}

#[test]
fn binary_ply_and_stl_match_ascii() {
    let s = io::read_surface(&data("cube_ascii.ply"), 1.0).unwrap();
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 8\nproperty double x\nproperty double y\nproperty double z\nelement face 12\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
    for p in &s.points {
        p.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes()));
    }
    for t in &s.triangles {
        b.push(3);
        t.iter()
            .for_each(|&v| b.extend_from_slice(&(v as u32).to_le_bytes()));
    }
    let s2 = io::parse_surface(Path::new("bin.ply"), &b, 1.0).unwrap();
    assert_eq!(s2, s);
    let p = tmp("cube.stl");
    io::write_stl(&p, &s).unwrap();
    let s3 = io::read_surface(&p, 1.0).unwrap();
    assert!((enclosed_volume(&s3) - 1.0).abs() < 1e-12);
    assert_eq!(std::fs::metadata(&p).unwrap().len(), 84 + 50 * 12);
}

#[test]
fn surface_report_finds_holes_and_fins() {
    let mut s = io::read_surface(&data("cube.off"), 1.0).unwrap();
    let full = s.clone();
    s.triangles.pop();
    let r = io::surface_report(&s);
    // Removing one triangle of a closed surface opens its three edges.
    assert_eq!(r.open_edges.len(), 3);
    let mut fin = full.clone();
    let t = fin.triangles[0];
    fin.points.push([5.0, 5.0, 5.0]);
    fin.triangles.push([t[0], t[1], 8]);
    let r = io::surface_report(&fin);
    assert_eq!(r.nonmanifold_edges, vec![[t[0].min(t[1]), t[0].max(t[1])]]);
    let mut flip = full;
    flip.triangles[0].swap(1, 2);
    assert_eq!(io::surface_report(&flip).misoriented_edges.len(), 3);
}

#[test]
fn pvd_lists_every_snapshot_after_each_add() {
    let dir = tmp("pvd");
    let mut w = io::PvdWriter::new(dir.join("run.pvd"));
    for k in 0..3 {
        w.add(k as f64 * 1e-6, &dir.join(format!("snap_{k}.vtu")))
            .unwrap();
        let text = std::fs::read_to_string(dir.join("run.pvd")).unwrap();
        assert_eq!(text.matches("<DataSet").count(), k + 1);
        assert!(text.contains(&format!("file=\"snap_{k}.vtu\"")));
        assert!(text.trim_end().ends_with("</VTKFile>"));
    }
}

/// Two unit right tets sharing the face (1, 2, 3) at z = 0 (volumes 1/6 each).
const TWO_TETS: [[f64; 3]; 5] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, -1.0],
];

#[test]
fn abaqus_sets_generate_and_continuation_lines() {
    let inp = "** comment\n*HEADING\nfree text, with commas\n*Node\n  10, 0., 0., 0.\n  20, 1., 0., 0.\n  30, 0., 1., 0.\n  40, 0., 0., 1.\n  50, 0., 0., -1.\n\
*Element, type=C3D4, elset=UPPER\n100, 10, 20, 30,\n 40\n*ELEMENT, TYPE=C3D4, ELSET=LOWER\n101, 10, 30, 20, 50\n*ELEMENT, TYPE=S3\n200, 10, 20, 30\n\
*NSET, NSET=EVENS, GENERATE\n 20, 40, 20\n*NSET, NSET=MORE\nEVENS, 10,\n*ELSET, ELSET=ALL\nUPPER, LOWER\n*ELSET, ELSET=GEN, generate\n100, 101, 1\n";
    let (m, w) = io::parse_mesh(Path::new("t.inp"), inp.as_bytes(), 1.0).unwrap();
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(m.points, TWO_TETS.to_vec());
    assert_eq!(m.tets, vec![[0, 1, 2, 3], [0, 2, 1, 4]]);
    assert!((m.volume() - 1.0 / 3.0).abs() < 1e-15);
    // Tags are the 1-based order of the ELSET named on *ELEMENT.
    assert_eq!(m.tet_tags, vec![1, 2]);
    assert_eq!(m.triangles, vec![[0, 1, 2]]);
    assert_eq!(m.node_sets["EVENS"], vec![1, 3]);
    assert_eq!(m.node_sets["MORE"], vec![0, 1, 3]);
    assert_eq!(m.element_sets["UPPER"], vec![0]);
    assert_eq!(m.element_sets["ALL"], vec![0, 1]);
    assert_eq!(m.element_sets["GEN"], vec![0, 1]);
}

#[test]
fn tetgen_one_based_with_attributes_and_markers() {
    let node = "# comment\n5 3 1 1\n1 0 0 0 7.5 1\n2 1 0 0 7.5 1\n3 0 1 0 7.5 0\n4 0 0 1 7.5 1\n5 0 0 -1 7.5 1\n";
    let ele = "2 4 1\n1 1 2 3 4 3\n2 1 3 2 5 -2 # region\n";
    let (m, _) = io::parse_tetgen(
        (Path::new("t.node"), node.as_bytes()),
        (Path::new("t.ele"), ele.as_bytes()),
        1.0,
    )
    .unwrap();
    assert_eq!(m.points, TWO_TETS.to_vec());
    assert_eq!(m.tets, vec![[0, 1, 2, 3], [0, 2, 1, 4]]);
    assert_eq!(m.tet_tags, vec![3, -2]);
}

#[test]
fn obj_relative_indices_and_polygons() {
    // A square as one quad with relative indices, plus a triangle with v/vt/vn syntax.
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\nv 0 0 1\nf 1/1/1 2/2/2 5/3/3\n";
    let s = io::parse_surface(Path::new("t.obj"), obj.as_bytes(), 1.0).unwrap();
    assert_eq!(s.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 1, 4]]);
}

#[test]
fn medit_skips_other_sections() {
    let mesh = "MeshVersionFormatted 2\nDimension\n3\nVertices\n5\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\n0 0 -1 1\n\
Edges\n1\n1 2 0\nTetrahedra\n2\n1 2 3 4 5\n1 3 2 5 6\nCorners\n1\n1\nEnd\n";
    let (m, w) = io::parse_mesh(Path::new("t.mesh"), mesh.as_bytes(), 1.0).unwrap();
    assert_eq!(m.points, TWO_TETS.to_vec());
    assert_eq!(m.tet_tags, vec![5, 6]);
    assert_eq!(w.len(), 2, "{w:?}");
}

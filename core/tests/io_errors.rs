//! Bad input: every reader returns `Error::Mesh` naming the file, the line or byte offset,
//! and what was expected; validation fixes or rejects bad tets.

use fdem_core::error::{Error, Location};
use fdem_core::io;
use std::path::Path;

/// Parse `text` as the format of `name`, expect an error at `loc` whose message contains
/// every word of `words`.
fn expect_err(name: &str, text: &[u8], loc: Option<Location>, words: &[&str]) {
    let r = if matches!(name.rsplit('.').next(), Some("stl" | "obj" | "ply" | "off")) {
        io::parse_surface(Path::new(name), text, 1.0).map(|_| ())
    } else {
        io::parse_mesh(Path::new(name), text, 1.0).map(|_| ())
    };
    match r {
        Err(Error::Mesh {
            path,
            location,
            message,
        }) => {
            assert_eq!(path, Path::new(name));
            if loc.is_some() {
                assert_eq!(location, loc, "{name}: {message}");
            }
            for w in words {
                assert!(message.contains(w), "{name}: `{message}` lacks `{w}`");
            }
        }
        other => panic!("{name}: expected a mesh error, got {other:?}"),
    }
}

const MSH: &str = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n$Elements\n1\n1 4 2 1 1 1 2 3 4\n$EndElements\n";

#[test]
fn valid_single_tet_reads() {
    let (m, w) = io::parse_mesh(Path::new("a.msh"), MSH.as_bytes(), 1.0).unwrap();
    assert_eq!(m.tets, vec![[0, 1, 2, 3]]);
    // Unit right tet: volume 1/6.
    assert!((m.volume() - 1.0 / 6.0).abs() < 1e-16);
    assert!(w.is_empty());
}

#[test]
fn gmsh_errors_name_the_line() {
    let l = |n| Some(Location::Line(n));
    expect_err(
        "a.msh",
        MSH.replace("2 1 0 0", "2 NaN 0 0").as_bytes(),
        l(7),
        &["x", "finite"],
    );
    expect_err(
        "a.msh",
        MSH.replace("1 2 3 4\n$EndE", "1 2 3 9\n$EndE").as_bytes(),
        l(13),
        &["node tag 9"],
    );
    expect_err(
        "a.msh",
        MSH.replace("1 2 3 4\n$EndE", "1 2 3 -4\n$EndE").as_bytes(),
        l(13),
        &["node tag -4"],
    );
    expect_err(
        "a.msh",
        MSH.replace("1 4 2 1 1", "1 99 2 1 1").as_bytes(),
        l(13),
        &["unknown", "99"],
    );
    expect_err(
        "a.msh",
        MSH.replace("1 4 2 1 1", "1 5 2 1 1").as_bytes(),
        l(13),
        &["hexahedron", "supports only"],
    );
    expect_err(
        "a.msh",
        MSH.replace("$Nodes\n4", "$Nodes\n5").as_bytes(),
        l(10),
        &["x"],
    );
    expect_err(
        "a.msh",
        &MSH.as_bytes()[..MSH.len() - 20],
        l(13),
        &["has 1 nodes, expected 4"],
    );
    let cut = MSH.find("$Elements\n1\n").unwrap() + 12;
    expect_err(
        "a.msh",
        &MSH.as_bytes()[..cut],
        l(12),
        &["end of file", "element id"],
    );
    expect_err(
        "a.msh",
        MSH.replace("2.2 0 8", "3.0 0 8").as_bytes(),
        l(2),
        &["3.0", "2.2 or 4.1"],
    );
    expect_err("a.msh", b"", l(1), &["$MeshFormat"]);
    expect_err("a.msh", b"\xff\xfe\x00garbage", l(1), &["UTF-8"]);
}

#[test]
fn validation_fixes_inverted_and_rejects_degenerate() {
    let inv = MSH.replace("1 2 3 4\n$EndE", "1 3 2 4\n$EndE");
    let (m, w) = io::parse_mesh(Path::new("a.msh"), inv.as_bytes(), 1.0).unwrap();
    assert!(m.volume() > 0.0);
    assert!(
        w[0].contains("inverted") && w[0].contains("element ids 1"),
        "{w:?}"
    );
    let flat = MSH.replace("4 0 0 1", "4 0.5 0.5 0");
    expect_err(
        "a.msh",
        flat.as_bytes(),
        None,
        &["degenerate", "element ids 1"],
    );
    let rep = MSH.replace("1 2 3 4\n$EndE", "1 2 3 3\n$EndE");
    expect_err("a.msh", rep.as_bytes(), None, &["degenerate"]);
    let extra = MSH
        .replace("$Nodes\n4", "$Nodes\n5")
        .replace("4 0 0 1\n", "4 0 0 1\n5 9 9 9\n");
    let (m, w) = io::parse_mesh(Path::new("a.msh"), extra.as_bytes(), 1.0).unwrap();
    assert_eq!(m.points.len(), 4);
    assert!(w.iter().any(|w| w.contains("1 node(s)")), "{w:?}");
    let none = MSH.replace("$Elements\n1\n1 4 2 1 1 1 2 3 4", "$Elements\n0");
    expect_err("a.msh", none.as_bytes(), None, &["no tetrahedra"]);
}

#[test]
fn binary_errors_name_the_byte() {
    let bin =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cube_41_bin.msh"))
            .unwrap();
    let cut = &bin[..bin.len() / 2];
    match io::parse_mesh(Path::new("b.msh"), cut, 1.0) {
        Err(Error::Mesh {
            location: Some(Location::Byte(b)),
            message,
            ..
        }) => {
            assert!(b <= cut.len(), "{b} {message}");
            assert!(
                message.contains("truncated") || message.contains("remaining bytes"),
                "{message}"
            );
        }
        other => panic!("{other:?}"),
    }
    let stl =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cube_ascii.stl"))
            .unwrap();
    let s = io::parse_surface(Path::new("c.stl"), &stl, 1.0).unwrap();
    let p = std::env::temp_dir().join(format!("fdem-io-err-{}.stl", std::process::id()));
    io::write_stl(&p, &s).unwrap();
    let mut b = std::fs::read(&p).unwrap();
    b.truncate(84 + 50 * 5);
    expect_err("c.stl", &b, Some(Location::Byte(80)), &["12 triangles"]);
}

#[test]
fn other_formats_report_bad_values() {
    let l = |n| Some(Location::Line(n));
    let inp = "*NODE\n1, 0, 0, 0\n2, 1, 0, 0\n3, 0, 1, 0\n4, 0, 0, 1\n*ELEMENT, TYPE=C3D4\n1, 1, 2, 3, 4\n";
    assert!(io::parse_mesh(Path::new("a.inp"), inp.as_bytes(), 1.0).is_ok());
    expect_err(
        "a.inp",
        inp.replace("1, 2, 3, 4", "1, 2, 3, 7").as_bytes(),
        l(7),
        &["node 7"],
    );
    expect_err(
        "a.inp",
        inp.replace("C3D4", "C3D8").as_bytes(),
        l(6),
        &["C3D8"],
    );
    expect_err(
        "a.inp",
        inp.replace("3, 0, 1, 0", "3, 0, inf, 0").as_bytes(),
        l(4),
        &["non-finite"],
    );
    expect_err(
        "a.inp",
        inp.replace("1, 2, 3, 4", "1, 2, 3").as_bytes(),
        l(7),
        &["3 nodes, expected 4"],
    );
    expect_err(
        "a.inp",
        format!("{inp}*ELSET, ELSET=E, GENERATE\n5, 1, 1\n").as_bytes(),
        l(9),
        &["GENERATE"],
    );
    let mesh = "MeshVersionFormatted 1\nDimension 3\nVertices\n4\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\nTetrahedra\n1\n1 2 3 4 0\nEnd\n";
    assert!(io::parse_mesh(Path::new("a.mesh"), mesh.as_bytes(), 1.0).is_ok());
    expect_err(
        "a.mesh",
        mesh.replace("1 2 3 4 0", "1 2 3 5 0").as_bytes(),
        l(11),
        &["vertex 5"],
    );
    expect_err(
        "a.mesh",
        mesh.replace("1 2 3 4 0", "1 2 -3 4 0").as_bytes(),
        l(11),
        &["-3"],
    );
    expect_err(
        "a.mesh",
        mesh.replace("Tetrahedra", "Blobs").as_bytes(),
        l(9),
        &["Blobs"],
    );
    let vtu = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cube_ascii.vtu"),
    )
    .unwrap();
    expect_err(
        "a.vtu",
        vtu.replace("NumberOfCells=\"18\"", "NumberOfCells=\"19\"")
            .as_bytes(),
        None,
        &["expected"],
    );
    expect_err(
        "a.vtu",
        vtu.replacen("\n10\n", "\n12\n", 1).as_bytes(),
        None,
        &["type 12"],
    );
    expect_err(
        "a.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
        l(6),
        &["vertex 3"],
    );
    expect_err("a.obj", b"v 0 0 0\nv 1 0 0\nf 1 2 -3\n", l(3), &["-3"]);
    expect_err(
        "a.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0.5\n",
        None,
        &["vertex 0"],
    );
    expect_err("a.stl", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 nan 0\nendloop\nendfacet\nendsolid\n", l(6), &["finite"]);
    expect_err("a.xyz", b"", None, &["unknown mesh extension"]);
}

#[test]
fn tetgen_index_errors() {
    let node = b"4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n";
    let ele = b"1 4 0\n0 0 1 2 3\n";
    let n = Path::new("a.node");
    let e = Path::new("a.ele");
    assert!(io::parse_tetgen((n, node), (e, ele), 1.0).is_ok());
    match io::parse_tetgen((n, node), (e, b"1 4 0\n0 0 1 2 4\n"), 1.0) {
        Err(Error::Mesh {
            path,
            location,
            message,
        }) => {
            assert_eq!((path.as_path(), location), (e, Some(Location::Line(2))));
            assert!(message.contains("node 4"), "{message}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn binary_ply_errors_name_the_byte() {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    let body = b.len();
    for v in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.push(3);
    for v in [0i32, 1, 7] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    // The bad index 7 ends at the last byte: 36 bytes of vertices, 1 count, 12 indices.
    expect_err(
        "b.ply",
        &b,
        Some(Location::Byte(body + 36 + 1 + 12)),
        &["vertex 7"],
    );
}

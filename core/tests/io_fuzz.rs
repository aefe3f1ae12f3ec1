//! Every parser against random and mutated input: no panic, and whatever parses is a valid
//! mesh (indices in range, finite coordinates, positive volumes). 9 parsers x 1,500 cases
//! = 13,500 inputs, seeded from the fixtures (byte flips, truncations, insertions of
//! random bytes and of interesting tokens, deletions, duplications, pure noise).

use fdem_core::io;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::path::{Path, PathBuf};

const CASES: u32 = 1500;

fn fixture(name: &str) -> Vec<u8> {
    let p: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[derive(Debug, Clone)]
enum Op {
    Flip(usize, u8),
    Truncate(usize),
    Insert(usize, Vec<u8>),
    Token(usize, usize),
    Delete(usize, usize),
    Duplicate(usize, usize),
    Noise(Vec<u8>),
}

const TOKENS: [&str; 14] = [
    "-1",
    "0",
    "NaN",
    "inf",
    "1e308",
    "99999999999999999999",
    "4294967297",
    "\n",
    " ",
    ",",
    "$EndNodes",
    "<DataArray",
    "=",
    "\"",
];

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        4 => (any::<usize>(), 1u8..=255).prop_map(|(p, x)| Op::Flip(p, x)),
        2 => any::<usize>().prop_map(Op::Truncate),
        2 => (any::<usize>(), prop::collection::vec(any::<u8>(), 1..8)).prop_map(|(p, b)| Op::Insert(p, b)),
        3 => (any::<usize>(), 0..TOKENS.len()).prop_map(|(p, t)| Op::Token(p, t)),
        2 => (any::<usize>(), 1usize..16).prop_map(|(p, n)| Op::Delete(p, n)),
        1 => (any::<usize>(), 1usize..64).prop_map(|(p, n)| Op::Duplicate(p, n)),
        1 => prop::collection::vec(any::<u8>(), 0..256).prop_map(Op::Noise),
    ]
}

fn apply(mut b: Vec<u8>, ops: &[Op]) -> Vec<u8> {
    for o in ops {
        let at = |p: usize, b: &Vec<u8>| if b.is_empty() { 0 } else { p % (b.len() + 1) };
        match o {
            Op::Flip(p, x) => {
                if !b.is_empty() {
                    let i = p % b.len();
                    b[i] ^= x;
                }
            }
            Op::Truncate(p) => {
                let i = at(*p, &b);
                b.truncate(i);
            }
            Op::Insert(p, s) => {
                let i = at(*p, &b);
                b.splice(i..i, s.iter().copied());
            }
            Op::Token(p, t) => {
                let i = at(*p, &b);
                b.splice(i..i, TOKENS[*t].bytes());
            }
            Op::Delete(p, n) => {
                let i = at(*p, &b);
                let j = (i + n).min(b.len());
                b.drain(i..j);
            }
            Op::Duplicate(p, n) => {
                let i = at(*p, &b);
                let j = (i + n).min(b.len());
                let chunk = b[i..j].to_vec();
                b.splice(j..j, chunk);
            }
            Op::Noise(v) => b = v.clone(),
        }
    }
    b
}

fn check_mesh(
    r: fdem_core::Result<(fdem_core::mesh::TetMesh, Vec<String>)>,
) -> Result<bool, TestCaseError> {
    let parsed = r.is_ok();
    if let Ok((m, _)) = r {
        prop_assert!(!m.tets.is_empty());
        prop_assert!(m.check_indices().is_ok());
        for i in 0..m.tets.len() {
            prop_assert!(m.volume_of(i) > 0.0);
        }
        prop_assert!(m.tet_tags.is_empty() || m.tet_tags.len() == m.tets.len());
    }
    Ok(parsed)
}

fn check_surface(
    r: fdem_core::Result<fdem_core::mesh::SurfaceMesh>,
) -> Result<bool, TestCaseError> {
    let parsed = r.is_ok();
    if let Ok(s) = r {
        let n = s.points.len();
        prop_assert!(s.triangles.iter().flatten().all(|&v| v < n));
        prop_assert!(s.points.iter().flatten().all(|c| c.is_finite()));
        let _ = io::surface_report(&s);
    }
    Ok(parsed)
}

/// Run `CASES` mutated versions of the `seeds` through `f` (given the seed index and the
/// bytes); `f` returns whether the input parsed. Both outcomes must occur: a fuzzer whose
/// mutations never parse (or never fail) tests nothing.
fn fuzz(seeds: Vec<Vec<u8>>, f: impl Fn(usize, &[u8]) -> Result<bool, TestCaseError>) {
    let mut runner = TestRunner::new(Config {
        cases: CASES,
        failure_persistence: None,
        ..Config::default()
    });
    let n = seeds.len();
    let strategy = (0..n, prop::collection::vec(op(), 1..6));
    let ok = std::cell::Cell::new(0u32);
    let total = std::cell::Cell::new(0u32);
    runner
        .run(&strategy, |(k, ops)| {
            total.set(total.get() + 1);
            if f(k, &apply(seeds[k].clone(), &ops))? {
                ok.set(ok.get() + 1);
            }
            Ok(())
        })
        .unwrap();
    eprintln!("{} of {} mutated inputs parsed", ok.get(), total.get());
    assert!(ok.get() > 0 && ok.get() < total.get());
}

fn mesh_fuzz(name: &str, files: &[&str]) {
    let p = PathBuf::from(name);
    fuzz(files.iter().map(|f| fixture(f)).collect(), |_, b| {
        check_mesh(io::parse_mesh(&p, b, 1.0))
    });
}

fn surface_fuzz(name: &str, seeds: Vec<Vec<u8>>) {
    let p = PathBuf::from(name);
    fuzz(seeds, |_, b| check_surface(io::parse_surface(&p, b, 1.0)));
}

#[test]
fn fuzz_gmsh() {
    mesh_fuzz(
        "f.msh",
        &[
            "cube_22_ascii.msh",
            "cube_22_bin.msh",
            "cube_41_ascii.msh",
            "cube_41_bin.msh",
        ],
    );
}

#[test]
fn fuzz_vtu() {
    mesh_fuzz(
        "f.vtu",
        &[
            "cube_ascii.vtu",
            "cube_zlib.vtu",
            "cube_raw32.vtu",
            "cube_raw64.vtu",
            "cube_vtk_appended-raw.vtu",
            "cube_vtk_appended-base64.vtu",
            "cube_vtk_appended-zlib.vtu",
            "cube_vtk_binary-zlib.vtu",
        ],
    );
}

#[test]
fn fuzz_abaqus() {
    let mut generate = fixture("cube.inp");
    generate.extend_from_slice(
        b"*NSET, NSET=all, GENERATE\n1, 8, 1\n*ELSET, ELSET=e\n1, 2, 3\n*NSET, NSET=b\nall, 1\n",
    );
    let p = PathBuf::from("f.inp");
    fuzz(vec![fixture("cube.inp"), generate], |_, b| {
        check_mesh(io::parse_mesh(&p, b, 1.0))
    });
}

#[test]
fn fuzz_medit() {
    mesh_fuzz("f.mesh", &["cube.mesh"]);
}

#[test]
fn fuzz_tetgen() {
    let node = fixture("cube.node");
    let ele = fixture("cube.ele");
    let (np, ep) = (Path::new("f.node"), Path::new("f.ele"));
    // Mutate the two files independently: seed 0 mutates .node, seed 1 .ele.
    fuzz(vec![node.clone(), ele.clone()], |k, b| {
        let r = if k == 0 {
            io::parse_tetgen((np, b), (ep, &ele), 1.0)
        } else {
            io::parse_tetgen((np, &node), (ep, b), 1.0)
        };
        check_mesh(r)
    });
}

fn stl_binary() -> Vec<u8> {
    let s = io::parse_surface(Path::new("a.stl"), &fixture("cube_ascii.stl"), 1.0).unwrap();
    let p = std::env::temp_dir().join(format!("fdem-fuzz-{}.stl", std::process::id()));
    io::write_stl(&p, &s).unwrap();
    std::fs::read(&p).unwrap()
}

fn ply_binary() -> Vec<u8> {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for p in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]] {
        p.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes()));
    }
    for t in [[0i32, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]] {
        b.push(3);
        t.iter().for_each(|v| b.extend_from_slice(&v.to_le_bytes()));
    }
    b
}

#[test]
fn fuzz_stl() {
    surface_fuzz("f.stl", vec![fixture("cube_ascii.stl"), stl_binary()]);
}

#[test]
fn fuzz_obj() {
    surface_fuzz("f.obj", vec![fixture("cube.obj")]);
}

#[test]
fn fuzz_ply() {
    surface_fuzz("f.ply", vec![fixture("cube_ascii.ply"), ply_binary()]);
}

#[test]
fn fuzz_off() {
    surface_fuzz("f.off", vec![fixture("cube.off")]);
}

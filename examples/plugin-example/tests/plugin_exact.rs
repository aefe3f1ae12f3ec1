//! The plugin path is exact: `example/bilinear` (the built-in law's math compiled into a
//! separate shared library and called through the C interface) gives bit-identical
//! tractions, damage, recoverable energy, mode mix and history to the built-in `bilinear`
//! over single-interface driver paths. No tolerance: the same IEEE operations in the
//! same order must give the same bits, and any difference is a bug in the plugin path.

mod common;

use fdem_core::laws::{CohesiveLaw, CohesiveResponse};

fn pair(params: &str) -> (Box<dyn CohesiveLaw>, Box<dyn CohesiveLaw>) {
    let reg = std::sync::Arc::new(common::registry().0);
    let builtin =
        common::build::<dyn CohesiveLaw>(&reg, &format!("{{ type = \"bilinear\"{params} }}"))
            .expect("built-in");
    let plugin = common::build::<dyn CohesiveLaw>(
        &reg,
        &format!("{{ type = \"example/bilinear\"{params} }}"),
    )
    .expect("plugin");
    (builtin, plugin)
}

fn same(a: &CohesiveResponse, b: &CohesiveResponse) -> bool {
    let bits = |r: &CohesiveResponse| {
        [
            r.traction[0].to_bits(),
            r.traction[1].to_bits(),
            r.traction[2].to_bits(),
            r.damage.to_bits(),
            r.recoverable.to_bits(),
            r.mode_mix.to_bits(),
        ]
    };
    bits(a) == bits(b)
}

fn same_state(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Loading to 12 um, unloading to 2 um, reloading to 40 um, then closing into
/// compression (-1 um): crosses onset (0.27 um in mode I), softening, secant unloading
/// and full separation (7.9 um in mode I, 32 um in mode II), 1,560 steps.
fn magnitudes() -> Vec<f64> {
    let mut v = Vec::new();
    let leg = |v: &mut Vec<f64>, a: f64, b: f64, n: usize| {
        for i in 1..=n {
            v.push(a + (b - a) * i as f64 / n as f64);
        }
    };
    leg(&mut v, 0.0, 12e-6, 400);
    leg(&mut v, 12e-6, 2e-6, 200);
    leg(&mut v, 2e-6, 40e-6, 800);
    leg(&mut v, 40e-6, -1e-6, 160);
    v
}

/// Mode I, mode II (s and t), mixed and compression-shear directions.
const DIRECTIONS: [[f64; 3]; 7] = [
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, -1.0],
    [0.6, 0.8, 0.0],
    [0.5, -0.4, 0.3],
    [0.2, 0.1, 0.9],
    [-0.3, 0.7, 0.2],
];

fn drive_point_by_point(params: &str) {
    let (b, p) = pair(params);
    assert_eq!(b.n_state(), p.n_state());
    assert_eq!(b.max_stiffness(), p.max_stiffness());
    for (k, dir) in DIRECTIONS.iter().enumerate() {
        let mut sb = vec![0.0; b.n_state()];
        let mut sp = vec![0.0; p.n_state()];
        b.init_state(k, &mut sb);
        p.init_state(k, &mut sp);
        assert!(same_state(&sb, &sp));
        let mut initiated = false;
        for (i, m) in magnitudes().into_iter().enumerate() {
            let d = [dir[0] * m, dir[1] * m, dir[2] * m];
            let rb = b.update(&d, &mut sb);
            let rp = p.update(&d, &mut sp);
            assert!(
                same(&rb, &rp),
                "{params} dir {dir:?} step {i}: {rb:?} vs {rp:?}"
            );
            assert!(
                same_state(&sb, &sp),
                "{params} dir {dir:?} step {i}: {sb:?} vs {sp:?}"
            );
            initiated |= rb.damage > 0.0;
        }
        assert!(initiated, "the path must soften the point ({dir:?})");
    }
}

#[test]
fn default_bilinear_is_bit_identical_per_point() {
    drive_point_by_point("");
}

#[test]
fn quadratic_power_law_variant_is_bit_identical() {
    drive_point_by_point(
        ", k_n = 5e13, g_nc = 50.0, initiation = { type = \"quadratic_nominal_stress\", n_max = 20e6, s_max = 15e6, t_max = 10e6 }, mixed_mode = { type = \"power_law\", alpha = 2.0 }",
    );
}

/// The same paths as one batch of 7 points per step through `update_batch` (one plugin
/// call per step) against the built-in's batch.
#[test]
fn batches_are_bit_identical() {
    let (b, p) = pair(", mixed_mode = { type = \"bk\", eta = 1.5 }");
    let n = DIRECTIONS.len();
    let ns = b.n_state();
    let mut sb = vec![0.0; n * ns];
    let mut sp = vec![0.0; n * ns];
    for k in 0..n {
        b.init_state(k, &mut sb[k * ns..(k + 1) * ns]);
        p.init_state(k, &mut sp[k * ns..(k + 1) * ns]);
    }
    let mut ob = vec![CohesiveResponse::default(); n];
    let mut op = vec![CohesiveResponse::default(); n];
    for (i, m) in magnitudes().into_iter().enumerate() {
        let d: Vec<[f64; 3]> = DIRECTIONS
            .iter()
            .map(|u| [u[0] * m, u[1] * m, u[2] * m])
            .collect();
        b.update_batch(&d, &mut sb, &mut ob);
        p.update_batch(&d, &mut sp, &mut op);
        for k in 0..n {
            assert!(
                same(&ob[k], &op[k]),
                "step {i} point {k}: {:?} vs {:?}",
                ob[k],
                op[k]
            );
        }
        assert!(same_state(&sb, &sp), "step {i}");
    }
    // Sanity check that the paths reach the end of softening (the compression-shear path
    // stops just short of full separation).
    assert!(
        ob.iter().all(|r| r.damage > 0.99),
        "every path ends separated: {ob:?}"
    );
}

/// The intact branch through the interface (ABI v2: `Instance::intact`,
/// `cohesive_is_intact`, `cohesive_intact_index`) against the built-in's: the same
/// stiffness, the same intact flags before and after onset, and bit-identical failure
/// indices of trial-traction lanes, for both criteria. The history is passed with the
/// solver's stride and offset (3 points per CIE, point 1 of each); these criteria have
/// no per-point history, so only the interface's bounds on it are exercised here.
#[test]
fn intact_branch_is_bit_identical() {
    for params in [
        "",
        ", k_n = 5e13, initiation = { type = \"quadratic_nominal_stress\", n_max = 20e6, s_max = 15e6, t_max = 10e6 }",
    ] {
        let (b, p) = pair(params);
        let k = b.intact_stiffness().expect("the built-in declares the branch");
        assert_eq!(p.intact_stiffness(), Some(k), "{params}");
        let ns = b.n_state();
        // Histories of 20 CIEs x 3 points, as the solver lays them out.
        let n = 20;
        let mut sb = vec![0.0; 3 * n * ns];
        let mut sp = sb.clone();
        for q in 0..3 * n {
            b.init_state(q, &mut sb[q * ns..(q + 1) * ns]);
            p.init_state(q, &mut sp[q * ns..(q + 1) * ns]);
            assert!(b.is_intact(&sb[q * ns..(q + 1) * ns]));
            assert!(p.is_intact(&sp[q * ns..(q + 1) * ns]), "{params} point {q}");
        }
        // Trial tractions K delta over directions and magnitudes from well below to well
        // above onset (indices from 0 to about 40).
        let lanes: [Vec<f64>; 3] = std::array::from_fn(|c| {
            (0..n)
                .map(|i| {
                    let dir = DIRECTIONS[i % DIRECTIONS.len()];
                    k[c] * dir[c] * 1e-6 * i as f64
                })
                .collect()
        });
        let trial = [&lanes[0][..], &lanes[1][..], &lanes[2][..]];
        let (mut ib, mut ip) = (vec![0.0; n], vec![0.0; n]);
        b.intact_index_lanes(trial, &sb, 3 * ns, ns, &mut ib);
        p.intact_index_lanes(trial, &sp, 3 * ns, ns, &mut ip);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&ib), bits(&ip), "{params}: {ib:?} vs {ip:?}");
        assert!(ib.iter().any(|&x| x < 1.0) && ib.iter().any(|&x| x >= 1.0), "{ib:?}");
        // Past onset a point is off the branch for both.
        let q = 5;
        let d = [40e-6, 0.0, 0.0];
        b.update(&d, &mut sb[q * ns..(q + 1) * ns]);
        p.update(&d, &mut sp[q * ns..(q + 1) * ns]);
        assert!(!b.is_intact(&sb[q * ns..(q + 1) * ns]));
        assert!(!p.is_intact(&sp[q * ns..(q + 1) * ns]), "{params}");
    }
}

/// `example/linear_elastic` against the built-in `linear_elastic`: the same stress and
/// energy bits, per point and in one batch, for stretches, shears, a compression and a
/// rigid rotation (where the small-strain law gives large spurious stresses).
#[test]
fn linear_elastic_is_bit_identical() {
    use fdem_core::laws::SolidLaw;
    use nalgebra::{Matrix3, Rotation3, Vector3};
    let reg = std::sync::Arc::new(common::registry().0);
    let params = ", youngs_modulus = 70e9, poisson_ratio = 0.22";
    let b =
        common::build::<dyn SolidLaw>(&reg, &format!("{{ type = \"linear_elastic\"{params} }}"))
            .expect("built-in");
    let p = common::build::<dyn SolidLaw>(
        &reg,
        &format!("{{ type = \"example/linear_elastic\"{params} }}"),
    )
    .expect("plugin");
    assert_eq!(b.youngs_modulus().to_bits(), p.youngs_modulus().to_bits());
    assert_eq!(b.wave_modulus().to_bits(), p.wave_modulus().to_bits());
    let mut fs = vec![
        Matrix3::identity(),
        Matrix3::from_diagonal(&Vector3::new(1.001, 0.9998, 0.9998)),
        Matrix3::new(1.0, 2e-3, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        Matrix3::from_diagonal(&Vector3::new(0.97, 0.99, 1.0)),
        *Rotation3::from_axis_angle(&Vector3::z_axis(), 0.3).matrix(),
    ];
    for k in 0..40 {
        let x = k as f64;
        fs.push(Matrix3::from_fn(|i, j| {
            let id = if i == j { 1.0 } else { 0.0 };
            id + 1e-3 * ((x + 1.0) * (i as f64 + 2.0) * (j as f64 + 3.0)).sin()
        }));
    }
    let same = |a: &Matrix3<f64>, c: &Matrix3<f64>| {
        a.iter()
            .zip(c.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits())
    };
    for f in &fs {
        let (pb, wb) = b.stress(f);
        let (pp, wp) = p.stress(f);
        assert!(same(&pb, &pp), "{f}: {pb} vs {pp}");
        assert_eq!(wb.to_bits(), wp.to_bits());
    }
    let n = fs.len();
    let (mut pb, mut wb) = (vec![Matrix3::zeros(); n], vec![0.0; n]);
    let (mut pp, mut wp) = (vec![Matrix3::zeros(); n], vec![0.0; n]);
    b.stress_batch(&fs, &mut pb, &mut wb);
    p.stress_batch(&fs, &mut pp, &mut wp);
    for k in 0..n {
        assert!(
            same(&pb[k], &pp[k]) && wb[k].to_bits() == wp[k].to_bits(),
            "point {k}"
        );
    }
    // The lane form the tet pass calls: the built-in's packed kernel against the
    // plugin's batch call behind the trait's default (one plugin call per batch).
    use fdem_core::laws::LANES;
    assert!(n <= LANES);
    let mut fl = [[0.5; LANES]; 9];
    for (i, f) in fs.iter().enumerate() {
        for (e, fe) in fl.iter_mut().enumerate() {
            fe[i] = f[e];
        }
    }
    let (mut lb, mut lwb) = ([[0.0; LANES]; 9], [0.0; LANES]);
    let (mut lp, mut lwp) = ([[0.0; LANES]; 9], [0.0; LANES]);
    b.stress_lanes(&fl, &mut lb, &mut lwb, n);
    p.stress_lanes(&fl, &mut lp, &mut lwp, n);
    for k in 0..n {
        for e in 0..9 {
            assert_eq!(
                lb[e][k].to_bits(),
                lp[e][k].to_bits(),
                "lane {k}, entry {e}"
            );
            assert_eq!(
                lb[e][k].to_bits(),
                pb[k][e].to_bits(),
                "lane {k}, entry {e}"
            );
        }
        assert_eq!(lwb[k].to_bits(), lwp[k].to_bits(), "lane {k}");
    }
}

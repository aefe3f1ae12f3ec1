//! Extrinsic CIE insertion (issue 8 item 2; docs/physics.md "Extrinsic insertion"): the
//! body starts continuous (tied node copies), a rigid-linear-softening CIE is inserted
//! where the facet traction meets the criterion.

mod common;

use common::{registry, scene, simulation, two_tets, QUARTZ};
use fdem_core::mesh::TetMesh;
use fdem_core::model::{build_model, grain_mesh};
use fdem_core::scene::{load_str, Scene};
use fdem_core::solver::checkpoint::{Checkpoint, Fingerprint, OutputState};
use fdem_core::solver::{NoObserver, Simulation, StopReason};
use std::path::Path;

/// Cell edge of the structured meshes [m].
const H: f64 = 1e-4;
/// G_nC of the notched bar [J/m^2]: delta_c = 2 G / N_max = 1.6 um, resolved by
/// hundreds of steps (with 1 J/m^2 the softening took a handful of steps, and the
/// trapezoidal work lost 2 % of the energy balance).
const G_BAR: f64 = 10.0;
/// Cells along the bar.
const NX: usize = 11;
/// The notch: cell column 5 (x in [5H, 6H]), upper half of the section removed.
const NOTCH: [f64; 2] = [5.0 * H, 6.0 * H];

fn extrinsic_block(n_max: f64, g_nc: f64) -> String {
    extrinsic_block_s(n_max, 0.5 * n_max, g_nc)
}

fn extrinsic_block_s(n_max: f64, s_max: f64, g_nc: f64) -> String {
    format!(
        r#"[cohesive]
region = "all"
insertion = "extrinsic"
[cohesive.extrinsic]
law = {{ type = "linear_softening", g_nc = {g_nc}, g_sc = {g_sc}, initiation = {{ type = "max_nominal_stress", n_max = {n_max}, s_max = {s_max}, t_max = {s_max} }} }}
"#,
        g_sc = 2.0 * g_nc,
    )
}

fn intrinsic_block(n_max: f64, g_nc: f64) -> String {
    format!(
        r#"[cohesive]
region = "all"
[cohesive.law]
type = "bilinear"
g_nc = {g_nc}
g_sc = {g_sc}
initiation = {{ type = "max_nominal_stress", n_max = {n_max}, s_max = {s_max}, t_max = {s_max} }}
"#,
        g_sc = 2.0 * g_nc,
        s_max = 0.5 * n_max
    )
}

/// A bar along x (length `NX H`, section 2H x 2H) pulled at both ends at `v` [m/s] (x
/// only, after a 1 us ramp), with the given `[cohesive]` block and solver lines.
fn bar_text(cohesive: &str, v: f64, solver: &str) -> String {
    let l = NX as f64 * H;
    format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
{cohesive}
[[constraints]]
name = "left"
nodes = {{ box = {{ min = [-1, -1, -1], max = [{lo}, 1, 1] }} }}
motion = {{ type = "ramp", velocity = [{mv}, 0, 0], ramp_time = 2e-6 }}
components = [true, false, false]
[[constraints]]
name = "right"
nodes = {{ box = {{ min = [{hi}, -1, -1], max = [1, 1, 1] }} }}
motion = {{ type = "ramp", velocity = [{v}, 0, 0], ramp_time = 2e-6 }}
components = [true, false, false]
[solver]
{solver}
[output]
snapshots = false
history_every = 10
"#,
        lo = 1e-3 * H,
        hi = l - 1e-3 * H,
        mv = -v,
    )
}

/// The bar mesh; with `notch`, the tets of cell column 5 above y = H are removed.
fn bar_mesh(notch: bool) -> TetMesh {
    let l = NX as f64 * H;
    let mut m = fdem_core::mesh::structured::box_mesh([0.0; 3], [l, 2.0 * H, 2.0 * H], [NX, 2, 2]);
    if notch {
        let keep: Vec<[usize; 4]> = m
            .tets
            .iter()
            .copied()
            .filter(|t| {
                let c = centroid(&m.points, t);
                !(c[0] > NOTCH[0] && c[0] < NOTCH[1] && c[1] > H)
            })
            .collect();
        m.tets = keep;
        m.tet_tags.clear();
        m.drop_unreferenced_nodes();
    }
    m
}

fn centroid(p: &[[f64; 3]], t: &[usize; 4]) -> [f64; 3] {
    let mut c = [0.0; 3];
    for &v in t {
        for k in 0..3 {
            c[k] += 0.25 * p[v][k];
        }
    }
    c
}

/// Tet fragments: connected components of tets joined by CIEs that have not failed
/// (inactive or inserted and carrying load), by union-find (independent of the solver's
/// fragment tracker).
fn fragments(sim: &Simulation) -> usize {
    let m = &sim.model;
    let mut parent: Vec<usize> = (0..m.tets.len()).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for (c, t) in m.cie_tets.iter().enumerate() {
        if !sim.ws.cie_slots[c].failed() {
            let (a, b) = (
                find(&mut parent, t[0] as usize),
                find(&mut parent, t[1] as usize),
            );
            parent[a] = b;
        }
    }
    (0..m.tets.len())
        .filter(|&t| find(&mut parent, t) == t)
        .count()
}

/// Reference-configuration centroid of CIE `c`'s face [m].
fn cie_centre(sim: &Simulation, c: usize) -> [f64; 3] {
    let nd = sim.model.cie_nodes[c];
    let mut x = [0.0; 3];
    for &v in &nd[..3] {
        for (xk, pk) in x.iter_mut().zip(sim.model.x0[v as usize]) {
            *xk += pk / 3.0;
        }
    }
    x
}

fn ext<'a>(sim: &'a Simulation<'_>) -> &'a fdem_core::solver::extrinsic::Extrinsic {
    sim.ws.extrinsic.as_ref().expect("extrinsic mode")
}

/// The notched bar (252 tets, 11 x 2 x 2 cells of 0.1 mm, the upper half of the section
/// removed over cell column 5) pulled apart at 0.02 m/s per end (2 us ramp), with
/// S_max = T_max = N_max: with the reference S_max = N_max / 2, every 45-degree Kuhn
/// facet in uniaxial tension sees the same failure index sigma / N_max as the facets
/// normal to the load, so the bar's bending (the notch is eccentric) would insert shear
/// CIEs all along its lower half; this test isolates the stress concentration of the
/// notch.
fn notched_bar_scene(threads: usize) -> Scene {
    scene(&bar_text(
        &extrinsic_block_s(25.3e6, 25.3e6, G_BAR),
        0.02,
        &format!("threads = {threads}\nend = {{ time = 40e-6 }}"),
    ))
}

/// The notched bar cracks at the notch and nowhere else: every inserted CIE lies within
/// one element of the notch column (its face centroid at x in [4H, 7H]: the notch spans
/// [5H, 6H], plus one cell H either side), and at the end the bar is in exactly two
/// fragments (independent union-find over the tets through unfailed CIEs), the solver's
/// fragment tracker agreeing. Tolerance: the band is the brief's "within one element".
#[test]
fn notched_bar_cracks_at_the_notch_only() {
    let s = notched_bar_scene(2);
    let mesh = bar_mesh(true);
    let mut sim = simulation(&s, &mesh);
    assert_eq!(sim.model.tets.len(), NX * 4 * 6 - 12);
    let reason = sim.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(reason, StopReason::Time);
    let e = ext(&sim);
    let inserted: Vec<usize> = (0..e.inactive.len()).filter(|&c| !e.inactive[c]).collect();
    let failed = sim.ws.cie_slots.iter().filter(|s| s.failed()).count();
    let xs: Vec<f64> = inserted
        .iter()
        .map(|&c| cie_centre(&sim, c)[0] / H)
        .collect();
    eprintln!(
        "{} CIEs, {} inserted, {failed} failed; inserted at x/H {:?}",
        e.inactive.len(),
        inserted.len(),
        xs
    );
    assert!(!inserted.is_empty(), "no insertion");
    // summary.json reports the count: the active list against the flags.
    let summary = fdem_core::output::summarize(&sim, reason, 0.0);
    assert_eq!(summary.inserted_cies, Some(inserted.len()));
    // ... and so does the history, in its last column (a history row now).
    let header = sim.history_header();
    assert_eq!(header.last().map(String::as_str), Some("cies_inserted [-]"));
    let row = sim.history_row();
    assert_eq!(row.len(), header.len());
    assert_eq!(row.last().copied(), Some(inserted.len() as f64));
    for (&c, &x) in inserted.iter().zip(&xs) {
        assert!(
            (4.0 - 1e-9..=7.0 + 1e-9).contains(&x),
            "CIE {c} inserted at x = {x} H, away from the notch [5H, 6H]"
        );
    }
    assert_eq!(fragments(&sim), 2, "the bar must separate into two pieces");
    sim.fragments.update(&sim.model, &sim.ws.cie_slots);
    assert_eq!(sim.fragments.count(), 2, "fragment tracker");
    // The energy balance holds through insertion and separation (1 % of E_W: the
    // scheme's O(dt^2) error; the insertion itself moves no node).
    let en = sim.energies();
    assert!(
        en.balance_error.abs() < 0.01 * en.external_work,
        "balance {:e} of E_W {:e}",
        en.balance_error,
        en.external_work
    );
}

/// History rows, insertion steps and positions of the notched bar on `threads` threads.
fn bar_run(threads: usize) -> (Vec<Vec<u64>>, Vec<u64>, Vec<u64>) {
    let s = notched_bar_scene(threads);
    let mesh = bar_mesh(true);
    let mut sim = simulation(&s, &mesh);
    sim.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
    let rows = sim
        .rows
        .iter()
        .map(|r| r.iter().map(|v| v.to_bits()).collect())
        .collect();
    let x = sim.model.x.iter().flatten().map(|v| v.to_bits()).collect();
    (rows, ext(&sim).inserted_at.clone(), x)
}

/// 1 and 2 threads give the same bits with insertions, splits and failures happening
/// (tolerance zero: every sum runs in a fixed order, insertions are applied in CIE
/// order).
#[test]
fn insertion_is_deterministic_across_threads() {
    let one = bar_run(1);
    let two = bar_run(2);
    let n_inserted = one.1.iter().filter(|&&s| s != u64::MAX).count();
    assert!(n_inserted > 0, "the comparison needs insertions");
    assert_eq!(one.1, two.1, "insertion steps");
    assert_eq!(one.0, two.0, "history rows");
    assert_eq!(one.2, two.2, "positions");
}

/// Checkpoint after the first insertions, restore into a freshly built simulation, and
/// both go on to the same bits (tolerance zero: the activation flags, groups and law
/// history are in the checkpoint, the rest is rebuilt identically).
#[test]
fn restart_after_insertions_is_bit_identical() {
    let s = notched_bar_scene(2);
    let mesh = bar_mesh(true);
    let mut a = simulation(&s, &mesh);
    // Advance until some (not all) insertions have happened.
    let mut guard = 0;
    while ext(&a).inserted() == 0 {
        a.advance(20);
        guard += 1;
        assert!(guard < 1000, "no insertion within 20,000 steps");
    }
    a.advance(20);
    let at = a.step;
    let fp = Fingerprint::of(&a).unwrap_or_else(|e| panic!("{e}"));
    let bytes = Checkpoint::capture(&a, fp, OutputState::default())
        .encode()
        .unwrap_or_else(|e| panic!("{e}"));
    let ck = Checkpoint::decode(&bytes, Path::new("mem.bin")).unwrap_or_else(|e| panic!("{e}"));
    let mut b = simulation(&s, &mesh);
    ck.state.restore(&mut b).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(b.step, at);
    a.advance(400);
    b.advance(400);
    let bits = |s: &Simulation| -> Vec<u64> {
        let mut v: Vec<u64> = s.model.x.iter().flatten().map(|c| c.to_bits()).collect();
        v.extend(s.history_row().iter().map(|c| c.to_bits()));
        v
    };
    assert!(ext(&a).inserted() > 0);
    assert_eq!(ext(&a).inserted_at, ext(&b).inserted_at);
    assert_eq!(bits(&a), bits(&b));
}

/// A 3 x 3 x 3-cell box (162 tets) pulled at 0.05 m/s per end for 300 steps, strengths
/// out of reach: the extrinsic model (every facet a tied CIE) against the continuum one
/// (region "none", shared nodes) and the intrinsic one, all at the same explicit step.
/// Every node copy of the extrinsic model sits where its continuum node sits, and the
/// reactions and strain energies agree, to 1e-12 relative (round-off: only the order of
/// the per-node force sums differs). The intrinsic one (reference k_n = 9.44e13 Pa/m on
/// cells of 0.1 mm, E / (k_n H) = 10) is far softer: its reaction is below 80 % of the
/// continuum one (printed).
#[test]
fn before_insertion_the_extrinsic_model_is_the_continuum() {
    let mesh = fdem_core::mesh::structured::box_mesh([0.0; 3], [3.0 * H; 3], [3, 3, 3]);
    let text = |cohesive: &str, dt: Option<f64>| {
        let solver = match dt {
            Some(dt) => format!("time_step = {dt:e}\nend = {{ steps = 300 }}"),
            None => "end = { steps = 300 }".into(),
        };
        bar_text(cohesive, 0.05, &solver)
    };
    // The right end of the box is at x = 3H, not NX H: select it by its own box.
    let fix = |t: String| {
        t.replace(
            &format!("min = [{}, -1, -1]", NX as f64 * H - 1e-3 * H),
            &format!("min = [{}, -1, -1]", 3.0 * H - 1e-3 * H),
        )
    };
    let blocks = [
        "[cohesive]\nregion = \"none\"\n".to_string(),
        extrinsic_block(1e12, 100.0),
        intrinsic_block(1e12, 100.0),
    ];
    // The common step: the smallest computed one of the three.
    let dt = blocks
        .iter()
        .map(|b| {
            let s = scene(&fix(text(b, None)));
            simulation(&s, &mesh).dt
        })
        .fold(f64::INFINITY, f64::min);
    let run = |b: &str| {
        let s = scene(&fix(text(b, Some(dt))));
        let mut sim = simulation(&s, &mesh);
        sim.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
        let m = &sim.model;
        // Reaction of the right end [N] (sum over its prescribed nodes).
        let right = 3.0 * H - 1e-3 * H;
        let reaction: f64 = m
            .constraints
            .iter()
            .zip(&sim.ws.reaction)
            .filter(|(c, _)| m.x0[c.node as usize][0] >= right)
            .map(|(_, r)| r[0])
            .sum();
        let strain = sim.energies().strain;
        (
            sim.model.x.clone(),
            sim.model.node_origin.clone(),
            reaction,
            strain,
            sim.ws.extrinsic.as_ref().map(|e| e.inserted()),
        )
    };
    let (xc, oc, rc, ec, _) = run(&blocks[0]);
    let (xe, oe, re, ee, inserted) = run(&blocks[1]);
    let (_, _, ri, ei, _) = run(&blocks[2]);
    assert_eq!(inserted, Some(0));
    assert!(
        rc > 0.0 && ec > 0.0,
        "the box must be loaded: {rc} N, {ec} J"
    );
    // Continuum node of each mesh node.
    let mut of_mesh = vec![usize::MAX; mesh.points.len()];
    for (v, &o) in oc.iter().enumerate() {
        of_mesh[o as usize] = v;
    }
    let u_scale = xc
        .iter()
        .zip(&oc)
        .map(|(x, &o)| {
            (0..3)
                .map(|k| (x[k] - mesh.points[o as usize][k]).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    let worst = xe
        .iter()
        .zip(&oe)
        .map(|(x, &o)| {
            let y = xc[of_mesh[o as usize]];
            (0..3).map(|k| (x[k] - y[k]).abs()).fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    eprintln!(
        "dt {dt:e} s; reaction: continuum {rc:e} N, extrinsic {re:e} N, intrinsic {ri:e} N ({:.3} of continuum); strain energy {ec:e} / {ee:e} / {ei:e} J; worst copy offset {worst:e} m of displacements {u_scale:e} m",
        ri / rc
    );
    // Positions are stored absolutely (|x| <= 3e-4 m, one ulp 5e-20 m, already 1e-12 of
    // the displacements): copies agree with their continuum node to a few tens of ulp.
    let x_scale = 3.0 * H;
    assert!(
        worst <= 1e-14 * x_scale,
        "copies off their continuum node by {worst:e} m (displacements {u_scale:e} m)"
    );
    assert!(
        (re - rc).abs() <= 1e-12 * rc.abs(),
        "reaction {re:e} vs {rc:e}"
    );
    assert!(
        (ee - ec).abs() <= 1e-12 * ec,
        "strain energy {ee:e} vs {ec:e}"
    );
    assert!(
        ri < 0.8 * rc,
        "intrinsic reaction {ri:e} not softer than {rc:e}"
    );
}

/// One CIE between two tets (edge 0.1 mm, mirrored apexes pulled apart at 0.2 m/s each,
/// all components prescribed): by 3-fold symmetry the interface opens in pure mode I
/// (the tets are in uniaxial stress), so once it has failed it has dissipated
/// G_nC x area. Tolerance 1 %: the trapezoidal work is exact on the linear envelope; the
/// error is the first step after insertion and the step that crosses delta_c, each
/// under a percent of the ~hundreds of steps the softening takes.
#[test]
fn a_single_inserted_cie_dissipates_g_c_times_its_area() {
    let a = 1e-4;
    let g_nc = 10.0;
    let text = format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
{cohesive}
[[constraints]]
name = "top"
nodes = {{ box = {{ min = [-1, -1, {zt}], max = [1, 1, 1] }} }}
motion = {{ type = "ramp", velocity = [0, 0, 0.2], ramp_time = 2e-7 }}
[[constraints]]
name = "bottom"
nodes = {{ box = {{ min = [-1, -1, -1], max = [1, 1, {zb}] }} }}
motion = {{ type = "ramp", velocity = [0, 0, -0.2], ramp_time = 2e-7 }}
[solver]
end = {{ time = 8e-6 }}
[output]
snapshots = false
history_every = 10
"#,
        cohesive = extrinsic_block(25.3e6, g_nc),
        zt = 0.5 * a,
        zb = -0.5 * a,
    );
    let s = scene(&text);
    let mut sim = simulation(&s, &two_tets(a));
    assert_eq!(sim.model.cie_nodes.len(), 1);
    sim.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(ext(&sim).inserted(), 1);
    assert!(
        sim.ws.cie_slots[0].failed(),
        "the CIE must fail within the run"
    );
    let area = 3f64.sqrt() / 4.0 * a * a;
    let en = sim.energies();
    let want = g_nc * area;
    eprintln!(
        "E_D {:e} J, G_nC A {want:e} J, chi {:?}, E_W {:e} J, balance {:e} J, steps {}",
        en.cie_dissipated, sim.ws.cie_slots[0].chi, en.external_work, en.balance_error, sim.step
    );
    assert!((en.cie_dissipated - want).abs() < 0.01 * want);
    assert!(en.balance_error.abs() < 0.01 * en.external_work);
}

/// The coarse reference crush (898 tets) with the cohesive block replaced.
fn coarse_text(cohesive: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/sphere_crush_coarse.toml");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{e}"));
    let a = text.find("[cohesive]").expect("[cohesive]");
    let b = text.find("[contact.law]").expect("[contact.law]");
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/meshes/sphere_h150um.msh");
    format!("{}{cohesive}\n{}", &text[..a], &text[b..])
        .replace("../data/meshes/sphere_h150um.msh", &mesh.to_string_lossy())
}

fn coarse_sim(text: &str) -> (Scene, fdem_core::mesh::TetMesh) {
    let s = load_str(text, Path::new("coarse.toml"), &registry()).unwrap_or_else(|e| panic!("{e}"));
    let (mesh, _) = grain_mesh(&s).unwrap_or_else(|e| panic!("{e}"));
    (s, mesh)
}

/// Least-squares slope of force against travel over travel in [lo, hi] [N/m].
fn slope(rows: &[Vec<f64>], lo: f64, hi: f64) -> f64 {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r[2] >= lo && r[2] <= hi)
        .map(|r| (r[2], r[3]))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}

/// Initial stiffness of the coarse crush: the force/travel slope over travel 0.05-0.2 um,
/// at one common explicit step. The coarse mesh touches the platens at a few nodes, so
/// the contact stress reaches the (compression-blind) shear strength almost at once:
/// the extrinsic model inserts its first CIEs next to the contacts at about 0.24 um of
/// travel, before the tools' ramp ends (0.4 um). The window therefore lies inside the
/// ramp, where the continuum response is already quasi-static (its force/travel ratio
/// is constant to 0.1 % from 0.07 um to 4 um) and before any insertion (asserted).
/// There the extrinsic model's slope is within 2 % of the continuum's (the issue's
/// bound; it is the continuum up to round-off), the intrinsic one's far lower. The
/// forces at 4 um (after insertions near the contacts) are printed for the record.
#[test]
fn coarse_crush_initial_stiffness_extrinsic_matches_continuum() {
    let original = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/sphere_crush_coarse.toml"),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let intrinsic = coarse_text(
        &original[original.find("[cohesive]").unwrap()..original.find("[contact.law]").unwrap()],
    );
    let texts = [
        coarse_text("[cohesive]\nregion = \"none\"\n"),
        coarse_text(&extrinsic_block(25.3e6, 100.0)),
        intrinsic,
    ];
    let dt = texts
        .iter()
        .map(|t| {
            let (s, mesh) = coarse_sim(t);
            simulation(&s, &mesh).dt
        })
        .fold(f64::INFINITY, f64::min);
    let runs: Vec<(f64, f64, Option<f64>)> = texts
        .iter()
        .map(|t| {
            let t = t.replace(
                "end = { travel = 120e-6, breakage = true }",
                &format!("time_step = {dt:e}\nend = {{ travel = 4e-6 }}"),
            );
            assert!(t.contains("travel = 4e-6"));
            let (s, mesh) = coarse_sim(&t);
            let mut sim = simulation(&s, &mesh);
            sim.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
            // Travel at the first insertion (extrinsic only).
            let first = sim.ws.extrinsic.as_ref().map(|e| {
                let s1 = e.inserted_at.iter().copied().min().unwrap_or(u64::MAX);
                sim.rows
                    .iter()
                    .find(|r| r[0] as u64 >= s1)
                    .map_or(f64::INFINITY, |r| r[2])
            });
            let f_end = sim.rows.last().map_or(0.0, |r| r[3]);
            (slope(&sim.rows, 0.05e-6, 0.2e-6), f_end, first)
        })
        .collect();
    let k: Vec<f64> = runs.iter().map(|r| r.0).collect();
    eprintln!(
        "initial stiffness [N/m]: continuum {:.5e}, extrinsic {:.5e} ({:+.2e} %), intrinsic {:.5e} ({:+.3} %); first insertion at travel {:?} m; force at 4 um: {:.3} / {:.3} / {:.3} N",
        k[0],
        k[1],
        100.0 * (k[1] / k[0] - 1.0),
        k[2],
        100.0 * (k[2] / k[0] - 1.0),
        runs[1].2,
        runs[0].1,
        runs[1].1,
        runs[2].1
    );
    assert!(
        runs[1].2.is_some_and(|t| t > 0.2e-6),
        "insertion inside the window"
    );
    assert!((k[1] / k[0] - 1.0).abs() < 0.02);
    assert!(k[2] < 0.5 * k[0], "intrinsic not far softer");
}

/// The coarse crush with extrinsic insertion runs through its peak to the load drop
/// (the stress criterion declares breakage), with |energy balance| within 1 % of E_W at
/// every row (the scheme's O(dt^2) error and the insertion's step-wise jumps of traction
/// direction; the bound of the intrinsic reference test).
#[test]
fn coarse_crush_extrinsic_runs_through_the_peak_with_balanced_energy() {
    let (s, mesh) = coarse_sim(&coarse_text(&extrinsic_block(25.3e6, 100.0)));
    let (model, report) = build_model(&s, &mesh).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(&s, model, report).unwrap_or_else(|e| panic!("{e}"));
    let reason = sim.run(&mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
    let b = sim.breakage();
    let h = sim.history_header();
    let col = |name: &str| h.iter().position(|x| x.starts_with(name)).unwrap();
    let (cw, cb) = (col("E_W"), col("balance_error"));
    let worst = sim
        .rows
        .iter()
        .filter(|r| r[cw] > 1e-9)
        .map(|r| r[cb].abs() / r[cw])
        .fold(0.0, f64::max);
    let peak = b[0].row.unwrap_or(0);
    eprintln!(
        "stop {reason:?}; F_max {:.4} N at travel {:.3e} m; {} CIEs inserted, {} failed; worst |balance|/E_W {worst:.4}; steps {}",
        sim.rows[peak][3],
        sim.rows[peak][2],
        ext(&sim).inserted(),
        sim.ws.cie_slots.iter().filter(|c| c.failed()).count(),
        sim.step
    );
    assert_eq!(reason, StopReason::Breakage);
    assert!(b[0].broken);
    assert!(worst < 0.01);
}

/// Bad extrinsic settings are refused with the file, the line and the field named.
#[test]
fn bad_extrinsic_settings_name_the_field() {
    let base = |cohesive: &str| bar_text(cohesive, 0.05, "end = { steps = 10 }");
    let law = "law = { type = \"linear_softening\" }";
    let cases = [
        (
            "[cohesive]\nregion = \"all\"\ninsertion = \"extrinsic\"\n".to_string(),
            "needs a [cohesive.extrinsic] table",
        ),
        (
            format!("[cohesive]\nregion = \"none\"\ninsertion = \"extrinsic\"\n[cohesive.extrinsic]\n{law}\n"),
            "cohesive.region = \"none\" gives none",
        ),
        (
            format!("[cohesive]\nregion = \"all\"\ninsertion = \"extrinsic\"\n[cohesive.extrinsic]\ncheck_every = 0\n{law}\n"),
            "cohesive.extrinsic.check_every = 0",
        ),
        (
            format!("[cohesive]\nregion = \"all\"\n[cohesive.law]\ntype = \"bilinear\"\n[cohesive.extrinsic]\n{law}\n"),
            "only used with cohesive.insertion = \"extrinsic\"",
        ),
        (
            format!("[cohesive]\nregion = \"all\"\ninsertion = \"extrinsic\"\n[cohesive.law]\ntype = \"bilinear\"\n[cohesive.extrinsic]\n{law}\n"),
            "cohesive.law is the intrinsic law",
        ),
        (
            "[cohesive]\nregion = \"all\"\ninsertion = \"extrinsic\"\n[cohesive.extrinsic]\nlaw = { type = \"linear_softening\", g_nc = -1.0 }\n".to_string(),
            "g_nc",
        ),
    ];
    for (cohesive, want) in cases {
        let text = base(&cohesive);
        let err = load_str(&text, Path::new("bad.toml"), &registry())
            .err()
            .unwrap_or_else(|| panic!("accepted:\n{cohesive}"))
            .to_string();
        assert!(err.contains("bad.toml"), "{err}");
        assert!(err.contains(want), "{err}\nwanted {want}");
    }
}

//! Fragments (issue 4 items 1, 3, 6): detection, properties, pattern and fractal wiring,
//! outputs.

mod common;

use common::*;
use fdem_core::fragments::{properties, summarize_fragments, FragmentProps, FragmentTracker};
use fdem_core::model::{build_model, Model};
use fdem_core::solver::cohesive::CieSlot;
use fdem_core::solver::NoObserver;

/// A cube [0, a]^2 x [-a, a] in element sets top (z > 0) and bottom, CIEs only between
/// them (the plane z = 0), the top face pulled up, the bottom face held: the scene of
/// `physics_core::interface_pulled_apart_dissipates_area_times_gc` with a weak interface.
fn precut_scene(a: f64, end_time: f64) -> String {
    format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[cohesive]
region = {{ between = {{ a = "top", b = "bottom" }} }}
[cohesive.law]
type = "bilinear"
g_nc = 1.0
g_sc = 2.0
initiation = {{ type = "max_nominal_stress", n_max = 1e6, s_max = 2e6, t_max = 2e6 }}

[[constraints]]
name = "top"
nodes = {{ box = {{ min = [-1, -1, {top}], max = [1, 1, 1] }} }}
motion = {{ type = "ramp", velocity = [0, 0, 0.5], ramp_time = 1e-6 }}
[[constraints]]
name = "bottom"
nodes = {{ box = {{ min = [-1, -1, -1], max = [1, 1, {bottom}] }} }}

[solver]
end = {{ time = {end_time} }}
"#,
        top = 0.99 * a,
        bottom = -0.99 * a,
    )
}

fn centroid_z(m: &Model, t: usize) -> f64 {
    m.tets[t].iter().map(|&v| m.x0[v as usize][2]).sum::<f64>() / 4.0
}

/// The pre-cut cube pulled apart separates into exactly two fragments, the tets above
/// and below the plane, whose volumes are a^3 each. Tolerance 1e-12 relative: each
/// volume is a sum of 24 tet volumes from 3x3 determinants of coordinates exact in
/// binary up to a, so the round-off is a few 1e-16; a single mislabelled tet would be
/// off by 1/24.
#[test]
fn precut_cube_pulled_apart_gives_two_fragments_of_the_geometric_volume() {
    let a = 1e-4;
    let sc = scene(&precut_scene(a, 2e-5));
    let mesh = split_box([0.0, 0.0, -a], [a, a, a], [2, 2, 4]);
    let mut sim = simulation(&sc, &mesh);
    let nc = sim.model.cie_nodes.len();
    assert_eq!(nc, 8, "2 x 2 cells x 2 triangles on the plane");
    assert_eq!(sim.fragments.count(), 1);
    sim.run(&mut NoObserver).unwrap();
    let failed = sim.ws.cie_slots.iter().filter(|s| s.failed()).count();
    assert_eq!(failed, nc, "every plane CIE failed");
    assert_eq!(sim.fragments.n_failed(), nc);
    assert_eq!(sim.fragments.count(), 2);
    let frags = sim.fragment_properties();
    assert_eq!(frags.len(), 2);
    let m = &sim.model;
    for f in &frags {
        // Every tet of a fragment lies on one side of the plane.
        let side: Vec<bool> = (0..m.tets.len())
            .filter(|&t| sim.fragments.fragment_of(t) == f.id)
            .map(|t| centroid_z(m, t) > 0.0)
            .collect();
        assert!(
            side.iter().all(|&s| s == side[0]),
            "fragment {} straddles the plane",
            f.id
        );
        assert_eq!(f.tets, 48);
        let v = a * a * a;
        assert!(
            ((f.volume_ref - v) / v).abs() < 1e-12,
            "fragment {} volume {:.17e} vs a^3 {v:.17e}",
            f.id,
            f.volume_ref
        );
    }
    // The top piece moves up with the pulled face: its mass centre is above a/2.
    let top = frags
        .iter()
        .find(|f| f.centre[2] > 0.0)
        .expect("a top fragment");
    assert!(top.centre[2] > 0.5 * a);
}

/// A reference labelling by union-find over the same links, written independently of
/// the tracker: shared model nodes, and the CIEs not in `failed`. Returns for each tet
/// the smallest tet id of its component.
fn reference_labels(m: &Model, failed: &[bool]) -> Vec<u32> {
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let nt = m.tets.len();
    let mut p: Vec<usize> = (0..nt).collect();
    let union = |p: &mut Vec<usize>, a: usize, b: usize| {
        let (ra, rb) = (find(p, a), find(p, b));
        if ra != rb {
            p[ra.max(rb)] = ra.min(rb);
        }
    };
    // Shared nodes: all tets around a node.
    let mut first_tet = vec![usize::MAX; m.n_nodes()];
    for (t, tet) in m.tets.iter().enumerate() {
        for &v in tet {
            let v = v as usize;
            if first_tet[v] == usize::MAX {
                first_tet[v] = t;
            } else {
                union(&mut p, first_tet[v], t);
            }
        }
    }
    for (c, tt) in m.cie_tets.iter().enumerate() {
        if !failed[c] {
            union(&mut p, tt[0] as usize, tt[1] as usize);
        }
    }
    let mut min = vec![u32::MAX; nt];
    for t in 0..nt {
        let r = find(&mut p, t);
        min[r] = min[r].min(t as u32);
    }
    (0..nt).map(|t| min[find(&mut p, t)]).collect()
}

/// SplitMix64: a seeded, reproducible generator for the random failure sequences.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

fn model_of(region: &str, cells: [usize; 3]) -> Model {
    let text = format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[cohesive]
region = {region}
[cohesive.law]
type = "bilinear"
[solver]
end = {{ steps = 1 }}
"#
    );
    let sc = scene(&text);
    let mesh = split_box([0.0, 0.0, -1.0], [1.0, 1.0, 1.0], cells);
    build_model(&sc, &mesh).unwrap_or_else(|e| panic!("{e}")).0
}

/// Random CIE failures in random batches, applied through `update` (the solver's path,
/// from CIE slots with all three points at D = 1; slots with only two points at D = 1
/// must not count): after every batch the incremental labelling equals the union-find
/// reference exactly, and the fragment count equals the number of distinct reference
/// labels. Models: the full FDEM body (every facet a CIE) and region-limited ones
/// (a box of CIEs in a continuum with shared nodes; a single crack plane).
#[test]
fn incremental_update_equals_union_find_reference_after_random_failures() {
    let models = [
        ("\"all\"", model_of("\"all\"", [3, 3, 3])),
        (
            "box",
            model_of(
                "{ box = { min = [0, 0, -0.4], max = [0.7, 1, 1] } }",
                [3, 3, 4],
            ),
        ),
        (
            "between",
            model_of("{ between = { a = \"top\", b = \"bottom\" } }", [3, 3, 2]),
        ),
    ];
    for (name, m) in &models {
        let nc = m.cie_nodes.len();
        assert!(nc > 0, "{name}: no CIE");
        for seed in 0..8u64 {
            let mut rng = Rng(seed * 7919 + 1);
            let mut tr = FragmentTracker::new(m);
            let mut slots = vec![CieSlot::default(); nc];
            let mut failed = vec![false; nc];
            assert_eq!(tr.labels(), reference_labels(m, &failed).as_slice());
            let mut done = 0;
            while done < nc {
                let batch = 1 + rng.below(1 + nc / 10);
                for _ in 0..batch {
                    let c = rng.below(nc);
                    if rng.below(4) == 0 {
                        // Partly damaged: not failed.
                        slots[c].damage = [1.0, 1.0, slots[c].damage[2].max(0.5)];
                    } else {
                        slots[c].damage = [1.0; 3];
                    }
                }
                let newly_expected = slots
                    .iter()
                    .zip(&failed)
                    .filter(|(s, &f)| s.failed() && !f)
                    .count();
                for (f, s) in failed.iter_mut().zip(&slots) {
                    *f = s.failed();
                }
                done = failed.iter().filter(|&&f| f).count();
                let newly = tr.update(m, &slots);
                assert_eq!(newly, newly_expected, "{name} seed {seed}");
                let reference = reference_labels(m, &failed);
                assert_eq!(tr.labels(), reference.as_slice(), "{name} seed {seed}");
                let mut distinct = reference.clone();
                distinct.sort_unstable();
                distinct.dedup();
                assert_eq!(tr.count(), distinct.len(), "{name} seed {seed}");
                assert_eq!(tr.n_failed(), done);
                // No change: nothing to do.
                assert_eq!(tr.update(m, &slots), 0);
                if rng.below(3) == 0 {
                    // Make the remaining ones fail eventually: force progress.
                    let c = (0..nc).find(|&c| !failed[c]);
                    if let Some(c) = c {
                        slots[c].damage = [1.0; 3];
                    }
                }
            }
            // The incremental result equals a from-scratch labelling too.
            let scratch = FragmentTracker::with_failed(m, &failed);
            assert_eq!(tr, scratch, "{name} seed {seed}");
        }
    }
}

/// The state survives serde (the checkpoint stores it) and updates the same afterwards.
#[test]
fn tracker_state_round_trips_through_serde() {
    let m = model_of("\"all\"", [2, 2, 2]);
    let mut tr = FragmentTracker::new(&m);
    tr.fail(&m, &(0..m.cie_nodes.len()).step_by(2).collect::<Vec<_>>());
    let json = serde_json::to_string(&tr).unwrap();
    let mut back: FragmentTracker = serde_json::from_str(&json).unwrap();
    assert_eq!(back, tr);
    let rest: Vec<usize> = (1..m.cie_nodes.len()).step_by(2).collect();
    tr.fail(&m, &rest);
    back.fail(&m, &rest);
    assert_eq!(back, tr);
    assert_eq!(
        tr.count(),
        m.tets.len(),
        "every CIE failed: one fragment per tet"
    );
}

/// Closed form of a box a x b x c of mass M about its centre: M/12 (b^2 + c^2), etc.
fn box_moments(mass: f64, s: [f64; 3]) -> [f64; 3] {
    let mut i = [
        mass / 12.0 * (s[1] * s[1] + s[2] * s[2]),
        mass / 12.0 * (s[0] * s[0] + s[2] * s[2]),
        mass / 12.0 * (s[0] * s[0] + s[1] * s[1]),
    ];
    i.sort_by(|a, b| a.total_cmp(b));
    i
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(f64::MIN_POSITIVE)
}

/// A box of 2 x 3 x 4 cells (144 tets) rigidly rotated and moved: one fragment whose
/// principal moments equal the box's closed form and whose mass centre is the moved
/// centre. The tet second moments are exact for linear tets, so the only error is
/// round-off (sums of 144 terms and a 3x3 eigen-solve): 1e-10 relative.
#[test]
fn inertia_of_a_box_fragment_matches_the_closed_form() {
    let (sa, sb, sc_) = (1e-3, 2e-3, 3e-3);
    let text = format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [{sa}, {sb}, {sc_}], cells = [2, 3, 4] }}
{QUARTZ}
[cohesive]
region = "all"
[cohesive.law]
type = "bilinear"
[solver]
end = {{ steps = 1 }}
"#
    );
    let sc = scene(&text);
    let (mesh, _) = fdem_core::model::grain_mesh(&sc).unwrap();
    let (mut m, _) = build_model(&sc, &mesh).unwrap();
    // Rotation by 0.7 rad about the unit axis (1, 2, 2)/3 (Rodrigues), then a shift.
    let k = [1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0];
    let (s, c) = 0.7f64.sin_cos();
    let rot = |p: [f64; 3]| {
        let kxp = [
            k[1] * p[2] - k[2] * p[1],
            k[2] * p[0] - k[0] * p[2],
            k[0] * p[1] - k[1] * p[0],
        ];
        let kp = k[0] * p[0] + k[1] * p[1] + k[2] * p[2];
        [0, 1, 2].map(|i| p[i] * c + kxp[i] * s + k[i] * kp * (1.0 - c) + [0.1, -0.2, 0.3][i])
    };
    m.x = m.x0.iter().map(|&p| rot(p)).collect();
    // A rigid translation velocity.
    m.v = vec![[1.0, -2.0, 0.5]; m.n_nodes()];
    let tr = FragmentTracker::new(&m);
    let f = properties(&tr, &m, 2650.0, &[]);
    assert_eq!(f.len(), 1);
    let mass = 2650.0 * sa * sb * sc_;
    assert!(close(f[0].mass, mass, 1e-12));
    let want = box_moments(mass, [sa, sb, sc_]);
    for (i, (&got, &w)) in f[0].principal_inertia.iter().zip(&want).enumerate() {
        assert!(close(got, w, 1e-10), "I_{i} = {got:.15e} vs {w:.15e}");
    }
    let cen = rot([0.5 * sa, 0.5 * sb, 0.5 * sc_]);
    for i in 0..3 {
        assert!(
            (f[0].centre[i] - cen[i]).abs() < 1e-15,
            "centre {:?} vs {cen:?}",
            f[0].centre
        );
        assert!(close(f[0].velocity[i], [1.0, -2.0, 0.5][i], 1e-12));
    }
    // Rigid motion keeps the current volume equal to the reference one.
    assert!(close(f[0].volume, f[0].volume_ref, 1e-12));
}

/// The pre-cut cube with its plane CIEs marked failed: two boxes a x a x a at the
/// reference positions, centred at z = -a/2 and a/2, each with the box moments
/// M a^2 / 6 (all three equal). Same round-off tolerance as above.
#[test]
fn halves_of_a_cut_cube_are_two_boxes() {
    let a = 1e-4;
    let sc = scene(&precut_scene(a, 1e-6));
    let mesh = split_box([0.0, 0.0, -a], [a, a, a], [2, 2, 4]);
    let (m, _) = build_model(&sc, &mesh).unwrap();
    let mut tr = FragmentTracker::new(&m);
    assert_eq!(tr.count(), 1);
    let all: Vec<usize> = (0..m.cie_nodes.len()).collect();
    assert_eq!(tr.fail(&m, &all), 8);
    assert_eq!(tr.count(), 2);
    let f = properties(&tr, &m, 2650.0, &[]);
    let mass = 2650.0 * a * a * a;
    let mut zs: Vec<f64> = f.iter().map(|x| x.centre[2]).collect();
    zs.sort_by(|a, b| a.total_cmp(b));
    assert!(
        (zs[0] + 0.5 * a).abs() < 1e-15 && (zs[1] - 0.5 * a).abs() < 1e-15,
        "{zs:?}"
    );
    for x in &f {
        for i in 0..3 {
            assert!(
                close(x.principal_inertia[i], mass * a * a / 6.0, 1e-10),
                "{x:?}"
            );
        }
        assert!(close(
            x.diameter,
            (6.0 * a * a * a / std::f64::consts::PI).cbrt(),
            1e-12
        ));
    }
}

/// Synthetic fragments of the given volume fractions of a unit grain.
fn synthetic(fractions: &[f64]) -> Vec<FragmentProps> {
    fractions
        .iter()
        .enumerate()
        .map(|(i, &f)| FragmentProps {
            id: i as u32,
            tets: 1,
            volume_ref: f,
            volume: f,
            mass: f,
            centre: [0.0; 3],
            velocity: [0.0; 3],
            principal_inertia: [0.0; 3],
            diameter: fdem_core::analysis::fractal::equivalent_diameter(f),
            tools: vec![i % 2],
        })
        .collect()
}

fn settings_of(fragments_toml: &str) -> fdem_core::scene::FragmentSettings {
    let text = format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[solver]
end = {{ steps = 1 }}
{fragments_toml}
"#
    );
    scene(&text).fragments
}

/// The rule set in `[fragments.pattern]` decides the class in the summary, per the table
/// of analysis::pattern (each case worked by hand): with the default f_main = 0.1 the
/// fractions (0.45, 0.35, 0.2) hold three main fragments; with f_main = 0.3 only two.
/// (0.95, 0.03, 0.02): one main, detached 0.05 >= f_debris, f_1 >= f_chip = 0.9 ->
/// chipping; with f_chip = 0.97 -> no main fragment (local crushing). (0.9995, 0.0005):
/// detached 5e-4 < 1e-3 -> intact; with f_debris = 1e-4 -> chipping. Twenty pieces of
/// 0.05: none main.
#[test]
fn pattern_class_follows_the_configured_rule() {
    let names = vec!["top".to_string(), "bottom".to_string()];
    let cases: [(&[f64], &str, &str); 7] = [
        (&[0.45, 0.35, 0.2], "", "three or more main fragments"),
        (
            &[0.45, 0.35, 0.2],
            "[fragments.pattern]\nf_main = 0.3",
            "two main fragments",
        ),
        (&[0.95, 0.03, 0.02], "", "chipping"),
        (
            &[0.95, 0.03, 0.02],
            "[fragments.pattern]\nf_chip = 0.97\nf_debris = 1e-3",
            "no main fragment",
        ),
        (&[0.9995, 0.0005], "", "intact"),
        (
            &[0.9995, 0.0005],
            "[fragments.pattern]\nf_debris = 1e-4",
            "chipping",
        ),
        (
            &[0.05; 20],
            "[fragments]\nfractal_largest = 5",
            "no main fragment",
        ),
    ];
    for (fr, toml, want) in cases {
        let s = settings_of(toml);
        let sum = summarize_fragments(&synthetic(fr), 1.0, &s, &names);
        assert_eq!(sum.pattern.as_deref(), Some(want), "{fr:?} with {toml:?}");
        assert_eq!(sum.count, fr.len());
        assert_eq!(sum.pattern_rule, s.pattern);
        // Tools: fragment i touches tool i % 2.
        let tops: Vec<u32> = (0..fr.len() as u32).filter(|i| i % 2 == 0).collect();
        assert_eq!(sum.tools["top"], tops);
    }
}

/// Fragments built on an exact power law N(>=d) = C d^-D (the i-th largest has
/// d_i = (C / i)^(1/D)) give D back and R^2 = 1 to round-off (1e-9) through the summary;
/// only the `fractal_largest` largest enter the fit (adding tiny pieces off the law does
/// not change it). Two fragments: null with a reason. The JSON keys the study runner
/// reads are present.
#[test]
fn fractal_dimension_is_wired_with_the_configured_fit_size() {
    let d_f = 2.5;
    let c = 1e-3f64;
    let mut fr: Vec<f64> = (1..=8)
        .map(|i| {
            let d = (c / i as f64).powf(1.0 / d_f);
            std::f64::consts::PI * d * d * d / 6.0
        })
        .collect();
    let names: Vec<String> = Vec::new();
    let s = settings_of("[fragments]\nfractal_largest = 8");
    let total: f64 = fr.iter().sum();
    let sum = summarize_fragments(&synthetic(&fr), total, &s, &names);
    assert!(
        (sum.fractal_dimension.unwrap() - d_f).abs() < 1e-9,
        "{sum:?}"
    );
    assert!((sum.fractal_r2.unwrap() - 1.0).abs() < 1e-9);
    assert_eq!(sum.fractal_fragments, 8);
    // Ten tiny equal pieces beyond the 8 kept do not change the fit.
    fr.extend([1e-12; 10]);
    let sum = summarize_fragments(&synthetic(&fr), total, &s, &names);
    assert!((sum.fractal_dimension.unwrap() - d_f).abs() < 1e-9);
    let json = serde_json::to_value(&sum).unwrap();
    for key in ["count", "pattern", "fractal_dimension", "fractal_r2"] {
        assert!(json.get(key).is_some(), "summary key {key}");
    }
    assert_eq!(json["count"], 18);
    let two = summarize_fragments(&synthetic(&[0.6, 0.4]), 1.0, &s, &names);
    assert_eq!(two.fractal_dimension, None);
    assert!(two
        .fractal_reason
        .as_deref()
        .unwrap()
        .contains("at least 3"));
    let json = serde_json::to_value(&two).unwrap();
    assert!(json["fractal_dimension"].is_null() && json["fractal_r2"].is_null());
}

/// Bad `[fragments]` values are config errors naming the file, the line and the value.
#[test]
fn bad_fragment_settings_are_config_errors() {
    let base = format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[solver]
end = {{ steps = 1 }}
"#
    );
    let cases = [
        (
            "[fragments.pattern]\nf_main = 0.7\n",
            "f_main` = 0.7",
            "f_main",
        ),
        (
            "[fragments]\nfractal_largest = 1\n",
            "fractal_largest = 1",
            "fractal_largest",
        ),
        ("[fragments]\ncsv_every = 0\n", "csv_every = 0", "csv_every"),
        (
            "[fragments]\ncsv_at_times = [2e-6, 1e-6]\n",
            "increase",
            "csv_at_times",
        ),
        (
            "[fragments]\ncsv_at_times = [-1.0]\n",
            "csv_at_times[0] = -1",
            "csv_at_times",
        ),
        (
            "[fragments]\nmain_fraction = 0.2\n",
            "main_fraction",
            "main_fraction",
        ),
    ];
    for (extra, want, key) in cases {
        let text = format!("{base}{extra}");
        let e = fdem_core::scene::load_str(&text, std::path::Path::new("test.toml"), &registry())
            .err()
            .unwrap_or_else(|| panic!("{extra:?} accepted"));
        let msg = e.to_string();
        assert!(
            msg.contains(want) && msg.contains("test.toml"),
            "{extra:?}: {msg}"
        );
        let line = text
            .lines()
            .position(|l| l.trim_start().starts_with(key))
            .map(|i| i + 1)
            .unwrap();
        assert!(
            msg.contains(&format!(":{line}")),
            "{extra:?}: line {line} not in {msg}"
        );
    }
}

/// A full run through the run directory: the pre-cut cube with a fragments CSV at a
/// chosen time and every 400 steps, `fragments.csv` and `summary.json["fragments"]`
/// at the end, `fragment_id` in the VTU snapshots. Checked against the run's own
/// tracker (2 fragments of a^3, pattern "two main fragments": two fractions of 0.5 >=
/// f_main) and the step counts of the intervals.
#[test]
fn run_directory_holds_fragment_outputs() {
    let a = 1e-4;
    let text = format!(
        "{}\n[fragments]\ncsv_at_times = [1e-5]\ncsv_every = 400\n",
        precut_scene(a, 2e-5)
    );
    let sc = scene(&text);
    let mesh = split_box([0.0, 0.0, -a], [a, a, a], [2, 2, 4]);
    let mut sim = simulation(&sc, &mesh);
    let dir = tempfile::tempdir().unwrap();
    let mut w = fdem_core::output::RunWriter::create(dir.path(), &sc)
        .unwrap()
        .with_snapshots(fdem_core::output::write_snapshot);
    let reason = sim.run(&mut w).unwrap();
    let summary = fdem_core::output::summarize(&sim, reason, 0.0);
    w.write_summary(&summary).unwrap();
    w.write_fragments(&sim).unwrap();

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    let f = &json["fragments"];
    assert_eq!(f["count"], 2);
    assert_eq!(f["pattern"], "two main fragments");
    assert!(f["fractal_dimension"].is_null() && f["fractal_r2"].is_null());
    assert!(f["fractal_reason"].as_str().unwrap().contains("2 fragment"));

    let csv = std::fs::read_to_string(dir.path().join("fragments.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("id,tets,time [s],volume_ref [m^3]"));
    assert_eq!(lines.len(), 3);
    for l in &lines[1..] {
        let v: f64 = l.split(',').nth(3).unwrap().parse().unwrap();
        assert!(((v - a * a * a) / (a * a * a)).abs() < 1e-9, "{l}");
    }

    // Intermediate CSVs: every 400 steps, plus the first step at or after 1e-5 s.
    let mut want: Vec<u64> = (1..=sim.step).filter(|s| s % 400 == 0).collect();
    let at = (1..=sim.step)
        .find(|&s| s as f64 * sim.dt >= 1e-5 * (1.0 - 1e-12))
        .unwrap();
    want.push(at);
    want.sort_unstable();
    want.dedup();
    let mut got: Vec<u64> = std::fs::read_dir(dir.path().join("fragments"))
        .unwrap()
        .map(|e| {
            let n = e.unwrap().file_name().into_string().unwrap();
            n.trim_start_matches("step_")
                .trim_end_matches(".csv")
                .parse()
                .unwrap()
        })
        .collect();
    got.sort_unstable();
    assert_eq!(got, want);
    // The fragments' surfaces: one STL per fragment (at most `fractal_largest`), each
    // read back closed with the fragment's outer and crack faces.
    let n_frag = sim
        .fragment_properties()
        .len()
        .min(sim.scene.fragments.fractal_largest);
    let stls: Vec<_> = std::fs::read_dir(dir.path().join("fragment_surfaces"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(stls.len(), n_frag);
    for p in &stls {
        let s = fdem_core::io::read_surface(p, 1.0).unwrap();
        assert!(s.triangles.len() >= 4, "{}", p.display());
    }

    // The last snapshot carries the tracker's labels.
    let last = format!("snapshots/step_{:09}.vtu", sim.step);
    let vtu = fdem_core::io::read_vtu(&dir.path().join(last)).unwrap();
    let arr = vtu
        .cell_data
        .iter()
        .find(|d| d.name == "fragment_id")
        .expect("fragment_id array");
    let ids: Vec<i64> = match &arr.values {
        fdem_core::io::Values::I64(v) => v.clone(),
        other => panic!("fragment_id as {other:?}"),
    };
    let want: Vec<i64> = sim.fragments.labels().iter().map(|&l| l as i64).collect();
    assert_eq!(ids, want);
}

/// Each fragment's surface (the STL export) is closed and encloses the fragment: every
/// edge is shared by exactly two triangles traversed in opposite directions, and the
/// divergence-theorem volume of the triangles equals the sum of the fragment's tet
/// volumes at the current positions. Tolerance 1e-12 relative: both are sums of a few
/// dozen triple products of the same coordinates (round-off a few 1e-16); one missing or
/// flipped face would change the volume by a whole face's pyramid.
#[test]
fn fragment_surfaces_are_closed_and_enclose_the_fragment_volume() {
    let a = 1e-4;
    let sc = scene(&precut_scene(a, 2e-5));
    let mesh = split_box([0.0, 0.0, -a], [a, a, a], [2, 2, 4]);
    let mut sim = simulation(&sc, &mesh);
    // Intact: one fragment whose surface is the box's 2 (2x2 + 2x4 + 2x4) x 2 = 80
    // outer triangles (the plane's CIEs are bonded, so its facets are not surface).
    let before = sim.fragment_surfaces();
    assert_eq!(before.len(), 1);
    assert_eq!(before[0].1.triangles.len(), 80);
    sim.run(&mut NoObserver).unwrap();
    let surfaces = sim.fragment_surfaces();
    assert_eq!(surfaces.len(), 2);
    let m = &sim.model;
    for (id, s) in &surfaces {
        // The two halves: 2x2x2 outer cells' faces (5 sides) plus the 8 crack facets.
        assert_eq!(s.triangles.len(), 2 * (4 + 4 * 4) + 8, "fragment {id}");
        let mut edges = std::collections::HashMap::new();
        for t in &s.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        for (&(i, j), &n) in &edges {
            assert_eq!(n, 1, "edge {i}-{j} used {n} times in one direction");
            assert_eq!(edges.get(&(j, i)), Some(&1), "edge {i}-{j} has no twin");
        }
        let v_surf: f64 = s
            .triangles
            .iter()
            .map(|t| {
                let (p, q, r) = (s.points[t[0]], s.points[t[1]], s.points[t[2]]);
                (p[0] * (q[1] * r[2] - q[2] * r[1]) - p[1] * (q[0] * r[2] - q[2] * r[0])
                    + p[2] * (q[0] * r[1] - q[1] * r[0]))
                    / 6.0
            })
            .sum();
        let v_tets: f64 = (0..m.tets.len())
            .filter(|&t| sim.fragments.fragment_of(t) == *id)
            .map(|t| {
                let p = m.tets[t].map(|v| m.x[v as usize]);
                fdem_core::mesh::tet_volume(&p[0], &p[1], &p[2], &p[3])
            })
            .sum();
        assert!(
            ((v_surf - v_tets) / v_tets).abs() < 1e-12,
            "fragment {id}: surface volume {v_surf:e} vs tets {v_tets:e}"
        );
    }
}

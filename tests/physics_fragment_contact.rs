//! Fragment contact (node-to-face penalty with Coulomb friction) between separate bodies
//! of one mesh and between the faces of a failed CIE plane, against closed forms.
//!
//! Geometry: a lower block 0.2 x 0.2 x 0.1 mm (fixed at its base) and an upper block
//! 0.08 x 0.08 x 0.1 mm on it, meshed independently (non-matching interface, no node of
//! one on an edge line of the other), quartz.
//! Smallest tet height h_min = 1.44e-5 m (reported by each test).

mod common;

use common::*;
use fdem_core::mesh::structured::box_mesh;
use fdem_core::mesh::TetMesh;
use fdem_core::solver::Simulation;

const L: f64 = 2e-4;

/// Two boxes in one mesh (tags 1 = lower, 2 = upper): two separate bodies.
fn two_blocks(gap: f64) -> TetMesh {
    let lower = box_mesh([0.0, 0.0, -0.5 * L], [L, L, 0.0], [4, 4, 2]);
    let upper = box_mesh(
        [0.3 * L, 0.3 * L, gap],
        [0.7 * L, 0.7 * L, 0.5 * L + gap],
        [3, 3, 3],
    );
    let mut m = lower.clone();
    let off = m.points.len();
    m.points.extend_from_slice(&upper.points);
    m.tets.extend(upper.tets.iter().map(|t| t.map(|v| v + off)));
    m.tet_tags = (0..m.tets.len())
        .map(|t| if t < lower.tets.len() { 1 } else { 2 })
        .collect();
    m
}

/// A displacement program sampled every `dt_s` from a function of time.
fn program(t_end: f64, n: usize, u: impl Fn(f64) -> [f64; 3]) -> String {
    let times: Vec<String> = (0..=n)
        .map(|i| format!("{:.9e}", t_end * i as f64 / n as f64))
        .collect();
    let values: Vec<String> = (0..=n)
        .map(|i| {
            let v = u(t_end * i as f64 / n as f64);
            format!("[{:.9e}, {:.9e}, {:.9e}]", v[0], v[1], v[2])
        })
        .collect();
    format!(
        "{{ type = \"displacement\", times = [{}], values = [{}] }}",
        times.join(", "),
        values.join(", ")
    )
}

/// Smooth step 0 -> 1 over [a, b] (C1).
fn smooth(t: f64, a: f64, b: f64) -> f64 {
    let s = ((t - a) / (b - a)).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// Integral of `smooth` from a: the displacement of a velocity that rises smoothly to 1.
fn smooth_travel(t: f64, a: f64, b: f64) -> f64 {
    if t <= a {
        return 0.0;
    }
    let w = b - a;
    let s = ((t - a) / w).min(1.0);
    let ramp = w * (s * s * s - 0.5 * s * s * s * s);
    ramp + (t - b).max(0.0)
}

fn h_min(sim: &Simulation) -> f64 {
    sim.model
        .tet_height
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min)
}

/// Largest penetration [m] of the upper body's base nodes (z0 = `z_base`) into the
/// lower body's top surface (z0 = 0), measured vertically: each base node is located
/// in the lower top triangle under it (barycentric in x-y) and compared with the
/// triangle's interpolated height. Independent of the contact module's projection.
fn max_penetration(sim: &Simulation, lower_top: &[[u32; 3]], base: &[usize]) -> f64 {
    let x = &sim.model.x;
    let mut worst = 0.0f64;
    for &u in base {
        let p = x[u];
        for f in lower_top {
            let [a, b, c] = f.map(|v| x[v as usize]);
            let det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
            let l1 = ((p[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (p[1] - a[1])) / det;
            let l2 = ((b[0] - a[0]) * (p[1] - a[1]) - (p[0] - a[0]) * (b[1] - a[1])) / det;
            let l0 = 1.0 - l1 - l2;
            if l0 >= -1e-9 && l1 >= -1e-9 && l2 >= -1e-9 {
                let z = l0 * a[2] + l1 * b[2] + l2 * c[2];
                worst = worst.max(z - p[2]);
                break;
            }
        }
    }
    worst
}

/// The lower body's top faces (all corners at z0 = 0 and tag 1) and the upper body's
/// base nodes (z0 = `z_base`, in tag-2 tets).
fn interface(sim: &Simulation, z_base: f64) -> (Vec<[u32; 3]>, Vec<usize>) {
    let m = &sim.model;
    let lower_node: Vec<bool> = {
        let mut l = vec![false; m.n_nodes()];
        for (t, tet) in m.tets.iter().enumerate() {
            if m.tet_tag[t] == 1 {
                for &v in tet {
                    l[v as usize] = true;
                }
            }
        }
        l
    };
    let top: Vec<[u32; 3]> = m
        .surface_faces
        .iter()
        .filter(|f| {
            f.iter()
                .all(|&v| lower_node[v as usize] && m.x0[v as usize][2].abs() < 1e-12)
        })
        .copied()
        .collect();
    let base: Vec<usize> = (0..m.n_nodes())
        .filter(|&v| !lower_node[v] && (m.x0[v][2] - z_base).abs() < 1e-12)
        .collect();
    (top, base)
}

const PRESS: f64 = 4e-7;
const T_PRESS: f64 = 2e-6;
const T_DRAG0: f64 = 2.5e-6;
const T_DRAG1: f64 = 4.5e-6;
const T_STEADY: f64 = 5e-6;
const V_DRAG: f64 = 1.0;

/// Scene of a press (the top face goes down by PRESS over T_PRESS) and a drag in x
/// (speed rising smoothly to V_DRAG over [T_DRAG0, T_DRAG1]), bottom face fixed.
fn press_and_shear_scene(extra: &str, top_z: f64, bottom_z: f64, t_end: f64, drag: f64) -> String {
    let motion = program(t_end, 400, |t| {
        [
            drag * smooth_travel(t, T_DRAG0, T_DRAG1),
            0.0,
            -PRESS * smooth(t, 0.0, T_PRESS),
        ]
    });
    format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
{extra}
[contact]
[contact.law]
type = "penalty_coulomb"
friction = 0.5

[[constraints]]
name = "top"
nodes = {{ box = {{ min = [-1, -1, {top:.6e}], max = [1, 1, 1] }} }}
motion = {motion}
[[constraints]]
name = "bottom"
nodes = {{ box = {{ min = [-1, -1, -1], max = [1, 1, {bot:.6e}] }} }}

[solver]
bulk_viscosity = {{ linear = 0.5, quadratic = 1.2 }}
end = {{ time = {t_end:.6e} }}
"#,
        top = top_z - 1e-9,
        bot = bottom_z + 1e-9,
    )
}

/// The box of the pre-cut tests: two blocks split at z = 0 (`common::split_box`, 3 x 3 x 4
/// cells) joined by a plane of bilinear CIEs (`law` adds lines to its `[cohesive.law]`),
/// pressed and dragged at `drag` as in [`press_and_shear_scene`], fragment contact on or
/// off.
fn precut_box(law: &str, drag: f64, fragments: bool) -> (fdem_core::scene::Scene, TetMesh) {
    let extra = format!("[cohesive]\nregion = {{ between = {{ a = \"top\", b = \"bottom\" }} }}\n[cohesive.law]\ntype = \"bilinear\"\n{law}");
    let text = press_and_shear_scene(&extra, 0.5 * L, -0.5 * L, 2e-5, drag).replace(
        "[contact]\n",
        &format!("[contact]\nfragments = {fragments}\n"),
    );
    let mesh = split_box([0.0, 0.0, -0.5 * L], [L, L, 0.5 * L], [3, 3, 4]);
    (scene(&text), mesh)
}

/// Two separate bodies pressed together and sheared for 1e4 steps.
///
/// * No interpenetration: the penalty k_n = E / h per unit area lets a contact sink by
///   p h / E, a few 1e-3 h at the interface pressures here (up to ~3e8 Pa at the punch
///   edges). The tolerance 0.01 h_min is above that, 0.5 times the press depth (what
///   unopposed bodies would overlap by) and 50 times below the depth limit (which a
///   tunnelling node would have passed).
/// * Friction: over the steady sliding part, E_F grows by mu sum_n N_n ds_n, N the total
///   normal force of the contacts and ds the relative x motion of the upper base nodes
///   and the lower top nodes (kinematics, not the law's plastic slip). 2 % covers the
///   elastic (stick) share of the slip, the normal force changing along the drag, and
///   the nodes at the punch edge whose slip differs from the mean.
#[test]
fn separate_bodies_pressed_and_sheared() {
    let steps = 17_000u64;
    let text = press_and_shear_scene("", 0.5 * L, -0.5 * L, 2e-5, V_DRAG);
    let sc = scene(&text);
    let mut sim = simulation(&sc, &two_blocks(0.0));
    let h = h_min(&sim);
    assert!(
        sim.ws.fragment_contact.is_some(),
        "two bodies: fragment contact on by default"
    );
    let (top, base) = interface(&sim, 0.0);
    assert!(
        !top.is_empty() && base.len() == 16,
        "{} base nodes",
        base.len()
    );
    let lower_top: Vec<usize> = (0..sim.model.n_nodes())
        .filter(|&v| sim.model.tet_tag[0] == 1 && sim.model.x0[v][2].abs() < 1e-12)
        .filter(|&v| !base.contains(&v))
        .collect();
    let mean_dx = |sim: &Simulation, set: &[usize]| {
        set.iter()
            .map(|&v| sim.model.x[v][0] - sim.model.x0[v][0])
            .sum::<f64>()
            / set.len() as f64
    };
    // Lower top nodes under the punch (they slide against the upper base).
    let under: Vec<usize> = lower_top
        .iter()
        .copied()
        .filter(|&v| {
            let p = sim.model.x0[v];
            p[0] > 0.35 * L && p[0] < 0.65 * L && p[1] > 0.35 * L && p[1] < 0.65 * L
        })
        .collect();
    let mut worst: f64 = 0.0;
    let mut expected = 0.0;
    let (mut prev_rel, mut prev_n) = (0.0, 0.0);
    let mut f_start = None;
    let mut e_max_err: f64 = 0.0;
    for _ in 0..steps {
        sim.step();
        if sim.step % 10 == 0 {
            worst = worst.max(max_penetration(&sim, &top, &base));
        }
        let fc = sim.ws.fragment_contact.as_ref().unwrap();
        let n = fc.total_normal_force();
        let rel = mean_dx(&sim, &base) - mean_dx(&sim, &under);
        if sim.time > T_STEADY {
            f_start.get_or_insert_with(|| sim.energies().friction);
            expected += 0.5 * 0.5 * (n + prev_n) * (rel - prev_rel);
        }
        prev_rel = rel;
        prev_n = n;
        if sim.step % 100 == 0 {
            let e = sim.energies();
            e_max_err = e_max_err.max(e.balance_error.abs() / e.external_work.abs().max(1e-300));
        }
    }
    let e = sim.energies();
    let fc = sim.ws.fragment_contact.as_ref().unwrap();
    eprintln!(
        "h_min {h:.3e} m, max penetration {worst:.3e} m = {:.2e} h_min; N = {:.3} N; builds {} pairs {}",
        worst / h,
        fc.total_normal_force(),
        fc.stats.builds,
        fc.stats.pairs
    );
    assert!(
        sim.time > T_STEADY + 3e-6,
        "drag too short: t = {}",
        sim.time
    );
    assert!(
        worst < 0.01 * h,
        "penetration {worst:.3e} m vs h_min {h:.3e} m"
    );
    let f_start = f_start.unwrap();
    let df = e.friction - f_start;
    eprintln!(
        "E_F steady {df:.5e} J, mu N slip {expected:.5e} J, balance err max {e_max_err:.2e} of E_W"
    );
    assert!(expected > 0.0);
    assert!(
        (df - expected).abs() < 0.02 * expected,
        "E_F = {df:.5e} J vs mu N slip = {expected:.5e} J"
    );
    // The energy balance stays closed with fragment contact on (1 % of E_W).
    assert!(e_max_err < 0.01, "balance error {e_max_err:.3e} of E_W");
}

/// A block released 0.005 h above another falls under gravity (1e6 m/s^2: the 0.45 m/s
/// impact of a 1e-7 m fall within a few hundred steps), bounces and comes to rest:
/// bulk viscosity damps the ringing. At rest its mass centre velocity is below 1 % of
/// the impact speed sqrt(2 g H), its base sits on the lower block within 0.001 h (the
/// static penetration m g / K is ~1e-11 m; a tunnelled block would be > 0.5 h below,
/// past the depth limit), and the energy balance closes within 1 % of E_W.
#[test]
fn dropped_block_comes_to_rest() {
    let g = 1e6;
    let drop = 1e-7;
    let text = format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[contact.law]
type = "penalty_coulomb"
friction = 0.5

[[constraints]]
name = "bottom"
nodes = {{ box = {{ min = [-1, -1, -1], max = [1, 1, {bot:.6e}] }} }}

[solver]
gravity = [0, 0, {gz}]
bulk_viscosity = {{ linear = 0.5, quadratic = 1.2 }}
end = {{ steps = 10000 }}
"#,
        bot = -0.5 * L + 1e-9,
        gz = -g
    );
    let sc = scene(&text);
    let mut sim = simulation(&sc, &two_blocks(drop));
    let h = h_min(&sim);
    let (top, base) = interface(&sim, drop);
    let upper: Vec<usize> = (0..sim.model.n_nodes())
        .filter(|&v| {
            let m = &sim.model;
            m.node_tets
                .of(v)
                .iter()
                .any(|&e| m.tet_tag[(e / 4) as usize] == 2)
        })
        .collect();
    let mass: f64 = upper.iter().map(|&v| sim.model.mass[v]).sum();
    let v_cm = |sim: &Simulation| {
        let m = &sim.model;
        upper
            .iter()
            .map(|&v| m.mass[v] * (m.v[v][2] + 0.5 * sim.dt * m.a[v][2]))
            .sum::<f64>()
            / mass
    };
    let v_impact = (2.0 * g * drop).sqrt();
    let mut worst: f64 = 0.0;
    let mut e_max_err: f64 = 0.0;
    for _ in 0..10_000 {
        sim.step();
        worst = worst.max(max_penetration(&sim, &top, &base));
        if sim.step % 1000 == 0 {
            let e = sim.energies();
            eprintln!(
                "drop step {}: W {:.3e} K {:.3e} S {:.3e} F {:.3e} C {:.3e} V {:.3e} err {:.3e}",
                sim.step,
                e.external_work,
                e.kinetic,
                e.strain,
                e.friction,
                e.contact,
                e.viscous,
                e.balance_error
            );
        }
        if sim.step % 100 == 0 {
            let e = sim.energies();
            if e.external_work > 0.0 {
                e_max_err = e_max_err.max(e.balance_error.abs() / e.external_work);
            }
        }
    }
    let v_end = v_cm(&sim);
    // Vertical gap of the base nodes to the lower block (negative: penetration).
    let pen_end = max_penetration(&sim, &top, &base);
    let mean_base_z: f64 = base.iter().map(|&v| sim.model.x[v][2]).sum::<f64>() / base.len() as f64;
    eprintln!(
        "h_min {h:.3e}; v_impact {v_impact:.3} m/s, v_end {v_end:.3e} m/s; max penetration {worst:.3e} m, at end {pen_end:.3e} m; base z {mean_base_z:.3e} m; balance err {e_max_err:.2e}"
    );
    assert!(v_end.abs() < 0.01 * v_impact, "still moving: {v_end} m/s");
    assert!(
        worst < 0.001 * h,
        "penetration {worst:.3e} m vs h_min {h:.3e} m"
    );
    // Resting on it, not floating above: the base is within 0.001 h of z = 0 (the lower
    // block itself compresses by m g / (E A / H) ~ 1e-12 m).
    assert!(
        mean_base_z.abs() < 0.001 * h,
        "base at z = {mean_base_z:.3e} m"
    );
    // The energy balance stays closed through the impact and the settling (1 % of E_W).
    assert!(e_max_err < 0.01, "balance error {e_max_err:.3e} of E_W");
}

/// A box pre-cut by a failed CIE plane at z = 0 (crack faces of one body, matching
/// nodes), pressed: the fragment contact keeps the crack faces apart (same tolerance and
/// reasoning as for separate bodies), and the same run with `fragments = false` lets the
/// faces pass through each other (the control: its overlap exceeds the tolerance many
/// times). With matching twins at the free edges of the crack plane, nodes lie on the
/// edge lines of the other face: the edge taper keeps their contact energy continuous,
/// and the energy balance closes within 1 % of E_W (it was ~20x E_W without it).
/// Crack faces press with half the CIE law's k_n per unit area (the hand-over penalty,
/// see `fragment_contact::FragmentContact::new`): k_n = 1e16 Pa/m here makes that about
/// E / h of this mesh (h ~ 2e-5 m), the penalty the estimates below assume; with the
/// quartz k_n = 9.44e13 Pa/m the crack would be 50 times more compliant than this
/// 0.2 mm box (the artificial compliance of an intact CIE, kept after failure).
#[test]
fn precut_box_faces_stay_apart() {
    let run = |fragments: bool, steps: u64| {
        let (sc, mesh) = precut_box("k_n = 1e16\n", 0.0, fragments);
        let mut sim = simulation(&sc, &mesh);
        assert_eq!(sim.ws.fragment_contact.is_some(), fragments);
        for c in 0..sim.ws.cie_slots.len() {
            sim.fail_cie(c);
        }
        let h = h_min(&sim);
        let m = &sim.model;
        // Lower crack face: the b or a facets below z = 0 are CIE facets, not surface
        // faces; take the bottom tets' facets at z = 0 from the CIEs.
        let mut lower_top = Vec::new();
        let mut base = Vec::new();
        for (c, nd) in m.cie_nodes.iter().enumerate() {
            let [ta, tb] = m.cie_tets[c];
            let below = |t: u32| m.tet_tag[t as usize] == 1;
            let (lo, hi) = if below(ta) { (0, 3) } else { (3, 0) };
            let _ = tb;
            lower_top.push([nd[lo], nd[lo + 1], nd[lo + 2]]);
            for k in 0..3 {
                base.push(nd[hi + k] as usize);
            }
        }
        base.sort_unstable();
        base.dedup();
        let mut worst: f64 = 0.0;
        let mut e_max_err: f64 = 0.0;
        for _ in 0..steps {
            sim.step();
            if sim.step % 10 == 0 {
                worst = worst.max(max_penetration(&sim, &lower_top, &base));
            }
            if sim.step % 100 == 0 {
                let e = sim.energies();
                e_max_err =
                    e_max_err.max(e.balance_error.abs() / e.external_work.abs().max(1e-300));
                if sim.step % 2000 == 0 {
                    eprintln!("pre-cut {fragments} step {}: W {:.3e} K {:.3e} S {:.3e} F {:.3e} C {:.3e} V {:.3e} err {:.3e}", sim.step, e.external_work, e.kinetic, e.strain, e.friction, e.contact, e.viscous, e.balance_error);
                }
            }
        }
        (h, worst, e_max_err, sim.energies())
    };
    let (h, worst, err, e) = run(true, 12_000);
    eprintln!(
        "pre-cut: h_min {h:.3e}, max penetration {worst:.3e} m = {:.2e} h; balance err {err:.2e}; E_W {:.3e} J, E_F {:.3e} J",
        worst / h,
        e.external_work,
        e.friction
    );
    assert!(
        worst < 0.01 * h,
        "penetration {worst:.3e} m vs h_min {h:.3e}"
    );
    assert!(err < 0.01, "balance error {err:.3e} of E_W");
    let (_, worst_off, _, _) = run(false, 2_000);
    eprintln!("without fragment contact: max overlap {worst_off:.3e} m");
    // Unopposed, the upper half follows its top face down: the faces overlap by the
    // press depth (0.01 h here), less 10 % for the elastic shortening.
    assert!(worst_off > 0.9 * PRESS, "control overlap {worst_off:.3e} m");
    // With contact the overlap is well below the unopposed one (penalty estimate
    // ~0.1 PRESS; measured 0.09 PRESS).
    assert!(
        worst < 0.6 * worst_off,
        "{worst:.3e} m vs unopposed {worst_off:.3e} m"
    );
}

/// The scene of two tets (`common::two_tets` of edge 1e-4 m) joined by one CIE with
/// fragment contact, their apexes squeezed together.
fn two_tets_squeezed() -> String {
    format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[cohesive]
region = "all"
[cohesive.law]
type = "bilinear"
[contact]
fragments = true
[contact.law]
type = "penalty_coulomb"
friction = 0.5
[[constraints]]
name = "top"
nodes = {{ box = {{ min = [-1, -1, 0.99e-4], max = [1, 1, 1] }} }}
motion = {{ type = "ramp", velocity = [0, 0, -0.2], ramp_time = 1e-6 }}
[[constraints]]
name = "bottom"
nodes = {{ box = {{ min = [-1, -1, -1], max = [1, 1, -0.99e-4] }} }}
[solver]
bulk_viscosity = {{ linear = 0.5, quadratic = 1.2 }}
end = {{ steps = 1 }}
"#
    )
}

/// The exclusion rule: two tets joined by one CIE, squeezed apex to apex. While the CIE
/// is intact its copies of the shared corners touch the other tet's faces at their
/// corners; they are bonded, so no contact may act (a penalty there would be spurious).
/// Once the CIE has failed the twins are no longer bonded: the crack faces must carry
/// the load by contact and stay apart within 0.01 h (as above).
#[test]
fn bonded_twins_are_excluded_failed_twins_touch() {
    let a = 1e-4;
    let sc = scene(&two_tets_squeezed());
    for failed in [false, true] {
        let mut sim = simulation(&sc, &two_tets(a));
        if failed {
            sim.fail_cie(0);
        }
        let h = h_min(&sim);
        let nd = sim.model.cie_nodes[0];
        // Side a is tet 0 (above z = 0) in `two_tets`? Take whichever is below.
        let below =
            sim.model.x0[sim.model.tets[sim.model.cie_tets[0][0] as usize][3] as usize][2] < 0.0;
        let (lo, hi) = if below { (0, 3) } else { (3, 0) };
        let lower = [[nd[lo], nd[lo + 1], nd[lo + 2]]];
        let upper: Vec<usize> = (0..3).map(|k| nd[hi + k] as usize).collect();
        let mut worst: f64 = 0.0;
        let mut max_active = 0;
        for _ in 0..2000 {
            sim.step();
            let fc = sim.ws.fragment_contact.as_ref().expect("fragments = true");
            max_active = max_active.max(fc.stats.active);
            worst = worst.max(max_penetration(&sim, &lower, &upper));
        }
        let fc = sim.ws.fragment_contact.as_ref().unwrap();
        eprintln!(
            "failed = {failed}: active contacts up to {max_active}, N = {:.3e} N, penetration {worst:.3e} m ({:.2e} h)",
            fc.total_normal_force(),
            worst / h
        );
        if failed {
            assert!(max_active >= 3, "crack faces carry no contact");
            assert!(worst < 0.01 * h, "penetration {worst:.3e} m");
        } else {
            assert_eq!(max_active, 0, "contact between bonded twins");
        }
    }
}

/// The box pre-cut by a failed CIE plane (matching crack faces: every node of one face
/// sits on a node, hence on the edge lines, of the other), pressed and then sheared in
/// x by ~1.5 face sizes. The edge taper keeps the contact energy continuous where nodes
/// cross face edges or leave the crack plane at its free edges, so:
/// * the energy balance closes within 1 % of E_W (it was ~20x E_W without the taper);
/// * over steady sliding E_F grows by mu N slip within 2 % (same measure and reasoning
///   as for separate bodies: N the contacts' total normal force, slip the relative x
///   motion of the two crack faces' nodes);
/// * the crack faces stay apart within 0.01 h_min (as above).
#[test]
fn precut_box_pressed_and_sheared() {
    let steps = 17_000u64;
    let (sc, mesh) = precut_box("", V_DRAG, true);
    let mut sim = simulation(&sc, &mesh);
    for c in 0..sim.ws.cie_slots.len() {
        sim.fail_cie(c);
    }
    let h = h_min(&sim);
    let m = &sim.model;
    let mut lower_top = Vec::new();
    let (mut upper, mut lower) = (Vec::new(), Vec::new());
    for (c, nd) in m.cie_nodes.iter().enumerate() {
        let lo = if m.tet_tag[m.cie_tets[c][0] as usize] == 1 {
            0
        } else {
            3
        };
        let hi = 3 - lo;
        lower_top.push([nd[lo], nd[lo + 1], nd[lo + 2]]);
        for k in 0..3 {
            upper.push(nd[hi + k] as usize);
            lower.push(nd[lo + k] as usize);
        }
    }
    for s in [&mut upper, &mut lower] {
        s.sort_unstable();
        s.dedup();
    }
    let mean_dx = |sim: &Simulation, set: &[usize]| {
        set.iter()
            .map(|&v| sim.model.x[v][0] - sim.model.x0[v][0])
            .sum::<f64>()
            / set.len() as f64
    };
    let (mut worst, mut e_max_err, mut expected) = (0.0f64, 0.0f64, 0.0);
    let (mut prev_rel, mut prev_n) = (0.0, 0.0);
    let mut f_start = None;
    for _ in 0..steps {
        sim.step();
        if sim.step % 10 == 0 {
            worst = worst.max(max_penetration(&sim, &lower_top, &upper));
        }
        let n = sim
            .ws
            .fragment_contact
            .as_ref()
            .unwrap()
            .total_normal_force();
        let rel = mean_dx(&sim, &upper) - mean_dx(&sim, &lower);
        if sim.time > T_STEADY {
            f_start.get_or_insert_with(|| sim.energies().friction);
            expected += 0.5 * 0.5 * (n + prev_n) * (rel - prev_rel);
        }
        prev_rel = rel;
        prev_n = n;
        if sim.step % 100 == 0 {
            let e = sim.energies();
            e_max_err = e_max_err.max(e.balance_error.abs() / e.external_work.abs().max(1e-300));
        }
    }
    let e = sim.energies();
    let df = e.friction - f_start.unwrap();
    eprintln!(
        "pre-cut sheared: t {:.3e} s, slip {prev_rel:.3e} m, max penetration {:.2e} h_min, balance err max {e_max_err:.2e} of E_W (E_W {:.3e} J), E_F steady {df:.5e} J vs mu N slip {expected:.5e} J",
        sim.time,
        worst / h,
        e.external_work
    );
    assert!(
        sim.time > T_STEADY + 3e-6,
        "drag too short: t = {}",
        sim.time
    );
    assert!(
        worst < 0.01 * h,
        "penetration {worst:.3e} m vs h_min {h:.3e} m"
    );
    assert!(expected > 0.0);
    assert!(
        (df - expected).abs() < 0.02 * expected,
        "E_F = {df:.5e} J vs mu N slip = {expected:.5e} J"
    );
    assert!(e_max_err < 0.01, "balance error {e_max_err:.3e} of E_W");
}

/// The fragment-contact springs of the stable step on two tets joined by one CIE,
/// against areas computed here from the coordinates. Each node has the tributary area
/// A_o of its outer faces and A_c of its CIE facet (a third of each face's area); on an
/// outer face it presses with E / h over A_o and with the crack penalty k_n / 2 over
/// A_c (`fragment_contact::mixed_penalty`), on a crack face with k_n / 2 over both, so
/// its own spring is k_v = max(E / h A_o + k_n / 2 A_c, k_n / 2 (A_o + A_c)), and the
/// bound is 2 k_v + 2 max_u k_u (Gershgorin, see `potential_springs`). The relative
/// tolerance 1e-12 covers the different summation order of the areas. The bound before
/// session 16 took E / h over A_o + A_c: here that is 24 times the crack part, so the
/// shared corners' springs would be about 3.6 times larger and fail the comparison.
#[test]
fn stable_step_springs_take_the_crack_penalty_over_crack_faces() {
    let sc = scene(&two_tets_squeezed());
    let sim = simulation(&sc, &two_tets(1e-4));
    let m = &sim.model;
    assert_eq!(m.cie_nodes.len(), 1);
    let law = sc.contact.as_ref().unwrap().law.as_ref();
    let youngs = sc.material.solid.youngs_modulus();
    let k_n = sc.cohesive.law.as_ref().unwrap().max_stiffness()[0];
    let springs = fdem_core::solver::fragment_contact::potential_springs(m, law, youngs, Some(k_n));
    let tri_area = |t: [usize; 3]| {
        let p = t.map(|v| m.x0[v]);
        let (u, w) = (
            [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]],
            [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]],
        );
        let c = [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ];
        0.5 * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
    };
    let crack: Vec<usize> = m.cie_nodes[0].iter().map(|&v| v as usize).collect();
    let stiff = |p: f64, area: f64| {
        let (kn, kt) = law.stiffness(p);
        kn.max(kt) * area
    };
    let mut own = vec![0.0; m.n_nodes()];
    let mut crack_part_ratio: f64 = 0.0;
    for (t, tet) in m.tets.iter().enumerate() {
        let tet = tet.map(|v| v as usize);
        let e_over_h = youngs / m.tet_height[t];
        for v in tet {
            let (mut a_o, mut a_c) = (0.0, 0.0);
            for skip in 0..4 {
                let face: Vec<usize> = (0..4).filter(|&k| k != skip).map(|k| tet[k]).collect();
                if !face.contains(&v) {
                    continue;
                }
                let area = tri_area([face[0], face[1], face[2]]) / 3.0;
                if face.iter().all(|u| crack.contains(u)) {
                    a_c += area;
                } else {
                    a_o += area;
                }
            }
            own[v] =
                (stiff(e_over_h, a_o) + stiff(0.5 * k_n, a_c)).max(stiff(0.5 * k_n, a_o + a_c));
            if a_c > 0.0 {
                crack_part_ratio =
                    crack_part_ratio.max(stiff(e_over_h, a_c) / stiff(0.5 * k_n, a_c));
            }
        }
    }
    let k_max = own.iter().cloned().fold(0.0, f64::max);
    eprintln!("E/h over the crack penalty: {crack_part_ratio:.1}");
    assert!(crack_part_ratio > 10.0, "the test needs E / h >> k_n / 2");
    assert_eq!(springs.len(), m.n_nodes(), "every node can touch");
    for &(v, k) in &springs {
        let expect = 2.0 * own[v as usize] + 2.0 * k_max;
        assert!(
            (k - expect).abs() <= 1e-12 * expect,
            "node {v}: spring {k:e} N/m, expected {expect:e}"
        );
    }
}

/// The penalty of a node at a crack mouth is the area-weighted mean of its two parts,
/// and exactly one of them when the other has no area (so contacts of nodes without
/// crack faces keep their bits).
#[test]
fn mixed_penalty_weights_outer_and_crack_areas() {
    use fdem_core::solver::fragment_contact::mixed_penalty;
    let (e_h, k_c) = (2e15, 5e13);
    // 1/4 of the area outer: (2e15 + 3 x 5e13) / 4, exact in binary up to rounding.
    let p = mixed_penalty(e_h, k_c, 4e-10, 1e-10);
    let expect = (e_h + 3.0 * k_c) / 4.0;
    assert!((p - expect).abs() <= 1e-15 * expect, "{p:e} vs {expect:e}");
    assert_eq!(
        mixed_penalty(e_h, k_c, 3e-10, 3e-10).to_bits(),
        e_h.to_bits()
    );
    assert_eq!(mixed_penalty(e_h, k_c, 3e-10, 0.0).to_bits(), k_c.to_bits());
    assert_eq!(mixed_penalty(e_h, k_c, 0.0, 0.0).to_bits(), e_h.to_bits());
}

/// CIEs that fail in shear while pressed shut: the pre-cut box of
/// `precut_box_pressed_and_sheared`, its crack plane intact and weak in shear (s_max =
/// t_max = 2 MPa, G_sc = 0.5 J/m^2), pressed and dragged. Half the CIEs fail first, so
/// the twins of a failed CIE stay bonded through its intact neighbours around the same
/// mesh node; the facets of a failed CIE must still press on each other (the exclusion
/// rule's exception), and their contact takes over the CIE's compression energy (a
/// node already in contact widens its area to its new crack faces). When the rule
/// barred that contact, the energy booked as handed over was lost: the error reached
/// 37 % of E_W a few steps after the first failures, and E_D turned negative.
///
/// Tolerances. E_D >= 0 at every 10th step. The balance error (every 100th step, as for
/// the pre-cut crack): within 6 % of E_W throughout and 1 % at the end. The hand-over is
/// exact only when each node presses on its own twin facet at the CIE point's opening;
/// a node of several failed CIEs carries them through one contact, on one face at one
/// gap, so the energy its contact takes differs from theirs by the spread of their
/// openings: measured 5.1 % of E_W just after the second group of failures, decaying to
/// 0.4 % as E_W grows (the error itself stays at 0.9-1.5e-8 J).
#[test]
fn cies_failing_closed_keep_the_energy_balance() {
    let (sc, mesh) = precut_box(
        "g_sc = 0.5\ninitiation = { type = \"max_nominal_stress\", n_max = 25.3e6, s_max = 2e6, t_max = 2e6 }\n",
        V_DRAG,
        true,
    );
    let mut sim = simulation(&sc, &mesh);
    let n_cies = sim.ws.cie_slots.len();
    let (mut worst, mut min_dissipated) = (0.0f64, 0.0f64);
    let (mut failed, mut first_batch) = (0, 0);
    for _ in 0..6000 {
        sim.step();
        if sim.step % 10 == 0 {
            let e = sim.energies();
            min_dissipated = min_dissipated.min(e.cie_dissipated);
            if sim.step % 100 == 0 {
                worst = worst.max(e.balance_error.abs() / e.external_work.abs().max(1e-300));
            }
            failed = (0..n_cies).filter(|&c| sim.cie_slot(c).failed()).count();
            if first_batch == 0 {
                first_batch = failed;
            }
        }
    }
    let e = sim.energies();
    let end = e.balance_error.abs() / e.external_work.abs();
    let fc = sim.ws.fragment_contact.as_ref().unwrap();
    eprintln!(
        "{failed} of {n_cies} CIEs failed ({first_batch} first); handed over {:.3e} J; balance error up to {worst:.2e} of E_W, {end:.2e} at the end; E_D >= {min_dissipated:.3e} J",
        fc.handed_over
    );
    assert!(
        first_batch > 0 && first_batch < n_cies,
        "first failures: {first_batch} of {n_cies}"
    );
    assert!(fc.handed_over > 0.0, "no CIE failed closed");
    assert!(min_dissipated >= 0.0, "E_D = {min_dissipated:e} J");
    assert!(worst < 0.06, "balance error {worst:.3e} of E_W");
    assert!(end < 0.01, "balance error {end:.3e} of E_W at the end");
}

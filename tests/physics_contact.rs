//! Contact and interface compliance against closed forms.

mod common;

use common::*;
use fdem_core::mesh::structured::box_mesh;

/// A continuum block (0.2 mm cube) held at its top face, pressed onto a platen that
/// rises by 0.2 um and then drags sideways, reaching 1 m/s smoothly, for 20 um more.
/// While the contact slides, Coulomb friction dissipates mu N per unit slip: the test
/// integrates mu N d(slip) from the platen's normal force and the relative motion of
/// platen and contact nodes (kinematics, not the law's internal plastic slip) over the
/// steady-sliding part of the drag and compares it with the ledger's E_F. Bulk viscosity
/// (b1 = 0.5) damps the friction-excited ringing of the block, without which the contact
/// nodes chatter and stick intermittently. 1 % covers the elastic part of the slip
/// (|F_t| / k_t changes as N does) and the trapezoidal sums.
/// End of the drag [s].
const T_END: f64 = 3.400000000e-05;
/// Start of the steady sliding at 1 m/s [s].
const T_STEADY: f64 = 1.500000000e-05;

#[test]
fn dragged_block_dissipates_mu_n_times_slip() {
    let text = format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[contact.law]
type = "penalty_coulomb"
friction = 0.5

[[tools]]
name = "platen"
shape = {{ type = "platen", normal = [0, 0, 1] }}
motion = {{ type = "displacement", times = [0.000000000e+00, 2.000000000e-07, 4.000000000e-07, 6.000000000e-07, 8.000000000e-07, 1.000000000e-06, 1.200000000e-06, 1.400000000e-06, 1.600000000e-06, 1.800000000e-06, 2.000000000e-06, 2.200000000e-06, 2.400000000e-06, 2.600000000e-06, 2.800000000e-06, 3.000000000e-06, 3.200000000e-06, 3.400000000e-06, 3.600000000e-06, 3.800000000e-06, 4.000000000e-06, 6.000000000e-06, 6.200000000e-06, 6.400000000e-06, 6.600000000e-06, 6.800000000e-06, 7.000000000e-06, 7.200000000e-06, 7.400000000e-06, 7.600000000e-06, 7.800000000e-06, 8.000000000e-06, 8.200000000e-06, 8.400000000e-06, 8.600000000e-06, 8.800000000e-06, 9.000000000e-06, 9.200000000e-06, 9.400000000e-06, 9.600000000e-06, 9.800000000e-06, 1.000000000e-05, 1.020000000e-05, 1.040000000e-05, 1.060000000e-05, 1.080000000e-05, 1.100000000e-05, 1.120000000e-05, 1.140000000e-05, 1.160000000e-05, 1.180000000e-05, 1.200000000e-05, 1.220000000e-05, 1.240000000e-05, 1.260000000e-05, 1.280000000e-05, 1.300000000e-05, 1.320000000e-05, 1.340000000e-05, 1.360000000e-05, 1.380000000e-05, 1.400000000e-05, 3.400000000e-05], values = [[0.000000000e+00, 0, 0.000000000e+00], [0.000000000e+00, 0, 1.450000000e-09], [0.000000000e+00, 0, 5.600000000e-09], [0.000000000e+00, 0, 1.215000000e-08], [0.000000000e+00, 0, 2.080000000e-08], [0.000000000e+00, 0, 3.125000000e-08], [0.000000000e+00, 0, 4.320000000e-08], [0.000000000e+00, 0, 5.635000000e-08], [0.000000000e+00, 0, 7.040000000e-08], [0.000000000e+00, 0, 8.505000000e-08], [0.000000000e+00, 0, 1.000000000e-07], [0.000000000e+00, 0, 1.149500000e-07], [0.000000000e+00, 0, 1.296000000e-07], [0.000000000e+00, 0, 1.436500000e-07], [0.000000000e+00, 0, 1.568000000e-07], [0.000000000e+00, 0, 1.687500000e-07], [0.000000000e+00, 0, 1.792000000e-07], [0.000000000e+00, 0, 1.878500000e-07], [0.000000000e+00, 0, 1.944000000e-07], [0.000000000e+00, 0, 1.985500000e-07], [0.000000000e+00, 0, 2.000000000e-07], [0.000000000e+00, 0, 2.000000000e-07], [1.234375000e-10, 0, 2.000000000e-07], [9.750000000e-10, 0, 2.000000000e-07], [3.248437500e-09, 0, 2.000000000e-07], [7.600000000e-09, 0, 2.000000000e-07], [1.464843750e-08, 0, 2.000000000e-07], [2.497500000e-08, 0, 2.000000000e-07], [3.912343750e-08, 0, 2.000000000e-07], [5.760000000e-08, 0, 2.000000000e-07], [8.087343750e-08, 0, 2.000000000e-07], [1.093750000e-07, 0, 2.000000000e-07], [1.434984375e-07, 0, 2.000000000e-07], [1.836000000e-07, 0, 2.000000000e-07], [2.299984375e-07, 0, 2.000000000e-07], [2.829750000e-07, 0, 2.000000000e-07], [3.427734375e-07, 0, 2.000000000e-07], [4.096000000e-07, 0, 2.000000000e-07], [4.836234375e-07, 0, 2.000000000e-07], [5.649750000e-07, 0, 2.000000000e-07], [6.537484375e-07, 0, 2.000000000e-07], [7.500000000e-07, 0, 2.000000000e-07], [8.537484375e-07, 0, 2.000000000e-07], [9.649750000e-07, 0, 2.000000000e-07], [1.083623438e-06, 0, 2.000000000e-07], [1.209600000e-06, 0, 2.000000000e-07], [1.342773437e-06, 0, 2.000000000e-07], [1.482975000e-06, 0, 2.000000000e-07], [1.629998438e-06, 0, 2.000000000e-07], [1.783600000e-06, 0, 2.000000000e-07], [1.943498438e-06, 0, 2.000000000e-07], [2.109375000e-06, 0, 2.000000000e-07], [2.280873438e-06, 0, 2.000000000e-07], [2.457600000e-06, 0, 2.000000000e-07], [2.639123438e-06, 0, 2.000000000e-07], [2.824975000e-06, 0, 2.000000000e-07], [3.014648437e-06, 0, 2.000000000e-07], [3.207600000e-06, 0, 2.000000000e-07], [3.403248438e-06, 0, 2.000000000e-07], [3.600975000e-06, 0, 2.000000000e-07], [3.800123437e-06, 0, 2.000000000e-07], [4.000000000e-06, 0, 2.000000000e-07], [2.400000000e-05, 0, 2.000000000e-07]] }}

[[constraints]]
name = "top"
nodes = {{ box = {{ min = [-1, -1, 1.99e-4], max = [1, 1, 1] }} }}

[solver]
bulk_viscosity = {{ linear = 0.5, quadratic = 1.2 }}
end = {{ time = 3.400000000e-05 }}
[output]
history_every = 50
"#
    );
    let sc = scene(&text);
    let mesh = box_mesh([0.0; 3], [2e-4; 3], [3, 3, 3]);
    let mut sim = simulation(&sc, &mesh);
    // Integrate mu N |slip| over the drag phase by hand, from the tool's normal force and
    // the mean tangential motion of the contact nodes.
    let bottom: Vec<usize> = (0..sim.model.n_nodes())
        .filter(|&i| sim.model.x0[i][2] < 1e-12)
        .collect();
    let mean_x = |sim: &fdem_core::solver::Simulation| {
        bottom
            .iter()
            .map(|&i| sim.model.x[i][0] - sim.model.x0[i][0])
            .sum::<f64>()
            / bottom.len() as f64
    };
    let mut expected = 0.0;
    let mut prev_rel = 0.0;
    let mut prev_n = 0.0;
    let mut f_start = None;
    let mut ratio_mid = None;
    while sim.time < T_END {
        sim.step();
        let n = sim.model.tools[0].force[2];
        let rel = sim.model.tools[0].displacement[0] - mean_x(&sim);
        if sim.time > T_STEADY {
            f_start.get_or_insert_with(|| sim.energies().friction);
            expected += 0.5 * 0.5 * (n + prev_n) * (rel - prev_rel);
        }
        if ratio_mid.is_none() && sim.time > 0.5 * (T_STEADY + T_END) {
            let f = sim.model.tools[0].force;
            ratio_mid = Some(f[0].abs() / f[2]);
        }
        prev_rel = rel;
        prev_n = n;
    }
    let f_start = f_start.unwrap();
    let e = sim.energies();
    assert!(
        (e.friction - f_start - expected).abs() < 0.01 * expected,
        "E_F = {:.5e} J (at the start of steady sliding {f_start:.5e} J), mu N slip = {expected:.5e} J",
        e.friction
    );
    eprintln!(
        "E_F during steady sliding {:.5e} J, mu N slip {expected:.5e} J",
        e.friction - f_start
    );
    let r = ratio_mid.unwrap();
    eprintln!("F_t / N at mid-drag {r:.6}");
    // Every node slides: the platen feels mu N (1e-3 for the viscous normal force).
    assert!((r - 0.5).abs() < 1e-3, "F_t / N = {r}");
}

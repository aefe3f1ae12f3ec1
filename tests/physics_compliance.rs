//! The artificial compliance of intrinsic CIEs (PHYSICS.md section 11).

mod common;

use common::*;
use fdem_core::mesh::structured::box_mesh;
use fdem_core::solver::NoObserver;

/// A 0.3 mm cube of tets with a CIE on every interior facet (3 x 3 x 3 cells, 162 tets,
/// 270 CIEs) in uniaxial tension: face x = 0 held in x, face x = L pulled to a strain of
/// 1e-4 over 200 wave transits (quasi-static: the dynamic part of the force is ~L/(cT),
/// 0.5 %). The effective modulus E_eff = (F/A)/(u/L) is compared with the uniform-stress
/// (Reuss) estimate, in which every facet carries the macroscopic stress:
/// 1/E_R = 1/E + (1/V) sum_CIE A (n_x^4 / k_n + n_x^2 (1 - n_x^2) / k_s).
/// That estimate is a lower bound of the stiffness (complementary energy) and E an upper
/// bound; the test asserts E_R <= E_eff <= E, with 1 % slack for the dynamic residue,
/// and prints the three numbers (reported in docs/physics.md). The strain stays far
/// below initiation (sigma ~ 5 MPa << 25 MPa), so no damage can blur the comparison.
#[test]
fn intrinsic_cies_soften_a_cube_between_the_reuss_estimate_and_e() {
    let l = 3e-4;
    let strain = 1e-4;
    let c = (94.4e9f64 / 2650.0).sqrt();
    let t_load = 200.0 * l / c;
    let text = format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[cohesive]
region = "all"
[cohesive.law]
type = "bilinear"
[[constraints]]
name = "held"
nodes = {{ box = {{ min = [-1, -1, -1], max = [1e-9, 1, 1] }} }}
components = [true, false, false]
[[constraints]]
name = "pulled"
nodes = {{ box = {{ min = [{xmin}, -1, -1], max = [1, 1, 1] }} }}
components = [true, false, false]
motion = {{ type = "ramp", velocity = [{v}, 0, 0], ramp_time = {t_load} }}
[solver]
end = {{ time = {t_end} }}
"#,
        xmin = l - 1e-9,
        // Ramp over t_load (mean speed v/2), then hold the speed for another 10 % of it.
        v = strain * l / (0.5 * t_load + 0.1 * t_load),
        t_end = 1.1 * t_load,
    );
    let sc = scene(&text);
    let mesh = box_mesh([0.0; 3], [l; 3], [3, 3, 3]);
    let mut sim = simulation(&sc, &mesh);
    sim.run(&mut NoObserver).unwrap();
    let m = &sim.model;
    // Reaction of the held face (constraint entries of the first constraint).
    let f: f64 = m
        .constraints
        .iter()
        .zip(&sim.ws.reaction)
        .filter(|(c, _)| c.motion == 0)
        .map(|(_, r)| r[0])
        .sum();
    let u = fdem_core::model::tools::displacement(&m.constraint_motions[1], sim.time)[0];
    let e_eff = (f.abs() / (l * l)) / (u / l);
    let (kn, ks) = (9.44e13, 4.22e13);
    let mut s = 0.0;
    for (ci, nd) in m.cie_nodes.iter().enumerate() {
        let p: Vec<[f64; 3]> = nd[..3].iter().map(|&v| m.x0[v as usize]).collect();
        let n = fdem_core::mesh::cross(
            &fdem_core::mesh::sub(&p[1], &p[0]),
            &fdem_core::mesh::sub(&p[2], &p[0]),
        );
        let nx = n[0] / fdem_core::mesh::norm(&n);
        s += m.cie_area[ci] * (nx.powi(4) / kn + nx * nx * (1.0 - nx * nx) / ks);
    }
    let e = 94.4e9;
    let e_reuss = 1.0 / (1.0 / e + s / (l * l * l));
    eprintln!(
        "E = {e:.4e} Pa, E_eff = {e_eff:.4e} Pa ({:.1} % of E), Reuss estimate {e_reuss:.4e} Pa ({:.1} % of E)",
        100.0 * e_eff / e,
        100.0 * e_reuss / e
    );
    assert!(
        e_eff >= 0.99 * e_reuss && e_eff <= 1.01 * e,
        "E_eff {e_eff:e}"
    );
    assert_eq!(
        fdem_core::solver::FailureShares::of(&sim.ws.cie_slots).failed,
        0
    );
}

//! Physics core checks against closed forms (issue: physics core).

mod common;

use common::*;
use fdem_core::solver::{FailureShares, NoObserver};

/// Two blocks of tets joined by CIEs on the plane z = 0 (2 CIEs, 6 nodal points), the
/// top face pulled up at 0.2 m/s (smooth ramp), the bottom face held. The tets are ~70
/// times stiffer than the interface springs, so the opening is nearly uniform and every
/// point fails in mode I; each nodal point dissipates G_nC A/3, so E_D = A G_nC = a^2
/// 100 J/m^2. Tolerance 1 %: the per-point trapezoidal work integral errs by far less
/// (< 1e-4, one step's triangle), and the BK rule adds (shear ratio)^2 100 J/m^2 for the
/// small shear of the non-symmetric Kuhn tets (< 0.1 %). Energy balance within 1 % of
/// the external work (the scheme's O(dt^2) error is far smaller).
#[test]
fn interface_pulled_apart_dissipates_area_times_gc() {
    let a = 1e-4;
    let text = format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
{QUARTZ}
[cohesive]
region = {{ between = {{ a = "top", b = "bottom" }} }}
[cohesive.law]
type = "bilinear"

[[constraints]]
name = "top"
nodes = {{ box = {{ min = [-1, -1, 0.99e-4], max = [1, 1, 1] }} }}
motion = {{ type = "ramp", velocity = [0, 0, 0.2], ramp_time = 2e-6 }}
[[constraints]]
name = "bottom"
nodes = {{ box = {{ min = [-1, -1, -1], max = [1, 1, -0.99e-4] }} }}

[solver]
end = {{ time = 6e-5 }}
"#
    );
    let sc = scene(&text);
    let mesh = split_box([0.0, 0.0, -a], [a, a, a], [1, 1, 2]);
    let mut sim = simulation(&sc, &mesh);
    assert_eq!(sim.model.cie_nodes.len(), 2);
    sim.run(&mut NoObserver).unwrap();
    let e = sim.energies();
    let expected = a * a * 100.0;
    eprintln!(
        "E_D {:.6e} J vs A G_C {expected:.6e} J; balance {:.3e} of E_W {:.3e}",
        e.cie_dissipated, e.balance_error, e.external_work
    );
    assert_eq!(
        FailureShares::of(&sim.ws.cie_slots).failed,
        2,
        "{:?}",
        sim.ws.cie_slots
    );
    assert!(
        (e.cie_dissipated - expected).abs() < 0.01 * expected,
        "E_D = {:.6e}, A G_C = {expected:.6e}",
        e.cie_dissipated
    );
    assert!(
        e.balance_error.abs() < 0.01 * e.external_work,
        "balance {:.3e} of E_W {:.3e}",
        e.balance_error,
        e.external_work
    );
}

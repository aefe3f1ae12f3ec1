//! The solver's intact-CIE path (`solver::cohesive`: no per-step history while a CIE's
//! points are on the law's intact branch) against the full per-step bookkeeping of the
//! same law, in one process, on raw f64 values.

mod common;

use common::{cube_platens_with_default_nested_laws, scene, simulation};
use fdem_core::error::ParamError;
use fdem_core::laws::{CohesiveLaw, CohesiveResponse};
use fdem_plugins::bilinear::Bilinear;
use serde::{Deserialize, Serialize};

/// The built-in bilinear law with its intact branch hidden: every point goes through
/// `update_batch` and the trapezoidal work, as before session 7 (and as a run-time
/// plugin law does).
#[derive(Debug, Serialize, Deserialize)]
#[serde(transparent)]
struct FullBookkeeping(Bilinear);

#[typetag::serde(name = "test_full_bookkeeping_bilinear")]
impl CohesiveLaw for FullBookkeeping {
    fn validate(&self) -> Result<(), ParamError> {
        self.0.validate()
    }
    fn n_state(&self) -> usize {
        self.0.n_state()
    }
    fn init_state(&self, point: usize, state: &mut [f64]) {
        self.0.init_state(point, state)
    }
    fn max_stiffness(&self) -> [f64; 3] {
        self.0.max_stiffness()
    }
    fn update(&self, delta: &[f64; 3], state: &mut [f64]) -> CohesiveResponse {
        self.0.update(delta, state)
    }
    fn update_batch(&self, delta: &[[f64; 3]], state: &mut [f64], out: &mut [CohesiveResponse]) {
        self.0.update_batch(delta, state, out)
    }
}

fn bits(v: &[[f64; 3]]) -> Vec<u64> {
    v.iter().flatten().map(|x| x.to_bits()).collect()
}

/// Two runs of a cube crush (brittle interfaces) through onset, damage and failure: the built-in law (intact CIEs
/// evaluated without history) and the same law with its intact branch hidden. Positions,
/// CIE forces, the law's history and every slot field but the work agree bit for bit at
/// every step (the same arithmetic: the contract of `CohesiveLaw::intact_stiffness`, and
/// the onset slot rebuilt from the previous step's positions). The work differs in
/// rounding only: for an intact point the trapezoidal sum telescopes to
/// 1/2 delta K delta in exact arithmetic, which the intact path books directly. Each step
/// adds a few ulps of the energy the point holds then to the summed form: over the 9,000
/// steps here about 1e-12 of the largest energy it held (points unload before they fail,
/// so that is not the current value: measured up to 1.2e-10 of it). 1e-10 of the largest
/// work the point showed so far (sampled every 25 steps; plus 1e-30 J) bounds it, while a
/// missed or doubled increment (about 1e-3 of the energy per step of loading) would
/// exceed it by orders.
#[test]
fn intact_path_equals_the_full_bookkeeping() {
    // The shipped cube crush with brittle interfaces, so that CIEs fail (all three points
    // at D = 1) soon after onset.
    let text = cube_platens_with_default_nested_laws().replace(
        "[cohesive.law]\n",
        "[cohesive.law]\ng_nc = 1.0\ng_sc = 2.0\n",
    );
    let intact = scene(&text);
    let mut full = scene(&text);
    // The same parameters as the TOML: the defaults with those fracture energies.
    full.cohesive.law = Some(Box::new(FullBookkeeping(Bilinear {
        g_nc: 1.0,
        g_sc: 2.0,
        ..Bilinear::default()
    })));
    let (mesh, _) = fdem_core::model::grain_mesh(&intact).unwrap_or_else(|e| panic!("{e}"));
    let mut a = simulation(&intact, &mesh);
    let mut b = simulation(&full, &mesh);
    assert!(a.ws.cie_intact.iter().all(|&i| i));
    assert!(b.ws.cie_intact.iter().all(|&i| !i));
    let mut largest = vec![0.0f64; 3 * a.ws.cie_slots.len()];
    let mut left = 0;
    for step in 1..=9000 {
        a.advance(1);
        b.advance(1);
        assert_eq!(bits(&a.model.x), bits(&b.model.x), "positions, step {step}");
        let (fa, fb): (Vec<u64>, Vec<u64>) = (
            a.cie_forces()
                .iter()
                .flatten()
                .flatten()
                .map(|v| v.to_bits())
                .collect(),
            b.cie_forces()
                .iter()
                .flatten()
                .flatten()
                .map(|v| v.to_bits())
                .collect(),
        );
        assert_eq!(fa, fb, "CIE forces, step {step}");
        if step % 25 != 0 {
            continue;
        }
        // The law's history of a removed CIE (three points at D = 1) is never read again:
        // the intact path stops updating it at removal, the full bookkeeping kept
        // calling the law on it. Compare the others.
        let per = a.ws.cie_state.len() / a.ws.cie_slots.len();
        for c in 0..a.ws.cie_slots.len() {
            if b.ws.cie_slots[c].failed() {
                continue;
            }
            let range = c * per..(c + 1) * per;
            let (sa, sb) = (&a.ws.cie_state[range.clone()], &b.ws.cie_state[range]);
            let same = sa.iter().zip(sb).all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(
                same,
                "law history of CIE {c}, step {step}: {sa:?} against {sb:?}"
            );
        }
        for c in 0..a.ws.cie_slots.len() {
            let (p, q) = (a.cie_slot(c), b.ws.cie_slots[c]);
            assert_eq!(bits(&p.delta), bits(&q.delta), "CIE {c} delta, step {step}");
            assert_eq!(
                bits(&p.traction),
                bits(&q.traction),
                "CIE {c} traction, step {step}"
            );
            for k in 0..3 {
                assert_eq!(
                    p.damage[k].to_bits(),
                    q.damage[k].to_bits(),
                    "CIE {c} damage"
                );
                assert_eq!(p.chi[k].to_bits(), q.chi[k].to_bits(), "CIE {c} chi");
                assert_eq!(
                    p.recoverable[k].to_bits(),
                    q.recoverable[k].to_bits(),
                    "CIE {c} recoverable, step {step}"
                );
                let top = &mut largest[3 * c + k];
                *top = top.max(p.work[k].abs()).max(q.work[k].abs());
                assert!(
                    (p.work[k] - q.work[k]).abs() <= 1e-10 * *top + 1e-30,
                    "CIE {c} point {k} work {:e} against {:e} (largest {:e}), step {step}",
                    p.work[k],
                    q.work[k],
                    *top
                );
            }
        }
        left = a.ws.cie_intact.iter().filter(|&&i| !i).count();
    }
    // The comparison must have gone through onsets and failures.
    let failed = b.ws.cie_slots.iter().filter(|s| s.failed()).count();
    println!("{left} CIEs left the intact branch, {failed} failed");
    assert!(
        left > 0 && failed > 0,
        "{left} CIEs left the branch, {failed} failed"
    );
    // The ledger's totals, against the tools' work (the balance's own scale).
    let (ea, eb) = (a.energies(), b.energies());
    let scale = 1e-10 * eb.external_work.abs();
    assert!(
        (ea.cie_dissipated - eb.cie_dissipated).abs() <= scale,
        "{ea:?} against {eb:?}"
    );
    assert!(
        (ea.cie_recoverable - eb.cie_recoverable).abs() <= scale,
        "{ea:?} against {eb:?}"
    );
    assert!(
        (ea.balance_error - eb.balance_error).abs() <= scale,
        "{ea:?} against {eb:?}"
    );
}

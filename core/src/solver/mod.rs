//! The explicit solver: stable step, force terms, central-difference integration, the
//! energy ledger and stopping rules.
//!
//! One step (read top to bottom in [`Simulation::step`]):
//! 1. half-step velocities v_{n+1/2} = v_{n-1/2} + dt a_n; prescribed components set;
//! 2. positions x_{n+1} = x_n + dt v_{n+1/2}; tools moved to t_{n+1};
//! 3. forces at x_{n+1}: tets, CIEs, tool contact (each its own module), gathered per
//!    node in a fixed order; gravity;
//! 4. accelerations a = f / m; the ledger's work terms integrated (trapezoidal rule).
//!
//! No allocation happens in the step loop: every buffer lives in [`Workspace`].

pub mod blocks;
pub mod broad_phase;
pub mod checkpoint;
pub mod cohesive;
pub mod extrinsic; // extrinsic: insertion check and inserted-CIE forces (issue 8 item 2)
pub mod fragment_contact;
pub mod gather; // speed: fixed-size per-node gather records
pub mod health; // phys: solver health checks (issue 8 item 4)
mod ledger;
pub mod mass_scaling; // phys: optional mass scaling
pub mod peak; // phys: per-step peak force
pub mod phase_times;
pub mod solid;
pub mod tied; // extrinsic: tied node groups
pub mod timestep;
pub mod tool_contact;
pub mod verlet; // speed: what the Verlet lists share (drift bound, sorted-list slices)
pub mod viscous;

/// Run `f` with this thread's scratch in `key` (the element kernels keep one per worker
/// thread, in static thread-local storage: no allocation, no zeroing per batch), or with
/// `fresh()` on the stack when the thread is already inside `f` (a law that itself runs
/// parallel work).
#[inline]
pub(crate) fn with_scratch<S: 'static, R>(
    key: &'static std::thread::LocalKey<std::cell::RefCell<S>>,
    fresh: impl FnOnce() -> S,
    f: impl FnOnce(&mut S) -> R,
) -> R {
    key.with(|cell| match cell.try_borrow_mut() {
        Ok(mut s) => f(&mut s),
        Err(_) => f(&mut fresh()),
    })
}

pub use ledger::{Energies, FailureShares};
pub use mass_scaling::MassScalingReport;
pub use peak::PeakForce;
pub use timestep::{stable_time_step, TimeStepReport};

use crate::error::{Error, Result};
use crate::laws::{Breakage, HistoryView};
use crate::model::{tools, BuildReport, Model};
use crate::scene::{Motion, Scene};
use cohesive::CieSlot;
use tool_contact::ContactSlot;

/// Buffers the step loop writes into.
///
/// Stored whole in checkpoints ([`checkpoint::SimState`]): a new field only needs its
/// type to derive `Serialize` and `Deserialize`.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Workspace {
    /// Tet element forces \[N\], in lanes: groups of `solid::GROUP` tets, the force
    /// component c on local node k of tet t at `solid::lane_force_offset(t, k) + c
    /// solid::GROUP` (`solid::lane_force` reads one tet's).
    pub tet_force: Vec<f64>,
    /// Tet strain energies \[J\].
    pub tet_energy: Vec<f64>,
    /// Bulk-viscosity state of each tet.
    pub tet_viscous: Vec<viscous::ViscousSlot>,
    /// CIE forces on their six nodes ([`cohesive::CieForce`]; the a node of a pair gets
    /// the opposite of its b node), one entry per CIE and then [`cohesive::PAD`]
    /// ([`Simulation::cie_forces`] gives the CIEs' alone).
    pub cie_force: Vec<cohesive::CieForce>,
    /// CIE law history, `max(n_state, 1)` per point, 3 points per CIE.
    pub cie_state: Vec<f64>,
    /// CIE running data (left as at the start while the CIE is intact, see
    /// [`Workspace::cie_intact`]: read it through [`Simulation::cie_slot`], and fail a CIE
    /// with [`Simulation::fail_cie`]; a damage written here into an intact CIE's slot is
    /// not seen by the solver).
    pub cie_slots: Vec<CieSlot>,
    /// CIEs on their law's intact branch ([`crate::laws::CohesiveLaw::intact_stiffness`]):
    /// evaluated without history, their slot untouched, their work their elastic energy
    /// ([`cohesive::intact_history`]). Cleared for good when a point initiates.
    pub cie_intact: Vec<bool>,
    /// Contact history per (surface node, tool).
    pub contact_state: Vec<f64>,
    /// Contact running data per (surface node, tool).
    pub contact_slots: Vec<ContactSlot>,
    /// Force on each node from tool contact.
    pub contact_node_force: Vec<[f64; 3]>,
    /// Positions at the previous step.
    pub x_prev: Vec<[f64; 3]>,
    /// Tool displacement increments of the step.
    pub dx_tool: Vec<[f64; 3]>,
    /// Tool forces at the previous step.
    pub tool_force_prev: Vec<[f64; 3]>,
    /// Map node -> surface index (or u32::MAX).
    pub surface_index: Vec<u32>,
    /// Inverse lumped masses [1/kg].
    pub inv_mass: Vec<f64>,
    /// Reaction of each prescribed node at the current step \[N\].
    pub reaction: Vec<[f64; 3]>,
    /// ... and at the previous step.
    pub reaction_prev: Vec<[f64; 3]>,
    // ---- fcontact: fragment contact (None when off)
    /// Contact between fragments, crack faces and bodies ([`fragment_contact`]).
    pub fragment_contact: Option<fragment_contact::FragmentContact>,
    // extrinsic: insertion state (None with intrinsic CIEs)
    /// Extrinsic insertion: activation flags, law history, tied groups ([`extrinsic`]).
    pub extrinsic: Option<extrinsic::Extrinsic>,
    /// The switch from [`Simulation::dt_before_contact`] to the full stable step.
    pub dt_switch: DtSwitch,
    /// The next step's velocities and positions, computed by the force sum of this one
    /// (see [`Next`]). Not in checkpoints: a restored run starts with an integration pass.
    #[serde(skip)]
    pub next: Next,
}

/// Where a run stands with its two time steps ([`Simulation::dt_before_contact`]).
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct DtSwitch {
    /// The last force evaluation found that fragment contact can act: the next
    /// integration switches to the full stable step.
    pub pending: bool,
    /// The step whose integration switched (v advanced by the mean of the two steps, x by
    /// the new one), or 0 when fragment contact could act from the start; None while the
    /// run is on the longer step (or has only one).
    pub at_step: Option<u64>,
}

impl DtSwitch {
    /// The report of the step in force here: `before` (the step before contact, when the
    /// run has one) until the switch, then `full`.
    pub fn report<'a>(
        &self,
        before: Option<&'a TimeStepReport>,
        full: &'a TimeStepReport,
    ) -> &'a TimeStepReport {
        match (before, self.at_step) {
            (Some(before), None) => before,
            _ => full,
        }
    }
}

/// The next step's velocities v + dt a and positions x + dt v, computed node by node
/// right after the force sum gives a: the integration then reads data already in cache
/// and needs no parallel region of its own, and the next step only swaps buffers. The
/// same operations in the same order as the integration pass, so the same bits.
///
/// Only the solver's own step loops ([`Simulation::advance`], [`Simulation::run`]) use
/// it, between two steps they run back to back: a caller that changes positions or
/// velocities between two calls of [`Simulation::step`] is always seen.
#[derive(Debug, Clone, Default)]
pub struct Next {
    /// Positions of the next step \[m\].
    pub x: Vec<[f64; 3]>,
    /// Velocities of the next step [m/s].
    pub v: Vec<[f64; 3]>,
    /// Whether `x` and `v` follow from the current state (set by the force sum, cleared
    /// when used or when a step is started from outside).
    pub(crate) valid: bool,
    /// The largest squared speed in `v` [m^2/s^2].
    pub(crate) speed2: f64,
    /// Whether `Model::a` is still to be filled in for the current forces: the force sum
    /// that predicts the next step writes `Model::f` but not the accelerations (the
    /// chained step does not read them). They are `f * inv_mass` node by node, the same
    /// operation as the sum's, and `Simulation::settle_accelerations` writes them before
    /// anything reads them: an observer, a row, a checkpoint, the integration pass, or
    /// the caller once a loop returns.
    pub(crate) a_pending: bool,
}

impl Next {
    /// Whether the next step's integration is computed already (the solver's loops
    /// leave it so after their last step).
    pub fn is_valid(&self) -> bool {
        self.valid
    }
}

/// The central-difference update of one node: v + dt a, then x + dt v with the new v;
/// returns (x, v). The integration pass and the force sum's prediction ([`Next`]) both
/// call it, so they are the same operations.
#[inline(always)]
pub(crate) fn central_difference(
    x: &[f64; 3],
    v: &[f64; 3],
    a: &[f64; 3],
    dt: f64,
) -> ([f64; 3], [f64; 3]) {
    central_difference_across(x, v, a, dt, dt)
}

/// The central-difference update across a change of step: v + dt_v a, with dt_v the mean
/// of the steps before and after x_n (v lives at half steps), then x + dt v with the new
/// v and the new step `dt`. With dt_v = dt it is [`central_difference`], operation for
/// operation.
#[inline(always)]
pub(crate) fn central_difference_across(
    x: &[f64; 3],
    v: &[f64; 3],
    a: &[f64; 3],
    dt_v: f64,
    dt: f64,
) -> ([f64; 3], [f64; 3]) {
    let v = [v[0] + dt_v * a[0], v[1] + dt_v * a[1], v[2] + dt_v * a[2]];
    ([x[0] + dt * v[0], x[1] + dt * v[1], x[2] + dt * v[2]], v)
}

/// |v|^2.
#[inline(always)]
pub(crate) fn norm2(v: &[f64; 3]) -> f64 {
    v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
}

/// The larger of `a` and `b`, NaN if either is: the drift bounds take a NaN speed as an
/// unknown move (a check of every node), not as none.
#[inline(always)]
pub(crate) fn max_or_nan(a: f64, b: f64) -> f64 {
    if b > a || b.is_nan() {
        b
    } else {
        a
    }
}

/// Why a run ended.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Tool travel reached.
    Travel,
    /// Simulated time reached.
    Time,
    /// Step count reached.
    Steps,
    /// A breakage criterion declared the grain broken (plus any post-breakage travel).
    Breakage,
    /// The user interrupted the run.
    Interrupted,
    /// The solver stopped the run with an error (see the message printed and logged).
    Failed,
}

/// Receives what the run produces; the loop does not know what is written.
pub trait Observer: Send {
    /// A history row was added (see [`Simulation::history_header`]).
    fn row(&mut self, _sim: &Simulation, _row: &[f64]) -> Result<()> {
        Ok(())
    }
    /// Time for a mesh snapshot.
    fn snapshot(&mut self, _sim: &Simulation) -> Result<()> {
        Ok(())
    }
    /// Progress in [0, 1].
    fn progress(&mut self, _fraction: f64) {}
    /// Polled every output row: stop cleanly when true.
    fn interrupted(&self) -> bool {
        false
    }
    /// Time for an intermediate fragments CSV (`[fragments]` csv_at_times / csv_every).
    fn fragments(&mut self, _sim: &Simulation) -> Result<()> {
        Ok(())
    }
    /// Time for a checkpoint (every `output.checkpoint_every` steps or
    /// `output.checkpoint_minutes` of wall time, and when interrupted). Called after the
    /// step's row and snapshot, so that the rows reported so far are exactly
    /// `sim.rows`.
    fn checkpoint(&mut self, _sim: &Simulation) -> Result<()> {
        Ok(())
    }
}

/// An observer that does nothing.
pub struct NoObserver;
impl Observer for NoObserver {}

/// A scene under simulation.
///
/// Every field that changes during a run must also be in [`checkpoint::SimState`], or a
/// restarted run will differ from an uninterrupted one.
pub struct Simulation<'s> {
    /// The scene (owns the laws).
    pub scene: &'s Scene,
    /// Flat arrays.
    pub model: Model,
    /// Buffers.
    pub ws: Workspace,
    /// Build facts.
    pub build: BuildReport,
    /// Time step facts: the stable step with every spring the run can ever have,
    /// fragment contact included.
    pub dt_report: TimeStepReport,
    /// The stable step without the fragment-contact springs, when it is the longer one and
    /// the run starts with it: fragment contact (on by default with CIEs) cannot act
    /// before a CIE fails or a node comes within the search margin of a face
    /// ([`fragment_contact::FragmentContact::can_act`]), so until then its springs do not
    /// exist and the step is bounded by the tets, the CIE springs and the tool contact
    /// alone. From the step after fragment contact could first act the run uses
    /// `dt_report.used` ([`Workspace::dt_switch`]). None with an explicit `time_step`,
    /// mass scaling, extrinsic insertion or without fragment contact: the run then uses
    /// `dt_report.used` throughout.
    pub dt_before_contact: Option<TimeStepReport>,
    /// Time step now \[s\].
    pub dt: f64,
    /// Simulated time \[s\].
    pub time: f64,
    /// Steps done.
    pub step: u64,
    /// Work-type energy terms integrated so far.
    pub work: ledger::WorkTerms,
    /// History columns kept for breakage criteria and the summary.
    pub hist: ledger::HistoryColumns,
    /// Every history row so far.
    pub rows: Vec<Vec<f64>>,
    /// Loading axis (tool 0 into the grain).
    pub axis: [f64; 3],
    /// Loading distance d \[m\].
    pub loading_distance: f64,
    /// Run-time plugins whose error slots are polled at every history row.
    pub plugins: Vec<crate::laws::dynamic::PluginInfo>,
    // phys: peak force sampled every step; mass added per node by mass scaling [kg]
    // (empty without it); local element height per surface node for the penetration check.
    /// Peak loading force, updated at every step.
    pub peak: PeakForce,
    /// Mass added to each node by mass scaling \[kg\] (empty when off).
    pub added_mass: Vec<f64>,
    /// Local element height of each surface node \[m\] (`health::surface_heights`).
    pub surface_heights: Vec<f64>,
    /// fragments (issue 4): the tet -> fragment labelling, brought up to date at every
    /// history row (outputs use [`crate::fragments::FragmentTracker::current`]).
    pub fragments: crate::fragments::FragmentTracker,
    /// Travel at which the first breakage criterion declared the grain broken \[m\].
    pub broken_at_travel: Option<f64>,
    /// Wall time per phase of the step, summed over this process's steps.
    pub timing: phase_times::PhaseTimes,
    /// speed: per-node gather records of the force sum (static, rebuilt from the model).
    gather: gather::NodeGather,
    /// speed: Dm^-1 and V0 of the tets in the lanes of the step's batches (static).
    tet_lanes: solid::TetLanes,
    /// speed: the element blocks of the step's element pass (static, from the model).
    blocks: blocks::ElementBlocks,
    /// speed: the surface nodes each tool's contact sweep looks at (a Verlet list; not
    /// state: it changes no result, whatever its skin).
    pub tool_candidates: tool_contact::ToolCandidates,
    pool: std::sync::Arc<rayon::ThreadPool>,
}

impl Workspace {
    /// (name, length here, length in `fresh`) of every array whose length the model and
    /// scene fix, for a checkpoint's workspace (`self`) against the one `fresh` built for
    /// the model it is restored into (`checkpoint::SimState::restore`).
    pub(crate) fn lengths_against(&self, fresh: &Workspace) -> Vec<(&'static str, usize, usize)> {
        let pairs = |w: &Workspace| {
            [
                ("tet forces", w.tet_force.len()),
                ("CIE forces", w.cie_force.len()),
                ("CIE law state", w.cie_state.len()),
                ("CIE slots", w.cie_slots.len()),
                ("CIE flags", w.cie_intact.len()),
                ("contact state", w.contact_state.len()),
                ("contact slots", w.contact_slots.len()),
                ("tet energies", w.tet_energy.len()),
                ("tet viscous slots", w.tet_viscous.len()),
                ("contact node forces", w.contact_node_force.len()),
                ("previous positions", w.x_prev.len()),
                ("tool increments", w.dx_tool.len()),
                ("previous tool forces", w.tool_force_prev.len()),
                ("surface indices", w.surface_index.len()),
                ("inverse masses", w.inv_mass.len()),
                ("constraint reactions", w.reaction.len()),
                ("previous constraint reactions", w.reaction_prev.len()),
            ]
        };
        pairs(self)
            .into_iter()
            .zip(pairs(fresh))
            .map(|((what, got), (_, want))| (what, got, want))
            .collect()
    }
}

/// The most worker threads a simulation takes (`solver.threads`, `--threads`): far above
/// any machine's cores, and low enough that a mistyped count is refused instead of
/// spawning threads until the machine stalls.
pub const MAX_THREADS: usize = 1024;

/// `Ok` for a worker-thread count `n` of at most [`MAX_THREADS`] (0: all cores); else
/// the error that names `what` (the field or the flag) and the value.
pub fn check_threads(n: usize, what: &str) -> Result<()> {
    if n > MAX_THREADS {
        return Err(Error::Other(format!(
            "{what} = {n}: at most {MAX_THREADS} worker threads (0 takes one per core; this machine has {})",
            std::thread::available_parallelism().map_or(1, |c| c.get())
        )));
    }
    Ok(())
}

impl<'s> Simulation<'s> {
    /// Prepare a simulation: buffers, time step, initial forces.
    pub fn new(scene: &'s Scene, mut model: Model, build: BuildReport) -> Result<Self> {
        check_threads(scene.solver.threads, "solver.threads")?;
        let pool = std::sync::Arc::new(
            rayon::ThreadPoolBuilder::new()
                .num_threads(scene.solver.threads)
                .build()
                .map_err(|e| Error::Other(format!("cannot start worker threads: {e}")))?,
        );
        let law = scene.cohesive.law.as_deref();
        let contact = scene.contact.as_ref().map(|c| c.law.as_ref());
        // extrinsic: the extrinsic law, when CIEs are inserted at the strength.
        let ext_law = match scene.cohesive.insertion {
            crate::scene::Insertion::Extrinsic => scene.cohesive.extrinsic.as_ref(),
            crate::scene::Insertion::Intrinsic => None,
        }
        .map(|e| e.law.as_ref());
        // ---- fcontact: fragment contact and its springs in the stable step
        let youngs = scene.material.solid.youngs_modulus();
        let frag_contact = scene
            .contact
            .as_ref()
            .filter(|c| fragment_contact::enabled(c.fragments, &model))
            .map(|c| {
                // The CIEs' compression stiffness k_n, continued by crack-face contact
                // (the extrinsic law's compression penalty with extrinsic insertion).
                let k_cie = match ext_law {
                    Some(l) => Some(l.max_stiffness()),
                    None => law.map(|l| l.max_stiffness()[0]),
                }
                .filter(|_| !model.cie_nodes.is_empty());
                let fc = fragment_contact::FragmentContact::new(
                    &model,
                    c.law.as_ref(),
                    youngs,
                    c.search_margin,
                    k_cie,
                );
                let springs =
                    fragment_contact::potential_springs(&model, c.law.as_ref(), youngs, k_cie);
                (fc, springs)
            });
        let extra_springs = frag_contact.as_ref().map(|f| &f.1[..]).unwrap_or(&[]);
        // extrinsic: tied groups (and the group's contact penalty on every copy) before
        // the stable step, which counts the law's compression penalty on every CIE.
        let ext = ext_law.map(|l| extrinsic::Extrinsic::new(&model, l));
        if let Some(e) = &ext {
            e.tie_surface_penalties(&mut model);
        }
        // The fraction of the critical step used: `time_step_factor` (stability studies,
        // above 1 on purpose) replaces the safety factor when given.
        let step_factor = scene
            .solver
            .time_step_factor
            .unwrap_or(scene.solver.safety_factor);
        let mut dt_report = pool.install(|| match ext_law {
            Some(l) => timestep::stable_time_step_springs(
                &model,
                scene.material.solid.as_ref(),
                scene.material.density,
                l.max_stiffness(),
                contact,
                extra_springs,
                step_factor,
                scene.solver.time_step,
            ),
            None => timestep::stable_time_step_with(
                &model,
                scene.material.solid.as_ref(),
                scene.material.density,
                law,
                contact,
                extra_springs,
                step_factor,
                scene.solver.time_step,
            ),
        });
        // The step before fragment contact can act: the same bound without its springs
        // (see `dt_before_contact`), where the run has the two phases.
        let two_steps = !extra_springs.is_empty()
            && ext_law.is_none()
            && scene.solver.mass_scaling.is_none()
            && scene.solver.time_step.is_none();
        let mut dt_before_contact = two_steps.then(|| {
            pool.install(|| {
                timestep::stable_time_step_with(
                    &model,
                    scene.material.solid.as_ref(),
                    scene.material.density,
                    law,
                    contact,
                    &[],
                    step_factor,
                    None,
                )
            })
        });
        let mut f_bv = 1.0;
        if let Some(bv) = &scene.solver.bulk_viscosity {
            // Damping of the highest mode by the linear term: dt (sqrt(1 + b1^2) - b1).
            let f = (1.0 + bv.linear * bv.linear).sqrt() - bv.linear;
            f_bv = f;
            for r in std::iter::once(&mut dt_report).chain(dt_before_contact.as_mut()) {
                r.critical *= f;
                r.solids *= f;
                if scene.solver.time_step.is_none() {
                    r.used = r.safety_factor * r.critical;
                }
            }
        }
        let dt_before_contact = dt_before_contact.filter(|r| r.used > dt_report.used);
        // phys: mass scaling (off by default) raises the masses before any buffer is made.
        let mut added_mass = Vec::new();
        if let Some(ms) = &scene.solver.mass_scaling {
            let (_, added) = pool.install(|| {
                mass_scaling::apply(
                    ms,
                    &mut model,
                    scene.material.solid.as_ref(),
                    scene.material.density,
                    law,
                    contact,
                    extra_springs,
                    f_bv,
                    &mut dt_report,
                )
            })?;
            added_mass = added;
        }
        let frag_contact = frag_contact.map(|f| f.0);
        if !(dt_report.used.is_finite() && dt_report.used > 0.0) {
            return Err(Error::Model(format!(
                "the stable time step is {} s: check the material and the mesh",
                dt_report.used
            )));
        }
        let nc = model.cie_nodes.len();
        let ns = law.map(|l| l.n_state()).unwrap_or(0).max(1);
        let mut cie_state = vec![0.0; nc * 3 * ns];
        if let Some(l) = law {
            let n = l.n_state();
            for p in 0..nc * 3 {
                l.init_state(p, &mut cie_state[p * ns..p * ns + n]);
            }
        }
        let cie_slots = vec![
            CieSlot {
                chi: [-1.0; 3],
                ..Default::default()
            };
            nc
        ];
        let intact_law = law.filter(|l| l.intact_stiffness().is_some());
        let cie_intact = (0..nc)
            .map(|c| {
                intact_law.is_some_and(|l| {
                    (3 * c..3 * c + 3).all(|p| l.is_intact(&cie_state[p * ns..(p + 1) * ns]))
                })
            })
            .collect();
        let nt = model.tools.len();
        let cns = contact.map(|l| l.n_state()).unwrap_or(0).max(1);
        let nsurf = model.surface_nodes.len();
        let mut surface_index = vec![u32::MAX; model.n_nodes()];
        for (i, &v) in model.surface_nodes.iter().enumerate() {
            surface_index[v as usize] = i as u32;
        }
        let ws = Workspace {
            tet_force: vec![0.0; solid::lane_force_len(model.tets.len())],
            tet_energy: vec![0.0; model.tets.len()],
            tet_viscous: vec![viscous::ViscousSlot::default(); model.tets.len()],
            cie_force: (0..nc)
                .map(|_| cohesive::REMOVED)
                .chain([cohesive::PAD])
                .collect(),
            cie_state,
            cie_slots,
            cie_intact,
            contact_state: vec![0.0; nsurf * nt * cns],
            contact_slots: vec![ContactSlot::default(); nsurf * nt],
            contact_node_force: vec![[0.0; 3]; model.n_nodes()],
            x_prev: model.x.clone(),
            dx_tool: vec![[0.0; 3]; nt],
            tool_force_prev: vec![[0.0; 3]; nt],
            surface_index,
            inv_mass: model.mass.iter().map(|&m| 1.0 / m).collect(),
            reaction: vec![[0.0; 3]; model.constraints.len()],
            reaction_prev: vec![[0.0; 3]; model.constraints.len()],
            fragment_contact: frag_contact,
            extrinsic: ext, // extrinsic
            dt_switch: DtSwitch::default(),
            next: Next::default(),
        };
        let axis = build.loading_axis.unwrap_or([0.0, 0.0, 1.0]);
        let loading_distance = scene
            .breakage
            .loading_distance
            .or(build.loading_distance)
            .unwrap_or_else(|| {
                let (lo, hi) = bbox(&model.x0);
                (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max)
            });
        let fragments = crate::fragments::FragmentTracker::new(&model); // fragments (issue 4)
        let gather = gather::NodeGather::new(&model); // speed
        let blocks = blocks::ElementBlocks::of(&model); // speed
        let tet_lanes = solid::TetLanes::new(&model); // speed

        // speed: the tools' Verlet lists, with the skin of the fragment-contact margin.
        let h_min = model
            .tet_height
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let tool_candidates =
            tool_contact::ToolCandidates::new(fragment_contact::DEFAULT_MARGIN_FRACTION * h_min);
        let mut sim = Simulation {
            scene,
            model,
            ws,
            build,
            dt: dt_before_contact
                .as_ref()
                .map_or(dt_report.used, |r| r.used),
            dt_report,
            dt_before_contact,
            time: 0.0,
            step: 0,
            work: ledger::WorkTerms {
                tools: vec![0.0; nt],
                ..Default::default()
            },
            hist: Default::default(),
            rows: Vec::new(),
            axis,
            loading_distance,
            plugins: Vec::new(),
            peak: PeakForce::default(),
            added_mass,
            surface_heights: Vec::new(),
            fragments,
            broken_at_travel: None,
            timing: Default::default(),
            gather,
            tet_lanes,
            blocks,
            tool_candidates,
            pool,
        };
        sim.surface_heights = health::surface_heights(&sim.model);
        let pool = sim.pool.clone();
        pool.install(|| sim.compute_forces(false));
        if sim.ws.dt_switch.pending {
            // Fragment contact can act from the start: the full step throughout.
            sim.ws.dt_switch = DtSwitch {
                pending: false,
                at_step: Some(0),
            };
            sim.dt = sim.dt_report.used;
        }
        sim.fragments.update(&sim.model, &sim.ws.cie_slots); // fragments (issue 4)
                                                             // Start central differences: v_{-1/2} = v_0 - dt/2 a_0 (v_0 = 0).
        let half = 0.5 * sim.dt;
        for i in 0..sim.model.n_nodes() {
            for k in 0..3 {
                sim.model.v[i][k] = -half * sim.model.a[i][k];
            }
        }
        sim.reactions_into(0.0);
        for t in 0..sim.model.tools.len() {
            sim.ws.tool_force_prev[t] = sim.model.tools[t].force;
        }
        sim.peak.update(sim.loading_force(), sim.travel(), 0.0, 0);
        Ok(sim)
    }

    /// Forces and accelerations at the current positions; with `predict`, also the next
    /// step's velocities and positions ([`Next`]).
    fn compute_forces(&mut self, predict: bool) {
        let mut lap = phase_times::Lap::start();
        let scene = self.scene;
        let m = &mut self.model;
        let ws = &mut self.ws;
        let timing = &mut self.timing;
        let nt = m.tools.len();
        let nc = ws.cie_slots.len();
        // extrinsic: insertion check at the new positions, before the forces.
        let ext_law = scene
            .cohesive
            .extrinsic
            .as_ref()
            .map(|e| (e.law.as_ref(), e.check_every));
        if let (Some(ex), Some((law, every))) = (ws.extrinsic.as_mut(), ext_law) {
            if self.step % every == 0 {
                let solid = scene.material.solid.as_ref();
                ex.check(law, solid, m, &m.x, &mut ws.cie_slots, self.step);
            }
        }
        lap.mark(&mut timing.insertion_check);
        if nt > 0 && scene.contact.is_some() {
            self.tool_candidates.update(m, &m.x, &ws.contact_slots);
        }
        let candidates = &self.tool_candidates.lists;
        let failed = {
            // One pass over the element blocks (see `blocks`): each block's tets, their
            // bulk viscosity, its intrinsic CIEs and its tool contacts, on one thread.
            let mr: &Model = m;
            let tet_lanes = &self.tet_lanes;
            let dt = self.dt;
            let (x_prev, dx_tool) = (&ws.x_prev, &ws.dx_tool);
            let solid_law = scene.material.solid.as_ref();
            let cie_law = scene.cohesive.law.as_deref();
            let contact_law = scene.contact.as_ref().map(|c| c.law.as_ref());
            let rho = scene.material.density;
            let wave_speed = (scene.material.solid.wave_modulus() / rho).sqrt();
            let strides = blocks::Strides {
                cie_state: 3 * cie_law.map(|l| l.n_state()).unwrap_or(0).max(1),
                surface_slots: nt,
                surface_state: nt * contact_law.map(|l| l.n_state()).unwrap_or(0).max(1),
            };
            let parts = blocks::Parts {
                tet_force: &mut ws.tet_force,
                tet_energy: &mut ws.tet_energy,
                tet_viscous: &mut ws.tet_viscous,
                cie_state: &mut ws.cie_state,
                cie_slots: &mut ws.cie_slots,
                cie_intact: &mut ws.cie_intact,
                cie_force: &mut ws.cie_force[..nc],
                contact_state: &mut ws.contact_state,
                contact_slots: &mut ws.contact_slots,
            };
            let block = |start: [usize; 3], p: blocks::Parts<'_>| {
                solid::tet_forces_serial(
                    solid_law,
                    tet_lanes,
                    mr,
                    &mr.x,
                    start[0],
                    p.tet_force,
                    p.tet_energy,
                );
                if let Some(bv) = &scene.solver.bulk_viscosity {
                    viscous::add_bulk_viscosity(
                        bv,
                        rho,
                        wave_speed,
                        mr,
                        &mr.x,
                        &mr.v,
                        dt,
                        start[0],
                        p.tet_force,
                        p.tet_viscous,
                    );
                }
                let failed = cie_law
                    .map(|law| {
                        cohesive::cie_forces(
                            law,
                            mr,
                            &mr.x,
                            x_prev,
                            start[1],
                            p.cie_state,
                            p.cie_slots,
                            p.cie_intact,
                            p.cie_force,
                        )
                    })
                    .unwrap_or(0);
                if let (Some(law), true) = (contact_law, nt > 0) {
                    tool_contact::tool_contact(
                        law,
                        mr,
                        &mr.x,
                        x_prev,
                        dx_tool,
                        candidates,
                        start[2],
                        p.contact_state,
                        p.contact_slots,
                    );
                }
                failed
            };
            let failed = blocks::for_each_block(&self.blocks.bounds, parts, strides, &block);
            // The number of failed CIEs when the intrinsic pass saw every slot (None with
            // extrinsic insertion: fragment contact then scans the slots itself).
            let mut failed = cie_law.map(|_| failed);
            // extrinsic: the inserted CIEs only (inactive ones are tied, no force).
            if let (Some(ex), Some((law, _))) = (ws.extrinsic.as_mut(), ext_law) {
                ex.forces(law, mr, &mr.x, &mut ws.cie_slots, &mut ws.cie_force[..nc]);
                failed = None;
            }
            failed
        };
        lap.mark(&mut timing.element_forces);
        // ---- fcontact: fragment contact, after the CIEs (their failures add faces)
        if let (Some(fc), Some(c)) = (ws.fragment_contact.as_mut(), scene.contact.as_ref()) {
            fc.update(c.law.as_ref(), m, &m.x, &ws.x_prev, &ws.cie_slots, failed);
            // The switch comes at the next integration. A CIE that failed in this
            // evaluation may hand its faces over at once, so that one integration can
            // carry a contact force on the mean step: that hand-over spring continues the
            // CIE's own compression penalty, which both steps count, while the stiffer
            // outer-surface springs start only after a node crossed the search margin.
            let sw = &mut ws.dt_switch;
            if self.dt_before_contact.is_some() && sw.at_step.is_none() && fc.can_act() {
                sw.pending = true;
            }
        }
        lap.mark(&mut timing.fragment_contact);
        // Tool reactions, each summed over the surface nodes in their order. With contact
        // only the nodes of the tool's Verlet list can carry a force: a slot out of
        // contact holds +0.0 (`tool_contact`), and adding +-0.0 to a sum that starts at
        // +0.0 changes no bit (it never becomes -0.0), so the listed nodes give the sum
        // over all nodes bit for bit (tests/determinism.rs checks it step by step). The
        // lists are current: `ToolCandidates::update` ran above. Without a contact law no
        // slot is ever written, and the sum is +0.0.
        if scene.contact.is_some() {
            debug_assert_eq!(candidates.len(), nt, "the tools' Verlet lists");
            for (t, (tool, list)) in m.tools.iter_mut().zip(candidates).enumerate() {
                let mut f = [0.0; 3];
                for &i in list {
                    let s = &ws.contact_slots[i as usize * nt + t].force;
                    f[0] += s[0];
                    f[1] += s[1];
                    f[2] += s[2];
                }
                tool.force = f;
            }
        } else {
            for tool in m.tools.iter_mut() {
                tool.force = [0.0; 3];
            }
        }
        let g = scene.solver.gravity;
        // Element forces: the tets' in lanes (a record holds the lane offset of its tet
        // entry), the CIEs' flat, a CIE entry 6 c + k (`Model::node_cies`) indexing them
        // directly (see `gather`).
        let sum = gather::NodeSum {
            plan: &self.gather.nodes,
            tet: &ws.tet_force,
            cie: ws.cie_force.as_flattened(),
            node_tets: &m.node_tets,
            node_cies: &m.node_cies,
            surface_index: &ws.surface_index,
            contact: &ws.contact_slots,
            n_tools: nt,
            // fcontact: fragment contact forces, unless all zero (nothing touches).
            fragment: ws
                .fragment_contact
                .as_ref()
                .filter(|f| f.has_forces())
                .map(|f| &f.force[..]),
            gravity: (g != [0.0; 3]).then_some((&m.mass[..], g)),
            inv_mass: &ws.inv_mass,
        };
        // With extrinsic insertion the tied groups change a after this pass, and at a
        // switch of the time step the next integration is another: no prediction.
        let predict = predict && ws.extrinsic.is_none() && !ws.dt_switch.pending;
        let n_nodes = m.x.len();
        if predict && ws.next.x.len() != n_nodes {
            ws.next.x = vec![[0.0; 3]; n_nodes];
            ws.next.v = vec![[0.0; 3]; n_nodes];
        }
        let dt = self.dt;
        let then = if predict {
            gather::Then::Predict((
                (&m.x[..], &m.v[..]),
                (&mut ws.next.x[..], &mut ws.next.v[..]),
            ))
        } else {
            gather::Then::Accelerations(&mut m.a[..])
        };
        let node_range =
            |v0: usize, (f, then): (&mut [[f64; 3]], gather::Then<'_>)| sum.range(v0, f, then, dt);
        ws.next.speed2 =
            blocks::for_each_node_range(&self.blocks.nodes, (&mut m.f[..], then), &node_range);
        ws.next.valid = predict;
        ws.next.a_pending = predict;
        // extrinsic: tied copies move as one node, a = sum f / sum m per group.
        if let Some(ex) = ws.extrinsic.as_mut() {
            debug_assert!(!ws.next.a_pending, "extrinsic insertion does not predict");
            ex.groups.reduce(&m.f, &mut m.a);
        }
        lap.mark(&mut timing.assemble);
    }

    /// Advance `n` steps on the simulation's own worker threads (no output, no stopping
    /// rule: for benchmarks and tests).
    pub fn advance(&mut self, n: u64) {
        let pool = self.pool.clone();
        self.drop_prediction();
        self.forget_drift();
        pool.install(|| {
            for i in 0..n {
                self.step_chained(i + 1 < n);
            }
        });
    }

    /// The forces of every CIE at the last force evaluation (one [`cohesive::CieForce`]
    /// per CIE: `Workspace::cie_force` without its padding entry).
    pub fn cie_forces(&self) -> &[cohesive::CieForce] {
        &self.ws.cie_force[..self.ws.cie_slots.len()]
    }

    /// The running data of CIE `c` now: its slot, or for an intact CIE (whose slot is not
    /// kept, see [`Workspace::cie_intact`]) what the full bookkeeping would hold at the
    /// current positions.
    pub fn cie_slot(&self, c: usize) -> CieSlot {
        let k = self
            .scene
            .cohesive
            .law
            .as_ref()
            .and_then(|l| l.intact_stiffness());
        match (self.ws.cie_intact.get(c), k) {
            (Some(true), Some(k)) => cohesive::intact_history(&self.model, &self.model.x, c, &k),
            _ => self.ws.cie_slots[c],
        }
    }

    /// Mark CIE `c` as failed (D = 1 at its three points: a pre-cracked interface, set
    /// before the run starts, or a CIE removed by hand): it carries no force from the next
    /// evaluation on. An intact CIE first gets the history of its current state (its work
    /// so far is its elastic energy), so the ledger keeps that work.
    pub fn fail_cie(&mut self, c: usize) {
        self.ws.cie_slots[c] = self.cie_slot(c);
        self.ws.cie_slots[c].damage = [1.0; 3];
        if let Some(i) = self.ws.cie_intact.get_mut(c) {
            *i = false;
        }
    }

    /// Positions may have been changed from outside since the last step (the fields are
    /// public): fragment contact checks every node at the next update.
    fn forget_drift(&mut self) {
        if let Some(fc) = self.ws.fragment_contact.as_mut() {
            fc.forget_drift();
        }
        self.tool_candidates.forget();
    }

    /// Fill in `Model::a` from the forces if the last force sum left it to do
    /// ([`Next::a_pending`]): `f * inv_mass` node by node, the sum's own operation, so
    /// the same bits as if the sum had written it.
    fn settle_accelerations(&mut self) {
        if !self.ws.next.a_pending {
            return;
        }
        let m = &mut self.model;
        for ((a, f), &im) in m.a.iter_mut().zip(&m.f).zip(&self.ws.inv_mass) {
            *a = [f[0] * im, f[1] * im, f[2] * im];
        }
        self.ws.next.a_pending = false;
    }

    /// Forget the predicted next step (a step is started from outside the chained loop,
    /// whose integration pass reads the accelerations: settled first).
    fn drop_prediction(&mut self) {
        self.settle_accelerations();
        self.ws.next.valid = false;
    }

    /// Advance one step (a caller's own loop of it keeps every fragment-contact check
    /// node by node, since the caller may move nodes in between).
    pub fn step(&mut self) {
        self.drop_prediction();
        self.forget_drift();
        self.step_chained(false);
    }

    /// Advance one step; with `predict`, the force sum also computes the next step's
    /// integration ([`Next`]), for a loop that calls this again right away. A valid
    /// prediction is used instead of the integration pass.
    fn step_chained(&mut self, predict: bool) {
        let mut lap = phase_times::Lap::start();
        // The switch to the full stable step (see `dt_before_contact`): v at the half step
        // advances by the mean of the two steps, x by the new one.
        let dt_v = self.dt;
        if self.ws.dt_switch.pending {
            self.ws.dt_switch = DtSwitch {
                pending: false,
                at_step: Some(self.step),
            };
            self.dt = self.dt_report.used;
        }
        let dt = self.dt;
        let dt_v = if dt_v == dt { dt } else { 0.5 * (dt_v + dt) };
        let t0 = self.time;
        let t1 = t0 + dt;
        {
            let m = &mut self.model;
            let x_prev = &mut self.ws.x_prev;
            // 1.-2. Velocities and positions in one pass (x_prev keeps x_n), node by node
            // with the same update as the force sum's prediction. Node ranges follow the
            // element blocks (each stays on the thread that uses it).
            type Integrate<'a> = (
                (&'a mut [[f64; 3]], &'a mut [[f64; 3]]),
                (&'a [[f64; 3]], &'a mut [[f64; 3]]),
            );
            let range = |_: usize, ((x, v), (a, xp)): Integrate<'_>| {
                let mut speed2: f64 = 0.0;
                for (((x, v), a), xp) in x.iter_mut().zip(v).zip(a).zip(xp) {
                    *xp = *x;
                    (*x, *v) = central_difference_across(x, v, a, dt_v, dt);
                    speed2 = max_or_nan(speed2, norm2(v));
                }
                speed2
            };
            let next = &mut self.ws.next;
            // The largest squared speed of the step: every node moves by |v| dt.
            let mut speed2 = if next.valid {
                // Computed by the last force sum: x_prev takes x_n, x and v the new values.
                std::mem::swap(x_prev, &mut m.x);
                std::mem::swap(&mut m.x, &mut next.x);
                std::mem::swap(&mut m.v, &mut next.v);
                next.valid = false;
                next.speed2
            } else {
                blocks::for_each_node_range(
                    &self.blocks.nodes,
                    ((&mut m.x[..], &mut m.v[..]), (&m.a[..], &mut x_prev[..])),
                    &range,
                )
            };
            // Prescribed components (exact displacement increments), and their positions
            // redone from x_n: the same operations as if v had been set before x moved.
            for c in &m.constraints {
                let mo = &m.constraint_motions[c.motion];
                let u0 = tools::displacement(mo, t0);
                let u1 = tools::displacement(mo, t1);
                let i = c.node as usize;
                for k in 0..3 {
                    if c.components[k] {
                        m.v[i][k] = (u1[k] - u0[k]) / dt;
                        m.x[i][k] = x_prev[i][k] + dt * m.v[i][k];
                    }
                }
                speed2 = max_or_nan(speed2, norm2(&m.v[i]));
            }
            // fcontact: no node moved further than that this step (a bound that spares
            // the broad phase its per-node check, see `FragmentContact::moved_by`).
            let node_move = dt * speed2.sqrt();
            if let Some(fc) = self.ws.fragment_contact.as_mut() {
                fc.moved_by(node_move);
            }

            // Tools.
            for (t, tool) in m.tools.iter_mut().enumerate() {
                let u1 = tools::displacement(&tool.motion, t1);
                let du = [0, 1, 2].map(|k| u1[k] - tool.displacement[k]);
                self.ws.dx_tool[t] = du;
                self.ws.tool_force_prev[t] = tool.force;
                tool.displacement = u1;
            }
            let tool_move = self
                .ws
                .dx_tool
                .iter()
                .map(|d| norm2(d).sqrt())
                .fold(0.0, max_or_nan);
            self.tool_candidates.moved_by(node_move, tool_move);
        }
        lap.mark(&mut self.timing.integrate);
        // 3.-4. Forces and accelerations at t1 (timed phase by phase inside).
        self.compute_forces(predict);
        let mut lap = phase_times::Lap::start();
        self.constraint_work(t0, t1);
        // Work of the tools and of gravity over the step.
        for (t, tool) in self.model.tools.iter().enumerate() {
            let f0 = self.ws.tool_force_prev[t];
            let du = self.ws.dx_tool[t];
            self.work.tools[t] += 0.5
                * ((f0[0] + tool.force[0]) * du[0]
                    + (f0[1] + tool.force[1]) * du[1]
                    + (f0[2] + tool.force[2]) * du[2]);
        }
        let g = self.scene.solver.gravity;
        if g != [0.0; 3] {
            let m = &self.model;
            let mut w = 0.0;
            for ((mi, x), xp) in m.mass.iter().zip(&m.x).zip(&self.ws.x_prev) {
                for k in 0..3 {
                    w += mi * g[k] * (x[k] - xp[k]);
                }
            }
            self.work.gravity += w;
        }
        self.time = t1;
        self.step += 1;
        // phys: the peak force is sampled here, at every step.
        self.peak
            .update(self.loading_force(), self.travel(), self.time, self.step);
        lap.mark(&mut self.timing.bookkeeping);
        self.timing.steps += 1;
    }

    /// Reactions of the prescribed components at time `t` (forces at `t` must be current):
    /// R = m a_prescribed - f, with a_prescribed from the exact displacement increments.
    fn reactions_into(&mut self, t: f64) {
        let dt = self.dt;
        let m = &self.model;
        for (j, c) in m.constraints.iter().enumerate() {
            let mo = &m.constraint_motions[c.motion];
            let u_prev = tools::displacement(mo, t - dt);
            let u_now = tools::displacement(mo, t);
            let u_next = tools::displacement(mo, t + dt);
            let i = c.node as usize;
            for k in 0..3 {
                self.ws.reaction[j][k] = if c.components[k] {
                    let a = (u_next[k] - 2.0 * u_now[k] + u_prev[k]) / (dt * dt);
                    m.mass[i] * a - m.f[i][k]
                } else {
                    0.0
                };
            }
        }
    }

    /// Trapezoidal work of the constraint reactions over [t0, t1].
    fn constraint_work(&mut self, t0: f64, t1: f64) {
        if self.model.constraints.is_empty() {
            return;
        }
        std::mem::swap(&mut self.ws.reaction, &mut self.ws.reaction_prev);
        self.reactions_into(t1);
        let m = &self.model;
        let mut w = 0.0;
        for (j, c) in m.constraints.iter().enumerate() {
            let mo = &m.constraint_motions[c.motion];
            let u0 = tools::displacement(mo, t0);
            let u1 = tools::displacement(mo, t1);
            for k in 0..3 {
                w += 0.5 * (self.ws.reaction_prev[j][k] + self.ws.reaction[j][k]) * (u1[k] - u0[k]);
            }
        }
        self.work.constraints += w;
    }

    /// Header of the history rows, with units.
    pub fn history_header(&self) -> Vec<String> {
        let mut h: Vec<String> = [
            "step",
            "time [s]",
            "travel [m]",
            "force [N]",
            "E_W [J]",
            "E_K [J]",
            "E_S [J]",
            "E_E [J]",
            "E_D [J]",
            "E_F [J]",
            "E_contact [J]",
            "E_stored [J]",
            "balance_error [J]",
            "quasi_static_ratio [-]",
            "cies_damaged [-]",
            "cies_failed [-]",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        for t in &self.model.tools {
            h.push(format!("{}_force_axial [N]", t.name));
            h.push(format!("{}_displacement_axial [m]", t.name));
            h.push(format!("{}_work [J]", t.name));
        }
        h.push("E_V [J]".into());
        h.push("E_K_added [J]".into()); // phys: mass scaling
        if self.ws.extrinsic.is_some() {
            // extrinsic: facets released so far (the last column, extrinsic runs only).
            h.push("cies_inserted [-]".into());
        }
        h
    }

    /// Tool approach along the loading axis \[m\].
    pub fn travel(&self) -> f64 {
        let a = &self.axis;
        let t = &self.model.tools;
        let d = |i: usize| {
            let u = t[i].displacement;
            u[0] * a[0] + u[1] * a[1] + u[2] * a[2]
        };
        match t.len() {
            0 => 0.0,
            1 => d(0),
            _ => d(0) - d(1),
        }
    }

    /// Loading force: mean of the two tools' axial forces on the grain \[N\].
    pub fn loading_force(&self) -> f64 {
        let a = &self.axis;
        let t = &self.model.tools;
        let p = |i: usize| {
            let f = t[i].force;
            f[0] * a[0] + f[1] * a[1] + f[2] * a[2]
        };
        match t.len() {
            0 => 0.0,
            1 => p(0),
            _ => 0.5 * (p(0) - p(1)),
        }
    }

    /// The energy ledger at the current step.
    pub fn energies(&self) -> Energies {
        ledger::energies(self)
    }

    /// One history row (in [`Simulation::history_header`] order).
    pub fn history_row(&self) -> Vec<f64> {
        self.history_row_with(&self.energies())
    }

    /// The history row given the energies at the current step.
    fn history_row_with(&self, e: &Energies) -> Vec<f64> {
        let (damaged, failed) = ledger::cie_counts(&self.ws.cie_slots);
        let mut r = vec![
            self.step as f64,
            self.time,
            self.travel(),
            self.loading_force(),
            e.external_work,
            e.kinetic,
            e.strain,
            e.cie_recoverable,
            e.cie_dissipated,
            e.friction,
            e.contact,
            e.strain + e.cie_recoverable,
            e.balance_error,
            e.quasi_static_ratio(),
            damaged as f64,
            failed as f64,
        ];
        let a = self.axis;
        for (i, t) in self.model.tools.iter().enumerate() {
            let f = t.force;
            let u = t.displacement;
            r.push(f[0] * a[0] + f[1] * a[1] + f[2] * a[2]);
            r.push(u[0] * a[0] + u[1] * a[1] + u[2] * a[2]);
            r.push(self.work.tools[i]);
        }
        r.push(e.viscous);
        r.push(e.kinetic_added); // phys: mass scaling
        if let Some(ex) = &self.ws.extrinsic {
            r.push(ex.inserted() as f64);
        }
        r
    }

    /// Evaluate every breakage criterion on the history so far.
    pub fn breakage(&self) -> Vec<Breakage> {
        let h = &self.hist;
        let view = HistoryView {
            time: &h.time,
            travel: &h.travel,
            force: &h.force,
            stored_elastic: &h.stored,
            loading_distance: self.loading_distance,
        };
        self.scene
            .breakage
            .criteria
            .iter()
            .map(|c| c.evaluate(&view))
            .collect()
    }

    /// Steps between history rows: `output.history_every`, or a thousandth of the steps
    /// the end condition needs at the step the run started on (so a run restored after
    /// the switch of [`Simulation::dt_before_contact`] keeps the rows of the run it
    /// continues).
    pub fn output_interval(&self) -> u64 {
        if let Some(n) = self.scene.output.history_every {
            return n;
        }
        let est = self
            .estimated_steps_at(self.dt_at_start())
            .unwrap_or(100_000);
        (est / 1000).max(1)
    }

    /// The step the run started on: [`Simulation::dt_before_contact`] unless fragment
    /// contact could act from the start.
    fn dt_at_start(&self) -> f64 {
        match (&self.dt_before_contact, self.ws.dt_switch.at_step) {
            (Some(before), at) if at != Some(0) => before.used,
            _ => self.dt_report.used,
        }
    }

    /// Estimated step count from the end condition, when it can be known, at the current
    /// step (before the switch of [`Simulation::dt_before_contact`] the longer one, so
    /// the fewest steps).
    pub fn estimated_steps(&self) -> Option<u64> {
        self.estimated_steps_at(self.dt)
    }

    /// [`Simulation::estimated_steps`] at step `dt` \[s\].
    fn estimated_steps_at(&self, dt: f64) -> Option<u64> {
        let e = &self.scene.solver.end;
        let mut best: Option<f64> = e.steps.map(|s| s as f64);
        let mut consider = |t: f64| {
            let n = t / dt;
            best = Some(best.map_or(n, |b| b.min(n)));
        };
        if let Some(t) = e.time {
            consider(t);
        }
        if let Some(travel) = e.travel {
            if let Some(t) = self.time_for_travel(travel) {
                consider(t);
            }
        }
        best.map(|b| b.ceil() as u64)
    }

    /// Time at which the tools' approach reaches `travel`, from their motion programs.
    fn time_for_travel(&self, travel: f64) -> Option<f64> {
        let speed: f64 = self
            .model
            .tools
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let sign = if i == 0 { 1.0 } else { -1.0 };
                match &t.motion {
                    Motion::Ramp { velocity, .. } => {
                        sign * (velocity[0] * self.axis[0]
                            + velocity[1] * self.axis[1]
                            + velocity[2] * self.axis[2])
                    }
                    _ => 0.0,
                }
            })
            .take(2)
            .sum();
        if speed <= 0.0 {
            return None;
        }
        let ramp = self
            .model
            .tools
            .iter()
            .map(|t| match &t.motion {
                Motion::Ramp { ramp_time, .. } => *ramp_time,
                _ => 0.0,
            })
            .fold(0.0, f64::max);
        Some(travel / speed + 0.5 * ramp)
    }

    /// The report of the step the run uses now: [`Simulation::dt_before_contact`] until
    /// the switch, then [`Simulation::dt_report`].
    pub fn dt_now(&self) -> &TimeStepReport {
        self.ws
            .dt_switch
            .report(self.dt_before_contact.as_ref(), &self.dt_report)
    }

    fn check_state(&self, e: &Energies) -> Result<()> {
        let bad_node = self
            .model
            .x
            .iter()
            .position(|x| !(x[0].is_finite() && x[1].is_finite() && x[2].is_finite()));
        if let Some(i) = bad_node {
            return Err(self.stop_error(format!(
                "node {i} has a non-finite position: the run is unstable (time step {:.3e} s against a computed limit of {:.3e} s; limited by {})",
                self.dt, self.dt_now().critical, self.dt_now().limited_by
            )));
        }
        // phys: inverted elements and penetration into tools (solver::health).
        self.check_health()?;
        let scale = e.external_work.abs().max(e.strain + e.kinetic);
        if scale > self.scene.solver.energy_check_floor
            && e.balance_error.abs() > self.scene.solver.energy_tolerance * scale
        {
            return Err(self.stop_error(format!(
                "energy balance error {:.3e} J exceeds {} of the external work ({:.3e} J): likely an unstable time step ({:.3e} s, computed limit {:.3e} s) or too stiff a penalty",
                e.balance_error,
                self.scene.solver.energy_tolerance,
                e.external_work,
                self.dt,
                self.dt_now().critical
            )));
        }
        Ok(())
    }

    /// Inverted tets and excessive penetration into a tool (see [`health`]).
    fn check_health(&self) -> Result<()> {
        let m = &self.model;
        if let Some(inv) = health::first_inverted(m, &m.x) {
            return Err(self.stop_error(format!(
                "inverted element: tet {} (input mesh tet {}) has det F = {:.3e} (limit: det F > 0): the run is unstable or overloaded (time step {:.3e} s against a computed limit of {:.3e} s; limited by {})",
                inv.tet,
                m.tet_input_id.get(inv.tet).copied().unwrap_or(inv.tet as u32),
                inv.det_f,
                self.dt,
                self.dt_now().critical,
                self.dt_now().limited_by
            )));
        }
        let limit = self.scene.solver.max_penetration;
        if let Some(p) = health::worst_penetration(m, &m.x, &self.surface_heights, limit) {
            return Err(self.stop_error(format!(
                "excessive penetration: node {} (mesh node {}) is {:.3e} m inside tool \"{}\", {:.3} of its element height {:.3e} m (limit solver.max_penetration = {limit}): the contact penalty is too soft for the loading (raise the contact law's penalty_scale or slow the tools)",
                p.node,
                m.node_origin[p.node],
                p.depth,
                m.tools[p.tool].name,
                p.ratio(),
                p.height
            )));
        }
        Ok(())
    }

    fn stop_error(&self, message: String) -> Error {
        Error::Solver {
            step: self.step,
            time: self.time,
            message,
        }
    }

    fn record(&mut self, obs: &mut dyn Observer) -> Result<Energies> {
        crate::laws::dynamic::check_plugins(&self.plugins)?;
        let e = self.energies();
        self.fragments.update(&self.model, &self.ws.cie_slots); // fragments (issue 4)
        let row = self.history_row_with(&e);
        self.check_state(&e)?;
        self.hist.push(&row, e.strain + e.cie_recoverable);
        obs.row(self, &row)?;
        self.rows.push(row);
        Ok(e)
    }

    /// Run to the end condition, reporting rows to `obs`; returns why it stopped.
    pub fn run(&mut self, obs: &mut dyn Observer) -> Result<StopReason> {
        let pool = self.pool.clone();
        pool.install(|| self.run_inner(obs))
    }

    fn run_inner(&mut self, obs: &mut dyn Observer) -> Result<StopReason> {
        self.forget_drift();
        let every = self.output_interval();
        let snap_every = self.scene.output.snapshot_every;
        let end = self.scene.solver.end.clone();
        let est = self.estimated_steps();
        // A simulation restored from a checkpoint has its rows already.
        if self.rows.is_empty() {
            self.record(obs)?;
            if self.scene.output.snapshots {
                obs.snapshot(self)?;
            }
        }
        let ckpt_every = self.scene.output.checkpoint_every;
        let ckpt_wall = self
            .scene
            .output
            .checkpoint_minutes
            .map(|m| std::time::Duration::from_secs_f64(60.0 * m));
        let mut last_ckpt = std::time::Instant::now();
        // The loop runs the steps back to back (observers see the simulation read-only,
        // with its accelerations settled).
        self.drop_prediction();
        loop {
            let t_before = self.time;
            self.step_chained(true);
            // fragments (issue 4): intermediate fragments CSV.
            if self.scene.fragments.csv_due(self.step, t_before, self.time) {
                self.settle_accelerations();
                self.fragments.update(&self.model, &self.ws.cie_slots);
                obs.fragments(self)?;
            }
            let at_row = self.step % every == 0;
            let travel = self.travel();
            let mut reason = None;
            if end.travel.is_some_and(|t| travel >= t) {
                reason = Some(StopReason::Travel);
            }
            if end.time.is_some_and(|t| self.time >= t) {
                reason = Some(StopReason::Time);
            }
            if end.steps.is_some_and(|s| self.step >= s) {
                reason = Some(StopReason::Steps);
            }
            if at_row || reason.is_some() {
                self.settle_accelerations();
                self.record(obs)?;
                if let Some(est) = est {
                    obs.progress(self.step as f64 / est.max(1) as f64);
                }
                if end.breakage && self.broken_at_travel.is_none() {
                    if let Some(b) = self.breakage().first() {
                        if b.broken {
                            self.broken_at_travel = Some(travel);
                        }
                    }
                }
                if let Some(t0) = self.broken_at_travel {
                    if travel - t0 >= self.scene.breakage.post_breakage_travel {
                        reason = reason.or(Some(StopReason::Breakage));
                    }
                }
                // An interrupt polled on the row where the run ends anyway does not
                // override the final reason (a restart from its checkpoint would take
                // one step more than the uninterrupted run).
                if reason.is_none() && obs.interrupted() {
                    reason = Some(StopReason::Interrupted);
                }
            }
            if let Some(n) = snap_every {
                if self.scene.output.snapshots && self.step % n == 0 {
                    self.settle_accelerations();
                    obs.snapshot(self)?;
                }
            }
            if let Some(r) = reason {
                // Settled at the row above.
                debug_assert!(!self.ws.next.a_pending);
                if self.scene.output.snapshots {
                    obs.snapshot(self)?;
                }
                if r == StopReason::Interrupted {
                    obs.checkpoint(self)?;
                }
                return Ok(r);
            }
            let due_steps = ckpt_every.is_some_and(|n| self.step % n == 0);
            let due_wall = ckpt_wall.is_some_and(|w| last_ckpt.elapsed() >= w);
            if due_steps || due_wall {
                self.settle_accelerations();
                obs.checkpoint(self)?;
                last_ckpt = std::time::Instant::now();
            }
        }
    }
}

fn bbox(x: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in x {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod dt_switch_tests {
    use super::central_difference_across;

    /// x'' = -w^2 x from x = 1, v = 0 to time `t_end`, with step `h1` until `t_switch`
    /// and `h2` after it, started as the solver starts (v_{-1/2} = -h1/2 a_0); at the
    /// switch v advances by `mean(h1, h2)` (the solver's rule), or by `h2` alone
    /// (`naive`). Returns the error against cos(w t_end).
    fn oscillator(h1: f64, h2: f64, naive: bool) -> f64 {
        let (w, t_switch, t_end) = (1.0f64, 1.0, 2.0);
        let acc = |x: f64| [-w * w * x, 0.0, 0.0];
        let mut x = [1.0, 0.0, 0.0];
        let mut v = [-0.5 * h1 * acc(x[0])[0], 0.0, 0.0];
        let (mut t, mut h) = (0.0, h1);
        let n1 = (t_switch / h1).round() as usize;
        let n2 = ((t_end - t_switch) / h2).round() as usize;
        for i in 0..n1 + n2 {
            let h_new = if i < n1 { h1 } else { h2 };
            let h_v = match (h_new == h, naive) {
                (true, _) | (false, true) => h_new,
                (false, false) => 0.5 * (h + h_new),
            };
            h = h_new;
            (x, v) = central_difference_across(&x, &v, &acc(x[0]), h_v, h);
            t += h;
        }
        assert!(
            (t - t_end).abs() < 1e-9,
            "the steps must end at t_end ({t})"
        );
        (x[0] - (w * t_end).cos()).abs()
    }

    /// The step change keeps central differences second order: halving both steps
    /// divides the error at a fixed time by about 4 (measured 4.005; the bound 3.5 leaves
    /// room for higher-order terms). Advancing v by the new step alone at the switch
    /// leaves an O(h) error behind: the same halving then divides by about 2 (measured
    /// 2.000; below 2.5 asserted), which shows the test can tell the two apart.
    #[test]
    fn mean_step_rule_keeps_second_order() {
        let (h1, h2) = (0.02, 0.0125);
        let ratio = oscillator(h1, h2, false) / oscillator(h1 / 2.0, h2 / 2.0, false);
        let naive = oscillator(h1, h2, true) / oscillator(h1 / 2.0, h2 / 2.0, true);
        assert!(ratio > 3.5, "mean-step rule: error ratio {ratio}");
        assert!(naive < 2.5, "naive switch: error ratio {naive}");
        // And the rule is far more accurate than the naive switch at the same steps
        // (5.0e-7 against 1.7e-3 measured).
        assert!(oscillator(h1, h2, false) * 10.0 < oscillator(h1, h2, true));
    }
}

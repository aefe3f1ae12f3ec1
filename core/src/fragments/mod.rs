//! Fragments: the connected pieces of a grain once cohesive interfaces fail
//! (PHYSICS.md sections 1 and 7).
//!
//! * [`FragmentTracker`] (tracker.rs): the tet -> fragment labelling, kept up to date
//!   incrementally as CIEs fail;
//! * [`properties`](mod@properties) (properties.rs): per-fragment volume, mass, mass centre, velocity,
//!   principal moments of inertia, equivalent-volume diameter and the tools it touches,
//!   computed on demand from the current state;
//! * [`report`] (report.rs): the fracture pattern and fractal dimension of a fragment
//!   set (wiring [`crate::analysis::pattern`] and [`crate::analysis::fractal`] to the
//!   `[fragments]` settings), and the fragments CSV;
//! * [`surface`] (surface.rs): each fragment's closed surface (written as STL).
//!
//! **Connectivity.** Two tets are in the same fragment when a chain of links joins them,
//! a link being either a CIE that has not failed completely (not all three points at
//! D = 1, see [`crate::solver::cohesive::CieSlot::failed`]) or a shared model node (tets
//! of a continuum region, where the mesh kept shared nodes because the facets between
//! them carry no CIE). Shared-node links never break; CIE links break once.
//!
//! **When it is updated.** The solver brings `Simulation::fragments` up to date at every
//! history row (and before an intermediate fragments CSV), not at every step: finding
//! the new failures is a scan of the CIE states, which costs a few per cent of a step,
//! while the labelling depends only on which CIEs have failed, so updating later gives
//! the same labels. Outputs read it through `Simulation::current_fragments`, which
//! catches up on failures since the last row.
//!
//! **Fragment ids** are the smallest tet id (0-based, model order) of the fragment:
//! deterministic, independent of when the tracker was updated, and stable: when a
//! fragment splits, the piece holding its smallest tet keeps its id and every other
//! fragment keeps its own.

pub mod properties;
pub mod report;
pub mod surface;
mod tracker;

pub use properties::{properties, FragmentProps};
pub use report::{fragments_csv, summarize_fragments, FragmentSummary, LargestFragment};
pub use tracker::FragmentTracker;

impl crate::solver::Simulation<'_> {
    /// The fragment labelling at the current step (`self.fragments`, brought up to date
    /// if CIEs failed since the last history row).
    pub fn current_fragments(&self) -> std::borrow::Cow<'_, FragmentTracker> {
        self.fragments.current(&self.model, &self.ws.cie_slots)
    }

    /// The properties of every fragment at the current step (ascending id).
    pub fn fragment_properties(&self) -> Vec<FragmentProps> {
        properties(
            &self.current_fragments(),
            &self.model,
            self.scene.material.density,
            &self.ws.contact_slots,
        )
    }

    /// The closed surface of every fragment at the current positions (ascending id).
    pub fn fragment_surfaces(&self) -> Vec<(u32, crate::mesh::SurfaceMesh)> {
        surface::fragment_surfaces(
            &self.current_fragments(),
            &self.model,
            &self.ws.cie_slots,
            &self.model.x,
        )
    }

    /// The tools' names, in model order.
    pub fn tool_names(&self) -> Vec<String> {
        self.model.tools.iter().map(|t| t.name.clone()).collect()
    }

    /// The `fragments` object of the summary at the current step.
    pub fn fragment_summary(&self) -> FragmentSummary {
        summarize_fragments(
            &self.fragment_properties(),
            self.model.volume(),
            &self.scene.fragments,
            &self.tool_names(),
        )
    }

    /// The fragments CSV at the current step.
    pub fn fragments_csv(&self) -> String {
        fragments_csv(
            &self.fragment_properties(),
            self.time,
            self.model.volume(),
            &self.tool_names(),
        )
    }
}

//! The tet -> fragment labelling and its incremental update.
//!
//! The graph: tets are vertices; a CIE that has not failed links its two tets, and tets
//! that share a model node are linked for good. [`FragmentTracker::update`] compares the
//! CIEs' failure flags with the ones it last saw; when none newly failed it returns at
//! once. When some did, only the fragments that held them are re-labelled: every piece
//! of a fragment that split holds an end tet of a newly failed CIE (a piece without one
//! would still be linked to the rest of its old fragment), so a breadth-first search
//! from each such end tet, over the links left, visits exactly the affected fragments.
//! The cost of an update is the size of the fragments that held the failed CIEs, plus a
//! scan of the CIEs not yet failed to find the new failures.

use crate::model::Model;
use crate::solver::cohesive::CieSlot;
use serde::{Deserialize, Serialize};

/// The fragment labelling of a model's tets (see the module doc of [`crate::fragments`]).
///
/// Its state (labels, failure flags seen, the tet -> CIE lists) serializes with serde,
/// so a checkpoint can store it; the scratch buffers of the search are not stored.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct FragmentTracker {
    /// Fragment id of each tet: the smallest tet id of its fragment.
    label: Vec<u32>,
    /// Failure flag of each CIE as last seen.
    failed: Vec<bool>,
    /// Number of `true` in `failed`.
    n_failed: usize,
    /// Number of fragments.
    n_fragments: usize,
    /// tet -> CIE ids: `tet_cie_idx[tet_cie_ptr[t]..tet_cie_ptr[t + 1]]`.
    tet_cie_ptr: Vec<u32>,
    /// See `tet_cie_ptr`.
    tet_cie_idx: Vec<u32>,
    /// Scratch of the search (not part of the state).
    #[serde(skip)]
    scratch: Scratch,
}

#[derive(Debug, Clone, Default)]
struct Scratch {
    /// Visit stamp per tet (`epoch` when visited in the current search).
    stamp: Vec<u32>,
    epoch: u32,
    queue: Vec<u32>,
    seeds: Vec<u32>,
    old: Vec<u32>,
}

impl PartialEq for FragmentTracker {
    fn eq(&self, o: &Self) -> bool {
        self.label == o.label
            && self.failed == o.failed
            && self.n_failed == o.n_failed
            && self.n_fragments == o.n_fragments
            && self.tet_cie_ptr == o.tet_cie_ptr
            && self.tet_cie_idx == o.tet_cie_idx
    }
}

impl FragmentTracker {
    /// Why this tracker (read from a checkpoint) cannot belong to the model `fresh` was
    /// built for, if it cannot: its per-tet and per-CIE arrays must have the model's
    /// sizes, its static tet -> CIE lists must be the model's, and every label must name
    /// a tet, so that no later index runs out of bounds.
    pub fn mismatch(&self, fresh: &FragmentTracker) -> Option<String> {
        let nt = fresh.label.len();
        if self.label.len() != nt || self.failed.len() != fresh.failed.len() {
            return Some(format!(
                "its fragment labels cover {} tets and {} CIEs but the model has {nt} and {}",
                self.label.len(),
                self.failed.len(),
                fresh.failed.len()
            ));
        }
        if self.tet_cie_ptr != fresh.tet_cie_ptr || self.tet_cie_idx != fresh.tet_cie_idx {
            return Some("its tet -> CIE lists are not the model's".into());
        }
        if let Some(t) = self.label.iter().position(|&l| l as usize >= nt) {
            return Some(format!(
                "tet {t} has the fragment label {}, not a tet of the {nt}",
                self.label[t]
            ));
        }
        if self.n_failed != self.failed.iter().filter(|&&f| f).count() {
            return Some("its failed-CIE count does not match its flags".into());
        }
        None
    }

    /// The labelling of `model` with every CIE intact.
    pub fn new(model: &Model) -> FragmentTracker {
        Self::with_failed(model, &vec![false; model.cie_nodes.len()])
    }

    /// The labelling of `model` from scratch, with CIE `c` failed when `failed[c]`
    /// (a full search over every tet; `failed` shorter than the CIE list counts the
    /// missing ones as intact).
    pub fn with_failed(model: &Model, failed: &[bool]) -> FragmentTracker {
        let nt = model.tets.len();
        let nc = model.cie_nodes.len();
        let mut count = vec![0u32; nt + 1];
        for tt in &model.cie_tets {
            count[tt[0] as usize + 1] += 1;
            count[tt[1] as usize + 1] += 1;
        }
        for t in 0..nt {
            count[t + 1] += count[t];
        }
        let mut fill = count.clone();
        let mut idx = vec![0u32; count[nt] as usize];
        for (c, tt) in model.cie_tets.iter().enumerate() {
            for &t in tt {
                idx[fill[t as usize] as usize] = c as u32;
                fill[t as usize] += 1;
            }
        }
        let mut f = vec![false; nc];
        for (a, &b) in f.iter_mut().zip(failed) {
            *a = b;
        }
        let mut tr = FragmentTracker {
            label: vec![u32::MAX; nt],
            n_failed: f.iter().filter(|&&b| b).count(),
            failed: f,
            n_fragments: 0,
            tet_cie_ptr: count,
            tet_cie_idx: idx,
            scratch: Scratch::default(),
        };
        tr.relabel_all(model);
        tr
    }

    /// Re-label every tet from scratch with the failure flags held (tets in increasing
    /// id order seed the searches, so each fragment's id is its smallest tet).
    pub fn relabel_all(&mut self, model: &Model) {
        self.prepare(model.tets.len());
        let mut n = 0;
        for t in 0..model.tets.len() as u32 {
            if self.scratch.stamp[t as usize] != self.scratch.epoch {
                self.search(model, t);
                n += 1;
            }
        }
        self.n_fragments = n;
    }

    /// Bring the labelling up to date with the CIE states `slots` (one per CIE of
    /// `model`, as in [`crate::solver::Workspace::cie_slots`]). Returns the number of
    /// CIEs that failed since the last call; when 0, nothing else is done. A CIE once
    /// failed stays failed (removed CIEs never heal).
    pub fn update(&mut self, model: &Model, slots: &[CieSlot]) -> usize {
        let mut seeds = std::mem::take(&mut self.scratch.seeds);
        seeds.clear();
        for (c, (f, s)) in self.failed.iter_mut().zip(slots).enumerate() {
            if !*f && s.failed() {
                *f = true;
                let tt = model.cie_tets[c];
                seeds.push(tt[0]);
                seeds.push(tt[1]);
            }
        }
        let newly = seeds.len() / 2;
        if newly > 0 {
            self.n_failed += newly;
            self.relabel_from(model, &mut seeds);
        }
        self.scratch.seeds = seeds;
        newly
    }

    /// Whether the CIE states `slots` hold no failure this tracker has not seen (a scan
    /// of the CIEs not yet failed).
    pub fn is_current(&self, slots: &[CieSlot]) -> bool {
        !self
            .failed
            .iter()
            .zip(slots)
            .any(|(&f, s)| !f && s.failed())
    }

    /// This tracker if it is current for `slots`, else an updated copy: for outputs
    /// that hold only a shared reference.
    pub fn current(
        &self,
        model: &Model,
        slots: &[CieSlot],
    ) -> std::borrow::Cow<'_, FragmentTracker> {
        if self.is_current(slots) {
            std::borrow::Cow::Borrowed(self)
        } else {
            let mut t = self.clone();
            t.update(model, slots);
            std::borrow::Cow::Owned(t)
        }
    }

    /// Mark the CIEs `cies` failed (those already failed are skipped) and re-label the
    /// fragments that held them: the update of [`FragmentTracker::update`] for callers
    /// that know which CIEs failed. Returns how many newly failed. Ids out of range are
    /// ignored.
    pub fn fail(&mut self, model: &Model, cies: &[usize]) -> usize {
        let mut seeds = std::mem::take(&mut self.scratch.seeds);
        seeds.clear();
        for &c in cies {
            if c < self.failed.len() && !self.failed[c] {
                self.failed[c] = true;
                let tt = model.cie_tets[c];
                seeds.push(tt[0]);
                seeds.push(tt[1]);
            }
        }
        let newly = seeds.len() / 2;
        if newly > 0 {
            self.n_failed += newly;
            self.relabel_from(model, &mut seeds);
        }
        self.scratch.seeds = seeds;
        newly
    }

    /// Re-label the fragments holding the tets `seeds` (each seed's old fragment, whole).
    fn relabel_from(&mut self, model: &Model, seeds: &mut Vec<u32>) {
        seeds.sort_unstable();
        seeds.dedup();
        let mut old = std::mem::take(&mut self.scratch.old);
        old.clear();
        old.extend(seeds.iter().map(|&t| self.label[t as usize]));
        old.sort_unstable();
        old.dedup();
        self.prepare(model.tets.len());
        let mut pieces = 0;
        for &t in seeds.iter() {
            if self.scratch.stamp[t as usize] != self.scratch.epoch {
                self.search(model, t);
                pieces += 1;
            }
        }
        self.n_fragments = self.n_fragments + pieces - old.len();
        self.scratch.old = old;
    }

    /// Start a new search epoch (clearing the stamps only when the counter wraps).
    fn prepare(&mut self, nt: usize) {
        let s = &mut self.scratch;
        if s.stamp.len() != nt {
            s.stamp = vec![0; nt];
            s.epoch = 0;
        }
        if s.epoch == u32::MAX {
            s.stamp.iter_mut().for_each(|x| *x = 0);
            s.epoch = 0;
        }
        s.epoch += 1;
    }

    /// Breadth-first search from tet `seed` over the links left; labels the fragment
    /// found with its smallest tet id.
    fn search(&mut self, model: &Model, seed: u32) {
        let epoch = self.scratch.epoch;
        let (stamp, queue) = (&mut self.scratch.stamp, &mut self.scratch.queue);
        queue.clear();
        queue.push(seed);
        stamp[seed as usize] = epoch;
        let mut head = 0;
        let mut smallest = seed;
        while head < queue.len() {
            let t = queue[head];
            head += 1;
            smallest = smallest.min(t);
            for &v in &model.tets[t as usize] {
                for &e in model.node_tets.of(v as usize) {
                    let u = e / 4;
                    if stamp[u as usize] != epoch {
                        stamp[u as usize] = epoch;
                        queue.push(u);
                    }
                }
            }
            let r =
                self.tet_cie_ptr[t as usize] as usize..self.tet_cie_ptr[t as usize + 1] as usize;
            for &c in &self.tet_cie_idx[r] {
                if self.failed[c as usize] {
                    continue;
                }
                let tt = model.cie_tets[c as usize];
                let u = if tt[0] == t { tt[1] } else { tt[0] };
                if stamp[u as usize] != epoch {
                    stamp[u as usize] = epoch;
                    queue.push(u);
                }
            }
        }
        for &t in queue.iter() {
            self.label[t as usize] = smallest;
        }
    }

    /// Fragment id of every tet (the smallest tet id of its fragment).
    pub fn labels(&self) -> &[u32] {
        &self.label
    }

    /// Fragment id of tet `t`.
    pub fn fragment_of(&self, t: usize) -> u32 {
        self.label[t]
    }

    /// Number of fragments.
    pub fn count(&self) -> usize {
        self.n_fragments
    }

    /// Number of CIEs seen failed.
    pub fn n_failed(&self) -> usize {
        self.n_failed
    }

    /// Failure flag of each CIE as last seen.
    pub fn failed(&self) -> &[bool] {
        &self.failed
    }

    /// The fragment ids, ascending.
    pub fn ids(&self) -> Vec<u32> {
        self.label
            .iter()
            .enumerate()
            .filter(|&(t, &l)| l as usize == t)
            .map(|(_, &l)| l)
            .collect()
    }
}

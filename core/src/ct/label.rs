//! Connected-component labelling with 6-connectivity, in linear time.
//!
//! The mask is stored as runs of equal voxels along `x` (one list per `(y, z)` row, found in
//! parallel per slice). Runs in neighbouring rows (`y - 1` and `z - 1`) that overlap in `x`
//! share a face and are merged with a union-find (path halving, union by smaller index), so
//! the cost is linear in the number of runs plus the number of rows. Components are numbered
//! `1, 2, ...` by decreasing voxel count (ties: first found in scan order), so label 1 is
//! the largest.

use super::volume::Volume;
use crate::mesh::Point;
use rayon::prelude::*;
use std::path::PathBuf;

/// Voxels `x0..x1` of one row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Run {
    x0: u32,
    x1: u32,
}

/// One connected component.
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    /// Label, `1..=n`, 1 = largest.
    pub label: u32,
    /// Number of voxels.
    pub voxels: u64,
    /// Smallest voxel index along x, y, z.
    pub bbox_min: [usize; 3],
    /// Largest voxel index along x, y, z (inclusive).
    pub bbox_max: [usize; 3],
    /// `true` when the component reaches a face of the image.
    pub touches_border: bool,
}

/// The components of a mask, stored as labelled runs.
#[derive(Debug, Clone)]
pub struct Labels {
    /// Image dimensions in voxels.
    pub dims: [usize; 3],
    /// Voxel size of the image \[m\].
    pub voxel_size: [f64; 3],
    /// Origin of the image \[m\].
    pub origin: Point,
    /// Where the image came from.
    pub source: PathBuf,
    row_start: Vec<usize>,
    runs: Vec<Run>,
    run_label: Vec<u32>,
    /// Components, `components[l - 1]` has label `l`.
    pub components: Vec<Component>,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[parent[i as usize] as usize];
        parent[i as usize] = p;
        i = p;
    }
    i
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}

/// Label the 6-connected components of the voxels of `mask` equal to `value`
/// (`true`: the solid; `false`: pores and background).
pub fn label_value(mask: &Volume<bool>, value: bool) -> Labels {
    let [nx, ny, nz] = mask.dims;
    // Runs per slice, in parallel.
    let per_slice: Vec<(Vec<Run>, Vec<u32>)> = (0..nz)
        .into_par_iter()
        .map(|z| {
            let s = mask.slice(z);
            let mut runs = Vec::new();
            let mut counts = Vec::with_capacity(ny);
            for y in 0..ny {
                let row = &s[y * nx..(y + 1) * nx];
                let before = runs.len();
                let mut x = 0;
                while x < nx {
                    if row[x] == value {
                        let x0 = x;
                        while x < nx && row[x] == value {
                            x += 1;
                        }
                        runs.push(Run {
                            x0: x0 as u32,
                            x1: x as u32,
                        });
                    } else {
                        x += 1;
                    }
                }
                counts.push((runs.len() - before) as u32);
            }
            (runs, counts)
        })
        .collect();
    let mut row_start = Vec::with_capacity(ny * nz + 1);
    let total: usize = per_slice.iter().map(|(r, _)| r.len()).sum();
    let mut runs = Vec::with_capacity(total);
    row_start.push(0);
    for (r, counts) in per_slice {
        let mut acc = runs.len();
        for c in counts {
            acc += c as usize;
            row_start.push(acc);
        }
        runs.extend(r);
    }
    // Union runs that share a face with a run in row y-1 or slice z-1.
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    for z in 0..nz {
        for y in 0..ny {
            let r = y + ny * z;
            let cur = row_start[r]..row_start[r + 1];
            if cur.is_empty() {
                continue;
            }
            let mut neighbours = [None, None];
            if y > 0 {
                neighbours[0] = Some(r - 1);
            }
            if z > 0 {
                neighbours[1] = Some(r - ny);
            }
            for q in neighbours.into_iter().flatten() {
                let (mut i, mut j) = (cur.start, row_start[q]);
                let (iend, jend) = (cur.end, row_start[q + 1]);
                while i < iend && j < jend {
                    let (a, b) = (runs[i], runs[j]);
                    if a.x0 < b.x1 && b.x0 < a.x1 {
                        union(&mut parent, i as u32, j as u32);
                    }
                    if a.x1 < b.x1 {
                        i += 1;
                    } else {
                        j += 1;
                    }
                }
            }
        }
    }
    // Compact the roots to components and gather their statistics.
    let mut comp_of_root = vec![u32::MAX; runs.len()];
    let mut comps: Vec<Component> = Vec::new();
    let mut run_label = vec![0u32; runs.len()];
    for z in 0..nz {
        for y in 0..ny {
            let r = y + ny * z;
            for i in row_start[r]..row_start[r + 1] {
                let root = find(&mut parent, i as u32) as usize;
                if comp_of_root[root] == u32::MAX {
                    comp_of_root[root] = comps.len() as u32;
                    comps.push(Component {
                        label: 0,
                        voxels: 0,
                        bbox_min: [usize::MAX; 3],
                        bbox_max: [0; 3],
                        touches_border: false,
                    });
                }
                let c = comp_of_root[root];
                run_label[i] = c;
                let cm = &mut comps[c as usize];
                let run = runs[i];
                cm.voxels += (run.x1 - run.x0) as u64;
                let lo = [run.x0 as usize, y, z];
                let hi = [run.x1 as usize - 1, y, z];
                for k in 0..3 {
                    cm.bbox_min[k] = cm.bbox_min[k].min(lo[k]);
                    cm.bbox_max[k] = cm.bbox_max[k].max(hi[k]);
                }
            }
        }
    }
    // Number by decreasing size; the stable sort keeps scan order for ties.
    let mut order: Vec<usize> = (0..comps.len()).collect();
    order.sort_by(|&a, &b| comps[b].voxels.cmp(&comps[a].voxels));
    let mut new_label = vec![0u32; comps.len()];
    for (rank, &c) in order.iter().enumerate() {
        new_label[c] = rank as u32 + 1;
    }
    let components = order
        .iter()
        .map(|&c| {
            let mut cm = comps[c].clone();
            cm.label = new_label[c];
            cm.touches_border =
                (0..3).any(|k| cm.bbox_min[k] == 0 || cm.bbox_max[k] + 1 == mask.dims[k]);
            cm
        })
        .collect();
    run_label
        .par_iter_mut()
        .for_each(|l| *l = new_label[*l as usize]);
    Labels {
        dims: mask.dims,
        voxel_size: mask.voxel_size,
        origin: mask.origin,
        source: mask.source.clone(),
        row_start,
        runs,
        run_label,
        components,
    }
}

/// Label the 6-connected components of the `true` voxels of `mask`.
pub fn label_components(mask: &Volume<bool>) -> Labels {
    label_value(mask, true)
}

impl Labels {
    /// Number of components.
    pub fn len(&self) -> usize {
        self.components.len()
    }

    /// `true` when there is no component.
    pub fn is_empty(&self) -> bool {
        self.components.is_empty()
    }

    /// The component with label `l` (`1..=len`).
    pub fn component(&self, l: u32) -> Option<&Component> {
        self.components.get((l as usize).checked_sub(1)?)
    }

    /// Label of the component holding voxel `v`, `None` for a voxel outside every component
    /// or outside the image.
    pub fn label_at(&self, v: [usize; 3]) -> Option<u32> {
        let [nx, ny, nz] = self.dims;
        if v[0] >= nx || v[1] >= ny || v[2] >= nz {
            return None;
        }
        let r = v[1] + ny * v[2];
        let row = &self.runs[self.row_start[r]..self.row_start[r + 1]];
        let x = v[0] as u32;
        let i = row.partition_point(|run| run.x1 <= x);
        (i < row.len() && row[i].x0 <= x).then(|| self.run_label[self.row_start[r] + i])
    }

    /// Call `f(x0, x1, y, z, label)` for every run (voxels `x0..x1` of row `(y, z)`).
    pub fn for_each_run(&self, mut f: impl FnMut(usize, usize, usize, usize, u32)) {
        let ny = self.dims[1];
        for r in 0..self.row_start.len() - 1 {
            let (y, z) = (r % ny, r / ny);
            for i in self.row_start[r]..self.row_start[r + 1] {
                let run = self.runs[i];
                f(run.x0 as usize, run.x1 as usize, y, z, self.run_label[i]);
            }
        }
    }

    /// The label image: 0 outside every component, else the label, saturated at 65535
    /// (labels are sorted by size, so only the smallest specks saturate; a warning is logged).
    pub fn to_u16(&self) -> Volume<u16> {
        if self.len() > u16::MAX as usize {
            log::warn!(
                "{}: {} components; labels above 65535 are written as 65535",
                self.source.display(),
                self.len()
            );
        }
        let mut out = Volume::filled(self.dims, self.voxel_size, 0u16);
        out.origin = self.origin;
        out.source = self.source.clone();
        let nx = self.dims[0];
        self.for_each_run(|x0, x1, y, z, l| {
            let base = nx * (y + self.dims[1] * z);
            out.data[base + x0..base + x1].fill(l.min(u16::MAX as u32) as u16);
        });
        out
    }

    /// The mask of component `l` cropped to its bounding box grown by `pad` voxels on every
    /// side (the box may reach beyond the image; voxels there are `false`). The returned
    /// volume's origin \[m\] places it where it sits in the image. `None` for an unknown label.
    pub fn mask(&self, l: u32, pad: usize) -> Option<Volume<bool>> {
        let c = self.component(l)?;
        let lo: [isize; 3] = std::array::from_fn(|k| c.bbox_min[k] as isize - pad as isize);
        let dims: [usize; 3] = std::array::from_fn(|k| c.bbox_max[k] - c.bbox_min[k] + 1 + 2 * pad);
        let mut m = Volume::filled(dims, self.voxel_size, false);
        m.source = self.source.clone();
        m.origin = std::array::from_fn(|k| self.origin[k] + lo[k] as f64 * self.voxel_size[k]);
        let ny = self.dims[1];
        for z in c.bbox_min[2]..=c.bbox_max[2] {
            for y in c.bbox_min[1]..=c.bbox_max[1] {
                let r = y + ny * z;
                let mz = (z as isize - lo[2]) as usize;
                let my = (y as isize - lo[1]) as usize;
                let base = dims[0] * (my + dims[1] * mz);
                for i in self.row_start[r]..self.row_start[r + 1] {
                    if self.run_label[i] == l {
                        let run = self.runs[i];
                        let a = (run.x0 as isize - lo[0]) as usize;
                        let b = (run.x1 as isize - lo[0]) as usize;
                        m.data[base + a..base + b].fill(true);
                    }
                }
            }
        }
        Some(m)
    }
}

/// Fill the internal voids of `mask`: every 6-connected component of `false` voxels that does
/// not touch the border of `mask` becomes `true`. Returns the number of voxels filled.
/// Pass a mask padded by at least one voxel (as [`Labels::mask`] gives) so that the outside
/// of the grain is one component touching the border.
pub fn fill_voids(mask: &mut Volume<bool>) -> u64 {
    let bg = label_value(mask, false);
    let nx = mask.dims[0];
    let ny = mask.dims[1];
    let mut filled = 0;
    bg.for_each_run(|x0, x1, y, z, l| {
        if !bg.components[l as usize - 1].touches_border {
            let base = nx * (y + ny * z);
            mask.data[base + x0..base + x1].fill(true);
            filled += (x1 - x0) as u64;
        }
    });
    filled
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_connectivity_separates_diagonal_neighbours() {
        // Two voxels touching only along an edge are two components under 6-connectivity.
        let mut m = Volume::filled([4, 4, 4], [1.0; 3], false);
        let a = m.index(1, 1, 1);
        let b = m.index(2, 2, 1);
        m.data[a] = true;
        m.data[b] = true;
        assert_eq!(label_components(&m).len(), 2);
        let c = m.index(2, 1, 1);
        m.data[c] = true;
        let l = label_components(&m);
        assert_eq!(l.len(), 1);
        assert_eq!(l.components[0].voxels, 3);
        assert_eq!(l.label_at([2, 2, 1]), Some(1));
        assert_eq!(l.label_at([0, 0, 0]), None);
    }

    /// Union-find on runs against a plain breadth-first flood fill on random masks.
    #[test]
    fn matches_flood_fill_on_random_masks() {
        let mut state = 99u64;
        for trial in 0..5 {
            let dims = [10 + trial, 9, 8];
            let mut m = Volume::filled(dims, [1.0; 3], false);
            for b in &mut m.data {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *b = (state >> 33) % 100 < 40;
            }
            let l = label_components(&m);
            // Flood fill.
            let [nx, ny, nz] = dims;
            let mut comp = vec![usize::MAX; m.len()];
            let mut sizes = Vec::new();
            for start in 0..m.len() {
                if !m.data[start] || comp[start] != usize::MAX {
                    continue;
                }
                let id = sizes.len();
                let mut stack = vec![start];
                comp[start] = id;
                let mut size = 0u64;
                while let Some(i) = stack.pop() {
                    size += 1;
                    let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
                    let mut nb = Vec::new();
                    if x > 0 {
                        nb.push(i - 1);
                    }
                    if x + 1 < nx {
                        nb.push(i + 1);
                    }
                    if y > 0 {
                        nb.push(i - nx);
                    }
                    if y + 1 < ny {
                        nb.push(i + nx);
                    }
                    if z > 0 {
                        nb.push(i - nx * ny);
                    }
                    if z + 1 < nz {
                        nb.push(i + nx * ny);
                    }
                    for j in nb {
                        if m.data[j] && comp[j] == usize::MAX {
                            comp[j] = id;
                            stack.push(j);
                        }
                    }
                }
                sizes.push(size);
            }
            sizes.sort_unstable_by(|a, b| b.cmp(a));
            let got: Vec<u64> = l.components.iter().map(|c| c.voxels).collect();
            assert_eq!(got, sizes, "trial {trial}");
            // Same flood-fill component <=> same label.
            let mut label_of = vec![0u32; sizes.len()];
            for i in 0..m.len() {
                let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
                let lab = l.label_at([x, y, z]);
                if m.data[i] {
                    let lab = lab.unwrap();
                    if label_of[comp[i]] == 0 {
                        label_of[comp[i]] = lab;
                    }
                    assert_eq!(label_of[comp[i]], lab);
                } else {
                    assert_eq!(lab, None);
                }
            }
            let mut distinct = label_of.clone();
            distinct.sort_unstable();
            distinct.dedup();
            assert_eq!(distinct.len(), sizes.len());
        }
    }
}

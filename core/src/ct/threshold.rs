//! Binarisation: a given grey threshold or Otsu's method. Foreground is `value >= threshold`.

use super::volume::{Volume, Voxel};
use crate::error::{Error, Result};
use rayon::prelude::*;

/// How to choose the grey threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Threshold {
    /// Foreground is `value >= t` (grey units of the image).
    Value(f64),
    /// Otsu's method: the threshold maximising the between-class variance of the histogram.
    Otsu,
}

/// Histogram of `vol` with `bins` equal bins over `[lo, hi]`; bin of `v` is
/// `floor((v - lo) / width)` clamped to the last bin.
fn histogram<T: Voxel>(vol: &Volume<T>, lo: f64, width: f64, bins: usize) -> Vec<u64> {
    vol.data
        .par_chunks(1 << 16)
        .map(|c| {
            let mut h = vec![0u64; bins];
            for &v in c {
                let b = ((v.to_f64() - lo) / width).floor();
                let b = if b.is_nan() || b < 0.0 {
                    0
                } else {
                    (b as usize).min(bins - 1)
                };
                h[b] += 1;
            }
            h
        })
        .reduce(
            || vec![0u64; bins],
            |mut a, b| {
                a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                a
            },
        )
}

/// Otsu's threshold of `vol` (grey units): foreground is `value >= t`.
///
/// Integer images use one bin per grey level (exact Otsu); float images use 1024 bins.
/// Fails, naming the source, when the image has a single grey value.
pub fn otsu_threshold<T: Voxel>(vol: &Volume<T>) -> Result<f64> {
    let (lo, hi) = vol.range();
    if hi <= lo {
        return Err(Error::mesh(
            &vol.source,
            None,
            format!("every voxel has grey value {lo}: Otsu's method needs two grey levels"),
        ));
    }
    let (bins, width) = if T::INTEGER {
        ((hi - lo) as usize + 1, 1.0)
    } else {
        (1024, (hi - lo) / 1024.0)
    };
    let h = histogram(vol, lo, width, bins);
    let total: f64 = h.iter().map(|&c| c as f64).sum();
    let sum_all: f64 = h
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64)
        .sum();
    // Split before bin k: background = bins < k, foreground = bins >= k.
    let (mut w0, mut sum0) = (0.0f64, 0.0f64);
    let (mut best_k, mut best) = (1usize, -1.0f64);
    for k in 1..bins {
        w0 += h[k - 1] as f64;
        sum0 += (k - 1) as f64 * h[k - 1] as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let d = sum0 / w0 - (sum_all - sum0) / w1;
        let between = w0 * w1 * d * d;
        if between > best {
            best = between;
            best_k = k;
        }
    }
    Ok(lo + best_k as f64 * width)
}

/// The threshold value chosen by `t` for `vol` (grey units).
pub fn resolve_threshold<T: Voxel>(vol: &Volume<T>, t: Threshold) -> Result<f64> {
    match t {
        Threshold::Value(v) if v.is_finite() => Ok(v),
        Threshold::Value(v) => Err(Error::mesh(
            &vol.source,
            None,
            format!("threshold {v}: expected a finite grey value"),
        )),
        Threshold::Otsu => otsu_threshold(vol),
    }
}

/// The mask `value >= threshold`, and its voxel count.
///
/// Fails, naming the source, the threshold and the grey range, when the threshold selects no
/// voxel or every voxel (neither leaves a grain to find).
pub fn binarise<T: Voxel>(vol: &Volume<T>, threshold: f64) -> Result<(Volume<bool>, usize)> {
    let mask = vol.map(|v| v.to_f64() >= threshold);
    let count = mask.data.par_iter().filter(|&&b| b).count();
    if count == 0 || count == mask.len() {
        let (lo, hi) = vol.range();
        let what = if count == 0 {
            "no voxel"
        } else {
            "every voxel"
        };
        return Err(Error::mesh(
            &vol.source,
            None,
            format!(
                "threshold {threshold} selects {what} (grey values span {lo} to {hi}): expected a \
                 threshold above the background and at or below the grain's grey level"
            ),
        ));
    }
    Ok((mask, count))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn otsu_splits_two_levels_between_them() {
        // Two grey levels 50 and 180: any split between them separates the classes perfectly
        // and maximises the between-class variance; the first such split is 51.
        let mut v = Volume::filled([10, 10, 1], [1.0; 3], 50u8);
        for i in 0..30 {
            v.data[i] = 180;
        }
        let t = otsu_threshold(&v).unwrap();
        assert!(t > 50.0 && t <= 180.0, "t = {t}");
        let (_, n) = binarise(&v, t).unwrap();
        assert_eq!(n, 30);
        assert!(binarise(&v, 200.0).is_err());
        assert!(binarise(&v, 10.0).is_err());
    }
}

//! Separable Gaussian blur of a float volume (edges repeated), parallel over slices.

use super::volume::Volume;
use rayon::prelude::*;

/// Normalised Gaussian weights for standard deviation `sigma` (voxels), truncated at
/// `ceil(3 sigma)`; `[1.0]` for `sigma <= 0`.
pub fn gaussian_kernel(sigma: f64) -> Vec<f32> {
    if sigma.is_nan() || sigma <= 0.0 {
        return vec![1.0];
    }
    let r = (3.0 * sigma).ceil() as i64;
    let w: Vec<f64> = (-r..=r)
        .map(|i| (-0.5 * (i as f64 / sigma).powi(2)).exp())
        .collect();
    let s: f64 = w.iter().sum();
    w.iter().map(|v| (v / s) as f32).collect()
}

/// Blur `vol` in place with a Gaussian of standard deviation `sigma` voxels along x, y, z
/// (0 skips an axis). Outside the image the nearest edge value is repeated.
pub fn gaussian_blur(vol: &mut Volume<f32>, sigma: [f64; 3]) {
    let [nx, ny, nz] = vol.dims;
    if vol.is_empty() {
        return;
    }
    let s = nx * ny;
    let kx = gaussian_kernel(sigma[0]);
    if kx.len() > 1 {
        let r = kx.len() / 2;
        let src = vol.data.clone();
        vol.data
            .par_chunks_mut(nx)
            .zip(src.par_chunks(nx))
            .for_each(|(out, row)| {
                for (x, o) in out.iter_mut().enumerate() {
                    let mut acc = 0.0f32;
                    for (k, w) in kx.iter().enumerate() {
                        let xi = (x + k).saturating_sub(r).min(nx - 1);
                        acc += w * row[xi];
                    }
                    *o = acc;
                }
            });
    }
    let ky = gaussian_kernel(sigma[1]);
    if ky.len() > 1 {
        let r = ky.len() / 2;
        let src = vol.data.clone();
        vol.data
            .par_chunks_mut(s)
            .zip(src.par_chunks(s))
            .for_each(|(out, sl)| {
                out.fill(0.0);
                for y in 0..ny {
                    let o = &mut out[y * nx..(y + 1) * nx];
                    for (k, w) in ky.iter().enumerate() {
                        let yi = (y + k).saturating_sub(r).min(ny - 1);
                        let row = &sl[yi * nx..(yi + 1) * nx];
                        o.iter_mut().zip(row).for_each(|(a, b)| *a += w * b);
                    }
                }
            });
    }
    let kz = gaussian_kernel(sigma[2]);
    if kz.len() > 1 {
        let r = kz.len() / 2;
        let src = vol.data.clone();
        vol.data.par_chunks_mut(s).enumerate().for_each(|(z, out)| {
            out.fill(0.0);
            for (k, w) in kz.iter().enumerate() {
                let zi = (z + k).saturating_sub(r).min(nz - 1);
                let sl = &src[zi * s..(zi + 1) * s];
                out.iter_mut().zip(sl).for_each(|(a, b)| *a += w * b);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_is_normalised_and_blur_keeps_constants_and_mass() {
        let k = gaussian_kernel(1.0);
        assert_eq!(k.len(), 7);
        assert!((k.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        // A constant image stays constant (edges repeated).
        let mut v = Volume::filled([5, 6, 7], [1.0; 3], 3.0f32);
        gaussian_blur(&mut v, [1.0, 0.7, 1.3]);
        assert!(v.data.iter().all(|&x| (x - 3.0).abs() < 1e-5));
        // A point far from the edges keeps its mass and spreads with the kernel's weights.
        let mut p = Volume::filled([15, 15, 15], [1.0; 3], 0.0f32);
        let c = p.index(7, 7, 7);
        p.data[c] = 1.0;
        gaussian_blur(&mut p, [1.0; 3]);
        assert!((p.data.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        assert!((p.get(7, 7, 7) - k[3].powi(3)).abs() < 1e-6);
    }
}

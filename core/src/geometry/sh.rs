//! Spherical-harmonic (SH) star-shaped surfaces about a centre (PHYSICS.md section 8).
//!
//! # Convention
//! Internally fdem uses **real orthonormal** harmonics (`∫ Y Y' dΩ = δ` over the unit sphere):
//!
//! * `Y_n^0 = P̄_n^0(cos θ)`, `Y_n^m = √2 P̄_n^m(cos θ) cos(mφ)`,
//!   `Y_n^{-m} = √2 P̄_n^m(cos θ) sin(mφ)` for `m > 0`,
//!
//! where `P̄_n^m = sqrt((2n+1)/(4π) (n-m)!/(n+m)!) P_n^m` and `P_n^m` is the associated
//! Legendre function *without* the Condon-Shortley phase, computed by the standard stable
//! three-term recursion in `n` at fixed `m` (accurate to degree several hundred; fdem tests
//! the addition theorem to degree 40). The radius is `r(θ, φ) = Σ_{n≤N} Σ_m a_n^m Y_n^m`
//! \[m\], θ the polar angle from +z and φ the azimuth from +x.
//!
//! # Coefficient files
//! Files use the **complex** coefficients of the sand-grain literature: orthonormal
//! `Y_n^m = (-1)^m P̄_n^m(cos θ) e^{imφ}` (Condon-Shortley phase), `Y_n^{-m} = (-1)^m conj(Y_n^m)`,
//! and for a real surface `c_n^{-m} = (-1)^m conj(c_n^m)`. The two sets are related by
//! `a_n^m = √2 (-1)^m Re c_n^m`, `a_n^{-m} = -√2 (-1)^m Im c_n^m` (m > 0), `a_n^0 = c_n^0`,
//! a unitary change of basis, so the descriptors `D_n = sqrt(Σ_m |c_n^m|²)` are the same in
//! both. The format (text, one coefficient a line, `#` starts a comment):
//!
//! ```text
//! # fdem spherical-harmonic surface
//! # units: mm            (required: m, mm or um; applies to the centre and coefficients)
//! # centre: 0 0 0        (optional, default the origin)
//! # n m re im
//! 0 0 1.7724538509055159 0
//! 2 0 0.1 0
//! 2 1 0.02 -0.01
//! ```
//!
//! Lines with `m < 0` are optional; when present they must satisfy the reality condition.
//! Missing coefficients are zero; the degree is the largest `n` listed.

use super::icosphere::{icosphere, normalize};
use crate::error::{Error, Location, Result};
use crate::mesh::{Point, SurfaceMesh};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;
use std::path::Path;

/// Number of coefficients up to degree `n`: `(n+1)^2`.
pub fn coefficient_count(degree: usize) -> usize {
    (degree + 1) * (degree + 1)
}

/// Index of `(n, m)` in the coefficient vector: `n^2 + n + m`.
#[inline]
pub fn index(n: usize, m: isize) -> usize {
    ((n * n + n) as isize + m) as usize
}

/// Normalised associated Legendre functions `P̄_n^m(x)`, `x = cos θ`, for `0 <= m <= n <=
/// degree`, stored at `n(n+1)/2 + m`. `sin_theta` must be `sqrt(1 - x^2)` (passed so callers
/// keep full precision near the poles).
pub fn legendre_normalized(degree: usize, x: f64, sin_theta: f64, out: &mut Vec<f64>) {
    let len = (degree + 1) * (degree + 2) / 2;
    out.clear();
    out.resize(len, 0.0);
    let at = |n: usize, m: usize| n * (n + 1) / 2 + m;
    let mut pmm = (1.0 / (4.0 * PI)).sqrt();
    for m in 0..=degree {
        if m > 0 {
            pmm *= ((2 * m + 1) as f64 / (2 * m) as f64).sqrt() * sin_theta;
        }
        out[at(m, m)] = pmm;
        if m < degree {
            out[at(m + 1, m)] = ((2 * m + 3) as f64).sqrt() * x * pmm;
        }
        for n in (m + 2)..=degree {
            let nf = n as f64;
            let mf = m as f64;
            let a = ((4.0 * nf * nf - 1.0) / (nf * nf - mf * mf)).sqrt();
            let b = (((nf - 1.0).powi(2) - mf * mf) / (4.0 * (nf - 1.0).powi(2) - 1.0)).sqrt();
            out[at(n, m)] = a * (x * out[at(n - 1, m)] - b * out[at(n - 2, m)]);
        }
    }
}

/// Real orthonormal SH basis at the unit direction `u` (dimensionless), `(degree+1)^2`
/// values ordered by [`index`]. `scratch` is reused between calls.
pub fn real_basis(degree: usize, u: &Point, scratch: &mut Vec<f64>, out: &mut Vec<f64>) {
    let z = u[2].clamp(-1.0, 1.0);
    let s = (u[0] * u[0] + u[1] * u[1]).sqrt();
    let phi = u[1].atan2(u[0]);
    legendre_normalized(degree, z, s, scratch);
    out.clear();
    out.resize(coefficient_count(degree), 0.0);
    let r2 = std::f64::consts::SQRT_2;
    for n in 0..=degree {
        let base = n * (n + 1) / 2;
        out[index(n, 0)] = scratch[base];
        for m in 1..=n {
            let p = r2 * scratch[base + m];
            let (sm, cm) = (m as f64 * phi).sin_cos();
            out[index(n, m as isize)] = p * cm;
            out[index(n, -(m as isize))] = p * sm;
        }
    }
}

/// A star-shaped surface `x = centre + r(u) u`, `r` a real SH series.
#[derive(Debug, Clone, PartialEq)]
pub struct ShSurface {
    /// Centre of the radius function \[m\].
    pub centre: Point,
    /// Largest degree N.
    pub degree: usize,
    /// Real orthonormal coefficients `a_n^m` \[m\], `(N+1)^2` of them, ordered by [`index`].
    pub coeffs: Vec<f64>,
}

/// Quality of a least-squares SH fit.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FitReport {
    /// Root-mean-square radial residual over the points \[m\].
    pub rms: f64,
    /// Largest absolute radial residual \[m\].
    pub max_abs: f64,
}

impl ShSurface {
    /// A sphere of radius `radius` \[m\] about `centre` \[m\]: the single coefficient
    /// `a_0^0 = sqrt(4π) radius`.
    pub fn sphere(radius: f64, centre: Point) -> ShSurface {
        ShSurface {
            centre,
            degree: 0,
            coeffs: vec![(4.0 * PI).sqrt() * radius],
        }
    }

    /// Radius \[m\] along the unit direction `u`.
    pub fn radius(&self, u: &Point) -> f64 {
        let mut s = Vec::new();
        let mut b = Vec::new();
        self.radius_with(u, &mut s, &mut b)
    }

    /// [`radius`](Self::radius) with caller-owned scratch buffers (no allocation in loops).
    pub fn radius_with(&self, u: &Point, scratch: &mut Vec<f64>, basis: &mut Vec<f64>) -> f64 {
        real_basis(self.degree, u, scratch, basis);
        basis.iter().zip(&self.coeffs).map(|(b, c)| b * c).sum()
    }

    /// Radius \[m\] at polar angle `theta` and azimuth `phi` \[rad\].
    pub fn radius_at(&self, theta: f64, phi: f64) -> f64 {
        let (st, ct) = theta.sin_cos();
        self.radius(&[st * phi.cos(), st * phi.sin(), ct])
    }

    /// Per-degree descriptors `D_n = sqrt(Σ_m |c_n^m|^2)` \[m\], `n = 0..=N`; invariant under
    /// rotations about the centre.
    pub fn descriptors(&self) -> Vec<f64> {
        (0..=self.degree)
            .map(|n| {
                (index(n, -(n as isize))..=index(n, n as isize))
                    .map(|i| self.coeffs[i] * self.coeffs[i])
                    .sum::<f64>()
                    .sqrt()
            })
            .collect()
    }

    /// Enclosed volume `(1/3) ∫ r^3 dΩ` [m^3], by a Gauss-Legendre × uniform-azimuth product
    /// rule that is exact for the band-limited integrand (degree `3N`).
    pub fn volume(&self) -> f64 {
        let nq = 3 * self.degree + 2;
        let (x, w) = gauss_legendre(nq / 2 + 1);
        let nphi = 3 * self.degree + 2;
        let mut s = Vec::new();
        let mut b = Vec::new();
        let mut acc = 0.0;
        for (xi, wi) in x.iter().zip(&w) {
            let st = (1.0 - xi * xi).max(0.0).sqrt();
            for k in 0..nphi {
                let phi = 2.0 * PI * k as f64 / nphi as f64;
                let u = [st * phi.cos(), st * phi.sin(), *xi];
                let r = self.radius_with(&u, &mut s, &mut b);
                acc += wi * r * r * r;
            }
        }
        acc * 2.0 * PI / nphi as f64 / 3.0
    }

    /// Smallest radius \[m\] over the directions of an icosphere with `subdivisions` levels
    /// (a check that the surface is star-shaped: it must be > 0).
    pub fn min_radius(&self, subdivisions: u32) -> f64 {
        let ico = icosphere(subdivisions);
        let mut s = Vec::new();
        let mut b = Vec::new();
        ico.points
            .iter()
            .map(|u| self.radius_with(u, &mut s, &mut b))
            .fold(f64::INFINITY, f64::min)
    }

    /// Surface mesh \[m\]: the icosphere with `subdivisions` levels (`20*4^k` triangles) mapped
    /// through the radius function about the centre. Vertex `i` keeps the direction of
    /// icosphere vertex `i`, so antipodal partners are preserved.
    pub fn surface_mesh(&self, subdivisions: u32) -> SurfaceMesh {
        let mut m = icosphere(subdivisions);
        let mut s = Vec::new();
        let mut b = Vec::new();
        for p in &mut m.points {
            let r = self.radius_with(p, &mut s, &mut b);
            *p = [
                self.centre[0] + r * p[0],
                self.centre[1] + r * p[1],
                self.centre[2] + r * p[2],
            ];
        }
        m
    }

    /// Complex literature coefficients `(n, m, re, im)` for `m = -n..=n` \[m\] (see the
    /// module docs for the convention).
    pub fn complex_coefficients(&self) -> Vec<(usize, isize, f64, f64)> {
        let mut out = Vec::with_capacity(self.coeffs.len());
        let r2 = std::f64::consts::SQRT_2;
        for n in 0..=self.degree {
            for m in -(n as isize)..=(n as isize) {
                let k = m.unsigned_abs();
                if k == 0 {
                    out.push((n, 0, self.coeffs[index(n, 0)], 0.0));
                    continue;
                }
                let sgn = if k % 2 == 0 { 1.0 } else { -1.0 };
                let a = sgn * self.coeffs[index(n, k as isize)] / r2;
                let b = -sgn * self.coeffs[index(n, -(k as isize))] / r2;
                if m > 0 {
                    out.push((n, m, a, b));
                } else {
                    // c_n^{-k} = (-1)^k conj(c_n^k)
                    out.push((n, m, sgn * a, -sgn * b));
                }
            }
        }
        out
    }

    /// Write the coefficient file (format in the module docs), units m, atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        let mut s = String::from("# fdem spherical-harmonic surface\n# units: m\n");
        s += &format!(
            "# centre: {:e} {:e} {:e}\n# convention: complex orthonormal Y_n^m with Condon-Shortley phase\n# n m re im\n",
            self.centre[0], self.centre[1], self.centre[2]
        );
        for (n, m, re, im) in self.complex_coefficients() {
            s += &format!("{n} {m} {re:e} {im:e}\n");
        }
        crate::io::atomic_write(path, s.as_bytes())
    }

    /// Read a coefficient file (format in the module docs).
    pub fn read(path: &Path) -> Result<ShSurface> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parse the text of a coefficient file; `path` is only used in error messages.
    pub fn parse(text: &str, path: &Path) -> Result<ShSurface> {
        let err = |line: usize, msg: String| Error::mesh(path, Some(Location::Line(line)), msg);
        let mut scale: Option<f64> = None;
        let mut centre = [0.0; 3];
        let mut entries: Vec<(usize, usize, isize, f64, f64)> = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let ln = i + 1;
            let line = raw.trim();
            if let Some(c) = line.strip_prefix('#') {
                let c = c.trim();
                if let Some(u) = c.strip_prefix("units:") {
                    scale = Some(match u.trim() {
                        "m" => 1.0,
                        "mm" => 1e-3,
                        "um" => 1e-6,
                        other => {
                            return Err(err(
                                ln,
                                format!("`units` = `{other}`: expected m, mm or um"),
                            ))
                        }
                    });
                } else if let Some(cv) = c.strip_prefix("centre:") {
                    let v: Vec<&str> = cv.split_whitespace().collect();
                    if v.len() != 3 {
                        return Err(err(
                            ln,
                            format!("`centre` = `{}`: expected three numbers", cv.trim()),
                        ));
                    }
                    for k in 0..3 {
                        centre[k] = parse_f64(v[k]).ok_or_else(|| {
                            err(
                                ln,
                                format!("`centre` component `{}` is not a finite number", v[k]),
                            )
                        })?;
                    }
                }
                continue;
            }
            if line.is_empty() {
                continue;
            }
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.len() != 4 {
                return Err(err(
                    ln,
                    format!("expected `n m re im`, found {} fields in `{line}`", f.len()),
                ));
            }
            let n: usize = f[0].parse().map_err(|_| {
                err(
                    ln,
                    format!("degree `n` = `{}` is not a non-negative integer", f[0]),
                )
            })?;
            let m: isize = f[1]
                .parse()
                .map_err(|_| err(ln, format!("order `m` = `{}` is not an integer", f[1])))?;
            if n > 200 {
                return Err(err(
                    ln,
                    format!("degree `n` = {n}: at most 200 is supported"),
                ));
            }
            if m.unsigned_abs() > n {
                return Err(err(
                    ln,
                    format!("order `m` = {m}: |m| must not exceed n = {n}"),
                ));
            }
            let re = parse_f64(f[2])
                .ok_or_else(|| err(ln, format!("`re` = `{}` is not a finite number", f[2])))?;
            let im = parse_f64(f[3])
                .ok_or_else(|| err(ln, format!("`im` = `{}` is not a finite number", f[3])))?;
            entries.push((ln, n, m, re, im));
        }
        let scale = scale.ok_or_else(|| {
            Error::mesh(
                path,
                None,
                "missing header line `# units: m|mm|um`".to_string(),
            )
        })?;
        if entries.is_empty() {
            return Err(Error::mesh(
                path,
                None,
                "no coefficients (`n m re im` lines)".to_string(),
            ));
        }
        let degree = entries.iter().map(|e| e.1).max().unwrap_or(0);
        let big = entries
            .iter()
            .map(|e| e.3.abs().max(e.4.abs()))
            .fold(0.0, f64::max);
        let tol = 1e-9 * big.max(f64::MIN_POSITIVE);
        let mut coeffs = vec![0.0; coefficient_count(degree)];
        let mut seen: std::collections::HashMap<(usize, isize), (usize, f64, f64)> =
            std::collections::HashMap::new();
        for &(ln, n, m, re, im) in &entries {
            if let Some((first, _, _)) = seen.insert((n, m), (ln, re, im)) {
                return Err(err(
                    ln,
                    format!("coefficient n = {n}, m = {m} repeats line {first}"),
                ));
            }
        }
        let r2 = std::f64::consts::SQRT_2;
        for n in 0..=degree {
            if let Some(&(ln, re, im)) = seen.get(&(n, 0)) {
                if im.abs() > tol {
                    return Err(err(
                        ln,
                        format!("`im` = {im} for m = 0: a real surface needs im = 0"),
                    ));
                }
                coeffs[index(n, 0)] = re * scale;
            }
            for k in 1..=n as isize {
                let sgn = if k % 2 == 0 { 1.0 } else { -1.0 };
                let pos = seen.get(&(n, k)).copied();
                let neg = seen.get(&(n, -k)).copied();
                // c_n^{k} from the m = -k line: c_n^k = (-1)^k conj(c_n^{-k}).
                let from_neg = neg.map(|(ln, re, im)| (ln, sgn * re, -sgn * im));
                let (a, b) = match (pos, from_neg) {
                    (Some((_, a, b)), Some((ln, a2, b2))) => {
                        if (a - a2).abs() > tol || (b - b2).abs() > tol {
                            return Err(err(
                                ln,
                                format!("c(n={n}, m={}) is not (-1)^m conj(c(n={n}, m={k})): the surface would not be real", -k),
                            ));
                        }
                        (a, b)
                    }
                    (Some((_, a, b)), None) => (a, b),
                    (None, Some((_, a, b))) => (a, b),
                    (None, None) => (0.0, 0.0),
                };
                coeffs[index(n, k)] = sgn * r2 * a * scale;
                coeffs[index(n, -k)] = -sgn * r2 * b * scale;
            }
        }
        Ok(ShSurface {
            centre: [centre[0] * scale, centre[1] * scale, centre[2] * scale],
            degree,
            coeffs,
        })
    }
}

fn parse_f64(s: &str) -> Option<f64> {
    s.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// Gauss-Legendre nodes and weights on [-1, 1] (`n` points, exact to degree `2n - 1`).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * z * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 {
                1.0
            } else if n == 1 {
                z
            } else {
                p1
            };
            let pnm1 = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (z * pn - pnm1) / (z * z - 1.0);
            let dz = pn / dp;
            z -= dz;
            if dz.abs() < 1e-15 {
                break;
            }
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

/// Orthogonal projection of a radius function `radius(u)` \[m\] of the unit direction onto the
/// real SH basis to `degree`: `a_n^m = ∮ r Y_n^m dΩ`, by a Gauss-Legendre (`nq` nodes in
/// `cos θ`) × uniform (`2 nq` azimuths) product rule, exact for band-limited `r` of degree
/// below `nq` and spectrally accurate for smooth ones. `nq` must exceed `degree`.
pub fn project_sh(
    radius: &dyn Fn(&Point) -> f64,
    degree: usize,
    nq: usize,
    centre: Point,
) -> ShSurface {
    let nq = nq.max(degree + 1);
    let (x, w) = gauss_legendre(nq);
    let nphi = 2 * nq;
    let mut coeffs = vec![0.0; coefficient_count(degree)];
    let mut s = Vec::new();
    let mut b = Vec::new();
    let dphi = 2.0 * PI / nphi as f64;
    for (xi, wi) in x.iter().zip(&w) {
        let st = (1.0 - xi * xi).max(0.0).sqrt();
        for k in 0..nphi {
            let phi = dphi * k as f64;
            let u = [st * phi.cos(), st * phi.sin(), *xi];
            let r = radius(&u) * wi * dphi;
            real_basis(degree, &u, &mut s, &mut b);
            for (c, y) in coeffs.iter_mut().zip(&b) {
                *c += r * y;
            }
        }
    }
    ShSurface {
        centre,
        degree,
        coeffs,
    }
}

/// Least-squares fit of a star-shaped point cloud about `centre` \[m\] to degree `degree`:
/// each point gives its direction and radius `|x - centre|`, and the coefficients minimise
/// the sum of squared radial residuals (Householder QR of the design matrix, no normal
/// equations). Needs at least `(degree+1)^2` points none of which sits at the centre; the
/// fit is only meaningful when the points cover all directions.
pub fn fit_sh(points: &[Point], centre: &Point, degree: usize) -> Result<(ShSurface, FitReport)> {
    let nc = coefficient_count(degree);
    if points.len() < nc {
        return Err(Error::Other(format!(
            "SH fit to degree {degree} needs at least {nc} points, got {}",
            points.len()
        )));
    }
    let mut a = DMatrix::<f64>::zeros(points.len(), nc);
    let mut rhs = DVector::<f64>::zeros(points.len());
    let mut s = Vec::new();
    let mut b = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let d = crate::mesh::sub(p, centre);
        let r = crate::mesh::norm(&d);
        if !(r.is_finite() && r > 0.0) {
            return Err(Error::Other(format!(
                "SH fit: point {i} at {p:?} coincides with the centre or is not finite"
            )));
        }
        let u = normalize(&d);
        real_basis(degree, &u, &mut s, &mut b);
        for (j, v) in b.iter().enumerate() {
            a[(i, j)] = *v;
        }
        rhs[i] = r;
    }
    let qr = a.clone().qr();
    let qtb = qr.q().transpose() * &rhs;
    let x = qr.r().solve_upper_triangular(&qtb).ok_or_else(|| {
        Error::Other(format!(
            "SH fit to degree {degree}: the points do not determine the coefficients (rank deficient)"
        ))
    })?;
    let res = &a * &x - &rhs;
    let rms = (res.norm_squared() / points.len() as f64).sqrt();
    let max_abs = res.amax();
    Ok((
        ShSurface {
            centre: *centre,
            degree,
            coeffs: x.iter().copied().collect(),
        },
        FitReport { rms, max_abs },
    ))
}

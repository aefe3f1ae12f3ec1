//! Rigid analytic tools (platens and spheres) and motion programs.

use crate::scene::Motion;

/// Tool geometry in its reference position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ToolGeometry {
    /// Half-space behind the plane through `point` with unit `normal` towards the grain.
    Platen {
        /// A point of the plane \[m\].
        point: [f64; 3],
        /// Unit normal towards the grain.
        normal: [f64; 3],
    },
    /// Solid sphere.
    Sphere {
        /// Centre \[m\].
        centre: [f64; 3],
        /// Radius \[m\].
        radius: f64,
    },
}

/// A rigid tool with its motion and its running reaction.
#[derive(Debug, Clone)]
pub struct RigidTool {
    /// Name from the config.
    pub name: String,
    /// Reference geometry.
    pub geometry: ToolGeometry,
    /// Motion program.
    pub motion: Motion,
    /// Current displacement \[m\].
    pub displacement: [f64; 3],
    /// Force the tool exerts on the grain at the current step \[N\].
    pub force: [f64; 3],
}

impl RigidTool {
    /// Signed gap of point `x` to the displaced tool \[m\] (negative inside) and the unit
    /// normal of the tool surface pointing away from the tool.
    #[inline]
    pub fn gap(&self, x: &[f64; 3]) -> (f64, [f64; 3]) {
        let u = &self.displacement;
        match &self.geometry {
            ToolGeometry::Platen { point, normal } => platen_gap(point, normal, u, x),
            ToolGeometry::Sphere { centre, radius } => sphere_gap(centre, *radius, u, x),
        }
    }
}

/// [`RigidTool::gap`] of a platen through `point` with unit `normal`, displaced by `u`.
#[inline(always)]
pub fn platen_gap(
    point: &[f64; 3],
    normal: &[f64; 3],
    u: &[f64; 3],
    x: &[f64; 3],
) -> (f64, [f64; 3]) {
    let g = (x[0] - point[0] - u[0]) * normal[0]
        + (x[1] - point[1] - u[1]) * normal[1]
        + (x[2] - point[2] - u[2]) * normal[2];
    (g, *normal)
}

/// [`RigidTool::gap`] of a sphere with `centre` and `radius`, displaced by `u`.
#[inline(always)]
pub fn sphere_gap(centre: &[f64; 3], radius: f64, u: &[f64; 3], x: &[f64; 3]) -> (f64, [f64; 3]) {
    let d = [
        x[0] - centre[0] - u[0],
        x[1] - centre[1] - u[1],
        x[2] - centre[2] - u[2],
    ];
    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if r > 0.0 {
        (r - radius, [d[0] / r, d[1] / r, d[2] / r])
    } else {
        (-radius, [0.0, 0.0, 1.0])
    }
}

/// Smoothstep s(tau) = 3 tau^2 - 2 tau^3 and its integral tau^3 - tau^4 / 2.
#[inline]
fn smoothstep(tau: f64) -> (f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    (t * t * (3.0 - 2.0 * t), t * t * t - 0.5 * t * t * t * t)
}

/// Displacement of a motion program at time `t` \[m\].
pub fn displacement(m: &Motion, t: f64) -> [f64; 3] {
    match m {
        Motion::Fixed => [0.0; 3],
        Motion::Ramp {
            velocity,
            ramp_time,
        } => {
            let s = if *ramp_time > 0.0 {
                if t < *ramp_time {
                    ramp_time * smoothstep(t / ramp_time).1
                } else {
                    0.5 * ramp_time + (t - ramp_time)
                }
            } else {
                t
            };
            velocity.map(|v| v * s)
        }
        Motion::Displacement { times, values } => {
            if t <= times[0] {
                let f = if times[0] > 0.0 { t / times[0] } else { 1.0 };
                return values[0].map(|v| v * f.max(0.0));
            }
            for w in 0..times.len() - 1 {
                if t <= times[w + 1] {
                    let f = (t - times[w]) / (times[w + 1] - times[w]);
                    let (a, b) = (values[w], values[w + 1]);
                    return [
                        a[0] + f * (b[0] - a[0]),
                        a[1] + f * (b[1] - a[1]),
                        a[2] + f * (b[2] - a[2]),
                    ];
                }
            }
            *values.last().expect("validated non-empty")
        }
    }
}

/// Velocity of a motion program at time `t` [m/s].
pub fn velocity(m: &Motion, t: f64) -> [f64; 3] {
    match m {
        Motion::Fixed => [0.0; 3],
        Motion::Ramp {
            velocity,
            ramp_time,
        } => {
            let s = if *ramp_time > 0.0 {
                smoothstep(t / ramp_time).0
            } else {
                1.0
            };
            velocity.map(|v| v * s)
        }
        Motion::Displacement { .. } => {
            let h = 1e-12_f64.max(t.abs() * 1e-9);
            let a = displacement(m, t - h);
            let b = displacement(m, t + h);
            [0, 1, 2].map(|k| (b[k] - a[k]) / (2.0 * h))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ramp's displacement is the integral of its velocity: compare with a fine
    /// midpoint sum (error O(h^2) ~ 1e-10 relative).
    #[test]
    fn ramp_displacement_integrates_velocity() {
        let m = Motion::Ramp {
            velocity: [0.0, 0.0, -0.2],
            ramp_time: 1e-6,
        };
        let n = 10_000;
        let t_end = 3e-6;
        let h = t_end / n as f64;
        let mut s = 0.0;
        for i in 0..n {
            s += velocity(&m, (i as f64 + 0.5) * h)[2] * h;
        }
        let d = displacement(&m, t_end)[2];
        assert!((s - d).abs() < 1e-8 * d.abs(), "{s} vs {d}");
        assert!((d - (-0.2 * (0.5e-6 + 2e-6))).abs() < 1e-15);
    }

    #[test]
    fn sphere_and_platen_gaps() {
        let p = RigidTool {
            name: "p".into(),
            geometry: ToolGeometry::Platen {
                point: [0.0, 0.0, 1.0],
                normal: [0.0, 0.0, -1.0],
            },
            motion: Motion::Fixed,
            displacement: [0.0, 0.0, -0.25],
            force: [0.0; 3],
        };
        assert_eq!(p.gap(&[5.0, 3.0, 0.5]).0, 0.25);
        let s = RigidTool {
            geometry: ToolGeometry::Sphere {
                centre: [0.0; 3],
                radius: 1.0,
            },
            displacement: [0.0; 3],
            ..p
        };
        let (g, n) = s.gap(&[0.0, 2.0, 0.0]);
        assert_eq!(g, 1.0);
        assert_eq!(n, [0.0, 1.0, 0.0]);
    }
}

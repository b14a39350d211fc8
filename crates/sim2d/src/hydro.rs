//! Hydrodynamic strips: resistive drag, lateral added mass and Lighthill's
//! reactive tail force (the model of `../shared/design/hydrodynamics.md`,
//! after Kelasidi et al. 2015/2016 and Lighthill's large-amplitude elongated
//! body theory).
//!
//! Everything here is plain `f64` 2-D vector math, independent of rapier, so
//! that it can be checked in isolation.

use crate::params::{BodyParams, HydroParams};

/// A 2-D vector (x, y).
pub type V2 = [f64; 2];

#[inline]
pub(crate) fn dot(a: V2, b: V2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

#[inline]
pub(crate) fn scale(a: V2, s: f64) -> V2 {
    [a[0] * s, a[1] * s]
}

#[inline]
pub(crate) fn add(a: V2, b: V2) -> V2 {
    [a[0] + b[0], a[1] + b[1]]
}

#[inline]
pub(crate) fn sub(a: V2, b: V2) -> V2 {
    [a[0] - b[0], a[1] - b[1]]
}

/// One strip of a body segment, in that segment's local frame (local +x is
/// the swimming direction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Strip {
    /// Local x of the strip's centre.
    pub x: f64,
    /// Strip length along the body.
    pub ds: f64,
    /// Lateral drag coefficient times depth times length, times rho/2:
    /// the lateral force is `-kn |v_n| v_n`.
    pub kn: f64,
    /// Tangential (skin friction) coefficient: force `-kt |v_t| v_t`.
    pub kt: f64,
    /// Lateral added mass of the strip, kg.
    pub added_mass: f64,
}

/// The strips of one body segment plus its special points.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SegmentStrips {
    /// The strips.
    pub strips: Vec<Strip>,
}

impl SegmentStrips {
    /// Total lateral added mass.
    pub fn added_mass(&self) -> f64 {
        self.strips.iter().map(|s| s.added_mass).sum()
    }

    /// Added mass centre (local x) and rotational inertia about it.
    pub fn added_mass_com_inertia(&self) -> (f64, f64) {
        let m = self.added_mass();
        if m <= 0.0 {
            return (0.0, 0.0);
        }
        let com = self.strips.iter().map(|s| s.added_mass * s.x).sum::<f64>() / m;
        let j = self
            .strips
            .iter()
            .map(|s| s.added_mass * ((s.x - com).powi(2) + s.ds * s.ds / 12.0))
            .sum();
        (com, j)
    }
}

fn strips_over(
    x_start: f64,
    x_end: f64,
    n: usize,
    depth: impl Fn(f64) -> f64,
    perimeter: impl Fn(f64) -> f64,
    (cn, ca): (f64, f64),
    hydro: &HydroParams,
) -> Vec<Strip> {
    let len = x_end - x_start;
    let ds = len.abs() / n as f64;
    (0..n)
        .map(|k| {
            let u = (k as f64 + 0.5) / n as f64;
            let x = x_start + u * len;
            let h = depth(u);
            Strip {
                x,
                ds,
                kn: 0.5 * hydro.rho * cn * h * ds,
                kt: 0.5 * hydro.rho * hydro.cf * perimeter(u) * ds,
                added_mass: ca * hydro.rho * std::f64::consts::PI * h * h / 4.0 * ds,
            }
        })
        .collect()
}

/// Builds the strips of the head and of links 1..3 (link 3 includes the fin).
///
/// Local frames: the head's origin is at joint 1 with the nose at
/// `+head_length`; link `i`'s origin is at its front joint and it extends to
/// `-link_lengths[i]` (link 3 further to the fin's trailing edge).
pub fn build_strips(body: &BodyParams, hydro: &HydroParams) -> [SegmentStrips; 4] {
    let n = body.strips;
    // Head: elliptic profile, full depth at joint 1, closing to 30 % at the nose.
    let hd = body.head_depth;
    let hw = body.head_width;
    let head_profile = |u: f64| (1.0 - u * u).max(0.09).sqrt();
    let head = strips_over(
        0.0,
        body.head_length,
        n,
        |u| hd * head_profile(u),
        |u| 2.0 * (hd + hw) * head_profile(u),
        (hydro.cn_body, hydro.ca_body),
        hydro,
    );
    let mut links: Vec<SegmentStrips> = Vec::with_capacity(3);
    for i in 0..3 {
        let l = body.link_lengths[i];
        let d0 = if i == 0 {
            hd.min(body.link_depths[0] * 1.1)
        } else {
            body.link_depths[i - 1]
        };
        let d1 = body.link_depths[i];
        let w = body.link_widths[i];
        let mut s = strips_over(
            0.0,
            -l,
            n,
            |u| d0 + (d1 - d0) * u,
            |u| 2.0 * (d0 + (d1 - d0) * u + w),
            (hydro.cn_body, hydro.ca_body),
            hydro,
        );
        if i == 2 {
            let (r, t) = (body.fin_span_root, body.fin_span_tip);
            s.extend(strips_over(
                -l,
                -l - body.fin_chord,
                n,
                |u| r + (t - r) * u,
                |u| 2.0 * (r + (t - r) * u),
                (hydro.cn_fin, hydro.ca_fin),
                hydro,
            ));
        }
        links.push(SegmentStrips { strips: s });
    }
    let mut it = links.into_iter();
    let l1 = it.next().unwrap_or_default();
    let l2 = it.next().unwrap_or_default();
    let l3 = it.next().unwrap_or_default();
    [SegmentStrips { strips: head }, l1, l2, l3]
}

/// Resistive force on one strip moving at `v` (world frame) with unit tangent
/// `t` and unit normal `n`: lateral quadratic drag plus skin friction.
pub fn resistive_force(s: &Strip, v: V2, t: V2, n: V2) -> V2 {
    let vt = dot(v, t);
    let vn = dot(v, n);
    add(
        scale(n, -s.kn * vn.abs() * vn),
        scale(t, -s.kt * vt.abs() * vt),
    )
}

/// Explicit part of the lateral added-mass force of a strip,
/// `-m_a d/dt(v_n n) + kappa m_a dv/dt` (the `kappa` part is carried by the
/// rigid body's folded mass), from this and the previous step's velocity.
pub fn added_mass_force(m_a: f64, kappa: f64, v: V2, n: V2, v_prev: V2, n_prev: V2, dt: f64) -> V2 {
    let q = scale(n, dot(v, n));
    let q_prev = scale(n_prev, dot(v_prev, n_prev));
    let dq = scale(sub(q, q_prev), 1.0 / dt);
    let dv = scale(sub(v, v_prev), 1.0 / dt);
    add(scale(dq, -m_a), scale(dv, kappa * m_a))
}

/// Lighthill's reactive force at the trailing edge (span `span`):
/// `F = c (1/2 m w^2 t - m w u n)`, `m = rho pi span^2 / 4`, with `u`, `w`
/// the axial and lateral velocity of the edge.
pub fn lighthill_force(rho: f64, span: f64, c: f64, v: V2, t: V2, n: V2) -> V2 {
    let m = rho * std::f64::consts::PI * span * span / 4.0;
    let u = dot(v, t);
    let w = dot(v, n);
    add(scale(t, c * 0.5 * m * w * w), scale(n, -c * m * w * u))
}

/// Form drag on the nose: `-1/2 rho C_D A |u| u t` (only the axial part).
pub fn nose_drag(rho: f64, cd: f64, area: f64, v: V2, t: V2) -> V2 {
    let u = dot(v, t);
    scale(t, -0.5 * rho * cd * area * u.abs() * u)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drag_opposes_motion_and_matches_formula() {
        let h = HydroParams::default();
        let b = BodyParams::default();
        let s = build_strips(&b, &h);
        let st = s[1].strips[0];
        let t = [1.0, 0.0];
        let n = [0.0, 1.0];
        let f = resistive_force(&st, [0.0, 0.5], t, n);
        assert!(f[1] < 0.0 && f[0].abs() < 1e-15);
        assert!((f[1] + st.kn * 0.25).abs() < 1e-12);
        // kn = 1/2 rho Cn h ds
        let d0 = b.head_depth.min(b.link_depths[0] * 1.1);
        let h0 = d0 + (b.link_depths[0] - d0) * 0.5 / b.strips as f64;
        assert!((st.kn - 0.5 * 1000.0 * h.cn_body * h0 * st.ds).abs() < 1e-9);
        let f = resistive_force(&st, [-0.3, 0.0], t, n);
        assert!(f[0] > 0.0);
    }

    #[test]
    fn lighthill_thrust_is_forward_for_either_stroke() {
        let t = [1.0, 0.0];
        let n = [0.0, 1.0];
        for w in [-0.4, 0.4] {
            let f = lighthill_force(1000.0, 0.1, 1.0, [0.3, w], t, n);
            assert!(f[0] > 0.0);
            // Lateral part opposes the lateral motion when swimming forward.
            assert!(f[1] * w < 0.0);
            let m = 1000.0 * std::f64::consts::PI * 0.01 / 4.0;
            assert!((f[0] - 0.5 * m * w * w).abs() < 1e-12);
        }
    }

    #[test]
    fn added_mass_total_matches_closed_form() {
        let h = HydroParams::default();
        let b = BodyParams::default();
        let s = build_strips(&b, &h);
        // Fin strips: linear span from root to tip, m_a = rho pi/4 * int s(x)^2 dx.
        let fin: f64 = s[3].strips[b.strips..].iter().map(|s| s.added_mass).sum();
        let (r, t, c) = (b.fin_span_root, b.fin_span_tip, b.fin_chord);
        let exact =
            h.ca_fin * 1000.0 * std::f64::consts::PI / 4.0 * c * (r * r + r * t + t * t) / 3.0;
        // Midpoint rule with 4 strips on a quadratic: error (t-r)^2 c/(12 n^2) * rho pi/4.
        let bound = h.ca_fin * 1000.0 * std::f64::consts::PI / 4.0 * (t - r).powi(2) * c
            / (12.0 * (b.strips * b.strips) as f64);
        assert!((fin - exact).abs() <= bound * 1.0001, "{fin} vs {exact}");
    }

    #[test]
    fn added_mass_explicit_part_vanishes_for_steady_translation() {
        let v = [0.3, 0.1];
        let n = [0.0, 1.0];
        let f = added_mass_force(0.2, 0.5, v, n, v, n, 1e-3);
        assert_eq!(f, [0.0, 0.0]);
        // Lateral acceleration with kappa = 1: nothing explicit remains laterally.
        let f = added_mass_force(0.2, 1.0, [0.3, 0.2], n, [0.3, 0.1], n, 1e-3);
        assert!(f[1].abs() < 1e-12);
    }
}

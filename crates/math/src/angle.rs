//! Angle wrapping with one rounding at most.

use core::f64::consts::{PI, TAU};

/// `x` wrapped into (-pi, pi]: the remainder `x mod 2 pi` is exact (IEEE
/// `fmod`), and at most one addition of 2 pi rounds. Used for heading
/// errors, joint angles and phase differences (eq. 4.8's `theta_j -
/// theta_i`). NaN and infinities give NaN.
#[inline]
pub fn wrap_pi(x: f64) -> f64 {
    let r = x % TAU;
    if r > PI {
        r - TAU
    } else if r <= -PI {
        r + TAU
    } else {
        r
    }
}

/// `x mod 2 pi` in `[0, 2 pi)` (phases on the circle, eq. 4.8). NaN and
/// infinities give NaN.
#[inline]
pub fn wrap_2pi(x: f64) -> f64 {
    let r = x - TAU * libm::floor(x / TAU);
    // r rounds up to 2 pi for tiny negative x: that is 0 on the circle.
    if r.is_nan() || (0.0..TAU).contains(&r) {
        r
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_lands_in_minus_pi_to_pi() {
        for k in -50..=50 {
            for &a in &[0.0, 0.1, -0.1, 1.0, 3.0, -3.0, PI, -PI] {
                let x = a + f64::from(k) * TAU;
                let w = wrap_pi(x);
                assert!(w > -PI && w <= PI, "{x} -> {w}");
                // Same angle: the difference is a multiple of 2 pi.
                let turns = (x - w) / TAU;
                assert!((turns - turns.round()).abs() < 1e-9, "{x} -> {w}");
            }
        }
        assert_eq!(wrap_pi(PI), PI);
        assert_eq!(wrap_pi(-PI), PI);
        assert_eq!(wrap_pi(0.25), 0.25);
        assert_eq!(wrap_pi(-0.25), -0.25);
        assert!(wrap_pi(f64::NAN).is_nan());
        assert!(wrap_pi(f64::INFINITY).is_nan());
    }

    /// Inside (-pi, pi] the wrap is the identity, bit for bit (no rounding).
    #[test]
    fn wrap_pi_is_exact_inside_its_range() {
        let mut s = 0x2545_F491_4F6C_DD1Du64;
        for _ in 0..100_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let x = ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 * PI - PI;
            if x > -PI {
                assert_eq!(wrap_pi(x).to_bits(), x.to_bits());
            }
        }
    }

    #[test]
    fn wrap_2pi_range() {
        assert!(wrap_2pi(-1e-20) < TAU);
        assert_eq!(wrap_2pi(TAU), 0.0);
        assert!((wrap_2pi(-PI) - PI).abs() < 1e-15);
        assert!(wrap_2pi(f64::NAN).is_nan());
    }
}

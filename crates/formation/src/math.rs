//! The float kernels of the formation laws: the sine/cosine and angle wrap
//! of [`shoal_math`] (shared with the CPGs, the on-board program and the
//! simulator, bit for bit), and the antiphase error of eq. 4.8.

pub use shoal_math::wrap_2pi;
pub use shoal_math::{BLOCK, FAST_LIMIT, FAST_LIMIT_F32, sincos, sincos_block, sincos_f32};

/// The antiphase error of one neighbour pair: `|(d mod 2 pi) - pi|` in
/// `[0, pi]`, zero exactly when `d = pi + 2 k pi` (eq. 4.8).
#[inline]
pub fn antiphase_error(d: f64) -> f64 {
    (wrap_2pi(d) - core::f64::consts::PI).abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn antiphase_error_values() {
        use core::f64::consts::PI;
        assert!(antiphase_error(PI) < 1e-15);
        assert!(antiphase_error(-PI) < 1e-15);
        assert!(antiphase_error(3.0 * PI) < 1e-14);
        assert!((antiphase_error(0.0) - PI).abs() < 1e-15);
        assert!((antiphase_error(PI / 2.0) - PI / 2.0).abs() < 1e-15);
        assert!(wrap_2pi(-1e-20) < core::f64::consts::TAU);
    }
}

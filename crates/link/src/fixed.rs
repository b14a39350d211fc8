//! Fixed-point units of the wire format.
//!
//! Every physical quantity travels as a little-endian integer in a documented
//! unit. Encoding rounds to the nearest step (half away from zero); a value
//! that is NaN, infinite or outside the representable range is an error, never
//! a wrap. The one exception is a phase, which lives on the circle and is
//! reduced modulo 2π before quantization (thesis eq. 3.3: phases are angles).

use crate::error::{Error, Result};

/// 2π.
pub const TAU: f64 = core::f64::consts::TAU;

/// Unit of [`Freq`]: 1 mHz.
pub const FREQ_UNIT_HZ: f64 = 1e-3;
/// Unit of [`FreqCoarse`]: 0.02 Hz (1/50 Hz).
pub const FREQ_COARSE_UNIT_HZ: f64 = 0.02;
/// Unit of [`Angle`] and [`Amplitude`]: 1e-4 rad.
pub const ANGLE_UNIT_RAD: f64 = 1e-4;
/// Unit of [`Phase16`]: 2π / 65536 rad.
pub const PHASE_UNIT_RAD: f64 = TAU / 65536.0;
/// Unit of [`Voltage`]: 50 mV.
pub const VOLTAGE_UNIT_V: f64 = 0.05;

/// Rounds `x` to the nearest integer, half away from zero, exactly for
/// |x| < 2^53 (no `std` needed).
fn round(x: f64) -> f64 {
    let t = x as i64 as f64; // truncation toward zero (saturating)
    let frac = x - t;
    if frac >= 0.5 {
        t + 1.0
    } else if frac <= -0.5 {
        t - 1.0
    } else {
        t
    }
}

/// Quantizes `value` to a multiple of `unit` in the integer range
/// `[min, max]`, or fails with a typed error naming `field`.
/// `steps` is the number of steps per SI unit (1000 for mHz), so that values
/// convert back as `raw / steps`, the correctly rounded decimal.
pub fn quantize(value: f64, steps: f64, min: i64, max: i64, field: &'static str) -> Result<i64> {
    if !value.is_finite() {
        return Err(Error::NotFinite { field });
    }
    let out = || Error::OutOfRange {
        field,
        value,
        min: min as f64 / steps,
        max: max as f64 / steps,
    };
    let x = value * steps;
    // Reject early so the cast below cannot saturate silently.
    if x > max as f64 + 1.0 || x < min as f64 - 1.0 {
        return Err(out());
    }
    let q = round(x) as i64;
    if q < min || q > max {
        return Err(out());
    }
    Ok(q)
}

macro_rules! fixed {
    ($(#[$doc:meta])* $name:ident, $int:ty, $steps:expr, $field:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub $int);

        impl $name {
            /// The size of one step, in SI units.
            pub const UNIT: f64 = 1.0 / $steps;
            /// Steps per SI unit.
            pub const STEPS: f64 = $steps;
            /// Smallest encodable value (SI units).
            pub const MIN: f64 = <$int>::MIN as f64 / $steps;
            /// Largest encodable value (SI units).
            pub const MAX: f64 = <$int>::MAX as f64 / $steps;

            /// Quantizes a value in SI units (round to nearest); NaN, infinity
            /// and values outside [`Self::MIN`], [`Self::MAX`] are errors.
            pub fn from_si(value: f64) -> Result<Self> {
                Self::from_si_named(value, $field)
            }

            /// As [`Self::from_si`], naming `field` in the error.
            pub fn from_si_named(value: f64, field: &'static str) -> Result<Self> {
                let q = quantize(value, $steps, <$int>::MIN as i64, <$int>::MAX as i64, field)?;
                Ok(Self(q as $int))
            }

            /// The value in SI units.
            pub fn si(self) -> f64 {
                self.0 as f64 / $steps
            }
        }
    };
}

fixed!(
    /// A frequency (Hz) in steps of 1 mHz, `u16`: 0 ..= 65.535 Hz (the CPG's ν,
    /// thesis eq. 3.3; the thesis uses 0.5 ..= 3 Hz).
    Freq, u16, 1000.0, "frequency"
);
fixed!(
    /// A coarse frequency (Hz) in steps of 0.02 Hz, `u8`: 0 ..= 5.10 Hz, for the
    /// low-precision phase broadcast of formation coupling (thesis ch. 4).
    FreqCoarse, u8, 50.0, "frequency"
);
fixed!(
    /// A signed angle (rad) in steps of 1e-4 rad, `i16`: ±3.2767 rad (offsets
    /// X, X_i, phase biases φ_ij, joint angles θ_i; thesis eqs. 3.2-3.4).
    Angle, i16, 10000.0, "angle"
);
fixed!(
    /// A non-negative amplitude (rad) in steps of 1e-4 rad, `u16`: 0 ..= 6.5535 rad
    /// (R_i, thesis eq. 3.1).
    Amplitude, u16, 10000.0, "amplitude"
);
fixed!(
    /// A non-negative feedback gain (rad per rad) in steps of 1e-3, `u16`:
    /// 0 ..= 65.535 (the heading hold's k, `SET_HEADING`).
    Gain, u16, 1000.0, "gain"
);
fixed!(
    /// A battery voltage (V) in steps of 50 mV, `u8`: 0 ..= 12.75 V (four Ni-MH
    /// cells, thesis §2.1).
    Voltage, u8, 20.0, "battery"
);

/// A phase on the circle in steps of 2π/65536 rad (`u16`, about 96 µrad).
///
/// Any finite phase is accepted and reduced modulo 2π (thesis eq. 3.3: φ_i is an
/// angle); NaN and infinity are errors.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Phase16(pub u16);

impl Phase16 {
    /// The size of one step (rad).
    pub const UNIT: f64 = PHASE_UNIT_RAD;

    /// Quantizes a phase (rad), reducing it modulo 2π first.
    pub fn from_si(value: f64) -> Result<Self> {
        Self::from_si_named(value, "phase")
    }

    /// As [`Self::from_si`], naming `field` in the error.
    pub fn from_si_named(value: f64, field: &'static str) -> Result<Self> {
        if !value.is_finite() {
            return Err(Error::NotFinite { field });
        }
        let mut r = value % TAU;
        if r < 0.0 {
            r += TAU;
        }
        let q = round(r / TAU * 65536.0) as i64;
        Ok(Self((q & 0xFFFF) as u16))
    }

    /// The phase in [0, 2π) rad.
    pub fn si(self) -> f64 {
        self.0 as f64 * PHASE_UNIT_RAD
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_is_half_away_from_zero() {
        assert_eq!(round(2.5), 3.0);
        assert_eq!(round(-2.5), -3.0);
        assert_eq!(round(2.4999), 2.0);
        assert_eq!(round(-0.3 / 1e-4), -3000.0);
    }

    #[test]
    fn out_of_range_is_an_error_not_a_wrap() {
        assert!(Freq::from_si(-0.001).is_err());
        assert_eq!(Freq::from_si(-0.0004).unwrap(), Freq(0));
        assert_eq!(Freq::from_si(65.535).unwrap(), Freq(65535));
        assert!(Freq::from_si(65.536).is_err());
        assert!(Angle::from_si(3.3).is_err());
        assert_eq!(Angle::from_si(-3.2768).unwrap(), Angle(i16::MIN));
        assert!(matches!(
            Amplitude::from_si(f64::NAN),
            Err(Error::NotFinite { .. })
        ));
        assert!(matches!(
            Freq::from_si(f64::INFINITY),
            Err(Error::NotFinite { .. })
        ));
        assert!(FreqCoarse::from_si(5.11).is_err());
        assert!(Voltage::from_si(1e300).is_err());
    }

    #[test]
    fn phase_wraps_modulo_two_pi() {
        assert_eq!(Phase16::from_si(0.0).unwrap(), Phase16(0));
        assert_eq!(Phase16::from_si(TAU).unwrap(), Phase16(0));
        assert_eq!(Phase16::from_si(-TAU / 4.0).unwrap(), Phase16(49152));
        assert_eq!(
            Phase16::from_si(core::f64::consts::PI).unwrap(),
            Phase16(32768)
        );
        // Just below 2π rounds up to 65536 = 0.
        assert_eq!(Phase16::from_si(TAU - 1e-9).unwrap(), Phase16(0));
        assert!(Phase16::from_si(f64::NAN).is_err());
        assert_eq!(Angle(-3000).si(), -0.3);
        assert_eq!(Freq(1500).si(), 1.5);
        assert!((Phase16(12345).si() - 12345.0 * TAU / 65536.0).abs() < 1e-15);
    }
}

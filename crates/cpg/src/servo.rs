//! Servo output: joint angles to R/C pulse widths with saturation (the
//! ATmega128's PWM outputs to the Futaba servos of section 2.1).

use crate::Real;
use crate::error::{CpgError, Result, finite, positive};

/// A linear map from joint angle (rad) to R/C pulse width (microseconds),
/// saturated to [min_us, max_us].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoMap<T> {
    /// Pulse width at theta = 0 (plus trim), us.
    pub center_us: T,
    /// Microseconds per radian (negative reverses the servo).
    pub us_per_rad: T,
    /// Smallest pulse sent, us.
    pub min_us: T,
    /// Largest pulse sent, us.
    pub max_us: T,
}

/// One servo pulse and whether it was saturated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pulse<T> {
    /// Pulse width (us), within [min_us, max_us].
    pub width_us: T,
    /// Whether the requested angle was beyond the servo's range.
    pub saturated: bool,
}

impl<T: Real> Default for ServoMap<T> {
    /// A standard analogue R/C servo (Futaba S3003 class): 1500 us centre,
    /// 600-2400 us for -pi/2..pi/2 (900 us per pi/2 = 572.96 us/rad).
    fn default() -> Self {
        Self {
            center_us: T::of(1500.0),
            us_per_rad: T::of(1800.0 / core::f64::consts::PI),
            min_us: T::of(600.0),
            max_us: T::of(2400.0),
        }
    }
}

impl<T: Real> ServoMap<T> {
    /// A validated map (finite values, `min_us < max_us`, `us_per_rad != 0`).
    pub fn new(center_us: T, us_per_rad: T, min_us: T, max_us: T) -> Result<Self> {
        finite("servo centre", center_us)?;
        finite("servo gain", us_per_rad)?;
        positive("servo minimum pulse", min_us)?;
        finite("servo maximum pulse", max_us)?;
        if max_us <= min_us {
            return Err(CpgError::OutOfRange {
                what: "servo maximum pulse",
                value: max_us.as_f64(),
                min: min_us.as_f64(),
                max: f64::INFINITY,
            });
        }
        if us_per_rad == T::zero() {
            return Err(CpgError::NotPositive {
                what: "|servo gain|",
                value: 0.0,
            });
        }
        Ok(Self {
            center_us,
            us_per_rad,
            min_us,
            max_us,
        })
    }

    /// The pulse for angle `theta` (rad), saturated; NaN/inf are errors.
    pub fn pulse(&self, theta: T) -> Result<Pulse<T>> {
        finite("joint angle", theta)?;
        let w = self.center_us + self.us_per_rad * theta;
        Ok(if w < self.min_us {
            Pulse {
                width_us: self.min_us,
                saturated: true,
            }
        } else if w > self.max_us {
            Pulse {
                width_us: self.max_us,
                saturated: true,
            }
        } else {
            Pulse {
                width_us: w,
                saturated: false,
            }
        })
    }

    /// The pulse rounded to whole microseconds (as a timer compare value).
    pub fn pulse_us(&self, theta: T) -> Result<(u16, bool)> {
        let p = self.pulse(theta)?;
        let w = p.width_us.round().max(T::zero()).min(T::of(65535.0));
        Ok((w.to_u16().unwrap_or(u16::MAX), p.saturated))
    }
}

/// Maps every joint angle through its own servo map.
pub fn pulses<T: Real, const N: usize>(
    maps: &[ServoMap<T>; N],
    theta: &[T; N],
) -> Result<[Pulse<T>; N]> {
    let mut out = [Pulse {
        width_us: T::zero(),
        saturated: false,
    }; N];
    for i in 0..N {
        out[i] = maps[i].pulse(theta[i])?;
    }
    Ok(out)
}

//! The overhead camera of section 2.2: poses (x, y, heading, speed) every
//! 40 ms with configurable noise; the only state host-side controllers see.

use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::params::{non_negative, positive};
use crate::world::World;

/// Camera settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraParams {
    /// Frame period, s (40 ms in section 2.2).
    pub period: f64,
    /// Standard deviation of the position noise, m.
    pub position_noise: f64,
    /// Standard deviation of the heading noise, rad.
    pub heading_noise: f64,
    /// Frames over which the speed is differenced.
    pub speed_window: usize,
}

impl Default for CameraParams {
    fn default() -> Self {
        Self {
            period: 0.04,
            position_noise: 0.003,
            heading_noise: 0.02,
            speed_window: 5,
        }
    }
}

impl CameraParams {
    /// Checks the values.
    pub fn validate(&self) -> Result<(), SimError> {
        positive("camera.period", self.period)?;
        non_negative("camera.position_noise", self.position_noise)?;
        non_negative("camera.heading_noise", self.heading_noise)?;
        if self.speed_window == 0 || self.speed_window > 100 {
            return Err(SimError::param("camera.speed_window", "must be in 1..=100"));
        }
        Ok(())
    }
}

/// One camera observation of one fish.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Observation {
    /// Time, s.
    pub t: f64,
    /// Fish index.
    pub fish: usize,
    /// Head position x, m.
    pub x: f64,
    /// Head position y, m.
    pub y: f64,
    /// Heading, rad.
    pub heading: f64,
    /// Speed from differenced positions, m/s.
    pub speed: f64,
}

// The random streams are shoal-control's (`shoal_control::random`), so
// that a host controller in the tank draws the same numbers as the
// simulator's seeding.
pub(crate) use shoal_control::random::{normal, splitmix64, stream};

/// The camera: keeps a short history per fish for the speed estimate.
pub struct Camera {
    params: CameraParams,
    rng: Xoshiro256PlusPlus,
    history: Vec<Vec<(f64, f64, f64)>>,
    next: f64,
}

impl Camera {
    /// A camera with its own random stream.
    pub fn new(params: CameraParams, rng: Xoshiro256PlusPlus) -> Result<Self, SimError> {
        params.validate()?;
        Ok(Self {
            params,
            rng,
            history: Vec::new(),
            next: 0.0,
        })
    }

    /// Frame period, s.
    pub fn period(&self) -> f64 {
        self.params.period
    }

    /// Whether a frame is due at the world's time (call after each step).
    pub fn due(&self, world: &World) -> bool {
        world.time() + 1e-9 >= self.next
    }

    /// Forgets the speed history (after fish were moved).
    pub fn reset_history(&mut self) {
        for h in self.history.iter_mut() {
            h.clear();
        }
    }

    /// Takes one frame of every fish.
    pub fn capture(&mut self, world: &World) -> Vec<Observation> {
        self.next += self.params.period;
        let n = world.fish().len();
        self.history.resize(n, Vec::new());
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let Some((p, _)) = world.fish_pose(i) else {
                continue;
            };
            let x = p.x + self.params.position_noise * normal(&mut self.rng);
            let y = p.y + self.params.position_noise * normal(&mut self.rng);
            let h = p.heading + self.params.heading_noise * normal(&mut self.rng);
            let t = world.time();
            let hist = &mut self.history[i];
            hist.push((t, x, y));
            if hist.len() > self.params.speed_window + 1 {
                hist.remove(0);
            }
            let speed = match (hist.first(), hist.last()) {
                (Some(a), Some(b)) if b.0 > a.0 => {
                    ((b.1 - a.1).powi(2) + (b.2 - a.2).powi(2)).sqrt() / (b.0 - a.0)
                }
                _ => 0.0,
            };
            let heading =
                (h + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            out.push(Observation {
                t,
                fish: i,
                x,
                y,
                heading,
                speed,
            });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_draws_have_unit_variance() {
        let mut r = stream(1, 2, 3);
        let n = 20000;
        let xs: Vec<f64> = (0..n).map(|_| normal(&mut r)).collect();
        let m = xs.iter().sum::<f64>() / n as f64;
        let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n as f64;
        assert!(m.abs() < 0.03 && (v - 1.0).abs() < 0.04, "{m} {v}");
    }
}

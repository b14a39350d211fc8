//! Coupling through a radio channel (section 4.3, item 7 of the design).
//!
//! In the experiment of section 4.3 the fish exchanged phases by radio,
//! and "the final value of phase differences is not exactly pi because of
//! the low-precision data format". This module simulates eq. (4.4) with
//! every fish running the on-board step ([`crate::onboard::FishPhase`])
//! on *received* neighbour phases:
//!
//! * every fish broadcasts its phase every `sample_period` seconds,
//! * quantized to `bits` bits of a turn (2 pi / 2^bits; the link's PHASE
//!   message is `bits = 16`), or exact (`bits = None`),
//! * delivered `delay` seconds later,
//! * and the receiver estimates the neighbour's current phase by holding
//!   the last value, or by dead reckoning at omega from the sample time
//!   (delay known, e.g. a timestamp) or from the arrival time.
//!
//! Before the first message arrives a fish has no neighbour information
//! and runs uncoupled.

use alloc::vec;
use alloc::vec::Vec;

use crate::dynamics::PhaseModel;
use crate::error::{FormationError, Result, finite, positive};
use crate::limits::{MAX_STEPS, check_recorded};
use crate::math::{antiphase_error, wrap_2pi};
use crate::onboard::FishPhase;

/// How a receiver turns the last message into a phase estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Receiver {
    /// Use the received value as is (zero-order hold).
    Hold,
    /// Dead reckoning: value + omega (t - t_sample); compensates the delay.
    #[default]
    FromSample,
    /// Dead reckoning from the arrival time: value + omega (t - t_arrival);
    /// the delay is not compensated.
    FromArrival,
}

/// The channel between fish.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channel {
    /// Seconds between two broadcasts (a whole number >= 1 of steps).
    pub sample_period: f64,
    /// Transport delay in seconds (a whole number >= 0 of steps).
    pub delay: f64,
    /// Quantization of the phase to `bits` bits of a turn (1..=32), or exact.
    pub bits: Option<u32>,
    /// The receiver's estimate.
    pub receiver: Receiver,
}

impl Default for Channel {
    fn default() -> Self {
        Self {
            sample_period: 0.01,
            delay: 0.0,
            bits: None,
            receiver: Receiver::FromSample,
        }
    }
}

/// Quantizes a phase to `bits` bits of a turn (round to nearest, modulo
/// 2^bits) and decodes it: the value in [0, 2 pi) a receiver sees.
pub fn quantize(theta: f64, bits: u32) -> f64 {
    let levels = libm::ldexp(1.0, bits as i32);
    let q = libm::round(wrap_2pi(theta) / core::f64::consts::TAU * levels);
    let q = if q >= levels { 0.0 } else { q };
    q * core::f64::consts::TAU / levels
}

/// Result of [`simulate_channel`].
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelRun {
    /// Times of the error samples (every broadcast).
    pub times: Vec<f64>,
    /// Max antiphase error of the true phases at those times.
    pub errors: Vec<f64>,
    /// Final true phases.
    pub final_phases: Vec<f64>,
    /// Max error over the last `steady_fraction` of the run.
    pub steady_max: f64,
    /// Mean error over the same window.
    pub steady_mean: f64,
}

fn steps_of(name: &'static str, x: f64, dt: f64, min: u64) -> Result<u64> {
    let k = libm::round(x / dt);
    if k.is_nan() || k < min as f64 || (k * dt - x).abs() > 1e-9 * dt.max(x) || k > MAX_STEPS {
        return Err(FormationError::Parameter {
            name,
            reason: "must be a whole number of integration steps (sample_period >= 1 step)",
        });
    }
    Ok(k as u64)
}

/// Simulates the formation coupled through `channel` from `theta0` for
/// `t_end` seconds with on-board RK4 steps of `dt`; the steady-state
/// window is the last `steady_fraction` (in (0, 1]) of the run.
pub fn simulate_channel(
    model: &PhaseModel,
    theta0: &[f64],
    channel: &Channel,
    t_end: f64,
    dt: f64,
    steady_fraction: f64,
) -> Result<ChannelRun> {
    model.check_phases(theta0)?;
    positive("t_end", t_end)?;
    positive("dt", dt)?;
    finite("delay", channel.delay)?;
    if !(steady_fraction > 0.0 && steady_fraction <= 1.0) {
        return Err(FormationError::Parameter {
            name: "steady_fraction",
            reason: "must be in (0, 1]",
        });
    }
    if let Some(b) = channel.bits
        && !(1..=32).contains(&b)
    {
        return Err(FormationError::Parameter {
            name: "bits",
            reason: "must be in 1..=32",
        });
    }
    let m = steps_of("sample_period", channel.sample_period, dt, 1)?;
    let d = steps_of("delay", channel.delay, dt, 0)?;
    let steps = steps_of("t_end", libm::round(t_end / dt) * dt, dt, 1)?;
    let n = model.len();
    let law = *model.law();
    let omega = law.omega();
    let graph = model.graph();
    // Ring of broadcasts still in flight or last delivered: slot k % ring.
    check_recorded(
        "broadcasts in flight (delay / sample_period x n)",
        (d / m + 2) as f64,
        n,
    )?;
    check_recorded(
        "recorded errors (t_end / sample_period)",
        (steps / m + 2) as f64,
        1,
    )?;
    let ring = (d / m + 2) as usize;
    let mut sent = vec![0.0; ring * n];
    let mut fish: Vec<FishPhase> = theta0.iter().map(|&t| FishPhase { theta: t }).collect();
    let mut est: Vec<f64> = Vec::with_capacity(8);
    let mut run = ChannelRun {
        times: Vec::new(),
        errors: Vec::new(),
        final_phases: Vec::new(),
        steady_max: 0.0,
        steady_mean: 0.0,
    };
    let max_err = |f: &[FishPhase]| {
        let mut e = 0.0f64;
        for i in 0..n {
            for j in graph.neighbours(i) {
                e = e.max(antiphase_error(f[i].theta - f[j].theta));
            }
        }
        e
    };
    let mut prev: Vec<f64> = vec![0.0; n];
    for s in 0..steps {
        if s % m == 0 {
            let slot = ((s / m) % ring as u64) as usize;
            for (i, f) in fish.iter().enumerate() {
                sent[slot * n + i] = match channel.bits {
                    Some(b) => quantize(f.theta, b),
                    None => f.theta,
                };
            }
            run.times.push(s as f64 * dt);
            run.errors.push(max_err(&fish));
        }
        // The latest broadcast delivered by step s.
        let latest = if s >= d { Some((s - d) / m * m) } else { None };
        let t = s as f64 * dt;
        for (p, f) in prev.iter_mut().zip(&fish) {
            *p = f.theta;
        }
        for i in 0..n {
            est.clear();
            let mut rate = 0.0;
            if let Some(k) = latest {
                let slot = ((k / m) % ring as u64) as usize;
                let age = match channel.receiver {
                    Receiver::Hold => 0.0,
                    Receiver::FromSample => t - k as f64 * dt,
                    Receiver::FromArrival => t - (k + d) as f64 * dt,
                };
                if channel.receiver != Receiver::Hold {
                    rate = omega;
                }
                for j in graph.neighbours(i) {
                    est.push(sent[slot * n + j] + omega * age);
                }
            }
            let mut me = FishPhase { theta: prev[i] };
            me.step(&law, dt, &est, rate)?;
            fish[i] = me;
        }
    }
    run.times.push(steps as f64 * dt);
    run.errors.push(max_err(&fish));
    let from = (1.0 - steady_fraction) * steps as f64 * dt;
    let window: Vec<f64> = run
        .times
        .iter()
        .zip(&run.errors)
        .filter(|(t, _)| **t >= from)
        .map(|(_, e)| *e)
        .collect();
    run.steady_max = window.iter().copied().fold(0.0, f64::max);
    run.steady_mean = window.iter().sum::<f64>() / window.len().max(1) as f64;
    run.final_phases = fish.iter().map(|f| f.theta).collect();
    Ok(run)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formation::Formation;

    #[test]
    fn quantizer_levels() {
        use core::f64::consts::TAU;
        assert_eq!(quantize(0.0, 16), 0.0);
        assert!((quantize(TAU - 1e-9, 16)).abs() < 1e-12);
        let lsb = TAU / 65536.0;
        for k in 0..1000 {
            let x = k as f64 * 0.0137;
            assert!(
                antiphase_error(quantize(x, 16) - x + core::f64::consts::PI) <= 0.5 * lsb + 1e-12
            );
        }
        assert!((quantize(1.0, 2) - core::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }

    #[test]
    fn ideal_channel_converges_like_the_ideal_model() {
        let g = Formation::diamond(&[2, 3]).unwrap().graph();
        let model = PhaseModel::new(g, 4.69, 1.5).unwrap();
        let th0 = [0.3, 2.0, 4.0, 1.0, 5.5];
        let ch = Channel::default();
        let r = simulate_channel(&model, &th0, &ch, 30.0, 0.01, 0.2).unwrap();
        assert!(r.steady_max < 1e-6, "{}", r.steady_max);
    }

    #[test]
    fn channel_errors() {
        let g = Formation::diamond(&[2]).unwrap().graph();
        let model = PhaseModel::new(g, 1.0, 1.0).unwrap();
        let th0 = [0.0, 1.0];
        let bad = |c: Channel| simulate_channel(&model, &th0, &c, 1.0, 0.01, 0.5).is_err();
        assert!(bad(Channel {
            sample_period: 0.015,
            ..Channel::default()
        }));
        assert!(bad(Channel {
            sample_period: 0.0,
            ..Channel::default()
        }));
        assert!(bad(Channel {
            delay: -0.01,
            ..Channel::default()
        }));
        assert!(bad(Channel {
            delay: f64::NAN,
            ..Channel::default()
        }));
        assert!(bad(Channel {
            bits: Some(0),
            ..Channel::default()
        }));
        assert!(bad(Channel {
            bits: Some(33),
            ..Channel::default()
        }));
        assert!(simulate_channel(&model, &th0, &Channel::default(), 1.0, 0.01, 0.0).is_err());
        assert!(simulate_channel(&model, &[0.0], &Channel::default(), 1.0, 0.01, 0.5).is_err());
    }
}

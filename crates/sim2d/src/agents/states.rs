//! Couzin et al. 2002's validation: the collective states as the zone of
//! orientation grows (their Fig. 2-3: swarm, torus, dynamic parallel,
//! highly parallel, by the order parameters of [`super::order`]) and the
//! hysteresis between them (Fig. 4, "collective memory": the group's state
//! depends on whether delta r_o was increased from a swarm or decreased
//! from a parallel group). Free space in 3-D (the paper's) or 2-D (the
//! tank's plane). Every run has its own random stream
//! `stream_key(seed, point, run)` and the runs are spread over rayon's
//! threads: the results do not depend on the number of threads.

use rand::RngExt;
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use rayon::prelude::*;
use serde::Serialize;

use super::couzin::{Agent, Open, Shoal, ZoneParams};
use super::order::{State, angular_momentum, polarisation};
use super::vector::{self, Vector};
use crate::error::SimError;

/// The space the agents move in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub enum Space {
    /// Free 3-D space (Couzin et al. 2002).
    #[serde(rename = "3d")]
    Three,
    /// Free 2-D space (the tank's plane, without its walls).
    #[serde(rename = "2d")]
    Two,
}

/// How the agents start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// Uniform in a ball, random headings (a swarm).
    Random,
    /// Uniform in a ball, all heading along the first axis (a parallel
    /// group).
    Aligned,
}

/// Settings of a sweep over delta r_o.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepSettings {
    /// 3-D or 2-D.
    pub space: Space,
    /// Group size N (Couzin 2002: 100), 2..=1000.
    pub n: usize,
    /// The model; its `delta_ro` is replaced by each point of `delta_ro`.
    pub params: ZoneParams,
    /// The delta r_o values, increasing.
    pub delta_ro: Vec<f64>,
    /// Radius of the ball the agents start in (units).
    pub start_radius: f64,
    /// Steps before measuring, at each point.
    pub settle_steps: u64,
    /// Steps the order parameters are averaged over, at each point.
    pub measure_steps: u64,
    /// Independent runs per point, 1..=10000.
    pub runs: u64,
    /// Master seed.
    pub seed: u64,
}

impl SweepSettings {
    /// Couzin et al. 2002's sweep (N = 100, delta r_a = 14, delta r_o =
    /// 0..=15 by 1), with `runs` runs per point.
    pub fn couzin2002(space: Space, runs: u64, seed: u64) -> Self {
        Self {
            space,
            n: 100,
            params: ZoneParams::couzin2002(0.0, 14.0),
            delta_ro: (0..=15).map(f64::from).collect(),
            start_radius: 5.0,
            settle_steps: 3000,
            measure_steps: 1000,
            runs,
            seed,
        }
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<(), SimError> {
        self.params.validate("")?;
        if !(2..=1000).contains(&self.n) {
            return Err(SimError::param(
                "n",
                format!("must be in 2..=1000, got {}", self.n),
            ));
        }
        if self.delta_ro.is_empty() || self.delta_ro.len() > 1000 {
            return Err(SimError::param("delta_ro", "needs 1..=1000 values"));
        }
        let mut last = f64::NEG_INFINITY;
        for &d in &self.delta_ro {
            if !(d.is_finite() && (0.0..=super::couzin::MAX_ZONE).contains(&d)) || d <= last {
                return Err(SimError::param(
                    "delta_ro",
                    format!("values must be finite, in [0, 1e4] and increasing, got {d}"),
                ));
            }
            last = d;
        }
        if !(self.start_radius.is_finite() && self.start_radius > 0.0 && self.start_radius <= 1e4) {
            return Err(SimError::param("start_radius", "must be in (0, 1e4]"));
        }
        if !(1..=10_000_000).contains(&self.measure_steps) || self.settle_steps > 10_000_000 {
            return Err(SimError::param(
                "steps",
                "settle steps must be at most 1e7 and measure steps in 1..=1e7",
            ));
        }
        if !(1..=10_000).contains(&self.runs) {
            return Err(SimError::param("runs", "must be in 1..=10000"));
        }
        Ok(())
    }
}

/// The order parameters at one delta r_o, averaged over the runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StatePoint {
    /// delta r_o.
    pub delta_ro: f64,
    /// Mean polarisation p_group.
    pub p: f64,
    /// Mean angular momentum m_group.
    pub m: f64,
    /// Standard deviation of the runs' p.
    pub p_sd: f64,
    /// Standard deviation of the runs' m.
    pub m_sd: f64,
    /// The state of (p, m) ([`State::classify`]).
    pub state: State,
}

/// What a hysteresis sweep gives: the increasing branch (from a swarm at
/// the smallest delta r_o), the decreasing one (from a parallel group at
/// the largest), and their difference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Hysteresis {
    /// delta r_o increased step by step, the state carried over.
    pub increasing: Vec<StatePoint>,
    /// delta r_o decreased step by step, the state carried over (in
    /// increasing order of delta r_o, like `increasing`).
    pub decreasing: Vec<StatePoint>,
    /// Area between the branches' m curves, sum |m_inc - m_dec| times the
    /// spacing (trapezoid over the delta r_o grid).
    pub m_area: f64,
    /// Same for p.
    pub p_area: f64,
}

/// One run's agents: a uniform ball of `radius`, headings random or along
/// the first axis.
pub fn start<const D: usize>(
    n: usize,
    radius: f64,
    how: Start,
    rng: &mut Xoshiro256PlusPlus,
) -> Vec<Agent<D>> {
    (0..n)
        .map(|_| {
            let dir: Vector<D> = vector::random_unit(rng);
            let r = radius * rng.random::<f64>().powf(1.0 / D as f64);
            let v = match how {
                Start::Random => vector::random_unit(rng),
                Start::Aligned => std::array::from_fn(|k| if k == 0 { 1.0 } else { 0.0 }),
            };
            Agent {
                c: vector::scale(&dir, r),
                v,
                goal: None,
            }
        })
        .collect()
}

/// Runs `shoal` `steps` steps and returns its mean (p, m) over the last
/// `measure` of them.
fn measure<const D: usize>(shoal: &mut Shoal<D>, settle: u64, measure: u64) -> (f64, f64) {
    for _ in 0..settle {
        shoal.step(&[], &Open);
    }
    let (mut p, mut m) = (0.0, 0.0);
    for _ in 0..measure {
        shoal.step(&[], &Open);
        p += polarisation(&shoal.agents);
        m += angular_momentum(&shoal.agents);
    }
    (p / measure as f64, m / measure as f64)
}

fn point(delta_ro: f64, runs: &[(f64, f64)]) -> StatePoint {
    let k = runs.len().max(1) as f64;
    let p = runs.iter().map(|r| r.0).sum::<f64>() / k;
    let m = runs.iter().map(|r| r.1).sum::<f64>() / k;
    let p_sd = (runs.iter().map(|r| (r.0 - p).powi(2)).sum::<f64>() / k).sqrt();
    let m_sd = (runs.iter().map(|r| (r.1 - m).powi(2)).sum::<f64>() / k).sqrt();
    StatePoint {
        delta_ro,
        p,
        m,
        p_sd,
        m_sd,
        state: State::classify(p, m),
    }
}

fn rng(seed: u64, point: u64, run: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(shoal_seed::stream_key(seed, point, run))
}

fn fresh_run<const D: usize>(
    s: &SweepSettings,
    k: usize,
    run: u64,
) -> Result<(f64, f64), SimError> {
    let mut r = rng(s.seed, k as u64, run);
    let agents = start::<D>(s.n, s.start_radius, Start::Random, &mut r);
    let mut p = s.params.clone();
    p.delta_ro = s.delta_ro[k];
    let mut shoal = Shoal::new(p, 0.0, agents, r)?;
    Ok(measure(&mut shoal, s.settle_steps, s.measure_steps))
}

/// The states as delta r_o grows, every run from a fresh random start
/// (Couzin 2002, Fig. 2-3). `progress` is called with 1 after each run.
pub fn sweep(
    s: &SweepSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<StatePoint>, SimError> {
    sweep_until(s, progress, &|| false)
}

/// The error of a sweep whose `stop` returned true (the caller asked it to
/// end, e.g. Ctrl-C in the Python bindings).
pub(crate) fn stopped() -> SimError {
    SimError::param("sweep", "stopped before its end")
}

/// [`sweep`], ending early with an error once `stop` returns true (checked
/// before every run; a run started finishes). Without a stop the result
/// is [`sweep`]'s, bit for bit.
pub fn sweep_until(
    s: &SweepSettings,
    progress: &(dyn Fn(u64) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<StatePoint>, SimError> {
    s.validate()?;
    let units: Vec<(usize, u64)> = (0..s.delta_ro.len())
        .flat_map(|k| (0..s.runs).map(move |r| (k, r)))
        .collect();
    let results: Vec<(f64, f64)> = units
        .par_iter()
        .map(|&(k, run)| {
            if stop() {
                return Err(stopped());
            }
            let r = match s.space {
                Space::Three => fresh_run::<3>(s, k, run),
                Space::Two => fresh_run::<2>(s, k, run),
            };
            progress(1);
            r
        })
        .collect::<Result<_, _>>()?;
    Ok(results
        .chunks(s.runs as usize)
        .zip(&s.delta_ro)
        .map(|(c, &d)| point(d, c))
        .collect())
}

/// The points of `branch` for one run: delta r_o walked in `order`, the
/// state carried from point to point.
fn branch_run<const D: usize>(
    s: &SweepSettings,
    increasing: bool,
    run: u64,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<(f64, f64)>, SimError> {
    // Points 1_000_000 + 0/1 keep these streams apart from `sweep`'s.
    let mut r = rng(s.seed, 1_000_000 + u64::from(!increasing), run);
    let how = if increasing {
        Start::Random
    } else {
        Start::Aligned
    };
    let agents = start::<D>(s.n, s.start_radius, how, &mut r);
    let order: Vec<usize> = if increasing {
        (0..s.delta_ro.len()).collect()
    } else {
        (0..s.delta_ro.len()).rev().collect()
    };
    let mut p = s.params.clone();
    p.delta_ro = s.delta_ro[order[0]];
    let mut shoal = Shoal::new(p, 0.0, agents, r)?;
    let mut out = vec![(0.0, 0.0); s.delta_ro.len()];
    for k in order {
        if stop() {
            return Err(stopped());
        }
        shoal.set_delta_ro(s.delta_ro[k])?;
        out[k] = measure(&mut shoal, s.settle_steps, s.measure_steps);
    }
    Ok(out)
}

/// Couzin 2002's hysteresis (Fig. 4): delta r_o increased from a swarm and
/// decreased from a parallel group, the state carried over between
/// points. `progress` is called with the number of points after each run
/// of a branch.
pub fn hysteresis(
    s: &SweepSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Hysteresis, SimError> {
    hysteresis_until(s, progress, &|| false)
}

/// [`hysteresis`], ending early with an error once `stop` returns true
/// (checked before every point of a branch). Without a stop the result is
/// [`hysteresis`]'s, bit for bit.
pub fn hysteresis_until(
    s: &SweepSettings,
    progress: &(dyn Fn(u64) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Hysteresis, SimError> {
    s.validate()?;
    let units: Vec<(bool, u64)> = [true, false]
        .into_iter()
        .flat_map(|inc| (0..s.runs).map(move |r| (inc, r)))
        .collect();
    let results: Vec<Vec<(f64, f64)>> = units
        .par_iter()
        .map(|&(inc, run)| {
            let r = match s.space {
                Space::Three => branch_run::<3>(s, inc, run, stop),
                Space::Two => branch_run::<2>(s, inc, run, stop),
            };
            progress(s.delta_ro.len() as u64);
            r
        })
        .collect::<Result<_, _>>()?;
    let (inc, dec) = results.split_at(s.runs as usize);
    let collect = |runs: &[Vec<(f64, f64)>]| -> Vec<StatePoint> {
        s.delta_ro
            .iter()
            .enumerate()
            .map(|(k, &d)| {
                let at: Vec<(f64, f64)> = runs.iter().map(|r| r[k]).collect();
                point(d, &at)
            })
            .collect()
    };
    let increasing = collect(inc);
    let decreasing = collect(dec);
    let area = |f: &dyn Fn(&StatePoint) -> f64| -> f64 {
        let diff: Vec<f64> = increasing
            .iter()
            .zip(&decreasing)
            .map(|(a, b)| (f(a) - f(b)).abs())
            .collect();
        s.delta_ro
            .windows(2)
            .zip(diff.windows(2))
            .map(|(x, y)| (x[1] - x[0]) * (y[0] + y[1]) / 2.0)
            .sum()
    };
    let m_area = area(&|p| p.m);
    let p_area = area(&|p| p.p);
    Ok(Hysteresis {
        increasing,
        decreasing,
        m_area,
        p_area,
    })
}

/// The sweep's settings for the given number of units of work (runs of
/// [`sweep`] or branch runs of [`hysteresis`]), for progress bars.
pub fn units(s: &SweepSettings, hysteresis: bool) -> u64 {
    if hysteresis {
        2 * s.runs * s.delta_ro.len() as u64
    } else {
        s.runs * s.delta_ro.len() as u64
    }
}

//! Vortex phase matching (issue 18; Li, Nagy, Graving, Bak-Coleman, Xie &
//! Couzin, "Vortex phase matching as a strategy for schooling in robots and
//! in fish", Nat. Commun. 11, 5408, 2020): a leader and a follower in line,
//! the follower `d` behind, both beating their tails at the same frequency
//! `f`, the follower's phase lagging by `phi`. For each `d` the sweep finds
//! the lag `phi*(d)` that minimises the follower's servo power, then fits
//! `phi* = a + b d`: the paper's Eq. (2) predicts `b = 2 pi f / U_wake`, the
//! wake's wavenumber, `U_wake` the speed at which the leader's vortices
//! travel relative to the follower (docs/wake.md).
//!
//! Both fish are held on their line in a flume whose water flows at the
//! speed `U` (the fish's free-swimming speed at `f`, measured first, or
//! given; [`World::set_current`]): their heads are clamped
//! ([`World::hold_fish`]), so `d` and `phi` stay exactly what the grid says
//! and the follower's power is measured at a fixed position. By Galilean
//! invariance this is the pair towed at `U` through still water. Every fish runs shoal-fish's controller through its
//! pilot API ([`Pilot`]); the follower's controller starts `phi / (2 pi f)`
//! later (a whole number of steps), which makes its trajectory the leader's
//! delayed by exactly that lag. Every grid point is an independent,
//! deterministic simulation: the result is the same for any number of
//! threads (rayon).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::board::{Pilot, SimTable};
use crate::error::SimError;
use crate::measure::measure;
use crate::output::{Flow, Monitor, RunOutput, Summary};
use crate::params::{FishParams, WakeParams};
use crate::scenario::Scenario;
use crate::world::{Pose2, World};

/// Which power the sweep minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PowerMeasure {
    /// Mean net mechanical power of the follower's three servos (the work
    /// done on the water per unit time).
    #[default]
    Net,
    /// Mean positive mechanical power (what the servos cannot recover).
    Positive,
}

/// `[phase_matching]`: the sweep's grid and measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhaseMatchingScenario {
    /// Tail-beat (CPG) frequency of both fish, Hz, in [0.5, 3].
    pub freq: f64,
    /// Front-back distances, head to head, in body lengths (increasing,
    /// each in (1, 10]; 2 to 64 of them).
    pub distances: Vec<f64>,
    /// Phase lags per distance, evenly spaced over [0, 2 pi) (4 to 360).
    pub phases: usize,
    /// Whole tail-beat periods at the end of each run over which the power
    /// is averaged (1 to 1000); the run's length is the scenario's
    /// `duration`.
    pub periods: usize,
    /// Tow speed, m/s, in (0, 2]; absent: the fish's free-swimming speed at
    /// `freq`, measured first (12 s in open water, the last 6 s).
    pub speed: Option<f64>,
    /// The power minimised.
    pub power: PowerMeasure,
    /// Left-right offset G of the follower's line from the leader's, in
    /// body lengths, in [0, 2] (0: in line; the paper's map is at
    /// G = 0.31 BL). The follower swims `lateral` body lengths to the
    /// leader's left (+y), parallel to it.
    pub lateral: f64,
}

impl Default for PhaseMatchingScenario {
    fn default() -> Self {
        Self {
            freq: 2.5,
            distances: (0..9).map(|k| 1.2 + 0.1 * k as f64).collect(),
            phases: 16,
            periods: 10,
            speed: None,
            power: PowerMeasure::Net,
            lateral: 0.0,
        }
    }
}

/// Length of the free-swimming run that measures the tow speed, s.
pub const FREE_SWIM_DURATION: f64 = 12.0;
/// Its settling time, s.
pub const FREE_SWIM_SETTLE: f64 = 6.0;
/// Most distances of a sweep.
pub const MAX_DISTANCES: usize = 64;
/// Most phase lags per distance.
pub const MAX_PHASES: usize = 360;
/// Most averaged periods.
pub const MAX_PERIODS: usize = 1000;
/// Longest head-to-head distance, body lengths.
pub const MAX_DISTANCE_BL: f64 = 10.0;
/// Largest left-right offset of the follower, body lengths.
pub const MAX_LATERAL_BL: f64 = 2.0;

impl PhaseMatchingScenario {
    /// Checks the values against the run's `duration` (s).
    pub fn validate(&self, duration: f64) -> Result<(), SimError> {
        if !(self.freq.is_finite() && (0.5..=3.0).contains(&self.freq)) {
            return Err(SimError::param(
                "phase_matching.freq",
                format!("must be in [0.5, 3.0] Hz, got {}", self.freq),
            ));
        }
        let n = self.distances.len();
        if !(2..=MAX_DISTANCES).contains(&n) {
            return Err(SimError::param(
                "phase_matching.distances",
                format!("needs 2 to {MAX_DISTANCES} distances, got {n}"),
            ));
        }
        for (k, &d) in self.distances.iter().enumerate() {
            if !(d.is_finite() && d > 1.0 && d <= MAX_DISTANCE_BL) {
                return Err(SimError::param(
                    "phase_matching.distances",
                    format!(
                        "each must be in (1, {MAX_DISTANCE_BL}] body lengths (head to head: the fish must not overlap), got {d}"
                    ),
                ));
            }
            if k > 0 && d <= self.distances[k - 1] {
                return Err(SimError::param("phase_matching.distances", "must increase"));
            }
        }
        if !(4..=MAX_PHASES).contains(&self.phases) {
            return Err(SimError::param(
                "phase_matching.phases",
                format!("must be in 4..={MAX_PHASES}, got {}", self.phases),
            ));
        }
        if !(1..=MAX_PERIODS).contains(&self.periods) {
            return Err(SimError::param(
                "phase_matching.periods",
                format!("must be in 1..={MAX_PERIODS}, got {}", self.periods),
            ));
        }
        if !(self.lateral.is_finite() && (0.0..=MAX_LATERAL_BL).contains(&self.lateral)) {
            return Err(SimError::param(
                "phase_matching.lateral",
                format!(
                    "must be in [0, {MAX_LATERAL_BL}] body lengths, got {}",
                    self.lateral
                ),
            ));
        }
        if let Some(u) = self.speed
            && !(u.is_finite() && u > 0.0 && u <= 2.0)
        {
            return Err(SimError::param(
                "phase_matching.speed",
                format!("must be in (0, 2] m/s, got {u}"),
            ));
        }
        let measured = self.periods as f64 / self.freq;
        if duration < measured + 1.0 {
            return Err(SimError::param(
                "duration",
                format!(
                    "kind = \"phase_matching\" needs a duration of at least the {} measured periods plus 1 s ({:.3} s), got {duration}",
                    self.periods,
                    measured + 1.0
                ),
            ));
        }
        Ok(())
    }
}

/// The follower's power at one distance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DistanceRow {
    /// Head-to-head distance, body lengths.
    pub distance_bl: f64,
    /// Head-to-head distance, m.
    pub distance_m: f64,
    /// The minimised power at each phase lag of `phases_rad`, W.
    pub power_w: Vec<f64>,
    /// Mean net power at each lag, W.
    pub net_power_w: Vec<f64>,
    /// Mean positive power at each lag, W.
    pub positive_power_w: Vec<f64>,
    /// The lag minimising the power's first harmonic in the lag, rad in
    /// [0, 2 pi) (the fit `P = c0 + c1 cos phi + s1 sin phi`).
    pub optimal_phase_rad: f64,
    /// The same, unwrapped along the distances (the fitted values).
    pub optimal_phase_unwrapped_rad: f64,
    /// The grid lag of the smallest power, rad.
    pub grid_optimal_phase_rad: f64,
    /// Smallest power on the grid, W.
    pub min_power_w: f64,
    /// `min_power_w` over the solo fish's power.
    pub relative_min_power: f64,
    /// Amplitude of the first harmonic over the mean power.
    pub modulation: f64,
}

/// The sweep's result (the summary's `phase_matching`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhaseMatchingSummary {
    /// Tail-beat frequency f, Hz.
    pub freq_hz: f64,
    /// Tow speed U, m/s.
    pub tow_speed_m_s: f64,
    /// Whether U was measured (free swimming) or given.
    pub tow_speed_measured: bool,
    /// The follower's left-right offset G, body lengths.
    pub lateral_bl: f64,
    /// Body length L, m.
    pub body_length_m: f64,
    /// Mean velocity of the leader's vortices along the swimming direction
    /// in the tank (negative: backwards), m/s, from a leader alone.
    pub wake_drift_m_s: f64,
    /// U_wake = U - drift: the speed of the wake relative to the follower, m/s.
    pub wake_speed_m_s: f64,
    /// The minimised power of a fish alone (the leader without follower), W.
    pub solo_power_w: f64,
    /// Which power was minimised.
    pub power: PowerMeasure,
    /// The phase lags, rad (whole steps of the physics).
    pub phases_rad: Vec<f64>,
    /// One row per distance.
    pub rows: Vec<DistanceRow>,
    /// Fitted slope b of phi* = a + b d, rad/m.
    pub slope_rad_per_m: f64,
    /// The same per body length, rad/BL.
    pub slope_rad_per_bl: f64,
    /// Fitted intercept a, rad.
    pub intercept_rad: f64,
    /// Coefficient of determination of the fit.
    pub r_squared: f64,
    /// 2 pi f / U_wake, rad/m (the paper's Eq. 2 with this model's wake).
    pub predicted_slope_rad_per_m: f64,
    /// 2 pi f / U (a wake frozen in the tank), rad/m.
    pub tow_slope_rad_per_m: f64,
    /// slope / predicted slope.
    pub slope_ratio: f64,
}

/// One simulated run of the sweep: what the follower (and leader) did.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Point {
    net: f64,
    positive: f64,
    drift: f64,
}

/// Everything a run needs.
struct Setup<'a> {
    fish: &'a FishParams,
    wake: &'a WakeParams,
    table: &'a SimTable,
    dt: f64,
    freq: f64,
    speed: f64,
    total: u64,
    measured: u64,
    /// The follower's left-right offset, m.
    lateral: f64,
}

impl Setup<'_> {
    /// A run with the leader `distance` m ahead of the follower (None: the
    /// leader alone) and the follower `lateral` m to its left, the follower's
    /// controller starting `lag` steps late.
    fn run(&self, distance: Option<f64>, lag: u64) -> Result<Point, SimError> {
        let mut w = World::new(self.dt)?;
        w.set_wake(self.wake.clone())?;
        w.set_current([-self.speed, 0.0])?;
        let x_leader = distance.unwrap_or(0.0);
        let leader = w.add_fish(
            self.fish.clone(),
            Pose2 {
                x: x_leader,
                y: 0.0,
                heading: 0.0,
            },
        )?;
        w.hold_fish(leader)?;
        let follower = match distance {
            Some(_) => {
                let i = w.add_fish(
                    self.fish.clone(),
                    Pose2 {
                        x: 0.0,
                        y: self.lateral,
                        heading: 0.0,
                    },
                )?;
                w.hold_fish(i)?;
                Some(i)
            }
            None => None,
        };
        let mut lp = Pilot::new(self.table.clone(), self.dt)?;
        lp.command(self.freq, 0.0)?;
        let mut fp = Pilot::new(self.table.clone(), self.dt)?;
        fp.command(self.freq, 0.0)?;
        let start = self.total - self.measured;
        let mut w0 = (0.0, 0.0);
        let fish = follower.unwrap_or(leader);
        for k in 0..self.total {
            if k == start {
                let f = &w.fish()[fish];
                w0 = (sum(f.work()), sum(f.positive_work()));
            }
            w.set_targets(leader, lp.tick())?;
            if let Some(i) = follower {
                let t = if k >= lag { fp.tick() } else { [0.0; 3] };
                w.set_targets(i, t)?;
            }
            w.step()?;
        }
        let f = &w.fish()[fish];
        let span = self.measured as f64 * self.dt;
        // The leader's vortices older than a period: their mean drift.
        let (mut sum_u, mut n) = (0.0, 0usize);
        if let Some(wake) = w.wake() {
            for v in wake.vortices() {
                if v.owner == leader && v.age > 1.0 / self.freq {
                    sum_u += v.velocity[0] + self.speed;
                    n += 1;
                }
            }
        }
        Ok(Point {
            net: (sum(f.work()) - w0.0) / span,
            positive: (sum(f.positive_work()) - w0.1) / span,
            drift: if n > 0 { sum_u / n as f64 } else { 0.0 },
        })
    }
}

fn sum(w: [f64; 3]) -> f64 {
    w[0] + w[1] + w[2]
}

/// Least-squares fit of `y = c0 + c1 cos x + s1 sin x`; returns (c0, c1, s1).
pub fn fit_first_harmonic(x: &[f64], y: &[f64]) -> Option<(f64, f64, f64)> {
    // Normal equations A^T A p = A^T y, 3 x 3, by Cramer's rule.
    let mut m = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for (&xi, &yi) in x.iter().zip(y) {
        let a = [1.0, xi.cos(), xi.sin()];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += a[i] * a[j];
            }
            r[i] += a[i] * yi;
        }
    }
    let det3 = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det3(&m);
    if d.is_nan() || d.abs() <= 1e-12 {
        return None;
    }
    let mut p = [0.0; 3];
    for (k, pk) in p.iter_mut().enumerate() {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = r[i];
        }
        *pk = det3(&mk) / d;
    }
    Some((p[0], p[1], p[2]))
}

/// Least-squares line `y = a + b x`; returns (a, b, R^2).
pub fn fit_line(x: &[f64], y: &[f64]) -> Option<(f64, f64, f64)> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let syy: f64 = y.iter().map(|v| (v - my).powi(2)).sum();
    if sxx.is_nan() || sxx <= 0.0 {
        return None;
    }
    let b = sxy / sxx;
    let a = my - b * mx;
    let r2 = if syy > 0.0 {
        (sxy * sxy) / (sxx * syy)
    } else {
        1.0
    };
    Some((a, b, r2))
}

/// Unwraps angles along a sequence (successive jumps within (-pi, pi]).
pub fn unwrap(phases: &[f64]) -> Vec<f64> {
    let tau = std::f64::consts::TAU;
    let mut out: Vec<f64> = Vec::with_capacity(phases.len());
    for &p in phases {
        let q = match out.last() {
            Some(&prev) => p + tau * ((prev - p) / tau).round(),
            None => p,
        };
        out.push(q);
    }
    out
}

/// The flume's speed U of a held-fish experiment: `given`, or else the
/// free-swimming speed of `s`'s fish at `freq` measured in open water
/// ([`FREE_SWIM_DURATION`] s, the last [`FREE_SWIM_SETTLE`] s averaged),
/// with whether it was measured. Errors: the measurement's, or a speed
/// that is not positive (named `what`).
pub(crate) fn flume_speed(
    s: &Scenario,
    table: &SimTable,
    given: Option<f64>,
    freq: f64,
    what: &'static str,
) -> Result<(f64, bool), SimError> {
    let (speed, measured) = match given {
        Some(u) => (u, false),
        None => {
            let m = measure(
                &s.fish,
                table,
                freq,
                0.0,
                FREE_SWIM_DURATION,
                FREE_SWIM_SETTLE,
                s.dt,
            )?;
            (m.speed, true)
        }
    };
    if speed.is_nan() || speed <= 0.0 {
        return Err(SimError::param(
            what,
            format!("the free-swimming speed at {freq} Hz is not positive"),
        ));
    }
    Ok((speed, measured))
}

/// Runs the sweep of scenario `s` (`kind = "phase_matching"`), reporting
/// its progress to `monitor` after every batch of grid points (a stopped
/// monitor ends it early: the summary then covers nothing, and is marked
/// interrupted).
pub fn run_phase_matching(
    s: &Scenario,
    pm: &PhaseMatchingScenario,
    monitor: &mut dyn Monitor,
) -> Result<RunOutput, SimError> {
    pm.validate(s.duration)?;
    let wake = s
        .wake
        .clone()
        .ok_or_else(|| SimError::param("wake", "kind = \"phase_matching\" needs a [wake] table"))?;
    let table = s.load_speed_table()?;
    let (speed, measured_speed) =
        flume_speed(s, &table, pm.speed, pm.freq, "phase_matching.speed")?;
    let total = (s.duration / s.dt).round() as u64;
    let period_steps = 1.0 / (pm.freq * s.dt);
    let measured = ((pm.periods as f64 * period_steps).round() as u64).min(total);
    let body = s.fish.body.total_length();
    let setup = Setup {
        fish: &s.fish,
        wake: &wake,
        table: &table,
        dt: s.dt,
        freq: pm.freq,
        speed,
        total,
        measured,
        lateral: pm.lateral * body,
    };
    let lags: Vec<u64> = (0..pm.phases)
        .map(|k| (k as f64 * period_steps / pm.phases as f64).round() as u64)
        .collect();
    let phases_rad: Vec<f64> = lags
        .iter()
        .map(|&n| std::f64::consts::TAU * pm.freq * n as f64 * s.dt)
        .collect();
    let solo = setup.run(None, 0)?;
    let grid: Vec<(usize, usize)> = (0..pm.distances.len())
        .flat_map(|i| (0..pm.phases).map(move |k| (i, k)))
        .collect();
    let mut points: Vec<Point> = Vec::with_capacity(grid.len());
    let batch = (2 * rayon::current_num_threads()).max(1);
    let mut out = RunOutput::empty(None);
    let mut interrupted = false;
    for chunk in grid.chunks(batch) {
        let res: Result<Vec<Point>, SimError> = chunk
            .par_iter()
            .map(|&(i, k)| setup.run(Some(pm.distances[i] * body), lags[k]))
            .collect();
        points.extend(res?);
        if monitor.tick(&out, points.len() as f64 / grid.len() as f64) == Flow::Stop {
            interrupted = true;
            break;
        }
    }
    let pick = |p: &Point| match pm.power {
        PowerMeasure::Net => p.net,
        PowerMeasure::Positive => p.positive,
    };
    let solo_power = pick(&solo);
    let mut rows = Vec::new();
    for (i, &d) in pm.distances.iter().enumerate() {
        let Some(pts) = points.get(i * pm.phases..(i + 1) * pm.phases) else {
            break;
        };
        let power: Vec<f64> = pts.iter().map(pick).collect();
        let (c0, c1, s1) = fit_first_harmonic(&phases_rad, &power).ok_or_else(|| {
            SimError::param("phase_matching.phases", "cannot fit the power's harmonic")
        })?;
        let opt = (-s1).atan2(-c1).rem_euclid(std::f64::consts::TAU);
        let (kmin, pmin) =
            power
                .iter()
                .copied()
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |a, (k, p)| if p < a.1 { (k, p) } else { a },
                );
        rows.push(DistanceRow {
            distance_bl: d,
            distance_m: d * body,
            net_power_w: pts.iter().map(|p| p.net).collect(),
            positive_power_w: pts.iter().map(|p| p.positive).collect(),
            power_w: power,
            optimal_phase_rad: opt,
            optimal_phase_unwrapped_rad: opt,
            grid_optimal_phase_rad: phases_rad[kmin],
            min_power_w: pmin,
            relative_min_power: pmin / solo_power,
            modulation: c1.hypot(s1) / c0,
        });
    }
    let unwrapped = unwrap(&rows.iter().map(|r| r.optimal_phase_rad).collect::<Vec<_>>());
    for (r, u) in rows.iter_mut().zip(&unwrapped) {
        r.optimal_phase_unwrapped_rad = *u;
    }
    let xs: Vec<f64> = rows.iter().map(|r| r.distance_m).collect();
    let (a, b, r2) = fit_line(&xs, &unwrapped).unwrap_or((f64::NAN, f64::NAN, f64::NAN));
    let drift = solo.drift;
    let u_wake = speed - drift;
    let predicted = std::f64::consts::TAU * pm.freq / u_wake;
    out.summary = Summary {
        kind: "phase_matching".into(),
        seed: s.seed,
        sim_time_s: (points.len() + 1) as f64 * s.duration
            + if measured_speed {
                FREE_SWIM_DURATION
            } else {
                0.0
            },
        steps: (points.len() as u64 + 1) * total
            + if measured_speed {
                (FREE_SWIM_DURATION / s.dt).round() as u64
            } else {
                0
            },
        interrupted,
        phase_matching: Some(PhaseMatchingSummary {
            freq_hz: pm.freq,
            tow_speed_m_s: speed,
            tow_speed_measured: measured_speed,
            lateral_bl: pm.lateral,
            body_length_m: body,
            wake_drift_m_s: drift,
            wake_speed_m_s: u_wake,
            solo_power_w: solo_power,
            power: pm.power,
            phases_rad,
            rows,
            slope_rad_per_m: b,
            slope_rad_per_bl: b * body,
            intercept_rad: a,
            r_squared: r2,
            predicted_slope_rad_per_m: predicted,
            tow_slope_rad_per_m: std::f64::consts::TAU * pm.freq / speed,
            slope_ratio: b / predicted,
        }),
        ..Summary::default()
    };
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_fit_finds_the_minimum() {
        let x: Vec<f64> = (0..12)
            .map(|k| k as f64 * std::f64::consts::TAU / 12.0)
            .collect();
        let y: Vec<f64> = x.iter().map(|&p| 2.0 - 0.3 * (p - 1.1).cos()).collect();
        let (c0, c1, s1) = fit_first_harmonic(&x, &y).unwrap();
        assert!((c0 - 2.0).abs() < 1e-12);
        let opt = (-s1).atan2(-c1).rem_euclid(std::f64::consts::TAU);
        assert!((opt - 1.1).abs() < 1e-12, "{opt}");
    }

    #[test]
    fn line_fit_and_unwrap() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let (a, b, r2) = fit_line(&x, &[1.0, 3.0, 5.0, 7.0]).unwrap();
        assert!((a - 1.0).abs() < 1e-12 && (b - 2.0).abs() < 1e-12 && (r2 - 1.0).abs() < 1e-12);
        let tau = std::f64::consts::TAU;
        let u = unwrap(&[6.0, 0.5 + 0.0 * tau, 1.8, 3.5]);
        assert!((u[1] - (0.5 + tau)).abs() < 1e-12, "{u:?}");
        assert!(
            u.windows(2)
                .all(|w| (w[1] - w[0]).abs() <= std::f64::consts::PI)
        );
    }

    #[test]
    fn bad_grids_are_errors() {
        let ok = PhaseMatchingScenario::default();
        ok.validate(8.0).unwrap();
        for p in [
            PhaseMatchingScenario {
                freq: f64::NAN,
                ..ok.clone()
            },
            PhaseMatchingScenario {
                distances: vec![1.5, 1.2],
                ..ok.clone()
            },
            PhaseMatchingScenario {
                distances: vec![0.5, 1.2],
                ..ok.clone()
            },
            PhaseMatchingScenario {
                phases: 2,
                ..ok.clone()
            },
            PhaseMatchingScenario {
                speed: Some(-0.1),
                ..ok.clone()
            },
            PhaseMatchingScenario {
                lateral: -0.1,
                ..ok.clone()
            },
            PhaseMatchingScenario {
                lateral: f64::INFINITY,
                ..ok.clone()
            },
            PhaseMatchingScenario {
                lateral: 2.5,
                ..ok.clone()
            },
        ] {
            assert!(matches!(p.validate(8.0), Err(SimError::Parameter { .. })));
        }
        assert!(ok.validate(2.0).is_err());
    }
}

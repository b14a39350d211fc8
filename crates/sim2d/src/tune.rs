//! Gait tuning on the simulator (section 3.2): APSO from `shoal-cpg` over
//! (R_1, R_2, R_3, varphi_12, varphi_13) at each frequency, maximizing the
//! simulated forward speed, as the thesis did on its pool; the result is a
//! speed table the transition layer loads.

use rayon::prelude::*;
use shoal_cpg::apso::{Apso, ApsoError, ApsoResult, ApsoSearch, MAX_ITERATIONS, MAX_PARTICLES};
use shoal_cpg::{Provenance, SpeedRow, SpeedTable};

use crate::board::SimTable;
use crate::error::SimError;
use crate::measure::measure;
use crate::params::FishParams;

/// Settings of a tuning run.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneSettings {
    /// Frequencies to tune, Hz (thesis: 0.5 to 3.0 in 0.25 steps).
    pub freqs: Vec<f64>,
    /// Swarm size (thesis: 10).
    pub particles: usize,
    /// APSO iterations M (thesis: 12).
    pub iterations: usize,
    /// Simulated seconds per fitness evaluation.
    pub duration: f64,
    /// Seconds discarded before measuring.
    pub settle: f64,
    /// Physics step, s.
    pub dt: f64,
    /// Master seed (each frequency's APSO gets its own stream).
    pub seed: u64,
    /// Outer bounds of the amplitudes R_i, rad. The upper bound actually
    /// searched is the smaller of this and the servo limit
    /// ([`servo_amplitude_limit`] at `servo_limit_freq`), "the physical
    /// limitation of servomotors" of section 3.2.
    pub amplitude_bounds: (f64, f64),
    /// Frequency (Hz) at which the servos must still reproduce the commanded
    /// amplitude (the thesis: amplitude limited only beyond 2.5 Hz).
    pub servo_limit_freq: f64,
    /// Fraction of the commanded amplitude every servo must reproduce at
    /// `servo_limit_freq` (0 disables the servo limit).
    pub servo_tracking: f64,
    /// Bounds of the phase biases, rad.
    pub bias_bounds: (f64, f64),
}

impl Default for TuneSettings {
    fn default() -> Self {
        Self {
            freqs: (0..11).map(|k| 0.5 + 0.25 * k as f64).collect(),
            particles: 10,
            iterations: 12,
            duration: 8.0,
            settle: 4.0,
            dt: 2e-3,
            seed: 1,
            amplitude_bounds: (0.05, 0.6),
            servo_limit_freq: 2.5,
            servo_tracking: 0.85,
            bias_bounds: (-2.5, 0.0),
        }
    }
}

impl TuneSettings {
    /// Sets the simulated seconds per evaluation, the first half of which
    /// settles (as `shoal tune --duration` does).
    pub fn set_duration(&mut self, duration: f64) {
        self.duration = duration;
        self.settle = duration / 2.0;
    }

    /// Checks the frequencies (0.5 ..= 3.0 Hz, at least one) and the swarm
    /// size and iteration count (1 ..= the limits of `shoal_cpg::apso`),
    /// before any simulation runs.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.freqs.is_empty() {
            return Err(SimError::param("freqs", "at least one frequency"));
        }
        for &f in &self.freqs {
            if !(0.5..=3.0).contains(&f) {
                return Err(SimError::param(
                    "freqs",
                    format!("{f} Hz is outside [0.5, 3.0]"),
                ));
            }
        }
        for (name, v) in [("duration", self.duration), ("settle", self.settle)] {
            let max = crate::scenario::MAX_DURATION;
            if !(v.is_finite() && v >= 0.0 && v <= max) {
                return Err(SimError::param(
                    name,
                    format!("{v} s is outside [0, {max}]"),
                ));
            }
        }
        if self.settle >= self.duration {
            return Err(SimError::param(
                "settle",
                "must be shorter than duration (the speed is measured after it)",
            ));
        }
        for (name, v, max) in [
            ("particles", self.particles, MAX_PARTICLES),
            ("iterations", self.iterations, MAX_ITERATIONS),
        ] {
            if v == 0 || v > max {
                return Err(SimError::param(
                    name,
                    format!("must be in 1..={max}, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// One tuned frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct TunedRow {
    /// Frequency, Hz.
    pub freq: f64,
    /// Best amplitudes.
    pub amplitudes: [f64; 3],
    /// Best biases.
    pub biases: [f64; 2],
    /// Best simulated speed, m/s.
    pub speed: f64,
    /// Best fitness per iteration (Fig. 3.2a).
    pub history: Vec<f64>,
}

/// A speed table that gives the one gait at `freq` (two rows 0.01 Hz apart,
/// for evaluating a particle on a fish's controller).
pub fn fixed_table(
    freq: f64,
    amplitudes: [f64; 3],
    biases: [f64; 2],
) -> Result<SimTable, SimError> {
    let peer = SimError::Cpg;
    let (a, b) = if freq >= 3.0 {
        (freq - 0.01, freq)
    } else {
        (freq, freq + 0.01)
    };
    let rows = [
        SpeedRow::new(a, amplitudes, biases, Provenance::Tuned).map_err(peer)?,
        SpeedRow::new(b, amplitudes, biases, Provenance::Tuned).map_err(peer)?,
    ];
    SpeedTable::from_rows(&rows).map_err(peer)
}

/// Simulated forward speed of one gait (m/s): shoal-fish's controller under
/// [`fixed_table`], commanded on board (no radio: the particle evaluations
/// of section 3.2 need none).
pub fn gait_speed(
    params: &FishParams,
    freq: f64,
    x: &[f64],
    s: &TuneSettings,
) -> Result<f64, SimError> {
    if x.len() != 5 {
        return Err(SimError::param("particle", "needs 5 coordinates"));
    }
    let t = fixed_table(freq, [x[0], x[1], x[2]], [x[3], x[4]])?;
    Ok(measure(params, &t, freq, 0.0, s.duration, s.settle, s.dt)?.speed)
}

/// The servo limit of the APSO spectrum (section 3.2: "the spectrum of a
/// particle is determined by the physical limitation of servomotors"): the
/// servos' compression point. Commanded R_1 = R_2 = R_3 = A with the
/// thesis's 2.5 Hz phase biases at `freq`, joint j of the fish in water
/// moves with amplitude a_j(A) (half its peak-to-peak angle after settling);
/// its small-signal gain is g_j = a_j(A0) / A0 at A0 = 0.02 rad (inside the
/// proportional band, where the servo is linear). The limit is the largest A
/// with a_j(A) >= `tracking` g_j A for every joint: beyond it the drive
/// saturates and the amplitude is set by the servos' torque and speed, not
/// by the command (with `tracking` = 0.9: the 10 % compression point).
/// Found by bisection in [A0, 1.0] rad (14 steps, 4 s runs).
pub fn servo_amplitude_limit(
    params: &FishParams,
    freq: f64,
    tracking: f64,
    dt: f64,
) -> Result<f64, SimError> {
    if !(freq.is_finite() && (0.5..=3.0).contains(&freq)) {
        return Err(SimError::param(
            "servo_limit_freq",
            "must be in [0.5, 3.0] Hz",
        ));
    }
    if !(tracking.is_finite() && tracking > 0.0 && tracking < 1.0) {
        return Err(SimError::param("servo_tracking", "must be in (0, 1)"));
    }
    let b = crate::gait::GaitShape::thesis_2p5hz().biases;
    let amplitudes = |a: f64| -> Result<[f64; 3], SimError> {
        let t = fixed_table(freq, [a; 3], b)?;
        Ok(measure(params, &t, freq, 0.0, 4.0, 2.0, dt)?.joint_amplitudes)
    };
    const A0: f64 = 0.02;
    let gain = amplitudes(A0)?.map(|x| x / A0);
    if gain.iter().any(|g| !(g.is_finite() && *g > 0.0)) {
        return Err(SimError::param(
            "servo_tracking",
            format!("the servos do not move at {freq} Hz"),
        ));
    }
    let ok = |a: f64| -> Result<bool, SimError> {
        let m = amplitudes(a)?;
        Ok((0..3).all(|j| m[j] >= tracking * gain[j] * a))
    };
    let (mut lo, mut hi) = (A0, 1.0);
    if ok(hi)? {
        return Ok(hi);
    }
    for _ in 0..14 {
        let mid = 0.5 * (lo + hi);
        if ok(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// The amplitude bounds the APSO searches: `amplitude_bounds`, the upper
/// one lowered to the servo limit when `servo_tracking > 0`.
pub fn search_amplitude_bounds(
    params: &FishParams,
    s: &TuneSettings,
) -> Result<(f64, f64), SimError> {
    let (lo, hi) = s.amplitude_bounds;
    if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi) {
        return Err(SimError::param("amplitude_bounds", "need 0 < lo < hi"));
    }
    if s.servo_tracking == 0.0 {
        return Ok((lo, hi));
    }
    let lim = servo_amplitude_limit(params, s.servo_limit_freq, s.servo_tracking, s.dt)?;
    if lim <= lo {
        return Err(SimError::param(
            "servo_tracking",
            format!("servo limit {lim} rad is below the lower amplitude bound {lo}"),
        ));
    }
    Ok((lo, hi.min(lim)))
}

/// One frequency's APSO search, made by [`searches`]: its particles are
/// gaits at `freq`, their fitness the simulated speed ([`gait_speed`]).
#[derive(Debug, Clone)]
pub struct FrequencySearch {
    /// Frequency, Hz.
    pub freq: f64,
    /// The search (section 3.2), waiting for its swarm's speeds.
    pub search: ApsoSearch,
}

/// The searches of [`tune`], one per frequency in `s.freqs`, each over
/// (R_1, R_2, R_3) in the amplitude bounds ([`search_amplitude_bounds`])
/// and (varphi_12, varphi_13) in `s.bias_bounds`, with its own stream
/// (seeded from `s.seed` and the frequency's index). Driving each to its
/// end with [`gait_speed`] (in any order, on any machine) gives [`tune`]'s
/// rows through [`tuned_row`].
pub fn searches(params: &FishParams, s: &TuneSettings) -> Result<Vec<FrequencySearch>, SimError> {
    s.validate()?;
    let (alo, ahi) = search_amplitude_bounds(params, s)?;
    let (blo, bhi) = s.bias_bounds;
    s.freqs
        .iter()
        .enumerate()
        .map(|(k, &freq)| {
            let mut apso = Apso::new(vec![
                (alo, ahi),
                (alo, ahi),
                (alo, ahi),
                (blo, bhi),
                (blo, bhi),
            ]);
            apso.particles = s.particles;
            apso.iterations = s.iterations;
            // The simulator is deterministic: one measurement per particle.
            apso.repeats = 1;
            apso.seed = crate::camera::splitmix64(s.seed ^ crate::camera::splitmix64(k as u64));
            let search = apso
                .search()
                .map_err(|e| SimError::Tune(Box::new(ApsoError::Settings(e))))?;
            Ok(FrequencySearch { freq, search })
        })
        .collect()
}

/// The row of a finished search.
pub fn tuned_row(freq: f64, r: &ApsoResult) -> TunedRow {
    let p = &r.best_position;
    TunedRow {
        freq,
        amplitudes: [p[0], p[1], p[2]],
        biases: [p[3], p[4]],
        speed: r.best_fitness,
        history: r.history.iter().map(|h| h.best).collect(),
    }
}

/// APSO gait tuning at every frequency of `s` (in parallel over the
/// frequencies; each search's particles one after the other): the
/// [`searches`] driven to their ends with [`gait_speed`]. `progress` is
/// called with each frequency's index as it finishes.
pub fn tune(
    params: &FishParams,
    s: &TuneSettings,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<TunedRow>, SimError> {
    let all = searches(params, s)?;
    all.into_par_iter()
        .enumerate()
        .map(|(k, FrequencySearch { freq, search })| {
            let r = search
                .run(|x: &[f64]| gait_speed(params, freq, x, s))
                .map_err(|e| SimError::Tune(Box::new(e)))?;
            progress(k);
            Ok(tuned_row(freq, &r))
        })
        .collect()
}

/// The tuned rows as a speed table (provenance "tuned").
pub fn to_table(rows: &[TunedRow]) -> Result<SimTable, SimError> {
    let peer = SimError::Cpg;
    let r: Result<Vec<_>, _> = rows
        .iter()
        .map(|r| SpeedRow::new(r.freq, r.amplitudes, r.biases, Provenance::Tuned))
        .collect();
    SpeedTable::from_rows(&r.map_err(peer)?).map_err(peer)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn servo_limit_settings_are_validated() {
        let p = FishParams::default();
        for (f, t) in [
            (2.5, 0.0),
            (2.5, 1.0),
            (2.5, f64::NAN),
            (0.2, 0.85),
            (4.0, 0.85),
        ] {
            assert!(servo_amplitude_limit(&p, f, t, 2e-3).is_err(), "{f} {t}");
        }
        let s = TuneSettings {
            amplitude_bounds: (0.3, 0.2),
            ..TuneSettings::default()
        };
        assert!(search_amplitude_bounds(&p, &s).is_err());
        // Without the servo limit the outer bounds are searched as given.
        let s = TuneSettings {
            servo_tracking: 0.0,
            ..TuneSettings::default()
        };
        assert_eq!(search_amplitude_bounds(&p, &s).unwrap(), (0.05, 0.6));
    }
}

//! Gait tuning on the simulator (section 3.2): APSO from `shoal-cpg` over
//! (R_1, R_2, R_3, varphi_12, varphi_13) at each frequency, maximizing the
//! simulated forward speed, as the thesis did on its pool; the result is a
//! speed table the transition layer loads.

use rayon::prelude::*;
use shoal_cpg::apso::Apso;
use shoal_cpg::{Provenance, SpeedRow, SpeedTable};

use crate::cpg_gait::CpgGait;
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
    /// Bounds of the amplitudes R_i, rad ("the physical limitation of servomotors").
    pub amplitude_bounds: (f64, f64),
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
            bias_bounds: (-2.5, 0.0),
        }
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

/// A CPG whose transition layer always gives the one gait (for evaluation).
pub fn fixed_gait(freq: f64, amplitudes: [f64; 3], biases: [f64; 2]) -> Result<CpgGait, SimError> {
    let peer = |e: shoal_cpg::CpgError| SimError::Peer(format!("cpg: {e}"));
    let (a, b) = if freq >= 3.0 {
        (freq - 0.01, freq)
    } else {
        (freq, freq + 0.01)
    };
    let rows = [
        SpeedRow::new(a, amplitudes, biases, Provenance::Tuned).map_err(peer)?,
        SpeedRow::new(b, amplitudes, biases, Provenance::Tuned).map_err(peer)?,
    ];
    CpgGait::with_table(SpeedTable::from_rows(&rows).map_err(peer)?)
}

/// Simulated forward speed of one gait (m/s).
pub fn gait_speed(
    params: &FishParams,
    freq: f64,
    x: &[f64],
    s: &TuneSettings,
) -> Result<f64, SimError> {
    if x.len() != 5 {
        return Err(SimError::param("particle", "needs 5 coordinates"));
    }
    let g = fixed_gait(freq, [x[0], x[1], x[2]], [x[3], x[4]])?;
    Ok(measure(params, Box::new(g), freq, 0.0, s.duration, s.settle, s.dt)?.speed)
}

/// Tunes every frequency (in parallel; results do not depend on the thread
/// count). `progress` is called once per finished frequency.
pub fn tune(
    params: &FishParams,
    s: &TuneSettings,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<TunedRow>, SimError> {
    if s.freqs.is_empty() {
        return Err(SimError::param("freqs", "at least one frequency"));
    }
    for &f in &s.freqs {
        if !(0.5..=3.0).contains(&f) {
            return Err(SimError::param(
                "freqs",
                format!("{f} Hz is outside [0.5, 3.0]"),
            ));
        }
    }
    let (alo, ahi) = s.amplitude_bounds;
    let (blo, bhi) = s.bias_bounds;
    let rows: Result<Vec<TunedRow>, SimError> = s
        .freqs
        .par_iter()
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
            let r = apso
                .run(|x: &[f64]| gait_speed(params, freq, x, s))
                .map_err(|e| SimError::Peer(format!("apso: {e:?}")))?;
            progress(k);
            let p = &r.best_position;
            Ok(TunedRow {
                freq,
                amplitudes: [p[0], p[1], p[2]],
                biases: [p[3], p[4]],
                speed: r.best_fitness,
                history: r.history.iter().map(|h| h.best).collect(),
            })
        })
        .collect();
    rows
}

/// The tuned rows as a speed table (provenance "tuned").
pub fn to_table(rows: &[TunedRow]) -> Result<SpeedTable<f64>, SimError> {
    let peer = |e: shoal_cpg::CpgError| SimError::Peer(format!("cpg: {e}"));
    let r: Result<Vec<_>, _> = rows
        .iter()
        .map(|r| SpeedRow::new(r.freq, r.amplitudes, r.biases, Provenance::Tuned))
        .collect();
    SpeedTable::from_rows(&r.map_err(peer)?).map_err(peer)
}

//! The runtime-sized front (std only): a CPG whose joint count is chosen at
//! run time ([`DynCpg`], dispatching to the const-generic types for
//! 2..=[`MAX_JOINTS`] joints), command schedules (transitions at given
//! times, optionally through the transition layer) and [`simulate`], the
//! one function behind `shoal cpg` and `shoal.cpg.simulate` (so both give
//! bit-identical numbers).

use std::boxed::Box;
use std::format;
use std::string::{String, ToString};
use std::vec::Vec;

use serde::Deserialize;

use crate::command::{Command, Cpg, CpgState, Gains};
use crate::error::{CpgError, Result, finite, positive};
use crate::ijspeert::{IjspeertCpg, IjspeertParams};
use crate::linear::{Integrator, LinearCpg};
use crate::transition::{Clamp, TransitionLayer};

/// Largest joint count of the dynamic front.
pub const MAX_JOINTS: usize = 16;

/// Largest number of output values (samples x joints) [`simulate`] returns.
pub const MAX_OUTPUT_VALUES: usize = 200_000_000;

/// Which CPG model, with its settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    /// The linear CPG (eqs. 3.5-3.8).
    Linear {
        /// Exact (default) or RK4.
        integrator: Integrator,
        /// Structural parameters (default: follow the frequency).
        gains: Gains<f64>,
    },
    /// Ijspeert's CPG (eqs. 3.16-3.19), RK4.
    Ijspeert(IjspeertParams<f64>),
}

impl Model {
    /// The linear CPG, exact stepper, thesis gains.
    pub fn linear() -> Self {
        Model::Linear {
            integrator: Integrator::Exact,
            gains: Gains::thesis(),
        }
    }
    /// Ijspeert's CPG with the thesis's constants.
    pub fn ijspeert() -> Self {
        Model::Ijspeert(IjspeertParams::default())
    }
    /// `"linear"` or `"ijspeert"` (case-insensitive), default settings.
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "linear" => Ok(Self::linear()),
            "ijspeert" => Ok(Self::ijspeert()),
            _ => Err(CpgError::Parse(format!(
                "unknown model {name:?} (expected \"linear\" or \"ijspeert\")"
            ))),
        }
    }
}

/// A [`Command`] of run-time size: frequency (Hz), N amplitudes, N offsets
/// and N - 1 biases varphi_12..varphi_1N (rad).
#[derive(Debug, Clone, PartialEq)]
pub struct DynCommand {
    /// nu (Hz).
    pub freq: f64,
    /// R_i (rad).
    pub amplitudes: Vec<f64>,
    /// X_i (rad).
    pub offsets: Vec<f64>,
    /// varphi_12..varphi_1N (rad).
    pub biases: Vec<f64>,
}

impl DynCommand {
    /// A command (validated like [`Command::new`]: lengths, finiteness, signs).
    pub fn new(
        freq: f64,
        amplitudes: Vec<f64>,
        offsets: Vec<f64>,
        biases: Vec<f64>,
    ) -> Result<Self> {
        let c = Self {
            freq,
            amplitudes,
            offsets,
            biases,
        };
        c.validate()?;
        Ok(c)
    }

    /// The joint count (the number of amplitudes).
    pub fn joints(&self) -> usize {
        self.amplitudes.len()
    }

    /// Checks lengths and values.
    pub fn validate(&self) -> Result<()> {
        let n = self.joints();
        if n < 2 {
            return Err(CpgError::TooFewJoints(n));
        }
        if n > MAX_JOINTS {
            return Err(CpgError::TooManyJoints {
                got: n,
                max: MAX_JOINTS,
            });
        }
        if self.offsets.len() != n {
            return Err(CpgError::Length {
                what: "offsets",
                expected: n,
                got: self.offsets.len(),
            });
        }
        if self.biases.len() != n - 1 {
            return Err(CpgError::Length {
                what: "phase biases (varphi_12..varphi_1N)",
                expected: n - 1,
                got: self.biases.len(),
            });
        }
        // The checks of Command::new (values, signs, bounds), on the joints
        // given, padded to MAX_JOINTS.
        let mut a = [0.0; MAX_JOINTS];
        a[..n].copy_from_slice(&self.amplitudes);
        let mut o = [0.0; MAX_JOINTS];
        o[..n].copy_from_slice(&self.offsets);
        let mut b = [0.0; MAX_JOINTS - 1];
        b[..n - 1].copy_from_slice(&self.biases);
        Command::<f64, MAX_JOINTS>::new(self.freq, a, o, &b)?;
        Ok(())
    }

    /// The fixed-size command (errors if the size is not `N`).
    pub fn to_fixed<const N: usize>(&self) -> Result<Command<f64, N>> {
        let amplitudes: [f64; N] =
            self.amplitudes
                .as_slice()
                .try_into()
                .map_err(|_| CpgError::Length {
                    what: "amplitudes",
                    expected: N,
                    got: self.amplitudes.len(),
                })?;
        let offsets: [f64; N] =
            self.offsets
                .as_slice()
                .try_into()
                .map_err(|_| CpgError::Length {
                    what: "offsets",
                    expected: N,
                    got: self.offsets.len(),
                })?;
        Command::new(self.freq, amplitudes, offsets, &self.biases)
    }

    /// From a fixed-size command.
    pub fn from_fixed<const N: usize>(c: &Command<f64, N>) -> Self {
        Self {
            freq: c.freq(),
            amplitudes: c.amplitudes().to_vec(),
            offsets: c.offsets().to_vec(),
            biases: (1..N).map(|j| c.bias(0, j)).collect(),
        }
    }
}

/// A state of run-time size (the fields of [`CpgState`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DynState {
    /// Amplitudes r_i.
    pub r: Vec<f64>,
    /// Amplitude rates.
    pub dr: Vec<f64>,
    /// Offsets x_i.
    pub x: Vec<f64>,
    /// Offset rates.
    pub dx: Vec<f64>,
    /// Phases phi_i.
    pub phi: Vec<f64>,
    /// Phase velocities.
    pub dphi: Vec<f64>,
}

/// A CPG of run-time joint count (object safe), implemented for every
/// [`Cpg`] of 2..=[`MAX_JOINTS`] joints in `f64`.
pub trait DynCpg: Send + Sync {
    /// Joint count N.
    fn joints(&self) -> usize;
    /// Replaces the inputs (size must match).
    fn set_command(&mut self, command: &DynCommand) -> Result<()>;
    /// The current inputs.
    fn command(&self) -> DynCommand;
    /// One step of `dt` seconds.
    fn step(&mut self, dt: f64) -> Result<()>;
    /// One step with a phase-velocity correction (rad/s, one per joint).
    fn step_corrected(&mut self, dt: f64, correction: &[f64]) -> Result<()>;
    /// Outputs theta_i written into `out` (length N).
    fn theta_into(&self, out: &mut [f64]);
    /// Outputs theta_i.
    fn theta(&self) -> Vec<f64>;
    /// Output rates theta_i'.
    fn theta_dot(&self) -> Vec<f64>;
    /// The full state.
    fn state(&self) -> DynState;
    /// Replaces the state (sizes and finiteness validated).
    fn set_state(&mut self, state: &DynState) -> Result<()>;
    /// Time since construction (s).
    fn time(&self) -> f64;
}

struct Wrap<C, const N: usize>(C);

fn arr<const N: usize>(what: &'static str, v: &[f64]) -> Result<[f64; N]> {
    v.try_into().map_err(|_| CpgError::Length {
        what,
        expected: N,
        got: v.len(),
    })
}

impl<C: Cpg<f64, N> + Send + Sync, const N: usize> DynCpg for Wrap<C, N> {
    fn joints(&self) -> usize {
        N
    }
    fn set_command(&mut self, command: &DynCommand) -> Result<()> {
        self.0.set_command(command.to_fixed::<N>()?)
    }
    fn command(&self) -> DynCommand {
        DynCommand::from_fixed(self.0.command())
    }
    fn step(&mut self, dt: f64) -> Result<()> {
        self.0.step(dt)
    }
    fn step_corrected(&mut self, dt: f64, correction: &[f64]) -> Result<()> {
        self.0
            .step_corrected(dt, &arr::<N>("correction", correction)?)
    }
    fn theta_into(&self, out: &mut [f64]) {
        let th = self.0.theta();
        let k = out.len().min(N);
        out[..k].copy_from_slice(&th[..k]);
    }
    fn theta(&self) -> Vec<f64> {
        self.0.theta().to_vec()
    }
    fn theta_dot(&self) -> Vec<f64> {
        self.0.theta_dot().to_vec()
    }
    fn state(&self) -> DynState {
        let s = self.0.state();
        DynState {
            r: s.r.to_vec(),
            dr: s.dr.to_vec(),
            x: s.x.to_vec(),
            dx: s.dx.to_vec(),
            phi: s.phi.to_vec(),
            dphi: s.dphi.to_vec(),
        }
    }
    fn set_state(&mut self, st: &DynState) -> Result<()> {
        self.0.set_state(CpgState {
            r: arr("state r", &st.r)?,
            dr: arr("state dr", &st.dr)?,
            x: arr("state x", &st.x)?,
            dx: arr("state dx", &st.dx)?,
            phi: arr("state phi", &st.phi)?,
            dphi: arr("state dphi", &st.dphi)?,
        })
    }
    fn time(&self) -> f64 {
        self.0.time()
    }
}

fn build<const N: usize>(model: &Model, command: &DynCommand) -> Result<Box<dyn DynCpg>> {
    let c = command.to_fixed::<N>()?;
    Ok(match *model {
        Model::Linear { integrator, gains } => Box::new(Wrap::<_, N>(
            LinearCpg::with_gains(c, gains)?.with_integrator(integrator),
        )),
        Model::Ijspeert(p) => Box::new(Wrap::<_, N>(IjspeertCpg::with_params(c, p)?)),
    })
}

/// A CPG of `command.joints()` joints (2..=16) in the zero state.
pub fn new_dyn(model: &Model, command: &DynCommand) -> Result<Box<dyn DynCpg>> {
    command.validate()?;
    macro_rules! dispatch {
        ($($n:literal)*) => {
            match command.joints() {
                $($n => build::<$n>(model, command),)*
                n => Err(CpgError::TooManyJoints { got: n, max: MAX_JOINTS }),
            }
        };
    }
    dispatch!(2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
}

/// One transition of a [`Schedule`]: from time `t` on, `command` holds.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduleEntry {
    /// Time the command takes effect (s).
    pub t: f64,
    /// The CPG inputs.
    pub command: DynCommand,
    /// What the transition layer clamped to build it (if anything).
    pub clamp: Clamp<f64>,
}

/// A piecewise-constant command schedule (step changes of the inputs, as
/// the transition layer sends them). The first entry is at t = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    entries: Vec<ScheduleEntry>,
}

/// One `[[command]]` of a schedule file, before the transition layer fills
/// in what is missing (see [`Schedule::from_items`]).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduleItem {
    /// Time the command takes effect (s).
    pub t: f64,
    /// Frequency nu (Hz).
    pub freq: f64,
    /// R_i (rad); from the speed table when absent (3 joints).
    pub amplitudes: Option<Vec<f64>>,
    /// varphi_12..varphi_1N (rad); from the speed table when absent (3 joints).
    pub biases: Option<Vec<f64>>,
    /// X_i (rad); from `direction` when absent.
    pub offsets: Option<Vec<f64>>,
    /// Direction command X (rad, 3 joints): X_1 = X_2 = X, X_3 = 0; default 0.
    pub direction: Option<f64>,
    /// Clamp an out-of-range (nu, X) into range (reported) instead of failing.
    #[serde(default)]
    pub clamp: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScheduleFile {
    command: Vec<ScheduleItem>,
}

impl Schedule {
    /// One command for all time.
    pub fn constant(command: DynCommand) -> Result<Self> {
        Self::new(std::vec![(0.0, command)])
    }

    /// A schedule from (time, command) pairs: times finite, the first 0,
    /// strictly increasing; every command valid and of the same size.
    pub fn new(entries: Vec<(f64, DynCommand)>) -> Result<Self> {
        Self::from_entries(
            entries
                .into_iter()
                .map(|(t, command)| ScheduleEntry {
                    t,
                    command,
                    clamp: Clamp::default(),
                })
                .collect(),
        )
    }

    fn from_entries(entries: Vec<ScheduleEntry>) -> Result<Self> {
        let Some(first) = entries.first() else {
            return Err(CpgError::Parse(
                "a schedule needs at least one command".to_string(),
            ));
        };
        if first.t != 0.0 {
            return Err(CpgError::Parse(format!(
                "the first command of a schedule must be at t = 0 (got t = {})",
                first.t
            )));
        }
        let n = first.command.joints();
        for (k, e) in entries.iter().enumerate() {
            finite("schedule time", e.t)?;
            if k > 0 && e.t <= entries[k - 1].t {
                return Err(CpgError::Parse(format!(
                    "schedule times must increase strictly (command {} at t = {})",
                    k + 1,
                    e.t
                )));
            }
            e.command.validate()?;
            if e.command.joints() != n {
                return Err(CpgError::Length {
                    what: "joints of a schedule command",
                    expected: n,
                    got: e.command.joints(),
                });
            }
        }
        Ok(Self { entries })
    }

    /// The entries, sorted by time.
    pub fn entries(&self) -> &[ScheduleEntry] {
        &self.entries
    }

    /// Joint count.
    pub fn joints(&self) -> usize {
        self.entries[0].command.joints()
    }

    /// Parses a TOML schedule. Each `[[command]]` has `t` and `freq`, and
    /// optionally `amplitudes`, `biases` (taken from the speed table of
    /// `layer` when absent: 3 joints), `offsets` or `direction` X (the
    /// direction controller X_1 = X_2 = X, X_3 = 0; default 0), and
    /// `clamp = true` to clamp out-of-range (nu, X) instead of failing.
    pub fn from_toml_str(text: &str, layer: &TransitionLayer<f64>) -> Result<Self> {
        let f: ScheduleFile = toml::from_str(text).map_err(|e| {
            CpgError::Parse(format!(
                "schedule (TOML): {}",
                e.to_string().replace('\n', " ")
            ))
        })?;
        Self::from_items(f.command, layer)
    }

    /// A schedule from items, filling missing amplitudes/biases from the
    /// speed table of `layer` and missing offsets from the direction
    /// controller.
    pub fn from_items(items: Vec<ScheduleItem>, layer: &TransitionLayer<f64>) -> Result<Self> {
        let mut entries = Vec::with_capacity(items.len());
        for (k, e) in items.into_iter().enumerate() {
            let entry = entry_from_file(e, layer).map_err(|err| CpgError::Schedule {
                index: k + 1,
                source: Box::new(err),
            })?;
            entries.push(entry);
        }
        Self::from_entries(entries)
    }

    /// Loads a TOML schedule file (see [`from_toml_str`](Self::from_toml_str)).
    pub fn load(path: impl AsRef<std::path::Path>, layer: &TransitionLayer<f64>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|e| CpgError::Parse(format!("{}: {e}", path.display())))?;
        Self::from_toml_str(&text, layer)
            .map_err(|e| CpgError::Parse(format!("{}: {e}", path.display())))
    }

    /// Fig. 3.3: nu = 1 Hz, R_i = 0.5, X_i = 0, biases (-0.7, -1.6) switching
    /// to (1.2, 0.7) at `switch_time` (3 s for the linear CPG, 2.92 s for
    /// Ijspeert's in the thesis).
    pub fn fig_3_3(switch_time: f64) -> Result<Self> {
        let a = DynCommand::new(
            1.0,
            std::vec![0.5; 3],
            std::vec![0.0; 3],
            std::vec![-0.7, -1.6],
        )?;
        let b = DynCommand::new(
            1.0,
            std::vec![0.5; 3],
            std::vec![0.0; 3],
            std::vec![1.2, 0.7],
        )?;
        Self::new(std::vec![
            (0.0, a),
            (positive("switch time", switch_time)?, b)
        ])
    }

    /// Fig. 3.4 (frequency variation; the thesis does not print the values):
    /// R_i = 0.5, X_i = 0, biases (-0.7, -1.6); nu = 1.0 Hz, then 2.0 Hz
    /// from 4 s, then 0.5 Hz from 8 s.
    pub fn fig_3_4() -> Result<Self> {
        let c = |f: f64| {
            DynCommand::new(
                f,
                std::vec![0.5; 3],
                std::vec![0.0; 3],
                std::vec![-0.7, -1.6],
            )
        };
        Self::new(std::vec![(0.0, c(1.0)?), (4.0, c(2.0)?), (8.0, c(0.5)?)])
    }

    /// The (nu, X) commands of the Fig. 3.5 sequence (the thesis does not
    /// print them): fast forward (2.5 Hz, X = 0) 0-4 s, slow forward
    /// (1.0 Hz, X = 0) 4-8 s, gentle left (1.0 Hz, X = -0.3) 8-12 s, sharp
    /// right (1.0 Hz, X = 0.8) 12-16 s.
    pub const FIG_3_5: [(f64, f64, f64, &'static str); 4] = [
        (0.0, 2.5, 0.0, "fast forward"),
        (4.0, 1.0, 0.0, "slow forward"),
        (8.0, 1.0, -0.3, "gentle left"),
        (12.0, 1.0, 0.8, "sharp right"),
    ];

    /// Fig. 3.5 through the transition layer `layer` (see [`Self::FIG_3_5`]).
    pub fn fig_3_5(layer: &TransitionLayer<f64>) -> Result<Self> {
        let mut v = Vec::new();
        for (t, nu, x, _) in Self::FIG_3_5 {
            v.push((t, DynCommand::from_fixed(&layer.command(nu, x)?)));
        }
        Self::new(v)
    }
}

fn entry_from_file(e: ScheduleItem, layer: &TransitionLayer<f64>) -> Result<ScheduleEntry> {
    finite("t", e.t)?;
    if e.offsets.is_some() && e.direction.is_some() {
        return Err(CpgError::Parse(
            "give either `offsets` or `direction`, not both".to_string(),
        ));
    }
    let mut clamp = Clamp::default();
    let needs_table = e.amplitudes.is_none() || e.biases.is_none() || e.offsets.is_none();
    let table_cmd = if needs_table {
        let x = e.direction.unwrap_or(0.0);
        let n = e
            .amplitudes
            .as_ref()
            .map(Vec::len)
            .or(e.offsets.as_ref().map(Vec::len))
            .or(e.biases.as_ref().map(|b| b.len() + 1))
            .unwrap_or(3);
        if n != 3 {
            if e.direction.is_some() || e.amplitudes.is_none() || e.biases.is_none() {
                return Err(CpgError::Parse(format!(
                    "the transition layer (speed table, direction) drives 3 joints; with {n} joints give amplitudes, biases and offsets"
                )));
            }
            None
        } else if e.clamp {
            let (c, cl) = layer.command_clamped(e.freq, x)?;
            clamp = cl;
            Some(c)
        } else if e.amplitudes.is_none() || e.biases.is_none() {
            Some(layer.command(e.freq, x)?)
        } else {
            // Only the direction controller is needed.
            finite("direction command X", x)?;
            if x.abs() > layer.max_direction() {
                return Err(CpgError::OutOfRange {
                    what: "direction command X",
                    value: x,
                    min: -layer.max_direction(),
                    max: layer.max_direction(),
                });
            }
            let r = e.amplitudes.clone().unwrap_or_default();
            let b = e.biases.clone().unwrap_or_default();
            let cmd = DynCommand::new(e.freq, r, std::vec![x, x, 0.0], b)?;
            return Ok(ScheduleEntry {
                t: e.t,
                command: cmd,
                clamp,
            });
        }
    } else {
        None
    };
    let freq = table_cmd.map(|c| c.freq()).unwrap_or(e.freq);
    let amplitudes = match e.amplitudes {
        Some(a) => a,
        None => table_cmd
            .map(|c| c.amplitudes().to_vec())
            .unwrap_or_default(),
    };
    let biases = match e.biases {
        Some(b) => b,
        None => table_cmd
            .map(|c| std::vec![c.bias(0, 1), c.bias(0, 2)])
            .unwrap_or_default(),
    };
    let offsets = match e.offsets {
        Some(o) => o,
        None => table_cmd.map(|c| c.offsets().to_vec()).unwrap_or_default(),
    };
    Ok(ScheduleEntry {
        t: e.t,
        command: DynCommand::new(freq, amplitudes, offsets, biases)?,
        clamp,
    })
}

/// The result of [`simulate`]: sample times and outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// Joint count N.
    pub joints: usize,
    /// Sample times t_k = k dt, k = 0..=steps (s).
    pub t: Vec<f64>,
    /// theta_i(t_k), row-major: `theta[k * joints + i]` (rad).
    pub theta: Vec<f64>,
}

impl Simulation {
    /// Number of samples (rows).
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// The outputs at sample k.
    pub fn row(&self, k: usize) -> &[f64] {
        &self.theta[k * self.joints..(k + 1) * self.joints]
    }
}

/// The number of steps for `duration` at `dt`: floor(duration / dt), with
/// a relative tolerance of 1e-9 so that e.g. 5 / 0.001 gives 5000.
pub fn step_count(duration: f64, dt: f64) -> Result<usize> {
    positive("duration", duration)?;
    positive("time step dt", dt)?;
    let n = (duration / dt * (1.0 + 1e-9)).floor();
    if n < 1.0 {
        return Err(CpgError::OutOfRangeLeftOpen {
            what: "time step dt",
            value: dt,
            min: 0.0,
            max: duration,
        });
    }
    if n >= MAX_OUTPUT_VALUES as f64 {
        return Err(CpgError::OutOfRange {
            what: "duration / dt",
            value: n,
            min: 1.0,
            max: MAX_OUTPUT_VALUES as f64,
        });
    }
    Ok(n as usize)
}

/// Runs `model` from the zero state under `schedule` for `duration` s at
/// step `dt`, sampling theta at t_k = k dt (k = 0..=steps, so the first row
/// is the zero state). A schedule entry at time t_c takes effect at the
/// first sample time t_k >= t_c (to 1e-9 dt): the step from t_k on uses it.
pub fn simulate(model: &Model, schedule: &Schedule, duration: f64, dt: f64) -> Result<Simulation> {
    let steps = step_count(duration, dt)?;
    let n = schedule.joints();
    if (steps + 1).saturating_mul(n) > MAX_OUTPUT_VALUES {
        return Err(CpgError::OutOfRange {
            what: "samples x joints",
            value: ((steps + 1) * n) as f64,
            min: 1.0,
            max: MAX_OUTPUT_VALUES as f64,
        });
    }
    let entries = schedule.entries();
    let mut cpg = new_dyn(model, &entries[0].command)?;
    // Step index at which each entry applies.
    let starts: Vec<usize> = entries
        .iter()
        .map(|e| {
            let k = (e.t / dt - 1e-9).ceil();
            if k <= 0.0 {
                0
            } else if k >= steps as f64 {
                usize::MAX
            } else {
                k as usize
            }
        })
        .collect();
    let mut t = Vec::with_capacity(steps + 1);
    let mut theta = std::vec![0.0; (steps + 1) * n];
    let mut next = 1;
    cpg.theta_into(&mut theta[0..n]);
    t.push(0.0);
    for k in 0..steps {
        while next < entries.len() && starts[next] <= k {
            cpg.set_command(&entries[next].command)?;
            next += 1;
        }
        cpg.step(dt)?;
        t.push((k + 1) as f64 * dt);
        let row = &mut theta[(k + 1) * n..(k + 2) * n];
        cpg.theta_into(row);
        if row.iter().any(|v| !v.is_finite()) {
            return Err(CpgError::Diverged {
                t: (k + 1) as f64 * dt,
                dt,
                gains: gains_of(model, &cpg.command()),
            });
        }
    }
    Ok(Simulation {
        joints: n,
        t,
        theta,
    })
}

/// The gains of `model` under `command`, with their values, for
/// [`CpgError::Diverged`].
fn gains_of(model: &Model, command: &DynCommand) -> String {
    match model {
        Model::Linear { gains, .. } => match gains.resolve(command.freq) {
            Ok((a, b, m)) => format!("alpha = {a}, beta = {b}, mu = {m}"),
            Err(_) => "the gains alpha, beta, mu".to_string(),
        },
        Model::Ijspeert(p) => format!("a_r = {}, a_x = {}, coupling w = {}", p.a_r, p.a_x, p.w),
    }
}

/// Formats a simulation as CSV: header `t,theta1,...,thetaN`, then one row
/// per sample, numbers in Rust's shortest round-trip form (so parsing them
/// back gives the same `f64`s).
pub fn write_csv(sim: &Simulation, out: &mut impl std::io::Write) -> std::io::Result<()> {
    let mut header = String::from("t");
    for i in 1..=sim.joints {
        header.push_str(&format!(",theta{i}"));
    }
    writeln!(out, "{header}")?;
    let mut line = String::new();
    for k in 0..sim.len() {
        line.clear();
        line.push_str(&sim.t[k].to_string());
        for v in sim.row(k) {
            line.push(',');
            line.push_str(&v.to_string());
        }
        writeln!(out, "{line}")?;
    }
    Ok(())
}

#[cfg(test)]
mod hardening_tests {
    use super::*;

    fn command() -> DynCommand {
        DynCommand::new(1.0, std::vec![0.5; 3], std::vec![0.0; 3], std::vec![0.0; 2]).unwrap()
    }

    #[test]
    fn a_diverging_state_is_an_error_naming_the_gains() {
        let s = Schedule::constant(command()).unwrap();
        let m = Model::Ijspeert(IjspeertParams {
            a_r: 1e6,
            a_x: 20.0,
            w: 5.0,
        });
        match simulate(&m, &s, 0.1, 1e-3) {
            Err(CpgError::Diverged { gains, .. }) => assert!(gains.contains("a_r = 1000000")),
            other => panic!("{other:?}"),
        }
        let m = Model::Linear {
            integrator: Integrator::Rk4,
            gains: Gains {
                alpha: Some(1e6),
                beta: None,
                mu: None,
            },
        };
        assert!(matches!(
            simulate(&m, &s, 0.1, 1e-3),
            Err(CpgError::Diverged { .. })
        ));
        // The thesis's models stay finite and unchanged.
        assert!(simulate(&Model::ijspeert(), &s, 0.1, 1e-3).is_ok());
    }

    #[test]
    fn ijspeert_gains_are_bounded_and_dt_beyond_the_duration_is_left_open() {
        for p in [
            IjspeertParams {
                a_r: 1e308,
                a_x: 20.0,
                w: 5.0,
            },
            IjspeertParams {
                a_r: 20.0,
                a_x: 1e7,
                w: 5.0,
            },
            IjspeertParams {
                a_r: 20.0,
                a_x: 20.0,
                w: 1e308,
            },
        ] {
            assert!(
                matches!(p.validate(), Err(CpgError::OutOfRange { .. })),
                "{p:?}"
            );
        }
        let e = step_count(1.0, 5.0).unwrap_err();
        assert_eq!(e.to_string(), "time step dt = 5 is outside (0, 1]");
    }
}

//! The fish's real controller: `shoal-cpg`'s linear CPG (eqs. 3.5-3.8,
//! exact stepper) behind the transition layer of section 3.1.4.

use shoal_cpg::{Command, Cpg, LinearCpg, SpeedTable, TransitionLayer};

use crate::error::SimError;
use crate::gait::Gait;

fn peer(e: shoal_cpg::CpgError) -> SimError {
    SimError::Peer(format!("cpg: {e}"))
}

/// Frequency the CPG idles at when the fish is stopped (nu = 0): the lowest
/// row of the speed table with zero amplitudes, so that amplitudes decay
/// smoothly (eq. 3.5) instead of jumping.
const IDLE_FREQ: f64 = 0.5;

/// The speed table the simulated fish load by default: the table `shoal
/// tune` produced on this simulator (APSO, section 3.2), shipped in
/// `crates/sim2d/data/speed_table_sim.toml` (a copy is
/// `scenarios/speed_table_sim.toml`; a test keeps them equal).
pub const DEFAULT_SPEED_TABLE_TOML: &str = include_str!("../data/speed_table_sim.toml");

/// The shipped simulator-tuned speed table ([`DEFAULT_SPEED_TABLE_TOML`]).
pub fn default_speed_table() -> Result<SpeedTable<f64>, SimError> {
    SpeedTable::from_toml_str(DEFAULT_SPEED_TABLE_TOML).map_err(peer)
}

/// A [`Gait`] running `shoal_cpg::LinearCpg` under a transition layer.
pub struct CpgGait {
    cpg: LinearCpg<f64, 3>,
    layer: TransitionLayer<f64>,
    correction: f64,
}

impl CpgGait {
    /// A CPG at rest under the shipped simulator-tuned speed table
    /// ([`default_speed_table`]).
    pub fn new() -> Result<Self, SimError> {
        Self::with_table(default_speed_table()?)
    }

    /// A CPG at rest under `shoal-cpg`'s thesis table (the thesis's rows at
    /// 0.75 and 2.5 Hz, interpolated; `SpeedTable::thesis`).
    pub fn thesis() -> Result<Self, SimError> {
        Self::with_table(SpeedTable::thesis())
    }

    /// A CPG at rest under the given speed table (e.g. from `shoal tune`).
    pub fn with_table(table: SpeedTable<f64>) -> Result<Self, SimError> {
        let layer = TransitionLayer::new(table);
        let cmd = idle(&layer)?;
        Ok(Self {
            cpg: LinearCpg::new(cmd).map_err(peer)?,
            layer,
            correction: 0.0,
        })
    }

    /// The underlying CPG.
    pub fn cpg(&self) -> &LinearCpg<f64, 3> {
        &self.cpg
    }
}

fn idle(layer: &TransitionLayer<f64>) -> Result<Command<f64, 3>, SimError> {
    let lo = layer.table().range().0.max(IDLE_FREQ);
    layer
        .command(lo, 0.0)
        .and_then(|c| c.with_amplitudes([0.0; 3]))
        .map_err(peer)
}

impl Gait for CpgGait {
    fn set_command(&mut self, nu: f64, x: f64) -> Result<(), SimError> {
        let cmd = if nu == 0.0 {
            idle(&self.layer)?
        } else {
            self.layer.command(nu, x).map_err(peer)?
        };
        self.cpg.set_command(cmd).map_err(peer)
    }

    fn step(&mut self, dt: f64) -> [f64; 3] {
        // dt is validated by the world (finite, > 0) and the correction is
        // finite, so the exact stepper cannot fail; keep the last output if
        // it ever did.
        let _ = self.cpg.step_corrected(dt, &[self.correction, 0.0, 0.0]);
        self.cpg.theta()
    }

    fn phases(&self) -> [f64; 3] {
        self.cpg.phases()
    }

    fn set_phase_input(&mut self, dphi: f64) {
        self.correction = if dphi.is_finite() { dphi } else { 0.0 };
    }

    fn shift_phase(&mut self, delta: f64) {
        let mut s = self.cpg.state();
        for p in s.phi.iter_mut() {
            *p += delta;
        }
        let _ = self.cpg.set_state(s);
    }
}

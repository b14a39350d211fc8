//! Bindings of shoal-fish: the on-board controller of one fish (bytes in,
//! angles out), the same code and numbers as on a board and in the tank.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use shoal_cpg::SpeedTable;
use shoal_fish::{Estimator, FishConfig, FishController as Core, FishError, OUTBOX, SafeAction};
use shoal_link::MAX_WIRE;

use crate::errors;

fn err(e: FishError) -> PyErr {
    errors::parameter(e.to_string())
}

/// The on-board program of one fish in f64 (`shoal_fish::FishController`,
/// speed table of up to 64 rows, up to 6 neighbours).
#[pyclass(module = "shoal._shoal", name = "FishController")]
pub struct FishController {
    core: Box<Core<f64, 64, 6>>,
}

fn safe_action(safe: Option<(f64, f64)>) -> SafeAction<f64> {
    match safe {
        None => SafeAction::Stop,
        Some((nu, x)) => SafeAction::Gait { nu, x },
    }
}

#[pymethods]
impl FishController {
    #[new]
    #[pyo3(signature = (
        id, *, host = 0, epoch = 0, control_period_us = 20_000, feedback_period_us = 100_000,
        phase_period_us = 250_000, phase_offset_us = 0, phase_bits = 16, heartbeat_ms = 1000,
        link_timeout_ms = 4500, safe = None, battery_v = 5.0, speed_table = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        id: u8,
        host: u8,
        epoch: u8,
        control_period_us: u32,
        feedback_period_us: u32,
        phase_period_us: u32,
        phase_offset_us: u32,
        phase_bits: u8,
        heartbeat_ms: u32,
        link_timeout_ms: u32,
        safe: Option<(f64, f64)>,
        battery_v: f64,
        speed_table: Option<&str>,
    ) -> PyResult<Self> {
        let cfg = FishConfig {
            id,
            host,
            epoch,
            control_period_us,
            feedback_period_us,
            phase_period_us,
            phase_offset_us,
            phase_bits,
            heartbeat_ms,
            link_timeout_ms,
            safe: safe_action(safe),
            battery_v,
        };
        let table = match speed_table {
            None => SpeedTable::thesis(),
            Some(text) => SpeedTable::from_toml_str(text)
                .map_err(|e| errors::error(errors::Kind::Parse, e.to_string()))?,
        };
        Ok(Self {
            core: Box::new(Core::new(cfg, table).map_err(err)?),
        })
    }

    /// One control tick at `now_us`: steps the CPG, processes `rx`, returns
    /// (angles theta_1..3 as a float64 array, the bytes to transmit).
    #[pyo3(signature = (now_us, rx = None))]
    fn tick<'py>(
        &mut self,
        py: Python<'py>,
        now_us: u64,
        rx: Option<&[u8]>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyBytes>) {
        let mut tx = [0u8; OUTBOX * MAX_WIRE];
        let out = self.core.tick(now_us, rx.unwrap_or(&[]), &mut tx);
        (
            PyArray1::from_slice(py, &out.angles),
            PyBytes::new(py, &tx[..out.tx_len]),
        )
    }

    /// Switches the formation coupling of eq. (4.9) on: gain `gamma` (1/s),
    /// the neighbours' addresses, and the estimator: `None` holds the last
    /// received phase, an integer dead-reckons from the arrival time minus
    /// that latency (µs).
    #[pyo3(signature = (gamma, neighbours, latency_us = None))]
    fn set_coupling(
        &mut self,
        gamma: f64,
        neighbours: Vec<u8>,
        latency_us: Option<u32>,
    ) -> PyResult<()> {
        let est = match latency_us {
            None => Estimator::Hold,
            Some(latency_us) => Estimator::DeadReckon { latency_us },
        };
        self.core.set_coupling(gamma, &neighbours, est).map_err(err)
    }

    /// Switches on the formation coupling with a desired lag per neighbour:
    /// u_i = gamma sum_j sin(phi_j - phi_i - lags[j]) locks phi_j - phi_i at
    /// lags[j] (rad); lags of pi everywhere are eq. (4.9). Estimator as
    /// `set_coupling`.
    #[pyo3(signature = (gamma, neighbours, lags, latency_us = None))]
    fn set_lagged_coupling(
        &mut self,
        gamma: f64,
        neighbours: Vec<u8>,
        lags: Vec<f64>,
        latency_us: Option<u32>,
    ) -> PyResult<()> {
        let est = match latency_us {
            None => Estimator::Hold,
            Some(latency_us) => Estimator::DeadReckon { latency_us },
        };
        self.core
            .set_lagged_coupling(gamma, &neighbours, &lags, est)
            .map_err(err)
    }

    /// The desired lags of the neighbours (rad), in the order of the
    /// neighbour list (pi each after `set_coupling`).
    fn lags(&self) -> Vec<f64> {
        let mut out = [0.0; 6];
        let n = self.core.lags(&mut out);
        out[..n].to_vec()
    }

    /// Switches the formation coupling off.
    fn clear_coupling(&mut self) {
        self.core.clear_coupling();
    }

    /// Commands (nu, X) through the transition layer without the link;
    /// returns the ACK result a SET_GAIT would get ("accepted"/"rejected").
    fn command_gait(&mut self, nu: f64, x: f64) -> &'static str {
        self.core.command_gait(nu, x).name()
    }

    /// Stops undulating and goes idle.
    fn command_stop(&mut self) -> &'static str {
        self.core.command_stop().name()
    }

    /// Shifts every CPG phase by `delta` rad.
    fn shift_phases(&mut self, delta: f64) -> PyResult<()> {
        self.core.shift_phases(delta).map_err(err)
    }

    /// Sets the battery voltage reported in heartbeats (V).
    fn set_battery(&mut self, volts: f64) -> PyResult<()> {
        self.core.set_battery(volts).map_err(err)
    }

    /// The heading sensor's reading (rad, counter-clockwise; any finite
    /// value): the input of the on-board heading hold, used by the next
    /// ticks.
    fn set_heading(&mut self, yaw: f64) -> PyResult<()> {
        self.core.set_heading(yaw).map_err(err)
    }

    /// Switches the heading hold on, as SET_HEADING would: target heading
    /// (rad), gain k in (0, 50], offset saturation limit in (0, 1] rad.
    #[pyo3(signature = (target, gain, limit = 1.0))]
    fn set_heading_hold(&mut self, target: f64, gain: f64, limit: f64) -> PyResult<()> {
        self.core.set_heading_hold(target, gain, limit).map_err(err)
    }

    /// Switches the heading hold off (the last gait's X again).
    fn clear_heading_hold(&mut self) {
        self.core.clear_heading_hold();
    }

    /// Back to the state after construction under a new session epoch.
    fn reset(&mut self, epoch: u8) {
        self.core.reset(epoch);
    }

    /// A snapshot: time, mode, commands, measured frequency, phase, angles,
    /// amplitudes, link state and counters.
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.core.status();
        let d = PyDict::new(py);
        d.set_item("t_us", s.t_us)?;
        d.set_item("mode", s.mode.name())?;
        d.set_item("cmd_nu", s.cmd_nu)?;
        d.set_item("cmd_x", s.cmd_x)?;
        d.set_item("nu", s.nu)?;
        d.set_item("phase", s.phase)?;
        d.set_item("theta", s.theta.to_vec())?;
        d.set_item("r", s.r.to_vec())?;
        d.set_item("host_link_up", s.host_link_up)?;
        d.set_item("coupling", s.coupling)?;
        d.set_item("neighbours_heard", s.neighbours_heard)?;
        d.set_item("overruns", s.overruns)?;
        d.set_item("heading_hold", s.heading_hold)?;
        d.set_item("heading", s.heading)?;
        d.set_item("heading_target", s.heading_target)?;
        d.set_item("heading_error", s.heading_error)?;
        d.set_item("steer_x", s.steer_x)?;
        let l = s.link;
        let link = PyDict::new(py);
        for (k, v) in [
            ("host_frames", l.host_frames),
            ("duplicates", l.duplicates),
            ("gaps", l.gaps),
            ("late", l.late),
            ("host_restarts", l.host_restarts),
            ("stale_commands", l.stale_commands),
            ("commands", l.commands),
            ("ignored", l.ignored),
            ("phases", l.phases),
            ("link_losses", l.link_losses),
            ("tx_packets", l.tx_packets),
            ("tx_dropped", l.tx_dropped),
        ] {
            link.set_item(k, v)?;
        }
        link.set_item("decode_errors", s.decoder.errors())?;
        d.set_item("link", link)?;
        Ok(d)
    }
}

/// Registers the class.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<FishController>()?;
    Ok(())
}

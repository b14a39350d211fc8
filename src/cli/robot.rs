//! `shoal robot`: the virtual robot on a serial device. It runs the firmware
//! side of the link (decode commands, drive a shoal-cpg CPG at a fixed control
//! rate, send feedback and phase broadcasts) and falls back to its safe state
//! when the host is silent. Mode changes are printed as JSON lines on stdout.

use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use clap::Args;
use serde_json::json;
use shoal_link::robot::{RobotConfig, SafeAction, run_robot};
use shoal_link::transport::SerialTransport;

use super::{CliError, CliResult};

/// Arguments of `shoal robot`.
#[derive(Debug, Args)]
pub struct RobotArgs {
    /// Serial device (e.g. /dev/ttyUSB0 or a pseudo-terminal).
    #[arg(long)]
    pub port: String,
    /// Baud rate.
    #[arg(long, default_value_t = 115_200)]
    pub baud: u32,
    /// The robot's address (0..=254).
    #[arg(long, default_value_t = 1)]
    pub id: u8,
    /// The host's address.
    #[arg(long, default_value_t = 0)]
    pub host: u8,
    /// CPG control rate (Hz).
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    pub rate: f64,
    /// FEEDBACK rate (Hz).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub feedback_hz: f64,
    /// PHASE broadcast rate (Hz).
    #[arg(long, default_value_t = 4.0, allow_negative_numbers = true)]
    pub phase_hz: f64,
    /// Heartbeat period (ms).
    #[arg(long, default_value_t = 1000)]
    pub heartbeat_ms: u64,
    /// Host silence before the safe state (ms).
    #[arg(long, default_value_t = 4500)]
    pub link_timeout_ms: u64,
    /// Safe state: "stop" or "gait:NU,X" (Hz, rad).
    #[arg(long, default_value = "stop")]
    pub safe: String,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
}

fn safe(s: &str) -> CliResult<SafeAction> {
    if s == "stop" {
        return Ok(SafeAction::Stop);
    }
    let bad = || CliError::Usage(format!("--safe {s:?}: use \"stop\" or \"gait:NU,X\""));
    let rest = s.strip_prefix("gait:").ok_or_else(bad)?;
    let (a, b) = rest.split_once(',').ok_or_else(bad)?;
    let nu: f64 = a.trim().parse().map_err(|_| bad())?;
    let x: f64 = b.trim().parse().map_err(|_| bad())?;
    if !(nu.is_finite() && x.is_finite()) {
        return Err(bad());
    }
    Ok(SafeAction::Gait { nu, x })
}

/// Runs `shoal robot`.
pub fn run(a: RobotArgs) -> CliResult {
    let mut cfg = RobotConfig::new(a.id);
    cfg.host = a.host;
    cfg.control_hz = a.rate;
    cfg.feedback_hz = a.feedback_hz;
    cfg.phase_hz = a.phase_hz;
    cfg.session.heartbeat_ms = a.heartbeat_ms;
    cfg.session.link_timeout_ms = a.link_timeout_ms;
    cfg.safe = safe(&a.safe)?;
    if let Some(d) = a.duration.filter(|d| !(d.is_finite() && *d > 0.0)) {
        return Err(CliError::Usage(format!("--duration {d} must be > 0")));
    }
    // Check the whole configuration before touching the port.
    shoal_link::robot::RobotFirmware::new(cfg.clone())
        .map_err(|e| CliError::Core(e.to_string()))?;
    let port = SerialTransport::open(&a.port, a.baud, Duration::from_millis(20))
        .map_err(|e| CliError::Core(format!("{}: {e}", a.port)))?;
    let stop = Arc::new(AtomicBool::new(false));
    if let Some(d) = a.duration {
        let stop = stop.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_secs_f64(d));
            stop.store(true, Ordering::Relaxed);
        });
    }
    let id = a.id;
    let end = run_robot(port, cfg, stop, None, |t_ms, mode| {
        println!(
            "{}",
            json!({"robot": id, "t_ms": t_ms, "mode": mode.name()})
        );
        let _ = std::io::stdout().flush();
    })
    .map_err(|e| CliError::Core(e.to_string()))?;
    eprintln!(
        "robot {id}: {} commands, final mode {}, {} frames dropped",
        end.commands,
        end.mode.name(),
        end.decoder.errors()
    );
    Ok(())
}

//! `shoal robot`: the virtual robot on a serial device, a thin std wrapper
//! (serial port, wall clock, signals) around shoal-fish's on-board program.
//! It builds a `FishConfig` from the options (with a random session epoch),
//! runs `shoal_fish::serve` on the port until SIGINT, SIGTERM or
//! `--duration`, and prints mode changes as JSON lines on stdout.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use clap::Args;
use serde_json::json;
use shoal_cpg::SpeedTable;
use shoal_fish::serve::{Rate, serve, set_rates};
use shoal_fish::{FishConfig, FishController, FishError, SafeAction};
use shoal_link::session::SessionConfig;
use shoal_link::transport::SerialTransport;

use shoal_link::live::{LiveAddr, LiveError};

use super::robot_log::RobotLog;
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
    /// CPG control rate (Hz, 1..=10000).
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    pub rate: f64,
    /// FEEDBACK rate (Hz; 0: none; at most the control rate).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub feedback_hz: f64,
    /// PHASE broadcast rate (Hz; 0: none; at most the control rate).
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
    /// Speed table of the transition layer (TOML or JSON, as `shoal cpg
    /// --speed-table`); default: the shipped (thesis) table.
    #[arg(long)]
    pub speed_table: Option<PathBuf>,
    /// Stop after this many seconds (default: run until SIGINT or SIGTERM).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Write the robot's MCAP log here: state every tick, link counters,
    /// the body posed from the joint angles, mode changes
    /// (docs/foxglove.md); flushed every 0.5 s, closed on SIGINT/SIGTERM.
    #[arg(
        short = 'o',
        long = "output",
        visible_alias = "log",
        value_name = "FILE"
    )]
    pub log: Option<String>,
    /// Live view: serve the same channels over the Foxglove WebSocket
    /// protocol at ADDR (`PORT`, `HOST:PORT`; default 127.0.0.1:8765; port
    /// 0: any free port, printed).
    #[arg(
        long,
        value_name = "ADDR",
        num_args = 0..=1,
        default_missing_value = "127.0.0.1:8765"
    )]
    pub live: Option<String>,
}

fn safe(s: &str) -> CliResult<SafeAction<f64>> {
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

fn ms(option: &str, what: &str, v: u64) -> CliResult<u32> {
    match u32::try_from(v) {
        Ok(0) => Err(CliError::Usage(format!(
            "{option} 0: {what} must be > 0 ms"
        ))),
        Ok(v) => Ok(v),
        Err(_) => Err(CliError::Usage(format!(
            "{option} {v}: {what} must be at most {} ms",
            u32::MAX
        ))),
    }
}

/// The fish's configuration from the options; every bad value is a usage
/// error naming its option, found before the port is opened.
fn config(a: &RobotArgs) -> CliResult<FishConfig<f64>> {
    let mut cfg = FishConfig::new(a.id);
    cfg.host = a.host;
    cfg.epoch = SessionConfig::random_epoch();
    cfg.safe = safe(&a.safe)?;
    set_rates(&mut cfg, a.rate, a.feedback_hz, a.phase_hz).map_err(|e| {
        let (option, v) = match e.rate {
            Rate::Control => ("--rate", a.rate),
            Rate::Feedback => ("--feedback-hz", a.feedback_hz),
            Rate::Phase => ("--phase-hz", a.phase_hz),
        };
        CliError::Usage(format!("{option} {v}: {e}"))
    })?;
    cfg.heartbeat_ms = ms("--heartbeat-ms", "the heartbeat period", a.heartbeat_ms)?;
    cfg.link_timeout_ms = ms("--link-timeout-ms", "the link time-out", a.link_timeout_ms)?;
    if a.id == shoal_link::BROADCAST {
        return Err(CliError::Usage(
            "--id 255: session id 255 is the broadcast address".into(),
        ));
    }
    if a.host == shoal_link::BROADCAST || a.host == a.id {
        return Err(CliError::Usage(format!(
            "--host {}: host address {} must differ from the robot's ({}) and from 255",
            a.host, a.host, a.id
        )));
    }
    if cfg.link_timeout_ms <= cfg.heartbeat_ms {
        return Err(CliError::Usage(format!(
            "--link-timeout-ms {}: link time-out must exceed the heartbeat period ({} ms)",
            a.link_timeout_ms, a.heartbeat_ms
        )));
    }
    Ok(cfg)
}

/// Runs `shoal robot`.
pub fn run(a: RobotArgs) -> CliResult {
    if let Some(d) = a.duration.filter(|d| !(d.is_finite() && *d > 0.0)) {
        return Err(CliError::Usage(format!("--duration {d} must be > 0")));
    }
    let cfg = config(&a)?;
    let live: Option<LiveAddr> = a
        .live
        .as_deref()
        .map(|s| {
            s.parse()
                .map_err(|e: LiveError| CliError::Usage(e.to_string()))
        })
        .transpose()?;
    let table: SpeedTable<f64> = match &a.speed_table {
        Some(p) => {
            SpeedTable::load(p).map_err(|e| CliError::Usage(format!("--speed-table: {e}")))?
        }
        None => SpeedTable::thesis(),
    };
    // The whole configuration is checked before the port is touched: a safe
    // gait the transition layer rejects would otherwise be found out only
    // when the host falls silent.
    let mut fish = FishController::<f64, 64>::new(cfg, table).map_err(|e| match e {
        FishError::Cpg(_) => CliError::Usage(format!("--safe {}: safe gait: {e}", a.safe)),
        e => CliError::Usage(e.to_string()),
    })?;
    let port = SerialTransport::open(&a.port, a.baud, Duration::from_millis(20))
        .map_err(|e| CliError::Core(format!("{}: {e}", a.port)))?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // The first signal asks the loop to stop; a second one, should the
        // loop not have stopped, ends the process at once.
        signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&stop))
            .and_then(|_| signal_hook::flag::register(sig, Arc::clone(&stop)))
            .map_err(|e| CliError::Core(format!("cannot handle signal {sig}: {e}")))?;
    }
    let id = a.id;
    // After the port: a robot that cannot start leaves no log behind.
    let log = if a.log.is_some() || live.is_some() {
        Some(RobotLog::new(
            a.log.as_deref(),
            live.as_ref(),
            id,
            cfg.epoch,
        )?)
    } else {
        None
    };
    eprintln!(
        "robot {id}: on {} at {} baud, epoch {}, control period {} us",
        a.port, a.baud, cfg.epoch, cfg.control_period_us
    );
    if let (Some(port), Some(addr)) = (log.as_ref().and_then(RobotLog::live_port), &live) {
        let host = match addr.host() {
            "0.0.0.0" | "::" => "127.0.0.1",
            h => h,
        };
        eprintln!(
            "robot {id}: live view: ws://{host}:{port} (Foxglove: Open connection, Foxglove WebSocket)"
        );
    }
    let log = std::cell::RefCell::new(log);
    // Saturating: a duration beyond u64 microseconds never ends.
    let end_us = a.duration.map(|d| (d * 1e6) as u64);
    let end = serve(
        port,
        &mut fish,
        &stop,
        |t_ms, mode| {
            println!(
                "{}",
                json!({"robot": id, "t_ms": t_ms, "mode": mode.name()})
            );
            let _ = std::io::stdout().flush();
            if let Some(l) = log.borrow_mut().as_mut() {
                l.mode(t_ms, mode);
            }
        },
        |snap| {
            if let Some(l) = log.borrow_mut().as_mut() {
                l.tick(snap);
            }
            if end_us.is_some_and(|e| snap.now_us >= e) {
                stop.store(true, Ordering::Relaxed);
            }
        },
    );
    if let Some(l) = log.into_inner() {
        l.finish(&end)?;
    }
    let s = end.status;
    eprintln!(
        "robot {id}: {} commands, final mode {}, {} frames dropped",
        s.link.commands,
        s.mode.name(),
        s.decoder.errors()
    );
    Ok(())
}

//! `shoal control`: the host's real-time controller (shoal-control) pointed
//! at a pose feed and a radio: one scenario file, a camera (UDP pose feed or
//! an MCAP replay) and the fish's radio (one serial port with addressed
//! fish, or one port per fish). Everything is checked and opened before the
//! first command; Ctrl-C or SIGTERM stops every fish (STOP acknowledged,
//! retried) and closes the log. `--live [ADDR]` serves the log's channels
//! over the Foxglove WebSocket protocol while the loop runs.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use clap::Args;
use shoal_control::log::ControlLog;
use shoal_control::poses::{McapReplay, PoseFeedConfig, PoseSource, ReplaySpeed, UdpPoses};
use shoal_control::radio::{LinkRadio, RadioConfig};
use shoal_control::rt::{LoopConfig, run};
use shoal_control::trails::Trails;
use shoal_control::{
    Addressed, Controller, Event, FishPort, Frame, PosesSpec, Progress, RadioSpec, Scenario,
    Telemetry,
};
use shoal_link::live::{LiveAddr, LiveError};

use super::{CliError, CliResult};

/// Arguments of `shoal control`.
#[derive(Debug, Args)]
pub struct ControlArgs {
    /// The experiment: a scenario file (TOML; docs/control.md, examples in
    /// scenarios/control/).
    pub scenario: String,
    /// The radio: one serial device shared by every fish (addressed frames,
    /// the thesis's single radio), or `ADDR=DEVICE,ADDR=DEVICE,...` for one
    /// device per fish. Default: the scenario's `[radio]`.
    #[arg(long)]
    pub radio: Option<String>,
    /// The camera: `udp://HOST:PORT` (bind and receive the JSON pose
    /// datagrams of docs/control.md) or `mcap:FILE` (replay the camera
    /// observations of a log at their recorded times). Default: the
    /// scenario's `[poses]`.
    #[arg(long)]
    pub poses: Option<String>,
    /// Write the MCAP log (observations, commands, link events, loop
    /// timing) here; a hard kill loses at most its last half second.
    #[arg(
        short = 'o',
        long = "output",
        visible_alias = "log",
        value_name = "FILE"
    )]
    pub log: Option<String>,
    /// Live view: serve the log's channels over the Foxglove WebSocket
    /// protocol at ADDR (`PORT`, `HOST:PORT` or `HOST`; default
    /// 127.0.0.1:8765; port 0: any free port, printed), with or without
    /// `--log`.
    #[arg(
        long,
        num_args = 0..=1,
        default_missing_value = "127.0.0.1:8765",
        value_name = "ADDR"
    )]
    pub live: Option<String>,
    /// Write a PNG of the fish's (and the obstacle's) paths as the camera
    /// saw them here, when the run ends.
    #[arg(long, value_name = "FILE")]
    pub png: Option<String>,
    /// End after this many seconds (default: when the controller is done,
    /// the replay ends, or on SIGINT/SIGTERM).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Print the summary as JSON (no progress bar).
    #[arg(long)]
    pub json: bool,
    /// With `--json`: the loop's wall-clock statistics (`latency`,
    /// `jitter`, `cycle_time`, `controller_cost`, `duration_s`).
    #[arg(long, requires = "json")]
    pub timings: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Where the camera frames come from, from `--poses` or `[poses]`.
#[derive(Debug, Clone, PartialEq, Eq)]
enum PoseInput {
    Udp(String),
    Mcap(String),
}

/// Which devices reach the fish, from `--radio` or `[radio]`.
#[derive(Debug, Clone, PartialEq, Eq)]
enum RadioInput {
    Shared(String),
    PerFish(Vec<(u8, String)>),
}

/// `--poses` if given, else the scenario's `[poses]` (an MCAP path relative
/// to the scenario file).
fn pose_input(flag: Option<&str>, scenario: &Scenario, file: &str) -> CliResult<PoseInput> {
    if let Some(spec) = flag {
        if let Some(addr) = spec.strip_prefix("udp://") {
            return Ok(PoseInput::Udp(addr.to_string()));
        }
        if let Some(path) = spec.strip_prefix("mcap:") {
            return Ok(PoseInput::Mcap(path.to_string()));
        }
        return Err(CliError::Usage(format!(
            "--poses {spec:?}: use udp://HOST:PORT or mcap:FILE"
        )));
    }
    match &scenario.poses {
        Some(PosesSpec::Udp(a)) => Ok(PoseInput::Udp(a.clone())),
        Some(PosesSpec::Mcap(p)) => {
            let base = Path::new(file).parent().unwrap_or(Path::new(""));
            Ok(PoseInput::Mcap(base.join(p).display().to_string()))
        }
        None => Err(CliError::Usage(format!(
            "{file}: no camera: give --poses udp://HOST:PORT or mcap:FILE, or a [poses] table"
        ))),
    }
}

/// `--radio` if given, else the scenario's `[radio]`.
fn radio_input(flag: Option<&str>, scenario: &Scenario, file: &str) -> CliResult<RadioInput> {
    if let Some(spec) = flag {
        return Ok(match radio_ports(spec)? {
            None => RadioInput::Shared(spec.to_string()),
            Some(p) => RadioInput::PerFish(p),
        });
    }
    match &scenario.radio {
        Some(RadioSpec::Shared(d)) => Ok(RadioInput::Shared(d.clone())),
        Some(RadioSpec::PerFish(ports)) => Ok(RadioInput::PerFish(
            ports
                .iter()
                .map(|FishPort { address, device }| (*address, device.clone()))
                .collect(),
        )),
        None => Err(CliError::Usage(format!(
            "{file}: no radio: give --radio DEVICE or ADDR=DEVICE,..., or a [radio] table"
        ))),
    }
}

/// The scenario's controller as the loop drives it, watched on the way:
/// every frame goes into the trails (`--png`), and the progress bar counts
/// tasks (obstacle: `task_end` events) or elapsed time.
struct Watched<'a> {
    inner: &'a mut dyn Controller,
    trails: Option<&'a mut Trails>,
    bar: &'a indicatif::ProgressBar,
    by_tasks: bool,
    t0: Option<u64>,
    frames: u64,
}

impl Controller for Watched<'_> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn step(&mut self, frame: &Frame, link: &Telemetry, out: &mut Vec<Addressed>) -> Progress {
        if let Some(t) = self.trails.as_deref_mut() {
            t.record(frame);
        }
        let t0 = *self.t0.get_or_insert(frame.t_us);
        self.frames += 1;
        if !self.by_tasks && self.frames.is_multiple_of(25) {
            self.bar
                .set_position(frame.t_us.saturating_sub(t0) / 1_000_000);
        }
        self.inner.step(frame, link, out)
    }

    fn take_events(&mut self) -> Vec<Event> {
        let events = self.inner.take_events();
        for e in &events {
            if self.by_tasks && e.kind == "task_end" {
                self.bar.inc(1);
            }
            if matches!(
                e.kind.as_str(),
                "success" | "timeout" | "far_wall" | "end" | "return_failed"
            ) {
                self.bar.set_message(e.text.clone());
            }
        }
        events
    }

    fn summary(&self) -> serde_json::Value {
        self.inner.summary()
    }
}

/// The progress bar: tasks for the obstacle controller, seconds of
/// `--duration` otherwise (a counter of seconds without one).
fn progress_bar(
    scenario: &Scenario,
    duration: Option<f64>,
    hidden: bool,
) -> indicatif::ProgressBar {
    if hidden {
        return indicatif::ProgressBar::hidden();
    }
    let (bar, template) = match (&scenario.controller, duration) {
        (shoal_control::ControllerSpec::Obstacle(p), _) => (
            indicatif::ProgressBar::new(p.tasks as u64),
            "{elapsed_precise} [{bar:30}] task {pos}/{len} {msg}",
        ),
        (_, Some(d)) => (
            indicatif::ProgressBar::new(d.ceil() as u64),
            "{elapsed_precise} [{bar:30}] {pos}/{len} s {msg}",
        ),
        (_, None) => (
            indicatif::ProgressBar::no_length(),
            "{elapsed_precise} {pos} s {msg}",
        ),
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

fn usage(what: &str, e: impl std::fmt::Display) -> CliError {
    CliError::Usage(format!("{what}: {e}"))
}

fn radio_ports(spec: &str) -> CliResult<Option<Vec<(u8, String)>>> {
    if !spec.contains('=') {
        return Ok(None);
    }
    spec.split(',')
        .map(|item| {
            let (a, d) = item
                .split_once('=')
                .ok_or_else(|| CliError::Usage(format!("--radio {item:?}: use ADDR=DEVICE")))?;
            let addr: u8 = a
                .trim()
                .parse()
                .map_err(|_| CliError::Usage(format!("--radio {item:?}: bad address {a:?}")))?;
            Ok((addr, d.trim().to_string()))
        })
        .collect::<CliResult<Vec<_>>>()
        .map(Some)
}

fn pose_source(input: &PoseInput, fish: &[u8]) -> CliResult<Box<dyn PoseSource>> {
    match input {
        PoseInput::Udp(addr) => {
            let cfg = PoseFeedConfig {
                fish: Some(fish.to_vec()),
                ..PoseFeedConfig::default()
            };
            let src =
                UdpPoses::bind(&format!("udp://{addr}"), cfg).map_err(|e| usage("--poses", e))?;
            Ok(Box::new(src))
        }
        PoseInput::Mcap(path) => {
            let src = McapReplay::open(path, ReplaySpeed::Recorded { factor: 1.0 })
                .map_err(|e| usage("--poses", e))?;
            Ok(Box::new(src))
        }
    }
}

/// The loop report's wall-clock fields, in the JSON only with `--timings`.
const TIMINGS: [&str; 5] = [
    "latency",
    "jitter",
    "cycle_time",
    "controller_cost",
    "duration_s",
];

/// Runs `shoal control`.
pub fn run_control(a: ControlArgs) -> CliResult {
    let scenario = Scenario::load(&a.scenario).map_err(|e| CliError::Usage(e.to_string()))?;
    let fish = scenario.addresses();
    let mut controller: Box<dyn Controller> = scenario
        .controller()
        .map_err(|e| CliError::Usage(e.to_string()))?;
    let mut config = LoopConfig::at_rate(scenario.timing.rate_hz).map_err(|e| usage("rate", e))?;
    if let Some(d) = a.duration {
        if !(d.is_finite() && d > 0.0 && d <= 86_400.0) {
            return Err(CliError::Usage(format!(
                "--duration {d}: must be in (0, 86400] s"
            )));
        }
        config.max_duration = Some(Duration::from_secs_f64(d));
    }
    let mut rcfg = RadioConfig::new(scenario.timing.baud);
    rcfg.utilization = scenario.timing.utilization;
    let pose_in = pose_input(a.poses.as_deref(), &scenario, &a.scenario)?;
    let radio_in = radio_input(a.radio.as_deref(), &scenario, &a.scenario)?;
    rcfg.relay_phase = scenario
        .relay_phase(matches!(radio_in, RadioInput::Shared(_)))
        .map_err(|e| usage(&a.scenario, e))?;
    if let Some(p) = &a.png {
        check_writable("--png", p)?;
    }
    // Reserved before the loop (a read-only directory fails now), renamed
    // over the target when the picture is written.
    let png_out = a
        .png
        .as_deref()
        .map(|p| super::outfile::OutFile::reserve(Path::new(p)))
        .transpose()?;
    let live: Option<LiveAddr> = a
        .live
        .as_deref()
        .map(|s| {
            s.parse()
                .map_err(|e: LiveError| CliError::Usage(e.to_string()))
        })
        .transpose()?;
    // Everything that can fail is opened before anything moves: the pose
    // source, then the radio (a missing device is a one-line error), then
    // the log and the live view (a run that fails before it starts leaves
    // no log behind).
    let mut poses = pose_source(&pose_in, &fish)?;
    let mut radio = match &radio_in {
        RadioInput::Shared(dev) => LinkRadio::open_shared(dev, &fish, rcfg),
        RadioInput::PerFish(ports) => LinkRadio::open_per_fish(ports, rcfg),
    }
    // A device that cannot be opened, a log that cannot be created: runtime
    // errors (exit status 1).
    .map_err(|e| CliError::Core(format!("--radio: {e}")))?;
    let mut log = match (&a.log, &live) {
        (Some(p), _) => {
            Some(ControlLog::create(p).map_err(|e| CliError::Core(format!("--output: {e}")))?)
        }
        (None, Some(_)) => Some(ControlLog::without_file()),
        (None, None) => None,
    };
    let stop = Arc::new(AtomicBool::new(false));
    if let Err(e) = start(log.as_mut(), live.as_ref(), &stop) {
        if let Some(l) = log {
            let _ = l.discard();
        }
        return Err(e);
    }
    let mut trails = a.png.as_ref().map(|_| Trails::new(scenario.arena, &fish));
    let bar = progress_bar(&scenario, a.duration, a.json || a.quiet);
    let mut watched = Watched {
        inner: controller.as_mut(),
        trails: trails.as_mut(),
        bar: &bar,
        by_tasks: matches!(
            scenario.controller,
            shoal_control::ControllerSpec::Obstacle(_)
        ),
        t0: None,
        frames: 0,
    };
    let report = run(
        &mut watched,
        poses.as_mut(),
        &mut radio,
        &config,
        log.as_mut(),
        &stop,
    );
    bar.finish_and_clear();
    // A loop that could not start (its settings) leaves no log either.
    if report.is_err()
        && let Some(l) = log.take_if(|l| !l.is_finished())
    {
        let _ = l.discard();
    }
    // The picture is written whatever ended the run.
    if let (Some(out), Some(t)) = (png_out, &trails) {
        out.commit(&t.render_png(200.0)?)?;
    }
    let report = report.map_err(|e| match e {
        e @ shoal_control::rt::ControlIoError::Config { .. } => CliError::Usage(e.to_string()),
        e => e.into(),
    })?;
    let summary = serde_json::json!({
        "schema_version": 1,
        "scenario": a.scenario,
        "loop": report,
        "controller": controller.summary(),
    });
    if a.json {
        let mut summary = summary;
        if !a.timings
            && let Some(l) = summary.get_mut("loop").and_then(|l| l.as_object_mut())
        {
            for wall_clock in TIMINGS {
                l.remove(wall_clock);
            }
        }
        println!("{summary}");
    } else {
        println!(
            "{}: {} cycles, {:?}; latency p50 {} us, p99 {} us, max {} us; overruns {}",
            report.controller_name,
            report.cycles,
            report.end,
            report.latency.p50_us,
            report.latency.p99_us,
            report.latency.max_us,
            report.overruns
        );
        println!(
            "{}",
            serde_json::to_string_pretty(&summary["controller"]).unwrap_or_default()
        );
        if let Some(p) = &a.png {
            println!("PNG of the observed paths: {p}");
        }
    }
    Ok(())
}

/// What starts after the log is open: the live view (its address printed
/// on stderr) and the signal handlers (SIGINT or SIGTERM ends the loop,
/// which stops every fish and closes the log; a second signal exits at
/// once).
fn start(
    log: Option<&mut ControlLog>,
    live: Option<&LiveAddr>,
    stop: &Arc<AtomicBool>,
) -> CliResult {
    if let (Some(l), Some(addr)) = (log, live) {
        let port = l
            .serve_live(addr, "shoal control")
            .map_err(|e| CliError::Usage(e.to_string()))?;
        let host = match addr.host() {
            "0.0.0.0" => "127.0.0.1",
            "::" => "::1",
            h => h,
        };
        let host = if host.contains(':') {
            format!("[{host}]")
        } else {
            host.to_string()
        };
        eprintln!("live view: ws://{host}:{port} (Foxglove: open connection)");
    }
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(stop))
            .and_then(|_| signal_hook::flag::register(sig, Arc::clone(stop)))
            .map_err(|e| CliError::Core(format!("cannot handle signal {sig}: {e}")))?;
    }
    Ok(())
}

/// A file can be created at `path` (checked before anything moves; the
/// picture is written at the end).
fn check_writable(flag: &str, path: &str) -> CliResult {
    let p = Path::new(path);
    let dir = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(CliError::Usage(format!(
            "{flag} {path}: the directory {} does not exist",
            dir.display()
        )));
    }
    if p.is_dir() {
        return Err(CliError::Usage(format!("{flag} {path}: is a directory")));
    }
    Ok(())
}

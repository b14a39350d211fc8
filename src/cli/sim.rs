//! `shoal sim`: the simulated tank (crate `shoal-sim2d`).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use shoal_link::live::LiveAddr;
use shoal_sim2d::log::{LogMeta, SimLog};

use shoal_sim2d::scenario::{
    DEFAULT_DURATION, DEFAULT_SEED, OBSTACLE_DT, ObstacleScenario, SWIM_DEFAULTS, TURN_DEFAULTS,
};
use shoal_sim2d::serve::{RadioLayout, ServeConfig, ServeSummary, Server};
use shoal_sim2d::{Flow, FormationScenario, Kind, Monitor, RunOutput, Scenario};

use super::outfile::{self, OutFile};
use super::{CliError, CliResult};

/// How the served fish share the radio (`--radio`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RadioArg {
    /// One pseudo-terminal for every fish (addressed frames).
    Shared,
    /// One pseudo-terminal per fish.
    PerFish,
}

/// Arguments of `shoal sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// What to simulate.
    #[command(subcommand)]
    pub command: SimCommand,
}

/// The simulations: one subcommand each, with only the options it reads.
#[derive(Debug, clap::Subcommand)]
pub enum SimCommand {
    /// One fish swimming straight at a gait: its steady speed.
    Swim(SwimArgs),
    /// One fish turning at a gait: its radius and yaw rate.
    Turn(TurnArgs),
    /// The obstacle-removal game in the tank (thesis ch. 6, Table 6.3).
    Obstacle(ObstacleArgs),
    /// A diamond formation swimming forward, coupled over the radio (sec. 4.3).
    Formation(FormationArgs),
    /// Any scenario file (`.toml`, scenarios/); its settings live in the file.
    Run(FileArgs),
    /// Software in the loop: serve a shoal-control scenario file as the pool.
    #[command(after_long_help = SERVE_HELP)]
    Serve(ServeArgs),
    /// The `cargo run` demo: scenarios/default.toml, MCAP and PNG under target/shoal-sim/.
    Default(DefaultArgs),
    /// Fish agents: Couzin et al. 2002's collective states (swarm, torus,
    /// parallel) against delta r_o, or their hysteresis.
    States(super::sim_agents::StatesArgs),
    /// Fish agents: Couzin et al. 2005's effective leadership by informed
    /// agents (accuracy per group size and fraction informed).
    Informed(super::sim_agents::InformedArgs),
    /// Robots running the go-to controller lead fish agents across the
    /// tank: accuracy per fraction of robots.
    Leadership(super::sim_agents::LeadershipArgs),
}

/// The outputs of a simulation.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct Outputs {
    /// Print the summary as JSON (no progress bar).
    #[arg(long)]
    pub json: bool,
    /// Write the MCAP log here.
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<String>,
    /// Write the PNG render here.
    #[arg(long, value_name = "FILE")]
    pub png: Option<String>,
}

/// How a simulation is watched while it runs.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct WatchArgs {
    /// Pace the run to the wall clock.
    #[arg(long)]
    pub realtime: bool,
    /// Live view: serve the log's channels over the Foxglove WebSocket
    /// protocol at ADDR (`PORT`, `HOST:PORT`; default 127.0.0.1:8765; port
    /// 0: any free port, printed) while the run goes on, paced to the wall
    /// clock. In Foxglove: Open connection, Foxglove WebSocket,
    /// ws://HOST:PORT.
    #[arg(
        long,
        value_name = "ADDR",
        num_args = 0..=1,
        default_missing_value = "127.0.0.1:8765"
    )]
    pub live: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The seed and the physics step, which every simulation takes.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RunCommon {
    /// Master seed (default: the scenario's, 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Physics step, s (default: the scenario's).
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
}

/// `shoal sim swim` (defaults: `shoal_sim2d::scenario::SWIM_DEFAULTS`).
#[derive(Debug, Clone, clap::Args)]
pub struct SwimArgs {
    /// Frequency nu, Hz.
    #[arg(long, default_value_t = SWIM_DEFAULTS.freq, allow_negative_numbers = true)]
    pub freq: f64,
    /// Offset X, rad (> 0 turns right).
    #[arg(long, default_value_t = SWIM_DEFAULTS.offset, allow_negative_numbers = true)]
    pub offset: f64,
    /// Duration, s.
    #[arg(long, default_value_t = SWIM_DEFAULTS.duration, allow_negative_numbers = true)]
    pub duration: f64,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub run: RunCommon,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub out: Outputs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub watch: WatchArgs,
}

/// `shoal sim turn` (defaults: `shoal_sim2d::scenario::TURN_DEFAULTS`, Fig. 3.7).
#[derive(Debug, Clone, clap::Args)]
pub struct TurnArgs {
    /// Frequency nu, Hz.
    #[arg(long, default_value_t = TURN_DEFAULTS.freq, allow_negative_numbers = true)]
    pub freq: f64,
    /// Offset X, rad (> 0 turns right).
    #[arg(long, default_value_t = TURN_DEFAULTS.offset, allow_negative_numbers = true)]
    pub offset: f64,
    /// Duration, s.
    #[arg(long, default_value_t = TURN_DEFAULTS.duration, allow_negative_numbers = true)]
    pub duration: f64,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub run: RunCommon,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub out: Outputs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub watch: WatchArgs,
}

/// `shoal sim obstacle`.
#[derive(Debug, Clone, clap::Args)]
pub struct ObstacleArgs {
    /// Number of fish.
    #[arg(long, default_value_t = 5)]
    pub fish: usize,
    /// Obstacle 1, 2 or 3 (1.6, 2.0, 2.5 kg).
    #[arg(long, default_value_t = 1)]
    pub obstacle: u8,
    /// Number of tasks.
    #[arg(long, default_value_t = 100)]
    pub tasks: usize,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub run: RunCommon,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub out: Outputs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub watch: WatchArgs,
}

/// `shoal sim formation`.
#[derive(Debug, Clone, clap::Args)]
pub struct FormationArgs {
    /// Diamond column lengths, front first, e.g. `2,3,2` (default 2,3,2).
    #[arg(long, value_delimiter = ',')]
    pub diamond: Option<Vec<usize>>,
    /// Frequency nu, Hz (default 1.0).
    #[arg(long, allow_negative_numbers = true)]
    pub freq: Option<f64>,
    /// Coupling gain gamma, 1/s (default 1.5, as Fig. 4.6).
    #[arg(long, allow_negative_numbers = true)]
    pub gamma: Option<f64>,
    /// Bits of a turn the broadcast phase is quantized to, 1..=16.
    #[arg(long)]
    pub bits: Option<u32>,
    /// Radio latency, s.
    #[arg(long, allow_negative_numbers = true)]
    pub delay: Option<f64>,
    /// PHASE broadcasts per fish per second, Hz (default 5).
    #[arg(long, allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Time the coupling is switched on, s.
    #[arg(long, allow_negative_numbers = true)]
    pub coupling_start: Option<f64>,
    /// Run the formation without coupling (the control).
    #[arg(long)]
    pub uncoupled: bool,
    /// Tank length, m (default 10, a 2 m wide flume; 3 is the thesis tank,
    /// where the run ends at the far wall).
    #[arg(long, allow_negative_numbers = true)]
    pub tank_length: Option<f64>,
    /// Duration, s.
    #[arg(long, default_value_t = DURATION, allow_negative_numbers = true)]
    pub duration: f64,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub run: RunCommon,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub out: Outputs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub watch: WatchArgs,
}

/// `shoal sim run FILE`.
#[derive(Debug, Clone, clap::Args)]
pub struct FileArgs {
    /// The scenario file (TOML, scenarios/).
    pub file: String,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub run: RunCommon,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub out: Outputs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub watch: WatchArgs,
}

/// `shoal sim default`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct DefaultArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub watch: WatchArgs,
}

/// `shoal sim serve FILE`.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// A shoal-control scenario file (the one `shoal control` reads),
    /// served as the pool: the tank paced to the wall clock, every fish's
    /// on-board program behind pseudo-terminals (at the scenario's baud
    /// rate) and the overhead camera as UDP pose datagrams to `--poses-to`,
    /// until SIGINT/SIGTERM or `--duration`.
    pub scenario: String,
    /// Where the served camera's datagrams go: `udp://HOST:PORT` (the
    /// address `shoal control --poses` binds). Default: the scenario's
    /// `[poses] udp` (0.0.0.0 sent to as 127.0.0.1).
    #[arg(long, value_name = "udp://HOST:PORT")]
    pub poses_to: Option<String>,
    /// The served radio: one pty shared by every fish, or one per fish.
    /// Default: the kind of the scenario's `[radio]` (`shared` or
    /// `per_fish`), else shared.
    #[arg(long, value_enum)]
    pub radio: Option<RadioArg>,
    /// Also write the first line's JSON (the ptys, the `--radio` argument
    /// for `shoal control`) to this file once the tank is ready.
    #[arg(long, value_name = "FILE")]
    pub ready: Option<String>,
    /// A symlink at this path to the shared radio's pty (replaced if it is
    /// a symlink; removed at the end), so that `shoal control --radio PATH`
    /// can stay the same from run to run. The shared radio only.
    #[arg(long, value_name = "PATH", conflicts_with = "link_dir")]
    pub link: Option<String>,
    /// Symlinks DIR/fish-ADDR to each fish's pty. `--radio per-fish` only.
    #[arg(long, value_name = "DIR")]
    pub link_dir: Option<String>,
    /// Obstacle 1, 2 or 3 (an obstacle scenario; default 1).
    #[arg(long)]
    pub obstacle: Option<u8>,
    /// The fish's on-board coupling gain gamma, 1/s (a formation scenario).
    #[arg(long, allow_negative_numbers = true)]
    pub gamma: Option<f64>,
    /// PHASE broadcasts per fish per second, Hz (a formation scenario).
    #[arg(long, allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// No PHASE broadcasts, no on-board coupling (a formation scenario).
    #[arg(long)]
    pub uncoupled: bool,
    /// Wall-clock duration, s (default: until SIGINT/SIGTERM).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// The camera's noise seed (default 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Physics step, s (default 0.002).
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// The first line, the ptys, and the last, the summary, are JSON objects.
    #[arg(long)]
    pub json: bool,
    /// With `--json`: the summary's wall-clock fields (`wall_s`,
    /// `max_lag_ms`, `slipped_s`).
    #[arg(long, requires = "json")]
    pub timings: bool,
    /// Write the MCAP log here (the true poses, the camera and the host's
    /// commands, written at the end).
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<String>,
    /// Write the PNG render here.
    #[arg(long, value_name = "FILE")]
    pub png: Option<String>,
    /// Live view: serve the log's channels over the Foxglove WebSocket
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

/// The CLI's monitor: the progress bar, the wall-clock pacing, the log
/// written while the run goes on, and SIGINT/SIGTERM.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    realtime: bool,
    start: Instant,
    log: Option<SimLog<BufWriter<File>>>,
    /// Set by SIGINT or SIGTERM.
    stop: Arc<AtomicBool>,
    /// A failure of the log, which ends the run.
    failed: Option<shoal_sim2d::SimError>,
}

impl Monitor for Progress {
    fn tick(&mut self, out: &RunOutput, fraction: f64) -> Flow {
        if let Some(b) = &self.bar {
            b.set_position((fraction * 1000.0).round() as u64);
        }
        if let Some(log) = &mut self.log
            && let Err(e) = log.advance(out)
        {
            self.failed = Some(e);
            return Flow::Stop;
        }
        if self.realtime {
            let sim_time = out.frames.last().map_or(0.0, |f| f.t);
            let wall = self.start.elapsed().as_secs_f64();
            if sim_time > wall {
                std::thread::sleep(Duration::from_secs_f64(sim_time - wall));
            }
        }
        if self.stop.load(Ordering::Relaxed) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

/// SIGINT and SIGTERM set `stop`; a second one ends the process at once
/// (status 130).
fn stop_on_signals() -> CliResult<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&stop))
            .and_then(|_| signal_hook::flag::register(sig, Arc::clone(&stop)))
            .map_err(|e| CliError::Core(format!("cannot handle signal {sig}: {e}")))?;
    }
    Ok(stop)
}

/// `--live ADDR` parsed.
fn live_addr(live: Option<&str>) -> CliResult<Option<LiveAddr>> {
    live.map(|s| {
        s.parse::<LiveAddr>()
            .map_err(|e| CliError::Usage(e.to_string()))
    })
    .transpose()
}

fn check(name: &str, v: f64) -> CliResult<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(CliError::Usage(format!("--{name} must be finite")))
    }
}

/// Default duration of `sim formation`, s (a scenario file's).
const DURATION: f64 = DEFAULT_DURATION;

/// The seed, the physics step and the output paths given on the command
/// line, applied over a scenario's own; then the scenario is validated.
fn finish(mut s: Scenario, run: &RunCommon, out: &Outputs) -> CliResult<Scenario> {
    if let Some(seed) = run.seed {
        s.seed = seed;
    }
    if let Some(dt) = run.dt {
        s.dt = check("dt", dt)?;
    }
    if out.mcap.is_some() {
        s.output.mcap = out.mcap.clone();
    }
    if out.png.is_some() {
        s.output.png = out.png.clone();
    }
    s.validate().map_err(bad_input)?;
    Ok(s)
}

/// A scenario that does not parse or validate (a bad file or a bad option
/// value) is a usage error (exit status 2), with the file and line; a file
/// that cannot be read is a runtime error (1).
fn bad_input(e: shoal_sim2d::SimError) -> CliError {
    match e {
        e @ shoal_sim2d::SimError::Io { .. } => e.into(),
        e => CliError::Usage(e.to_string()),
    }
}

/// The scenario of `shoal sim swim` or `turn`.
fn single_scenario(
    kind: Kind,
    freq: f64,
    offset: f64,
    duration: f64,
    run: &RunCommon,
    out: &Outputs,
) -> CliResult<Scenario> {
    let s = Scenario::single(
        kind,
        check("freq", freq)?,
        check("offset", offset)?,
        check("duration", duration)?,
    );
    finish(s, run, out)
}

/// The scenario of `shoal sim obstacle`.
pub fn obstacle_scenario(a: &ObstacleArgs) -> CliResult<Scenario> {
    let cfg = ObstacleScenario {
        number: a.obstacle,
        fish: a.fish,
        tasks: a.tasks,
        ..ObstacleScenario::default()
    };
    let mut s = Scenario::obstacle(cfg, DEFAULT_SEED);
    s.dt = OBSTACLE_DT;
    finish(s, &a.run, &a.out)
}

/// The scenario of `shoal sim formation`.
pub fn formation_scenario(a: &FormationArgs) -> CliResult<Scenario> {
    let d = FormationScenario::default();
    let fs = FormationScenario {
        diamond: a.diamond.clone().unwrap_or(d.diamond),
        freq: check("freq", a.freq.unwrap_or(d.freq))?,
        gamma: check("gamma", a.gamma.unwrap_or(d.gamma))?,
        bits: a.bits.unwrap_or(d.bits),
        delay: check("delay", a.delay.unwrap_or(d.delay))?,
        rate: check("rate", a.rate.unwrap_or(d.rate))?,
        coupling_start: check(
            "coupling-start",
            a.coupling_start.unwrap_or(d.coupling_start),
        )?,
        coupling: !a.uncoupled,
        ..d
    };
    let mut s = Scenario::formation(fs, check("duration", a.duration)?, 1);
    if let (Some(l), Some(t)) = (a.tank_length, s.tank.as_mut()) {
        t.length = check("tank-length", l)?;
    }
    finish(s, &a.run, &a.out)
}

/// The scenario of `shoal sim run FILE`.
pub fn file_scenario(a: &FileArgs) -> CliResult<Scenario> {
    finish(Scenario::load(&a.file).map_err(bad_input)?, &a.run, &a.out)
}

/// How a run in the CLI is watched.
#[derive(Debug, Clone, Default)]
pub struct Watch {
    /// Pace the run to the wall clock.
    pub realtime: bool,
    /// No progress bar.
    pub quiet: bool,
    /// Serve a live view here (implies `realtime`).
    pub live: Option<LiveAddr>,
}

/// Runs a scenario with progress and pacing, writing its MCAP log as it
/// goes (flushed every simulated second, so a killed run leaves a readable
/// file) and serving the live view if asked; SIGINT/SIGTERM end it early
/// with its outputs written ([`CliError::Interrupted`]). Then writes the
/// PNG render.
pub fn execute(s: &Scenario, watch: &Watch) -> CliResult<RunOutput> {
    let stop = stop_on_signals()?;
    // The PNG is reserved first, then the log is created: a path that cannot
    // be written fails before the run and leaves no file.
    let png_out = match &s.output.png {
        Some(p) => Some(OutFile::reserve(Path::new(p))?),
        None => None,
    };
    let file = match &s.output.mcap {
        Some(p) => Some(BufWriter::new(
            File::create(p).map_err(|e| CliError::io(p.clone(), e))?,
        )),
        None => None,
    };
    let remove_log = || {
        if let Some(p) = &s.output.mcap {
            let _ = std::fs::remove_file(p);
        }
    };
    let log = if file.is_some() || watch.live.is_some() {
        match SimLog::new(file, watch.live.as_ref(), &LogMeta::of(s)) {
            Ok(l) => Some(l),
            Err(e) => {
                remove_log();
                return Err(e.into());
            }
        }
    } else {
        None
    };
    if let (Some(l), Some(a)) = (&log, &watch.live)
        && let Some(port) = l.live_port()
    {
        let host = match a.host() {
            "0.0.0.0" | "::" => "127.0.0.1",
            h => h,
        };
        eprintln!(
            "shoal: live view: ws://{host}:{port} (Foxglove: Open connection, Foxglove WebSocket)"
        );
    }
    let bar = if watch.quiet {
        None
    } else {
        let b = indicatif::ProgressBar::new(1000);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {percent:>3}% {elapsed} (eta {eta})")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(b)
    };
    let mut mon = Progress {
        bar,
        realtime: watch.realtime || watch.live.is_some(),
        start: Instant::now(),
        log,
        stop,
        failed: None,
    };
    let result = shoal_sim2d::run(s, &mut mon);
    if let Some(b) = &mon.bar {
        b.finish_and_clear();
    }
    let out = match (result, mon.failed.take()) {
        (Ok(out), None) => out,
        (Err(e), _) | (Ok(_), Some(e)) => {
            // A failed run leaves no log behind.
            drop(mon.log.take());
            remove_log();
            return Err(e.into());
        }
    };
    if let Some(log) = mon.log.take()
        && let Some(mut w) = log.finish(&out)?
        && let Some(p) = &s.output.mcap
    {
        w.flush().map_err(|e| CliError::io(p.clone(), e))?;
    }
    if let Some(f) = png_out {
        let png = shoal_sim2d::render::render_png(&out, 300.0)
            .map_err(CliError::from)
            .and_then(|png| f.commit(&png));
        if let Err(e) = png {
            remove_log();
            return Err(e);
        }
    }
    Ok(out)
}

/// Prints where the outputs went; an interrupted run is then an error
/// (status 130) after its outputs were written.
fn report_outputs(s: &Scenario, out: &RunOutput, quiet: bool) -> CliResult {
    if !quiet {
        for (what, p) in [
            ("MCAP log (open in Foxglove)", &s.output.mcap),
            ("PNG render", &s.output.png),
        ] {
            if let Some(p) = p {
                println!("{what}: {p}");
            }
        }
    }
    if out.summary.interrupted {
        return Err(CliError::Interrupted(format!(
            "interrupted at t = {:.2} s simulated; the outputs cover the run so far",
            out.summary.sim_time_s
        )));
    }
    Ok(())
}

fn print_summary(out: &RunOutput, json: bool) -> CliResult {
    for e in out.events.iter().filter(|e| e.kind == "warning") {
        eprintln!("shoal: warning: {}", e.text);
    }
    if json {
        println!("{}", super::json_pretty(&out.summary)?);
        return Ok(());
    }
    let s = &out.summary;
    println!(
        "{} (seed {}): {:.1} s simulated in {} steps",
        s.kind, s.seed, s.sim_time_s, s.steps
    );
    let show = |name: &str, v: Option<f64>, unit: &str| {
        if let Some(v) = v {
            println!("  {name:<18} {v:.4} {unit}");
        }
    };
    show("speed", s.speed_cm_s, "cm/s");
    show("camera speed", s.camera_speed_cm_s, "cm/s");
    show("radius", s.radius_cm, "cm");
    show("yaw rate", s.yaw_rate_rad_s, "rad/s");
    show("mean n_C", s.mean_n_c, "");
    show("mean n_B", s.mean_n_b, "");
    show("success rate", s.success_rate, "");
    show("mean task time", s.mean_task_time_s, "s");
    if let Some(sh) = &s.shoal {
        println!(
            "  {} fish agents, {} robots (fraction {:.3}, acceptance {})",
            sh.fish, sh.robots, sh.robot_fraction, sh.acceptance
        );
        if s.kind == "obstacle" {
            // Fish agents in the obstacle task (docs/fish-agents.md).
            show("polarisation", Some(sh.polarisation), "(end)");
            show("angular momentum", Some(sh.angular_momentum), "(end)");
            show(
                "fish fed",
                sh.arrived,
                "(mean fraction in the feeding area at a task's end)",
            );
        } else {
            show("polarisation", Some(sh.polarisation), "(last quarter)");
            show(
                "angular momentum",
                Some(sh.angular_momentum),
                "(last quarter)",
            );
            show("accuracy", sh.accuracy, "(cosine to the robots' target)");
            show("arrived", sh.arrived, "(fraction of fish)");
            show("lead time", sh.lead_time_s, "s");
            println!("  {:<18} {}", "robots done", sh.robots_done);
        }
    }
    if let Some(h) = &s.heading {
        println!(
            "  heading hold       target {:.1} deg, gain {} (Routh-Hurwitz critical gain {:.2}: beta {:.2}/s, kappa {:.3}/s), limit {} rad",
            h.target_deg, h.gain, h.critical_gain, h.beta, h.kappa, h.limit
        );
        show("initial error", Some(h.initial_error_deg), "deg");
        match h.settle_time_s {
            Some(t) => show("settle time", Some(t), "s (beat-averaged |error| < 5 deg)"),
            None => println!("  {:<18} never below 5 deg", "settle time"),
        }
        show(
            "final error",
            Some(h.final_error_deg),
            "deg (beat-averaged, last quarter)",
        );
        show(
            "max |error|",
            Some(h.final_max_abs_error_deg),
            "deg (beat-averaged, last quarter)",
        );
        show(
            "head swing",
            Some(h.final_raw_swing_deg),
            "deg peak to peak within beats (last quarter)",
        );
    }
    if let Some(f) = &s.formation {
        println!(
            "  diamond {:?}: {} fish, {} neighbour pairs",
            f.diamond, f.fish, f.pairs
        );
        show("antiphase error", Some(f.max_antiphase_error), "rad (end)");
        show("steady error", Some(f.steady_antiphase_error), "rad");
        match f.sync_time {
            Some(t) => show("sync time", Some(t), "s"),
            None => println!("  {:<18} not within {} rad", "sync time", f.tolerance),
        }
        show("model sync time", f.model_sync_time, "s");
        println!(
            "  radio              {} frames sent, {} received, {} lost, {} corrupt ({:.0} % air time)",
            f.radio.frames_sent,
            f.radio.frames_received,
            f.radio.deliveries_lost,
            f.radio.frames_corrupt,
            f.radio.utilization * 100.0
        );
        if f.ended_at_wall {
            println!("  ended at the far wall");
        }
    }
    if let Some(es) = &s.energy {
        println!("  energy (servo mechanical work; cost of transport = positive work / distance):");
        println!(
            "    {:>4} {:>9} {:>10} {:>10} {:>10} {:>10} {:>9}",
            "fish", "interval", "net W", "pos. W", "distance", "COT J/m", "COT"
        );
        for e in es {
            let opt = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.4}"));
            println!(
                "    {:>4} {:>8.2}s {:>10.4} {:>10.4} {:>9.3}m {:>10} {:>9}",
                e.fish,
                e.interval_s,
                e.mean_power_w,
                e.mean_positive_power_w,
                e.distance_m,
                opt(e.cost_of_transport_j_m),
                opt(e.cost_of_transport)
            );
        }
    }
    if let Some(p) = &s.phase_matching {
        print_phase_matching(p);
    }
    if let Some(fe) = &s.formation_energy {
        print!("{}", fe.table());
    }
    Ok(())
}

/// The phase-matching sweep's table and fit (text output).
fn print_phase_matching(p: &shoal_sim2d::phase_matching::PhaseMatchingSummary) {
    println!(
        "  f = {} Hz, U = {:.4} m/s ({}), L = {:.3} m, follower's left-right offset G = {} BL",
        p.freq_hz,
        p.tow_speed_m_s,
        if p.tow_speed_measured {
            "free-swimming speed, measured"
        } else {
            "given"
        },
        p.body_length_m,
        p.lateral_bl
    );
    println!(
        "  wake: drift {:+.4} m/s in the water, U_wake = {:.4} m/s; solo power {:.4} W ({})",
        p.wake_drift_m_s,
        p.wake_speed_m_s,
        p.solo_power_w,
        match p.power {
            shoal_sim2d::phase_matching::PowerMeasure::Net => "net power",
            shoal_sim2d::phase_matching::PowerMeasure::Positive => "positive power",
        }
    );
    println!(
        "    {:>7} {:>7} {:>9} {:>11} {:>9} {:>10} {:>8}",
        "d (BL)", "d (m)", "phi* rad", "unwrapped", "grid phi*", "min P/P0", "modul."
    );
    for r in &p.rows {
        println!(
            "    {:>7.3} {:>7.3} {:>9.3} {:>11.3} {:>9.3} {:>10.4} {:>8.4}",
            r.distance_bl,
            r.distance_m,
            r.optimal_phase_rad,
            r.optimal_phase_unwrapped_rad,
            r.grid_optimal_phase_rad,
            r.relative_min_power,
            r.modulation
        );
    }
    println!(
        "  fit phi* = a + b d: b = {:.3} rad/m ({:.3} rad/BL), a = {:.3} rad, R^2 = {:.4}",
        p.slope_rad_per_m, p.slope_rad_per_bl, p.intercept_rad, p.r_squared
    );
    println!(
        "  2 pi f / U_wake = {:.3} rad/m (b / that = {:.3}); 2 pi f / U = {:.3} rad/m",
        p.predicted_slope_rad_per_m, p.slope_ratio, p.tow_slope_rad_per_m
    );
}

/// The `--help` text of `shoal sim serve` (after the options).
const SERVE_HELP: &str = "\
Software in the loop (`shoal sim serve`): the tank stands in for the pool.

  shoal sim serve scenarios/control/goto.toml --poses-to udp://127.0.0.1:9870 [--radio shared|per-fish]
  shoal control scenarios/control/goto.toml --radio PTY --poses udp://127.0.0.1:9870

The first line names the pseudo-terminal(s) (with --json: one JSON object with
`radios` and `radio_arg`, the --radio argument of shoal control); the fish hear
the host at the scenario's [loop] baud. Between obstacle tasks the tank's
operator puts the obstacle back once every fish is 0.3 m behind it
(docs/sim2d.md, \"Software in the loop\"). SIGINT/SIGTERM ends it with a summary.";

fn radio_name(r: RadioLayout) -> &'static str {
    match r {
        RadioLayout::Shared => "shared",
        RadioLayout::PerFish => "per-fish",
    }
}

/// `shoal sim serve FILE ...`: software in the loop.
fn serve(a: &ServeArgs) -> CliResult {
    let file = a.scenario.as_str();
    let usage = |e: &dyn std::fmt::Display| CliError::Usage(e.to_string());
    let scenario = shoal_control::Scenario::load(file).map_err(|e| usage(&e))?;
    let poses = match (&a.poses_to, &scenario.poses) {
        (Some(p), _) => p.clone(),
        // The host binds the scenario's address; the tank sends to it
        // (a wildcard address is this machine).
        (None, Some(shoal_control::scenario::PosesSpec::Udp(addr))) => {
            let local = match addr.rsplit_once(':') {
                Some(("0.0.0.0", port)) => format!("127.0.0.1:{port}"),
                Some(("[::]", port)) => format!("[::1]:{port}"),
                _ => addr.clone(),
            };
            format!("udp://{local}")
        }
        (None, _) => {
            return Err(CliError::Usage(format!(
                "sim serve needs --poses-to udp://HOST:PORT ({file} has no [poses] udp)"
            )));
        }
    };
    let target = shoal_sim2d::serve::parse_udp_target(&poses).map_err(|e| usage(&e))?;
    let is_obstacle = matches!(
        scenario.controller,
        shoal_control::ControllerSpec::Obstacle(_)
    );
    if a.obstacle.is_some() && !is_obstacle {
        return Err(CliError::Usage(format!(
            "--obstacle applies to an obstacle scenario; {file} runs `{}`",
            scenario.controller.name()
        )));
    }
    let is_formation = matches!(
        scenario.controller,
        shoal_control::ControllerSpec::Formation(_)
    );
    if !is_formation && (a.gamma.is_some() || a.rate.is_some() || a.uncoupled) {
        return Err(CliError::Usage(format!(
            "--gamma, --rate and --uncoupled set a served formation's on-board coupling; {file} runs `{}`",
            scenario.controller.name()
        )));
    }
    let mut cfg = ServeConfig::new(target);
    if is_formation && !a.uncoupled {
        let d = shoal_sim2d::serve::Coupling::default();
        cfg.coupling = Some(shoal_sim2d::serve::Coupling {
            gamma: a.gamma.map_or(Ok(d.gamma), |g| check("gamma", g))?,
            rate: a.rate.map_or(Ok(d.rate), |r| check("rate", r))?,
        });
    }
    cfg.radio = match (a.radio, &scenario.radio) {
        (Some(RadioArg::PerFish), _) => RadioLayout::PerFish,
        (Some(RadioArg::Shared), _) => RadioLayout::Shared,
        (None, Some(shoal_control::scenario::RadioSpec::PerFish(_))) => RadioLayout::PerFish,
        (None, _) => RadioLayout::Shared,
    };
    if let Some(o) = a.obstacle {
        if !(1..=3).contains(&o) {
            return Err(CliError::Usage(format!("--obstacle {o}: use 1, 2 or 3")));
        }
        cfg.obstacle = o;
    }
    if let Some(seed) = a.seed {
        cfg.seed = seed;
    }
    if let Some(dt) = a.dt {
        cfg.dt = check("dt", dt)?;
    }
    if let Some(d) = a.duration {
        if !(d.is_finite() && d > 0.0 && d <= 86_400.0) {
            return Err(CliError::Usage(format!(
                "--duration {d}: must be in (0, 86400] s"
            )));
        }
        cfg.duration = Some(d);
    }
    if a.link.is_some() && cfg.radio == RadioLayout::PerFish {
        return Err(CliError::Usage(
            "--link names the shared radio's pty; with --radio per-fish use --link-dir".into(),
        ));
    }
    if a.link_dir.is_some() && cfg.radio == RadioLayout::Shared {
        return Err(CliError::Usage(
            "--link-dir makes one link per fish: it needs --radio per-fish".into(),
        ));
    }
    cfg.link = a.link.as_ref().map(Into::into);
    cfg.link_dir = a.link_dir.as_ref().map(Into::into);
    let live = live_addr(a.live.as_deref())?;
    cfg.record = a.mcap.is_some() || a.png.is_some() || live.is_some();
    // The output files are created now, so that a path that cannot be
    // written is an error before the tank starts.
    // Every output is checked before the tank starts: the files written at
    // the end (PNG) and the ready file are reserved, then the log created.
    let [png_out, ready_out] = outfile::reserve_all([
        a.png.as_deref().map(Path::new),
        a.ready.as_deref().map(Path::new),
    ])?;
    let log_file = match &a.mcap {
        Some(p) => Some(BufWriter::new(
            File::create(p).map_err(|e| CliError::io(p.clone(), e))?,
        )),
        None => None,
    };
    let remove_outputs = || {
        if let Some(p) = &a.mcap {
            let _ = std::fs::remove_file(p);
        }
    };
    let mut server = match Server::new(&scenario, cfg) {
        Ok(s) => s,
        Err(e) => {
            remove_outputs();
            return Err(bad_input(e));
        }
    };
    if log_file.is_some() || live.is_some() {
        let meta = LogMeta {
            scenario: format!("serve {}", scenario.controller.name()),
            seed: server.config().seed,
        };
        let attached = SimLog::new(log_file, live.as_ref(), &meta).and_then(|log| {
            let port = log.live_port();
            server.attach_log(log).map(|()| port)
        });
        match attached {
            Ok(Some(port)) => eprintln!(
                "shoal: live view: ws://{}:{port} (Foxglove: Open connection, Foxglove WebSocket)",
                live.as_ref().map_or("127.0.0.1", |l| match l.host() {
                    "0.0.0.0" | "::" => "127.0.0.1",
                    h => h,
                })
            ),
            Ok(None) => {}
            Err(e) => {
                remove_outputs();
                return Err(e.into());
            }
        }
    }
    let stop = stop_on_signals()?;
    let radio = radio_name(server.config().radio);
    let ready = serde_json::json!({
        "schema_version": super::SCHEMA_VERSION,
        "serve": "ready",
        "scenario": file,
        "controller": scenario.controller.name(),
        "radio": radio,
        "radios": server.radios(),
        "radio_arg": server.radio_arg(),
        "poses_to": format!("udp://{target}"),
        "baud": scenario.timing.baud,
        "rate_hz": scenario.timing.rate_hz,
        "dt": server.config().dt,
        "pid": std::process::id(),
    });
    if let Some(f) = ready_out {
        // Written whole, then renamed: a reader never sees half a file.
        f.commit(format!("{ready}\n").as_bytes())?;
    }
    if a.json {
        println!("{ready}");
    } else {
        println!(
            "shoal sim serve: {file} ({}, {} fish), radio {radio} at {} baud, camera {} Hz to udp://{target}",
            scenario.controller.name(),
            scenario.fish.len(),
            scenario.timing.baud,
            scenario.timing.rate_hz
        );
        for r in server.radios() {
            let fish: Vec<String> = r.fish.iter().map(u8::to_string).collect();
            match &r.link {
                Some(l) => println!(
                    "radio {} (link {}): fish {}",
                    r.path,
                    l.display(),
                    fish.join(", ")
                ),
                None => println!("radio {}: fish {}", r.path, fish.join(", ")),
            }
        }
        println!(
            "connect: shoal control {file} --radio {} --poses udp://{target}",
            server.radio_arg()
        );
    }
    let summary = server.run(&stop)?;
    if let Some(mut w) = server.finish_log()?
        && let Some(p) = &a.mcap
    {
        w.flush().map_err(|e| CliError::io(p.clone(), e))?;
    }
    if let (Some(out), Some(f)) = (server.output(), png_out) {
        let png = shoal_sim2d::render::render_png(&out, 300.0)?;
        f.commit(&png)?;
    }
    print_serve_summary(&summary, a.json, a.timings)
}

fn print_serve_summary(s: &ServeSummary, json: bool, timings: bool) -> CliResult {
    if json {
        let mut v = serde_json::to_value(s)?;
        if let Some(o) = v.as_object_mut() {
            o.insert("serve".into(), "summary".into());
            o.insert("schema_version".into(), super::SCHEMA_VERSION.into());
            if !timings {
                for wall_clock in ["wall_s", "max_lag_ms", "slipped_s"] {
                    o.remove(wall_clock);
                }
            }
        }
        println!("{v}");
        return Ok(());
    }
    println!(
        "served {:.1} s ({:?}): {:.1} s simulated in {} steps of {} s, max lag {:.1} ms, {} camera frames, {} operator resets",
        s.wall_s,
        s.end,
        s.sim_time_s,
        s.steps,
        s.dt,
        s.max_lag_ms,
        s.frames_sent,
        s.operator_resets
    );
    for f in &s.fish {
        println!(
            "  fish {}: {} (nu {:.3} Hz, X {:.3} rad), {} host frames, {} commands, at ({:.3}, {:.3})",
            f.address,
            f.mode,
            f.command.0,
            f.command.1,
            f.host_frames,
            f.commands,
            f.pose.x,
            f.pose.y
        );
    }
    for r in &s.radios {
        println!(
            "  radio {}: host {} bytes ({} frames), fish {} bytes, {} dropped",
            r.path, r.host_bytes, r.host_frames, r.fish_bytes, r.dropped
        );
    }
    if let Some(f) = &s.formation {
        println!(
            "  formation: {} neighbour pairs, antiphase error {:.4} rad at the end, {} PHASE frames used",
            f.pairs, f.max_antiphase_error, f.phases_used
        );
    }
    Ok(())
}

/// `shoal sim ...`.
pub fn run(a: SimArgs) -> CliResult {
    let (s, out, w) = match &a.command {
        SimCommand::Serve(a) => return serve(a),
        SimCommand::Default(d) => return default_demo(&watch(&d.watch, false)?),
        SimCommand::States(a) => return super::sim_agents::run_states(a),
        SimCommand::Informed(a) => return super::sim_agents::run_informed(a),
        SimCommand::Leadership(a) => return super::sim_agents::run_leadership(a),
        SimCommand::Swim(a) => (
            single_scenario(Kind::Swim, a.freq, a.offset, a.duration, &a.run, &a.out)?,
            &a.out,
            &a.watch,
        ),
        SimCommand::Turn(a) => (
            single_scenario(Kind::Turn, a.freq, a.offset, a.duration, &a.run, &a.out)?,
            &a.out,
            &a.watch,
        ),
        SimCommand::Obstacle(a) => (obstacle_scenario(a)?, &a.out, &a.watch),
        SimCommand::Formation(a) => (formation_scenario(a)?, &a.out, &a.watch),
        SimCommand::Run(a) => (file_scenario(a)?, &a.out, &a.watch),
    };
    if s.kind == Kind::PhaseMatching && (w.realtime || w.live.is_some()) {
        return Err(CliError::Usage(
            "kind = \"phase_matching\" is a sweep of many runs: it takes no --realtime or --live"
                .into(),
        ));
    }
    let result = execute(&s, &watch(w, out.json)?)?;
    print_summary(&result, out.json)?;
    report_outputs(&s, &result, out.json)
}

/// The `--realtime`, `--quiet` and `--live` options as a [`Watch`] (no
/// progress bar under `--json`).
fn watch(w: &WatchArgs, json: bool) -> CliResult<Watch> {
    Ok(Watch {
        realtime: w.realtime,
        quiet: w.quiet || json,
        live: live_addr(w.live.as_deref())?,
    })
}

/// The default scenario (`cargo run --release` with no arguments): five fish
/// with personalities removing obstacle 1, a short evolution that shows the
/// whole stack (CPGs, servos, hydrodynamics, camera, game model).
pub const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/default.toml");

/// Runs the default scenario and says where the MCAP and PNG went.
pub fn default_demo(watch: &Watch) -> CliResult {
    let mut s = Scenario::from_toml_str(DEFAULT_SCENARIO, "scenarios/default.toml")?;
    let dir = std::path::Path::new("target").join("shoal-sim");
    std::fs::create_dir_all(&dir).map_err(|e| CliError::io(dir.display().to_string(), e))?;
    let mcap = dir.join("default.mcap").display().to_string();
    let png = dir.join("default.png").display().to_string();
    s.output.mcap = Some(mcap.clone());
    s.output.png = Some(png.clone());
    println!("shoal: simulating the default scenario (scenarios/default.toml): 5 fish, obstacle 1");
    let out = execute(&s, watch)?;
    print_summary(&out, false)?;
    report_outputs(&s, &out, false)
}

//! `shoal sim`: the simulated tank (crate `shoal-sim2d`).

use std::time::{Duration, Instant};

use shoal_sim2d::scenario::ObstacleScenario;
use shoal_sim2d::{FormationScenario, Kind, Monitor, RunOutput, Scenario};

use super::{CliError, CliResult};

/// Arguments of `shoal sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// `swim`, `turn`, `obstacle`, `formation`, `default` (the `cargo run`
    /// demo), or a scenario file (`.toml`).
    pub target: String,
    /// Frequency nu, Hz (swim, turn: default 2.5; formation: 1.0).
    #[arg(long)]
    pub freq: Option<f64>,
    /// Offset X, rad (> 0 turns right) (swim, turn; default 0).
    #[arg(long)]
    pub offset: Option<f64>,
    /// Duration, s (swim, turn, formation; default 20).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Number of fish (obstacle; default 5).
    #[arg(long)]
    pub fish: Option<usize>,
    /// Obstacle 1, 2 or 3 (1.6, 2.0, 2.5 kg) (obstacle; default 1).
    #[arg(long)]
    pub obstacle: Option<u8>,
    /// Number of tasks (obstacle; default 100).
    #[arg(long)]
    pub tasks: Option<usize>,
    /// Diamond column lengths, front first, e.g. `2,3,2` (formation).
    #[arg(long, value_delimiter = ',')]
    pub diamond: Option<Vec<usize>>,
    /// Coupling gain gamma, 1/s (formation; 1.5 as Fig. 4.6).
    #[arg(long)]
    pub gamma: Option<f64>,
    /// Bits of a turn the broadcast phase is quantized to, 1..=16 (formation).
    #[arg(long)]
    pub bits: Option<u32>,
    /// Radio latency, s (formation).
    #[arg(long)]
    pub delay: Option<f64>,
    /// PHASE broadcasts per fish per second, Hz (formation).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Time the coupling is switched on, s (formation).
    #[arg(long)]
    pub coupling_start: Option<f64>,
    /// Run the formation without coupling (the control).
    #[arg(long)]
    pub uncoupled: bool,
    /// Tank length, m (formation: default 10, a 2 m wide flume; 3 is the
    /// thesis tank, where the run ends at the far wall).
    #[arg(long)]
    pub tank_length: Option<f64>,
    /// Master seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Physics step, s.
    #[arg(long)]
    pub dt: Option<f64>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the MCAP log here.
    #[arg(long)]
    pub mcap: Option<String>,
    /// Write the PNG render here.
    #[arg(long)]
    pub png: Option<String>,
    /// Pace the run to the wall clock.
    #[arg(long)]
    pub realtime: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

struct Progress {
    bar: Option<indicatif::ProgressBar>,
    realtime: bool,
    start: Instant,
}

impl Monitor for Progress {
    fn tick(&mut self, sim_time: f64, fraction: f64) {
        if let Some(b) = &self.bar {
            b.set_position((fraction * 1000.0).round() as u64);
        }
        if self.realtime {
            let wall = self.start.elapsed().as_secs_f64();
            if sim_time > wall {
                std::thread::sleep(Duration::from_secs_f64(sim_time - wall));
            }
        }
    }
}

fn core(e: shoal_sim2d::SimError) -> CliError {
    CliError::Core(e.to_string())
}

fn check(name: &str, v: f64) -> CliResult<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(CliError::Usage(format!("--{name} must be finite")))
    }
}

/// Default duration of `sim swim`, `turn` and `formation`, s.
const DURATION: f64 = 20.0;

/// The targets that read each option; an option given to any other target
/// is an error rather than silently ignored. `file` stands for a scenario
/// file (`.toml`), whose options live in the file except these overrides.
fn readers(a: &SimArgs) -> Vec<(&'static str, &'static [&'static str])> {
    const SINGLE: &[&str] = &["swim", "turn"];
    const MOVING: &[&str] = &["swim", "turn", "formation"];
    const OBSTACLE: &[&str] = &["obstacle"];
    const FORMATION: &[&str] = &["formation"];
    const RUNS: &[&str] = &["swim", "turn", "obstacle", "formation", "file"];
    const EVERY: &[&str] = &["swim", "turn", "obstacle", "formation", "file", "default"];
    [
        (a.freq.is_some(), "freq", MOVING),
        (a.offset.is_some(), "offset", SINGLE),
        (a.duration.is_some(), "duration", MOVING),
        (a.fish.is_some(), "fish", OBSTACLE),
        (a.obstacle.is_some(), "obstacle", OBSTACLE),
        (a.tasks.is_some(), "tasks", OBSTACLE),
        (a.diamond.is_some(), "diamond", FORMATION),
        (a.gamma.is_some(), "gamma", FORMATION),
        (a.bits.is_some(), "bits", FORMATION),
        (a.delay.is_some(), "delay", FORMATION),
        (a.rate.is_some(), "rate", FORMATION),
        (a.coupling_start.is_some(), "coupling-start", FORMATION),
        (a.uncoupled, "uncoupled", FORMATION),
        (a.tank_length.is_some(), "tank-length", FORMATION),
        (a.seed.is_some(), "seed", RUNS),
        (a.dt.is_some(), "dt", RUNS),
        (a.json, "json", RUNS),
        (a.mcap.is_some(), "mcap", RUNS),
        (a.png.is_some(), "png", RUNS),
        (a.realtime, "realtime", EVERY),
        (a.quiet, "quiet", EVERY),
    ]
    .into_iter()
    .filter(|(given, _, _)| *given)
    .map(|(_, name, targets)| (name, targets))
    .collect()
}

/// An option that the target does not read is a usage error naming it.
fn check_applicable(a: &SimArgs) -> CliResult {
    let target = match a.target.as_str() {
        t if t.ends_with(".toml") => "file",
        t @ ("swim" | "turn" | "obstacle" | "formation" | "default") => t,
        // Unknown targets are reported by `scenario`.
        _ => return Ok(()),
    };
    for (name, targets) in readers(a) {
        if !targets.contains(&target) {
            let hint = if target == "file" || target == "default" {
                " (set it in the scenario file)"
            } else {
                ""
            };
            return Err(CliError::Usage(format!(
                "--{name} does not apply to `sim {}`{hint}; it is read by: {}",
                a.target,
                targets.join(", ").replace("file", "a scenario file")
            )));
        }
    }
    Ok(())
}

/// Builds the scenario the arguments describe.
pub fn scenario(a: &SimArgs) -> CliResult<Scenario> {
    let mut s = match a.target.as_str() {
        "swim" | "turn" => {
            let kind = if a.target == "swim" {
                Kind::Swim
            } else {
                Kind::Turn
            };
            Scenario::single(
                kind,
                check("freq", a.freq.unwrap_or(2.5))?,
                check("offset", a.offset.unwrap_or(0.0))?,
                check("duration", a.duration.unwrap_or(DURATION))?,
            )
        }
        "obstacle" => {
            let cfg = ObstacleScenario {
                number: a.obstacle.unwrap_or(1),
                fish: a.fish.unwrap_or(5),
                tasks: a.tasks.unwrap_or(100),
                ..ObstacleScenario::default()
            };
            let mut s = Scenario::obstacle(cfg, 1);
            s.dt = 2e-3;
            s
        }
        "formation" => {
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
            let mut s =
                Scenario::formation(fs, check("duration", a.duration.unwrap_or(DURATION))?, 1);
            if let (Some(l), Some(t)) = (a.tank_length, s.tank.as_mut()) {
                t.length = check("tank-length", l)?;
            }
            s
        }
        path if path.ends_with(".toml") => Scenario::load(path).map_err(core)?,
        other => {
            return Err(CliError::Usage(format!(
                "unknown simulation `{other}` (swim, turn, obstacle, formation or a .toml file)"
            )));
        }
    };
    if let Some(seed) = a.seed {
        s.seed = seed;
    }
    if let Some(dt) = a.dt {
        s.dt = check("dt", dt)?;
    }
    if a.mcap.is_some() {
        s.output.mcap = a.mcap.clone();
    }
    if a.png.is_some() {
        s.output.png = a.png.clone();
    }
    s.validate().map_err(core)?;
    Ok(s)
}

/// Runs a scenario with progress and pacing, then writes its outputs.
pub fn execute(s: &Scenario, realtime: bool, quiet: bool) -> CliResult<RunOutput> {
    let bar = if quiet {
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
        realtime,
        start: Instant::now(),
    };
    let out = shoal_sim2d::run(s, &mut mon).map_err(core)?;
    if let Some(b) = &mon.bar {
        b.finish_and_clear();
    }
    if let Some(p) = &s.output.mcap {
        shoal_sim2d::log::write_mcap_file(&out, p).map_err(core)?;
    }
    if let Some(p) = &s.output.png {
        let png = shoal_sim2d::render::render_png(&out, 300.0).map_err(core)?;
        std::fs::write(p, png).map_err(|e| CliError::io(p.clone(), e))?;
    }
    Ok(out)
}

fn print_summary(out: &RunOutput, json: bool) -> CliResult {
    for e in out.events.iter().filter(|e| e.kind == "warning") {
        eprintln!("shoal: warning: {}", e.text);
    }
    if json {
        let t = serde_json::to_string_pretty(&out.summary)
            .map_err(|e| CliError::Core(e.to_string()))?;
        println!("{t}");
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
    Ok(())
}

/// `shoal sim ...`.
pub fn run(a: SimArgs) -> CliResult {
    check_applicable(&a)?;
    if a.target == "default" {
        return default_demo(a.realtime, a.quiet);
    }
    let s = scenario(&a)?;
    let out = execute(&s, a.realtime, a.quiet || a.json)?;
    print_summary(&out, a.json)?;
    if !a.json {
        for (what, p) in [("MCAP log", &s.output.mcap), ("PNG render", &s.output.png)] {
            if let Some(p) = p {
                println!("{what}: {p}");
            }
        }
    }
    Ok(())
}

/// The default scenario (`cargo run --release` with no arguments): five fish
/// with personalities removing obstacle 1, a short evolution that shows the
/// whole stack (CPGs, servos, hydrodynamics, camera, game model).
pub const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/default.toml");

/// Runs the default scenario and says where the MCAP and PNG went
/// (`realtime` paces it to the wall clock, `quiet` hides the progress bar).
pub fn default_demo(realtime: bool, quiet: bool) -> CliResult {
    let mut s =
        Scenario::from_toml_str(DEFAULT_SCENARIO, "scenarios/default.toml").map_err(core)?;
    let dir = std::path::Path::new("target").join("shoal-sim");
    std::fs::create_dir_all(&dir).map_err(|e| CliError::io(dir.display().to_string(), e))?;
    let mcap = dir.join("default.mcap").display().to_string();
    let png = dir.join("default.png").display().to_string();
    s.output.mcap = Some(mcap.clone());
    s.output.png = Some(png.clone());
    println!("shoal: simulating the default scenario (scenarios/default.toml): 5 fish, obstacle 1");
    let out = execute(&s, realtime, quiet)?;
    print_summary(&out, false)?;
    println!("MCAP log (open in Foxglove): {mcap}");
    println!("PNG render: {png}");
    Ok(())
}

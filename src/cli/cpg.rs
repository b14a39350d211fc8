//! `shoal cpg`: run a CPG (the linear one of thesis eqs. 3.5-3.8 or
//! Ijspeert's, eqs. 3.16-3.19) under given commands or a command schedule
//! and write CSV `t,theta1,...,thetaN`; and the default demo of
//! `cargo run --release` (the Fig. 3.5 behaviour sequence).

use std::io::Write;
use std::path::PathBuf;

use clap::ValueEnum;
use shoal_cpg::dynamic::{self, DynCommand, Model, Schedule};
use shoal_cpg::{Gains, IjspeertParams, Integrator, SpeedTable, TransitionLayer};

use super::{CliError, CliResult};

/// CPG model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// The partially linearized CPG (thesis eqs. 3.5-3.8, stable sign of 3.3).
    Linear,
    /// Ijspeert's CPG (thesis eqs. 3.16-3.19), integrated with RK4.
    Ijspeert,
}

/// Stepper of the linear CPG.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Exact discretization (closed form; default).
    Exact,
    /// Classical fourth-order Runge-Kutta.
    Rk4,
}

/// Run a CPG under given commands and print CSV `t,theta1,...,thetaN`.
///
/// The CPG starts from the zero state. Without `--schedule` one command
/// holds for the whole run: `--freq`, and `--amplitudes`, `--biases`,
/// `--offsets` (comma-separated lists; negative numbers are fine, e.g.
/// `--biases=-0.7,-1.6`). For 3 joints, missing amplitudes/biases come from
/// the transition layer's speed table at `--freq` and missing offsets from
/// the direction controller (`--direction X`: X_1 = X_2 = X, X_3 = 0).
#[derive(Debug, clap::Args)]
#[command(after_help = "\
The CPG starts from the zero state; output: CSV `t,theta1,...,thetaN` with t = k dt, k = 0..=floor(duration/dt).
Lists are comma-separated and may hold negative numbers (`--biases=-0.7,-1.6` or `--biases -0.7,-1.6`).
For 3 joints, missing --amplitudes/--biases come from the speed table at --freq (0.5-3.0 Hz) and
missing --offsets from --direction X (X_1 = X_2 = X, X_3 = 0; default 0).
Schedule file: [[command]] entries with t (first at 0), freq, and optional amplitudes, biases,
offsets or direction, clamp; an entry applies from the first sample time >= t (docs/cpg.md).
Example: shoal cpg --model linear --freq 1.0 --amplitudes 0.5,0.5,0.5 --biases=-0.7,-1.6 --offsets 0,0,0 --duration 5 --dt 0.001")]
pub struct CpgArgs {
    /// Print the Fig. 3.5 behaviour-sequence demo (transition layer -> linear
    /// CPG) instead of CSV; it takes no other option.
    #[arg(long, conflicts_with_all = ["model", "method", "freq", "amplitudes", "biases", "offsets", "direction", "clamp", "schedule", "speed_table", "duration", "dt", "alpha", "beta", "mu", "a_r", "a_x", "coupling", "output"])]
    pub demo: bool,
    /// CPG model.
    #[arg(long, value_enum, default_value = "linear")]
    pub model: ModelArg,
    /// Stepper of the linear model [default: exact] (Ijspeert's model is always RK4).
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// Desired frequency nu in Hz (Ijspeert: omega_i = 2 pi nu).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub freq: f64,
    /// Desired amplitudes R_1,...,R_N in rad (N >= 2 joints).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub amplitudes: Option<Vec<f64>>,
    /// Phase biases varphi_12,...,varphi_1N in rad (desired phi_j - phi_1).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub biases: Option<Vec<f64>>,
    /// Desired offsets X_1,...,X_N in rad.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub offsets: Option<Vec<f64>>,
    /// Direction command X in rad (3 joints; > 0 turns right), instead of --offsets.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "offsets")]
    pub direction: Option<f64>,
    /// Clamp an out-of-range speed/direction command into range (reported on stderr) instead of failing.
    #[arg(long)]
    pub clamp: bool,
    /// Command schedule (TOML, `[[command]]` entries with t, freq, ...; see docs/cpg.md); replaces the single command.
    #[arg(long, conflicts_with_all = ["freq", "amplitudes", "biases", "offsets", "direction", "clamp"])]
    pub schedule: Option<PathBuf>,
    /// Speed table of the transition layer (TOML or JSON); default: the shipped table.
    #[arg(long)]
    pub speed_table: Option<PathBuf>,
    /// Duration of the run in s.
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    pub duration: f64,
    /// Time step in s (the firmware runs at 0.02).
    #[arg(long, default_value_t = 0.001, allow_hyphen_values = true)]
    pub dt: f64,
    /// Override alpha (1/s; default 11.68 nu, eq. 3.11). Linear model only.
    #[arg(long, allow_hyphen_values = true)]
    pub alpha: Option<f64>,
    /// Override beta (1/s; default 11.68 nu, eq. 3.12). Linear model only.
    #[arg(long, allow_hyphen_values = true)]
    pub beta: Option<f64>,
    /// Override mu (1/s; default 5.84 nu, eq. 3.13). Linear model only.
    #[arg(long, allow_hyphen_values = true)]
    pub mu: Option<f64>,
    /// Ijspeert's amplitude gain a_r (rad/s; default 20).
    #[arg(long, allow_hyphen_values = true)]
    pub a_r: Option<f64>,
    /// Ijspeert's offset gain a_x (rad/s; default 20).
    #[arg(long, allow_hyphen_values = true)]
    pub a_x: Option<f64>,
    /// Ijspeert's coupling weight w_ij (1/s; default 5).
    #[arg(long, allow_hyphen_values = true)]
    pub coupling: Option<f64>,
    /// Write the CSV to this file instead of stdout.
    #[arg(long, short = 'o')]
    pub output: Option<PathBuf>,
}

fn core(e: shoal_cpg::CpgError) -> CliError {
    CliError::Core(e.to_string())
}

fn model_of(args: &CpgArgs) -> CliResult<Model> {
    match args.model {
        ModelArg::Linear => {
            if args.a_r.is_some() || args.a_x.is_some() || args.coupling.is_some() {
                return Err(CliError::Usage(
                    "--a-r, --a-x and --coupling apply to --model ijspeert only".into(),
                ));
            }
            let integrator = match args.method {
                None | Some(MethodArg::Exact) => Integrator::Exact,
                Some(MethodArg::Rk4) => Integrator::Rk4,
            };
            Ok(Model::Linear {
                integrator,
                gains: Gains {
                    alpha: args.alpha,
                    beta: args.beta,
                    mu: args.mu,
                },
            })
        }
        ModelArg::Ijspeert => {
            if args.alpha.is_some() || args.beta.is_some() || args.mu.is_some() {
                return Err(CliError::Usage(
                    "--alpha, --beta and --mu apply to --model linear only".into(),
                ));
            }
            if args.method == Some(MethodArg::Exact) {
                return Err(CliError::Usage(
                    "--method exact is not available for --model ijspeert (it is nonlinear; RK4 is used)".into(),
                ));
            }
            let d = IjspeertParams::<f64>::default();
            let p = IjspeertParams {
                a_r: args.a_r.unwrap_or(d.a_r),
                a_x: args.a_x.unwrap_or(d.a_x),
                w: args.coupling.unwrap_or(d.w),
            };
            p.validate().map_err(core)?;
            Ok(Model::Ijspeert(p))
        }
    }
}

fn layer_of(args: &CpgArgs) -> CliResult<TransitionLayer<f64>> {
    let table = match &args.speed_table {
        Some(p) => SpeedTable::load(p).map_err(core)?,
        None => SpeedTable::thesis(),
    };
    Ok(TransitionLayer::new(table))
}

fn single_command(args: &CpgArgs, layer: &TransitionLayer<f64>) -> CliResult<DynCommand> {
    let n = args
        .amplitudes
        .as_ref()
        .map(Vec::len)
        .or(args.offsets.as_ref().map(Vec::len))
        .or(args.biases.as_ref().map(|b| b.len() + 1))
        .unwrap_or(3);
    if n < 2 {
        return Err(core(shoal_cpg::CpgError::TooFewJoints(n)));
    }
    let needs_layer = args.amplitudes.is_none() || args.biases.is_none();
    if n != 3 && (needs_layer || args.direction.is_some()) {
        return Err(CliError::Usage(format!(
            "with {n} joints give --amplitudes, --biases and --offsets (the transition layer drives 3 joints)"
        )));
    }
    let x = args.direction.unwrap_or(0.0);
    let (freq, table_cmd) = if needs_layer || args.direction.is_some() {
        let (c, clamp) = if args.clamp {
            layer.command_clamped(args.freq, x).map_err(core)?
        } else if needs_layer {
            (
                layer.command(args.freq, x).map_err(core)?,
                Default::default(),
            )
        } else {
            // Only the direction controller: check X alone.
            let m = layer.max_direction();
            if !x.is_finite() || x.abs() > m {
                return Err(CliError::Usage(format!(
                    "--direction {x} is outside [-{m}, {m}] rad (use --clamp to clamp it)"
                )));
            }
            let c = shoal_cpg::Command::new(args.freq.max(0.0), [0.0; 3], [x, x, 0.0], &[0.0, 0.0])
                .map_err(core)?;
            (c, Default::default())
        };
        report_clamp(0.0, &clamp);
        let f = if clamp.freq.is_some() {
            c.freq()
        } else {
            args.freq
        };
        (f, Some(c))
    } else {
        (args.freq, None)
    };
    let from_table = |f: fn(&shoal_cpg::Command<f64, 3>) -> Vec<f64>| {
        table_cmd.as_ref().map(f).unwrap_or_default()
    };
    let amplitudes = args
        .amplitudes
        .clone()
        .unwrap_or_else(|| from_table(|c| c.amplitudes().to_vec()));
    let biases = args
        .biases
        .clone()
        .unwrap_or_else(|| from_table(|c| vec![c.bias(0, 1), c.bias(0, 2)]));
    let offsets = match &args.offsets {
        Some(o) => o.clone(),
        None if n == 3 => from_table(|c| c.offsets().to_vec()),
        None => vec![0.0; n],
    };
    DynCommand::new(freq, amplitudes, offsets, biases).map_err(core)
}

fn report_clamp(t: f64, clamp: &shoal_cpg::Clamp<f64>) {
    if let Some(f) = clamp.freq {
        eprintln!(
            "shoal: warning: command at t = {t} s: frequency {f} Hz clamped into the speed table's range"
        );
    }
    if let Some(x) = clamp.direction {
        eprintln!("shoal: warning: command at t = {t} s: direction {x} rad clamped into range");
    }
}

/// Runs `shoal cpg`.
pub fn run(args: CpgArgs) -> CliResult {
    if args.demo {
        return default_demo();
    }
    let model = model_of(&args)?;
    let layer = layer_of(&args)?;
    let schedule = match &args.schedule {
        Some(path) => {
            let s = Schedule::load(path, &layer).map_err(core)?;
            for e in s.entries() {
                report_clamp(e.t, &e.clamp);
            }
            s
        }
        None => Schedule::constant(single_command(&args, &layer)?).map_err(core)?,
    };
    let sim = dynamic::simulate(&model, &schedule, args.duration, args.dt).map_err(core)?;
    match &args.output {
        Some(path) => {
            let file = std::fs::File::create(path)
                .map_err(|e| CliError::io(path.display().to_string(), e))?;
            let mut w = std::io::BufWriter::new(file);
            dynamic::write_csv(&sim, &mut w)
                .and_then(|_| w.flush())
                .map_err(|e| CliError::io(path.display().to_string(), e))
        }
        None => {
            let stdout = std::io::stdout();
            let mut w = std::io::BufWriter::new(stdout.lock());
            match dynamic::write_csv(&sim, &mut w).and_then(|_| w.flush()) {
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
                other => other.map_err(|e| CliError::io("<stdout>", e)),
            }
        }
    }
}

/// Writes to stdout; a closed pipe (e.g. `| head`) is not an error.
fn write_stdout(bytes: &[u8]) -> CliResult {
    let mut w = std::io::stdout().lock();
    match w.write_all(bytes).and_then(|_| w.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.map_err(|e| CliError::io("<stdout>", e)),
    }
}

/// Wraps an angle into (-pi, pi].
fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let mut w = a.rem_euclid(t);
    if w > std::f64::consts::PI {
        w -= t;
    }
    w
}

/// The default job until the simulator exists: runs the Fig. 3.5 behaviour
/// sequence (fast forward, slow forward, gentle left, sharp right) through
/// the transition layer and the exact linear CPG at 1 ms, and prints what
/// each segment commanded and what the CPG reached, plus the continuity of
/// theta and theta' at the transitions.
pub fn default_demo() -> CliResult {
    let mut out = String::new();
    macro_rules! say {
        () => {
            out.push('\n')
        };
        ($($arg:tt)*) => {{
            out.push_str(&format!($($arg)*));
            out.push('\n');
        }};
    }
    let layer = TransitionLayer::<f64>::default();
    let schedule = Schedule::fig_3_5(&layer).map_err(core)?;
    let dt = 1e-3;
    let entries = schedule.entries();
    let mut cpg = dynamic::new_dyn(&Model::linear(), &entries[0].command).map_err(core)?;
    say!("shoal: the locomotion controller of one robotic fish (thesis ch. 3)");
    say!(
        "Fig. 3.5 sequence: transition layer -> linear CPG (exact stepper, dt = 1 ms), zero initial state"
    );
    say!();
    say!(
        "{:>5}  {:<13} {:>5} {:>5} | commanded: {:<20} {:<16} | reached at segment end: {:<20} {:<16} {:<22} {:>6}",
        "t/s",
        "behaviour",
        "nu",
        "X",
        "R",
        "biases",
        "r",
        "phi_j - phi_1",
        "x (offsets)",
        "f/Hz"
    );
    let steps_per_segment = 4000;
    let mut prev = cpg.theta();
    let mut prev_rate = cpg.theta_dot();
    let (mut max_jump, mut max_rate_jump_switch, mut max_rate_jump_other) =
        (0.0f64, 0.0f64, 0.0f64);
    for (k, (t0, nu, x, name)) in Schedule::FIG_3_5.iter().enumerate() {
        let cmd = &entries[k].command;
        if k > 0 {
            cpg.set_command(cmd).map_err(core)?;
        }
        for s in 0..steps_per_segment {
            cpg.step(dt).map_err(core)?;
            let th = cpg.theta();
            let rate = cpg.theta_dot();
            for i in 0..3 {
                max_jump = max_jump.max((th[i] - prev[i]).abs());
                let dj = (rate[i] - prev_rate[i]).abs();
                if s == 0 && k > 0 {
                    max_rate_jump_switch = max_rate_jump_switch.max(dj);
                } else {
                    max_rate_jump_other = max_rate_jump_other.max(dj);
                }
            }
            prev = th;
            prev_rate = rate;
        }
        let st = cpg.state();
        say!(
            "{:>5.1}  {:<13} {:>5.2} {:>+5.2} | commanded: ({:.2}, {:.2}, {:.2})   ({:+.2}, {:+.2})   | reached at segment end: ({:.2}, {:.2}, {:.2})   ({:+.2}, {:+.2})   ({:+.2}, {:+.2}, {:+.2})   {:>6.3}",
            t0,
            name,
            nu,
            x,
            cmd.amplitudes[0],
            cmd.amplitudes[1],
            cmd.amplitudes[2],
            cmd.biases[0],
            cmd.biases[1],
            st.r[0],
            st.r[1],
            st.r[2],
            wrap(st.phi[1] - st.phi[0]),
            wrap(st.phi[2] - st.phi[0]),
            st.x[0],
            st.x[1],
            st.x[2],
            st.dphi[0] / std::f64::consts::TAU,
        );
    }
    say!();
    say!(
        "continuity: max |theta(t+dt) - theta(t)| = {max_jump:.4} rad over the run; max |theta'(t+dt) - theta'(t)| = {max_rate_jump_switch:.4} rad/s at the 3 transitions vs {max_rate_jump_other:.4} rad/s elsewhere"
    );
    say!();
    say!(
        "More: shoal cpg --help (CSV for any command or schedule), docs/cpg.md, python/examples/fig3_*.py"
    );
    write_stdout(out.as_bytes())
}

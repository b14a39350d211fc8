//! `shoal cpg linear|ijspeert|demo`: run a CPG (the linear one of thesis
//! eqs. 3.5-3.8 or Ijspeert's, eqs. 3.16-3.19; one subcommand per model,
//! each with only its own constants, parsed into shoal-cpg's
//! [`ModelSpec`]) under given commands or a command schedule and write CSV
//! `t,theta1,...,thetaN`; and the Fig. 3.5 behaviour-sequence demo.

use std::io::Write;
use std::path::PathBuf;

use clap::ValueEnum;
use shoal_cpg::dynamic::{self, DynCommand, Model, Schedule};
use shoal_cpg::{
    Gains, IjspeertParams, LinearMethod, ModelSpec, RkMethod, SpeedTable, TransitionLayer,
};

use super::outfile::OutFile;
use super::{CliError, CliResult};

/// Stepper of the linear CPG (shoal-cpg's [`LinearMethod`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Exact discretization (closed form; default).
    Exact,
    /// Classical fourth-order Runge-Kutta.
    Rk4,
}

impl From<MethodArg> for LinearMethod {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Exact => LinearMethod::Exact,
            MethodArg::Rk4 => LinearMethod::Rk4,
        }
    }
}

const AFTER_HELP: &str = "\
The CPG starts from the zero state; output: CSV `t,theta1,...,thetaN` with t = k dt, k = 0..=floor(duration/dt).
Lists are comma-separated and may hold negative numbers (`--biases=-0.7,-1.6` or `--biases -0.7,-1.6`);
each list option is given at most once (a repeated --amplitudes, --biases or --offsets is an error).
For 3 joints, missing --amplitudes/--biases come from the speed table at --freq (0.5-3.0 Hz) and
missing --offsets from --direction X (X_1 = X_2 = X, X_3 = 0; default 0).
Schedule file: [[command]] entries with t (first at 0), freq, and optional amplitudes, biases,
offsets or direction, clamp; an entry applies from the first sample time >= t (docs/cpg.md).
Example: shoal cpg linear --freq 1.0 --amplitudes 0.5,0.5,0.5 --biases=-0.7,-1.6 --offsets 0,0,0 --duration 5 --dt 0.001";

/// Arguments of `shoal cpg`: the model is the subcommand.
#[derive(Debug, clap::Args)]
pub struct CpgArgs {
    /// The CPG model (or the demo).
    #[command(subcommand)]
    pub model: CpgCommand,
}

/// The subcommands of `shoal cpg`.
#[derive(Debug, clap::Subcommand)]
pub enum CpgCommand {
    /// The partially linearized CPG (eqs. 3.5-3.8, stable sign of 3.3): CSV `t,theta1,...,thetaN`.
    #[command(after_help = AFTER_HELP)]
    Linear(LinearArgs),
    /// Ijspeert's CPG (eqs. 3.16-3.19), RK4: CSV `t,theta1,...,thetaN`.
    #[command(after_help = AFTER_HELP)]
    Ijspeert(IjspeertArgs),
    /// Print the Fig. 3.5 behaviour-sequence demo (transition layer -> exact linear CPG).
    Demo,
}

/// `shoal cpg linear`.
#[derive(Debug, clap::Args)]
pub struct LinearArgs {
    /// Stepper.
    #[arg(long, value_enum, default_value = "exact")]
    pub method: MethodArg,
    /// Override alpha (1/s; default 11.68 nu, eq. 3.11).
    #[arg(long, allow_hyphen_values = true)]
    pub alpha: Option<f64>,
    /// Override beta (1/s; default 11.68 nu, eq. 3.12).
    #[arg(long, allow_hyphen_values = true)]
    pub beta: Option<f64>,
    /// Override mu (1/s; default 5.84 nu, eq. 3.13).
    #[arg(long, allow_hyphen_values = true)]
    pub mu: Option<f64>,
    /// Commands, run length and output.
    #[command(flatten)]
    pub run: RunArgs,
}

/// `shoal cpg ijspeert` (always RK4: the model has no exact method).
#[derive(Debug, clap::Args)]
pub struct IjspeertArgs {
    /// Amplitude gain a_r (rad/s; default 20, eq. 3.17).
    #[arg(long, allow_hyphen_values = true)]
    pub a_r: Option<f64>,
    /// Offset gain a_x (rad/s; default 20, eq. 3.18).
    #[arg(long, allow_hyphen_values = true)]
    pub a_x: Option<f64>,
    /// Coupling weight w_ij (1/s; default 5, eq. 3.16).
    #[arg(long, allow_hyphen_values = true)]
    pub coupling: Option<f64>,
    /// Commands, run length and output.
    #[command(flatten)]
    pub run: RunArgs,
}

/// One command for the whole run (instead of `--schedule`).
#[derive(Debug, clap::Args)]
#[group(id = "single_command", multiple = true)]
pub struct CommandArgs {
    /// Desired frequency nu in Hz (Ijspeert: omega_i = 2 pi nu) [default: 1].
    #[arg(long, allow_hyphen_values = true)]
    pub freq: Option<f64>,
    /// Desired amplitudes R_1,...,R_N in rad (N >= 2 joints).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, action = clap::ArgAction::Set)]
    pub amplitudes: Option<Vec<f64>>,
    /// Phase biases varphi_12,...,varphi_1N in rad (desired phi_j - phi_1).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, action = clap::ArgAction::Set)]
    pub biases: Option<Vec<f64>>,
    /// Desired offsets X_1,...,X_N in rad.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, action = clap::ArgAction::Set)]
    pub offsets: Option<Vec<f64>>,
    /// Direction command X in rad (3 joints; > 0 turns right), instead of --offsets.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "offsets")]
    pub direction: Option<f64>,
    /// Clamp an out-of-range speed/direction command into range (reported on stderr) instead of failing.
    #[arg(long)]
    pub clamp: bool,
}

/// What every model's run reads: the commands, the run length, the output.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The single command.
    #[command(flatten)]
    pub command: CommandArgs,
    /// Command schedule (TOML, `[[command]]` entries with t, freq, ...; see docs/cpg.md); replaces the single command.
    #[arg(long, conflicts_with = "single_command")]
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
    /// Write the CSV to this file instead of stdout.
    #[arg(long, short = 'o')]
    pub output: Option<PathBuf>,
}

/// A command-line value rejected by shoal-cpg (exit status 2).
fn usage(e: shoal_cpg::CpgError) -> CliError {
    CliError::Usage(e.to_string())
}

impl CpgCommand {
    /// The model and method this subcommand chose (`None` for `demo`): the
    /// same [`ModelSpec`] as its text form, e.g. `linear --method rk4` is
    /// `"linear:rk4"`.
    pub fn spec(&self) -> Option<ModelSpec> {
        match self {
            CpgCommand::Linear(a) => Some(ModelSpec::Linear {
                method: a.method.into(),
            }),
            CpgCommand::Ijspeert(_) => Some(ModelSpec::IJSPEERT),
            CpgCommand::Demo => None,
        }
    }
}

/// The model of `shoal cpg linear`: `--method` (a [`LinearMethod`]) with
/// the gains given.
fn linear_model(a: &LinearArgs) -> Model {
    LinearMethod::from(a.method).model(Gains {
        alpha: a.alpha,
        beta: a.beta,
        mu: a.mu,
    })
}

/// The model of `shoal cpg ijspeert`: RK4 (its only [`RkMethod`]) with the
/// constants given.
fn ijspeert_model(a: &IjspeertArgs) -> CliResult<Model> {
    let d = IjspeertParams::<f64>::default();
    let p = IjspeertParams {
        a_r: a.a_r.unwrap_or(d.a_r),
        a_x: a.a_x.unwrap_or(d.a_x),
        w: a.coupling.unwrap_or(d.w),
    };
    p.validate().map_err(usage)?;
    Ok(RkMethod::Rk4.model(p))
}

fn layer_of(args: &RunArgs) -> CliResult<TransitionLayer<f64>> {
    let table = match &args.speed_table {
        Some(p) => SpeedTable::load(p)?,
        None => SpeedTable::thesis(),
    };
    Ok(TransitionLayer::new(table))
}

/// Whether the single command needs the transition layer (speed table or
/// direction controller).
fn uses_layer(c: &CommandArgs) -> bool {
    c.amplitudes.is_none() || c.biases.is_none() || c.direction.is_some()
}

fn single_command(args: &CommandArgs, layer: &TransitionLayer<f64>) -> CliResult<DynCommand> {
    let freq_arg = args.freq.unwrap_or(1.0);
    let n = args
        .amplitudes
        .as_ref()
        .map(Vec::len)
        .or(args.offsets.as_ref().map(Vec::len))
        .or(args.biases.as_ref().map(|b| b.len() + 1))
        .unwrap_or(3);
    if n < 2 {
        return Err(usage(shoal_cpg::CpgError::TooFewJoints(n)));
    }
    let needs_layer = args.amplitudes.is_none() || args.biases.is_none();
    if n != 3 && (needs_layer || args.direction.is_some()) {
        return Err(CliError::Usage(format!(
            "with {n} joints give --amplitudes, --biases and --offsets (the transition layer drives 3 joints)"
        )));
    }
    if !uses_layer(args) && args.clamp {
        return Err(CliError::Usage(
            "--clamp applies only to a command the transition layer builds (without --amplitudes or --biases, or with --direction)".into(),
        ));
    }
    let x = args.direction.unwrap_or(0.0);
    let (freq, table_cmd) = if needs_layer || args.direction.is_some() {
        let (c, clamp) = if args.clamp {
            layer.command_clamped(freq_arg, x).map_err(usage)?
        } else if needs_layer {
            (
                layer.command(freq_arg, x).map_err(usage)?,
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
            let c = shoal_cpg::Command::new(freq_arg.max(0.0), [0.0; 3], [x, x, 0.0], &[0.0, 0.0])
                .map_err(usage)?;
            (c, Default::default())
        };
        report_clamp(0.0, &clamp);
        let f = if clamp.freq.is_some() {
            c.freq()
        } else {
            freq_arg
        };
        (f, Some(c))
    } else {
        (freq_arg, None)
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
    // Without --offsets: from the direction controller when the layer built
    // the command, else 0 (a full command without offsets used to fail
    // with "offsets: expected 3 values, got 0").
    let offsets = match (&args.offsets, &table_cmd) {
        (Some(o), _) => o.clone(),
        (None, Some(c)) => c.offsets().to_vec(),
        (None, None) => vec![0.0; n],
    };
    DynCommand::new(freq, amplitudes, offsets, biases).map_err(usage)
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
    match &args.model {
        CpgCommand::Demo => default_demo(),
        CpgCommand::Linear(a) => simulate_and_write(&linear_model(a), &a.run),
        CpgCommand::Ijspeert(a) => simulate_and_write(&ijspeert_model(a)?, &a.run),
    }
}

fn simulate_and_write(model: &Model, args: &RunArgs) -> CliResult {
    if args.schedule.is_none() && args.speed_table.is_some() && !uses_layer(&args.command) {
        return Err(CliError::Usage(
            "--speed-table is not read: --amplitudes and --biases are given and there is no --direction or --schedule".into(),
        ));
    }
    // The output is reserved before the work: a bad path fails at once and
    // a failed run leaves no file.
    let out = match &args.output {
        Some(path) => Some(OutFile::reserve(path)?),
        None => None,
    };
    let layer = layer_of(args)?;
    let schedule = match &args.schedule {
        Some(path) => {
            let s = Schedule::load(path, &layer)?;
            for e in s.entries() {
                report_clamp(e.t, &e.clamp);
            }
            s
        }
        None => Schedule::constant(single_command(&args.command, &layer)?).map_err(usage)?,
    };
    let sim = dynamic::simulate(model, &schedule, args.duration, args.dt).map_err(usage)?;
    match out {
        Some(out) => {
            let mut bytes = Vec::new();
            dynamic::write_csv(&sim, &mut bytes)
                .map_err(|e| CliError::io(out.path().display().to_string(), e))?;
            out.commit(&bytes)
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

use shoal_math::wrap_pi as wrap;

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
    let schedule = Schedule::fig_3_5(&layer)?;
    let dt = 1e-3;
    let entries = schedule.entries();
    let mut cpg = dynamic::new_dyn(&Model::from(ModelSpec::LINEAR), &entries[0].command)?;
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
            cpg.set_command(cmd)?;
        }
        for s in 0..steps_per_segment {
            cpg.step(dt)?;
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
        "More: shoal cpg linear --help (CSV for any command or schedule), docs/cpg.md, python/examples/fig3_*.py"
    );
    write_stdout(out.as_bytes())
}

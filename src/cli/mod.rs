//! The subcommands of `shoal`, one module each.

use clap::{Parser, Subcommand};

pub mod control;
pub mod cpg;
pub mod formation;
pub mod games;
pub mod games_ch5;
pub mod games_obstacle;
pub mod link;
pub mod robot;
pub mod robot_log;
pub mod sim;
pub mod tune;

/// Errors of the command-line layer: each is printed as one line.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// An invalid command-line value (the message names the option).
    #[error("{0}")]
    Usage(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The path involved.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An error from a core crate, already formatted.
    #[error("{0}")]
    Core(String),
    /// The run was ended by SIGINT or SIGTERM after writing its outputs
    /// (exit status 130, as a shell reports a process ended by Ctrl-C).
    #[error("{0}")]
    Interrupted(String),
}

impl CliError {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<String>, source: std::io::Error) -> Self {
        CliError::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result type of every subcommand.
pub type CliResult<T = ()> = Result<T, CliError>;

/// Flattens an error (and its sources) into a single line.
pub fn one_line(err: &CliError) -> String {
    let mut out = err.to_string();
    let mut source = std::error::Error::source(err);
    while let Some(s) = source {
        let text = s.to_string();
        if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
        source = s.source();
    }
    out.replace('\n', " ")
}

/// shoal: control and coordination of robotic fish (CPGs, formations, games,
/// a simulated tank and the radio link), after C. Wang's thesis (Groningen 2014).
#[derive(Debug, Parser)]
#[command(name = "shoal", version, about, long_about = None)]
pub struct Cli {
    /// What to run.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Drive robotic fish from a scenario: a pose feed in, commands over the radio (shoal-control).
    Control(control::ControlArgs),
    /// Run a CPG (linear or Ijspeert's) under given commands and print CSV (thesis ch. 3).
    Cpg(cpg::CpgArgs),
    /// Evolutionary games: water polo cooperation (ch. 5), obstacle removal (ch. 6).
    Games(games::GamesArgs),
    /// The radio link: encode/decode frames, bandwidth budget, monitor, simulate.
    Link(link::LinkArgs),
    /// The virtual robot on a serial port: shoal-fish's on-board program (link, CPG, safe state).
    Robot(robot::RobotArgs),
    /// Antiphase synchronization of a fish formation: simulate, summarize, CSV (thesis ch. 4).
    Formation(formation::FormationArgs),
    /// Run the simulated tank: swim, turn, obstacle or a scenario file (thesis ch. 2, 3, 6).
    Sim(sim::SimArgs),
    /// Tune the gaits with APSO on the simulator and write the speed table (thesis sec. 3.2).
    Tune(tune::TuneArgs),
}

/// Runs the chosen subcommand; with none, the simulator's default scenario
/// (`scenarios/default.toml`).
pub fn run(cli: Cli) -> CliResult {
    match cli.command {
        Some(Command::Control(args)) => control::run_control(args),
        Some(Command::Cpg(args)) => cpg::run(args),
        Some(Command::Formation(args)) => formation::run(args),
        Some(Command::Sim(args)) => sim::run(args),
        Some(Command::Tune(args)) => tune::run(args),
        Some(Command::Games(args)) => games::run(args),
        Some(Command::Link(args)) => link::run(args),
        Some(Command::Robot(args)) => robot::run(args),
        None => sim::default_demo(&sim::Watch::default()),
    }
}

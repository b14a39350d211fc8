//! `shoal games`: the evolutionary games of chapters 5 and 6.
//!
//! Shared by the chapter-5 and chapter-6 subcommands: each chapter keeps its
//! handlers in its own module and only adds enum variants and match arms here.

use super::CliResult;
use super::games_ch5;
use super::games_obstacle;

/// Arguments of `shoal games`.
#[derive(Debug, clap::Args)]
pub struct GamesArgs {
    /// Which game tool to run.
    #[command(subcommand)]
    pub command: GamesCommand,
}

/// The subcommands of `shoal games`.
#[derive(Debug, clap::Subcommand)]
pub enum GamesCommand {
    // Chapter 5 subcommands go here.
    /// The exact stage-game payoff matrix of reactive strategies (eq. 5.7).
    StageMatrix(games_ch5::StageMatrixArgs),
    /// Rest points of the replicator dynamics with ESS / ES-set classes (ch. 5.2):
    /// of the stage game or of any matrix.
    Equilibria(games_ch5::EquilibriaArgs),
    /// Table 5.1: k sweep with bisected bifurcation values.
    Table(games_ch5::TableArgs),
    /// A replicator-dynamics trajectory (eq. 5.8) as CSV: of the stage game or
    /// of any matrix.
    Replicator(games_ch5::ReplicatorArgs),
    /// The Fermi process with co-evolving k (Fig. 5.3 sweep), CSV or JSON.
    Fermi(games_ch5::FermiArgs),
    // Chapter 6 subcommands:
    /// One evolution (or R runs) of the obstacle-removal game (ch. 6): means,
    /// per-task records to CSV.
    Obstacle(games_obstacle::ObstacleArgs),
    /// A sweep of the obstacle game: the thesis's grid N x lambda x T/N
    /// (ch. 6.4.2) or the experimental setting (Table 6.3), in parallel, with
    /// a progress bar; CSV/JSON out.
    Sweep(games_obstacle::SweepArgs),
    /// Fit the threshold T of each obstacle to success rates (Table 6.2).
    Fit(games_obstacle::FitArgs),
}

/// Runs `shoal games ...`.
pub fn run(args: GamesArgs) -> CliResult {
    match args.command {
        GamesCommand::StageMatrix(a) => games_ch5::run_stage_matrix(a),
        GamesCommand::Equilibria(a) => games_ch5::run_equilibria(a),
        GamesCommand::Table(a) => games_ch5::run_table(a),
        GamesCommand::Replicator(a) => games_ch5::run_replicator(a),
        GamesCommand::Fermi(a) => games_ch5::run_fermi(a),
        GamesCommand::Obstacle(a) => games_obstacle::run_obstacle(a),
        GamesCommand::Sweep(a) => games_obstacle::run_sweep(a),
        GamesCommand::Fit(a) => games_obstacle::run_fit(a),
    }
}

//! `shoal games stage-matrix | equilibria | table | replicator | fermi`:
//! cooperation in robot water polo, thesis chapter 5 (shoal-games modules
//! `reactive`, `replicator`, `fermi`).

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use serde_json::{Value, json};
use shoal_games::GamesError;
use shoal_games::bimatrix::Matrix;
use shoal_games::fermi::{self, FermiParams, RunLength};
use shoal_games::limits;
use shoal_games::reactive::{Reactive, StageGame, parse_strategies};
use shoal_games::replicator::{self, Replicator, RestSet};

use super::outfile::OutFile;
use super::{CliError, CliResult};

/// A game or setting rejected by shoal-games: a command-line value (exit
/// status 2).
fn bad_value(e: GamesError) -> CliError {
    CliError::Usage(e.to_string())
}

/// A comma-separated list of numbers: every entry must be a number (an
/// empty entry, as in `1.5,,2` or `0.5,`, is an error, not skipped).
fn parse_f64_list(option: &str, text: &str) -> CliResult<Vec<f64>> {
    text.split(',')
        .map(str::trim)
        .map(|s| {
            if s.is_empty() {
                return Err(CliError::Usage(format!(
                    "{option}: `{text}` has an empty entry (values are separated by single commas)"
                )));
            }
            s.parse::<f64>()
                .map_err(|_| CliError::Usage(format!("{option}: `{s}` is not a number")))
        })
        .collect()
}

/// Reserves the output file (if any) before the work (issue 15: a bad
/// path fails before anything is computed).
fn reserve(output: &Option<PathBuf>) -> CliResult<Option<OutFile>> {
    output.as_deref().map(OutFile::reserve).transpose()
}

/// Writes `text` to the reserved output (atomically) or to stdout.
fn emit(output: Option<OutFile>, text: &str) -> CliResult {
    match output {
        Some(f) => f.commit(text.as_bytes()),
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(text.as_bytes())
                .map_err(|e| CliError::io("<stdout>", e))
        }
    }
}

/// The stage game (section 5.2.1) options shared by several subcommands.
#[derive(Debug, Clone, clap::Args)]
pub struct StageOptions {
    /// Benefit b of the base game (5.1), b > c > 0.
    #[arg(long, default_value_t = 1.5, allow_negative_numbers = true)]
    pub b: f64,
    /// Cost c of the base game (5.1).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub c: f64,
    /// Rounds m of the base game per stage game.
    #[arg(long, default_value_t = 5)]
    pub m: u32,
    /// Reactive strategies: names (`ALLC,TFT,STFT`, also `ALLD`) or `u,p,q`
    /// triples separated by `:` (e.g. `1,1,1:0.5,0.9,0.2`).
    #[arg(long, default_value = "ALLC,TFT,STFT")]
    pub strategies: String,
}

impl StageOptions {
    fn game(&self) -> CliResult<StageGame> {
        let s = parse_strategies(&self.strategies).map_err(bad_value)?;
        StageGame::new(&s, self.b, self.c, self.m).map_err(bad_value)
    }
}

fn names(s: &[Reactive]) -> Vec<String> {
    s.iter().map(Reactive::label).collect()
}

/// Arguments of `shoal games stage-matrix`.
#[derive(Debug, clap::Args)]
pub struct StageMatrixArgs {
    /// The stage game.
    #[command(flatten)]
    pub stage: StageOptions,
    /// Cooperation coefficient k > 0.
    #[arg(long, allow_negative_numbers = true)]
    pub k: f64,
    /// Print `{"matrix": [[...], ...]}` instead of CSV.
    #[arg(long)]
    pub json: bool,
    /// Also print the expected mutual-cooperation rounds N_cc (CSV/JSON).
    #[arg(long)]
    pub ncc: bool,
}

/// `shoal games stage-matrix`: the exact stage payoff matrix (eq. 5.7).
pub fn run_stage_matrix(a: StageMatrixArgs) -> CliResult {
    let g = a.stage.game()?;
    let m = g.matrix(a.k).map_err(bad_value)?;
    let labels = names(g.strategies());
    if a.json {
        let mut v = json!({ "matrix": m.to_rows() });
        if a.ncc {
            v["ncc"] = json!(g.ncc().to_rows());
            v["strategies"] = json!(labels);
        }
        println!("{}", super::json_line(&v)?);
        return Ok(());
    }
    let mut s = format!("strategy,{}\n", labels.join(","));
    for (i, row) in m.to_rows().iter().enumerate() {
        let cells: Vec<String> = row.iter().map(|x| format!("{x}")).collect();
        s.push_str(&format!("{},{}\n", labels[i], cells.join(",")));
    }
    if a.ncc {
        for (i, row) in g.ncc().to_rows().iter().enumerate() {
            let cells: Vec<String> = row.iter().map(|x| format!("{x}")).collect();
            s.push_str(&format!("ncc:{},{}\n", labels[i], cells.join(",")));
        }
    }
    emit(None, &s)
}

/// The game of `equilibria` and `replicator`: the stage game at a k, or a
/// general payoff matrix.
#[derive(Debug, clap::Args)]
pub struct StageGameK {
    /// The stage game.
    #[command(flatten)]
    pub stage: StageOptions,
    /// Cooperation coefficient k > 0.
    #[arg(long, default_value_t = 0.45, allow_negative_numbers = true)]
    pub k: f64,
}

/// A general square payoff matrix.
#[derive(Debug, clap::Args)]
pub struct MatrixGame {
    /// Rows separated by `;`, entries by `,` (e.g. `0,-1,1;1,0,-1;-1,1,0`).
    #[arg(long, allow_hyphen_values = true)]
    pub matrix: String,
}

impl StageGameK {
    fn matrix(&self) -> CliResult<(Matrix, Vec<String>)> {
        let g = self.stage.game()?;
        Ok((g.matrix(self.k).map_err(bad_value)?, names(g.strategies())))
    }
}

impl MatrixGame {
    fn matrix(&self) -> CliResult<(Matrix, Vec<String>)> {
        let m = parse_matrix(&self.matrix)?;
        let l = (1..=m.rows()).map(|i| format!("s{i}")).collect();
        Ok((m, l))
    }
}

/// Arguments of `shoal games equilibria`: the game is the subcommand.
#[derive(Debug, clap::Args)]
pub struct EquilibriaArgs {
    /// The game.
    #[command(subcommand)]
    pub game: EquilibriaCommand,
}

/// The games of `shoal games equilibria`.
#[derive(Debug, clap::Subcommand)]
pub enum EquilibriaCommand {
    /// The stage game of reactive strategies (eq. 5.7) at a k.
    Stage(EquilibriaStageArgs),
    /// A general square payoff matrix.
    Matrix(EquilibriaMatrixArgs),
}

/// `shoal games equilibria stage`.
#[derive(Debug, clap::Args)]
pub struct EquilibriaStageArgs {
    /// The stage game and k.
    #[command(flatten)]
    pub game: StageGameK,
    /// Print JSON instead of a text table.
    #[arg(long)]
    pub json: bool,
}

/// `shoal games equilibria matrix`.
#[derive(Debug, clap::Args)]
pub struct EquilibriaMatrixArgs {
    /// The payoff matrix.
    #[command(flatten)]
    pub game: MatrixGame,
    /// Print JSON instead of a text table.
    #[arg(long)]
    pub json: bool,
}

fn parse_matrix(text: &str) -> CliResult<Matrix> {
    let rows: Vec<Vec<f64>> = text
        .split(';')
        .map(|r| parse_f64_list("--matrix", r))
        .collect::<CliResult<_>>()?;
    Matrix::square_from_rows(&rows).map_err(bad_value)
}

fn rest_json(r: &RestSet, labels: &[String]) -> Value {
    let mut v = json!({
        "kind": r.kind.as_str(),
        "class": r.class.as_str(),
        "nash": r.nash,
        "neutrally_stable": r.neutrally_stable,
        "stable": r.stable,
        "support": r.support.iter().map(|&i| labels[i].clone()).collect::<Vec<_>>(),
        "eigenvalues": r.eigenvalues.iter().map(|e| json!([e.0, e.1])).collect::<Vec<_>>(),
        "parent": r.parent,
    });
    match r.kind {
        replicator::RestKind::Point => v["point"] = json!(r.vertices[0]),
        replicator::RestKind::Segment => v["endpoints"] = json!(r.vertices),
        replicator::RestKind::Face => v["vertices"] = json!(r.vertices),
    }
    v
}

fn rest_text(r: &RestSet, labels: &[String]) -> String {
    let fmt = |x: &[f64]| {
        let c: Vec<String> = x.iter().map(|v| format!("{v:.6}")).collect();
        format!("({})", c.join(", "))
    };
    let verts: Vec<String> = r.vertices.iter().map(|v| fmt(v)).collect();
    let sup: Vec<&str> = r.support.iter().map(|&i| labels[i].as_str()).collect();
    format!(
        "{:<8} {:<7} nash={:<5} stable={:<5} face={:<16} {}",
        r.kind.as_str(),
        r.class.as_str(),
        r.nash,
        r.stable,
        sup.join("-"),
        verts.join(" -- ")
    )
}

/// `shoal games equilibria`: every rest point and continuum of (5.8) with
/// its ESS / ES-set classification.
pub fn run_equilibria(a: EquilibriaArgs) -> CliResult {
    let ((mat, labels), json) = match &a.game {
        EquilibriaCommand::Stage(g) => (g.game.matrix()?, g.json),
        EquilibriaCommand::Matrix(g) => (g.game.matrix()?, g.json),
    };
    let sets = replicator::rest_points(&mat).map_err(bad_value)?;
    if json {
        let v = json!({
            "strategies": labels,
            "rest_points": sets.iter().map(|r| rest_json(r, &labels)).collect::<Vec<_>>(),
        });
        println!("{}", super::json_line(&v)?);
    } else {
        let mut s = String::new();
        for r in &sets {
            s.push_str(&rest_text(r, &labels));
            s.push('\n');
        }
        emit(None, &s)?;
    }
    Ok(())
}

/// Arguments of `shoal games table` (Table 5.1).
#[derive(Debug, clap::Args)]
pub struct TableArgs {
    /// The stage game.
    #[command(flatten)]
    pub stage: StageOptions,
    /// Lower end of the k sweep.
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    pub k_min: f64,
    /// Upper end of the k sweep.
    #[arg(long, default_value_t = 2.5, allow_negative_numbers = true)]
    pub k_max: f64,
    /// Grid points of the sweep (bifurcations are then bisected).
    #[arg(long, default_value_t = 200)]
    pub grid: usize,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `shoal games table`: Table 5.1 by a k sweep with bisected bifurcations.
pub fn run_table(a: TableArgs) -> CliResult {
    let g = a.stage.game()?;
    let labels = names(g.strategies());
    let t = replicator::bifurcation_table(&g, a.k_min, a.k_max, a.grid).map_err(bad_value)?;
    if a.json {
        let rows: Vec<Value> = t
            .rows
            .iter()
            .map(|r| {
                json!({
                    "k_lo": r.k_lo, "k_hi": r.k_hi, "at_bifurcation": r.at_bifurcation, "k": r.k,
                    "rest_points": r.rest_sets.iter().map(|s| rest_json(s, &labels)).collect::<Vec<_>>(),
                })
            })
            .collect();
        let v = json!({"bifurcations": t.bifurcations, "bifurcations_raw": t.bifurcations_raw, "rows": rows});
        println!("{}", super::json_line(&v)?);
        return Ok(());
    }
    let mut s = format!("bifurcation values of k: {:?}\n", t.bifurcations);
    for r in &t.rows {
        if r.at_bifurcation {
            s.push_str(&format!("\nk = {}\n", r.k));
        } else {
            s.push_str(&format!(
                "\n{} < k < {}  (computed at k = {})\n",
                r.k_lo, r.k_hi, r.k
            ));
        }
        for set in &r.rest_sets {
            s.push_str("  ");
            s.push_str(&rest_text(set, &labels));
            s.push('\n');
        }
    }
    emit(None, &s)
}

/// Arguments of `shoal games replicator`: the game is the subcommand.
#[derive(Debug, clap::Args)]
pub struct ReplicatorArgs {
    /// The game.
    #[command(subcommand)]
    pub game: ReplicatorCommand,
}

/// The games of `shoal games replicator`.
#[derive(Debug, clap::Subcommand)]
pub enum ReplicatorCommand {
    /// The stage game of reactive strategies (eq. 5.7) at a k.
    Stage(ReplicatorStageArgs),
    /// A general square payoff matrix.
    Matrix(ReplicatorMatrixArgs),
}

/// The trajectory settings of `shoal games replicator`.
#[derive(Debug, clap::Args)]
pub struct TrajectoryArgs {
    /// Initial state (a point of the simplex), comma separated.
    #[arg(long, allow_hyphen_values = true)]
    pub x0: String,
    /// Final time.
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    pub t_end: f64,
    /// RK4 step.
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    pub dt: f64,
    /// Record every n-th step.
    #[arg(long, default_value_t = 10)]
    pub every: usize,
    /// CSV output file (default: stdout).
    #[arg(long, short)]
    pub output: Option<PathBuf>,
}

/// `shoal games replicator stage`.
#[derive(Debug, clap::Args)]
pub struct ReplicatorStageArgs {
    /// The stage game and k.
    #[command(flatten)]
    pub game: StageGameK,
    /// The trajectory.
    #[command(flatten)]
    pub trajectory: TrajectoryArgs,
}

/// `shoal games replicator matrix`.
#[derive(Debug, clap::Args)]
pub struct ReplicatorMatrixArgs {
    /// The payoff matrix.
    #[command(flatten)]
    pub game: MatrixGame,
    /// The trajectory.
    #[command(flatten)]
    pub trajectory: TrajectoryArgs,
}

/// `shoal games replicator`: a trajectory of (5.8) as CSV `t,x1,...,xn`.
pub fn run_replicator(a: ReplicatorArgs) -> CliResult {
    let ((mat, labels), a) = match &a.game {
        ReplicatorCommand::Stage(g) => (g.game.matrix()?, &g.trajectory),
        ReplicatorCommand::Matrix(g) => (g.game.matrix()?, &g.trajectory),
    };
    let x0 = parse_f64_list("--x0", &a.x0)?;
    if a.every == 0 {
        return Err(CliError::Usage(
            "--every = 0: must be at least 1 (record every n-th step)".into(),
        ));
    }
    let rep = Replicator::new(mat).map_err(bad_value)?;
    let out = reserve(&a.output)?;
    let tr = rep
        .integrate(&x0, a.t_end, a.dt, a.every)
        .map_err(bad_value)?;
    let mut s = format!("t,{}\n", labels.join(","));
    for (t, x) in tr.t.iter().zip(&tr.x) {
        let cells: Vec<String> = x.iter().map(|v| format!("{v}")).collect();
        s.push_str(&format!("{t},{}\n", cells.join(",")));
    }
    emit(out, &s)
}

/// Arguments of `shoal games fermi` (Fig. 5.3).
#[derive(Debug, clap::Args)]
pub struct FermiArgs {
    /// The stage game.
    #[command(flatten)]
    pub stage: StageOptions,
    /// Learning coefficients eta, comma separated (default: 1.0 to 3.0 in
    /// steps of 0.05, as Fig. 5.3).
    #[arg(long, allow_hyphen_values = true)]
    pub eta: Option<String>,
    /// Runs per eta.
    #[arg(long, default_value_t = 10_000)]
    pub runs: u64,
    /// Master seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Population size N.
    #[arg(long, default_value_t = 12)]
    pub population: usize,
    /// Imitation intensity beta of eq. (5.15).
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    pub beta: f64,
    /// Initial cooperation coefficient k(0).
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub k0: f64,
    /// Lower bound k_min of eq. (5.16).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    pub k_min: f64,
    /// Upper bound k_max of eq. (5.16).
    #[arg(long, default_value_t = 1.5, allow_negative_numbers = true)]
    pub k_max: f64,
    /// Cap on stage games per run, 1 to 10^9 (runs end at absorption).
    #[arg(long, default_value_t = 10_000_000)]
    pub max_games: u64,
    /// Run exactly this many stage games (1 to 10^9) instead of until absorption.
    #[arg(long, conflicts_with = "max_games")]
    pub fixed_games: Option<u64>,
    /// Print JSON instead of CSV.
    #[arg(long)]
    pub json: bool,
    /// Output file (default: stdout).
    #[arg(long, short)]
    pub output: Option<PathBuf>,
    /// No progress bar and no throughput line on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// Worker threads, 1 to 1024 (default: all cores; results are identical for every count).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Add the wall-clock time (`seconds`) and the thread count (`threads`) to the JSON.
    #[arg(long)]
    pub timings: bool,
}

/// Runs `f` on a pool of `threads` workers (None: rayon's global pool).
fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> CliResult<T> {
    match threads {
        None => Ok(f()),
        Some(0) => Err(CliError::Usage("--threads = 0: must be at least 1".into())),
        Some(n) if n > limits::MAX_THREADS => Err(CliError::Usage(format!(
            "--threads = {n} is above the limit of {} (shoal_games::limits::MAX_THREADS)",
            limits::MAX_THREADS
        ))),
        Some(n) => Ok(rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| CliError::Core(format!("--threads {n}: {e}")))?
            .install(f)),
    }
}

/// `shoal games fermi`: the sweep of Fig. 5.3 (parallel, progress bar).
pub fn run_fermi(a: FermiArgs) -> CliResult {
    let g = a.stage.game()?;
    let labels = names(g.strategies());
    let etas: Vec<f64> = match &a.eta {
        Some(t) => parse_f64_list("--eta", t)?,
        None => fermi::thesis_etas().to_vec(),
    };
    if etas.is_empty() {
        return Err(CliError::Usage("--eta: no values".into()));
    }
    let base = FermiParams {
        population: a.population,
        beta: a.beta,
        eta: etas[0],
        k0: a.k0,
        k_min: a.k_min,
        k_max: a.k_max,
        run_length: match a.fixed_games {
            Some(games) => RunLength::Fixed { games },
            None => RunLength::UntilAbsorbed {
                max_games: a.max_games,
            },
        },
    };
    // Every parameter, size and the work checked before any work (and
    // the output reserved).
    limits::check_threads(a.threads).map_err(bad_value)?;
    base.validate().map_err(bad_value)?;
    for &eta in &etas {
        FermiParams {
            eta,
            ..base.clone()
        }
        .validate()
        .map_err(bad_value)?;
    }
    limits::check_positive("runs", a.runs).map_err(bad_value)?;
    limits::check("runs", a.runs, limits::MAX_FERMI_RUNS).map_err(bad_value)?;
    if let Some(games) = a.fixed_games {
        limits::check(
            "total stage games (etas x runs x fixed_games)",
            limits::product(limits::product(etas.len() as u64, a.runs), games),
            limits::MAX_TOTAL_GAMES,
        )
        .map_err(bad_value)?;
    }
    let out = reserve(&a.output)?;
    let total = etas.len() as u64 * a.runs;
    let pb = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(total)
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {pos}/{len} runs ({eta} left)",
    ) {
        pb.set_style(style);
    }
    let cancel = AtomicBool::new(false);
    let cb = |n: u64| pb.inc(n);
    let start = std::time::Instant::now();
    let (pts, threads) = with_threads(a.threads, || {
        (
            fermi::fermi_sweep(&g, &base, &etas, a.runs, a.seed, Some(&cb), Some(&cancel)),
            rayon::current_num_threads(),
        )
    })?;
    let pts = pts.map_err(bad_value)?;
    pb.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    let games: u64 = pts.iter().map(|p| p.total_games).sum();
    let _ = cancel.load(Ordering::Relaxed);
    if a.json {
        let points: Vec<Value> = pts
            .iter()
            .map(|p| {
                let shares: serde_json::Map<String, Value> = labels
                    .iter()
                    .cloned()
                    .zip(p.shares.iter().map(|&s| json!(s)))
                    .collect();
                json!({
                    "eta": p.eta, "shares": shares, "epsilon_k": p.eps_k,
                    "frac_k_max": p.frac_k_max, "mean_k": p.mean_k,
                    "mean_games": p.mean_games, "absorbed": p.absorbed,
                })
            })
            .collect();
        let mut v = json!({
            "runs": a.runs, "seed": a.seed, "stage_games": games,
            "points": points,
        });
        if a.timings {
            v["seconds"] = json!(secs);
            v["threads"] = json!(threads);
        }
        return emit(out, &format!("{}\n", super::json_line(&v)?));
    }
    let mut s = format!(
        "eta,{},epsilon_k,frac_k_max,mean_k,mean_games,absorbed\n",
        labels
            .iter()
            .map(|l| format!("share_{l}"))
            .collect::<Vec<_>>()
            .join(",")
    );
    for p in &pts {
        let sh: Vec<String> = p.shares.iter().map(|v| format!("{v}")).collect();
        s.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            p.eta,
            sh.join(","),
            p.eps_k,
            p.frac_k_max,
            p.mean_k,
            p.mean_games,
            p.absorbed
        ));
    }
    emit(out, &s)?;
    if !a.quiet {
        eprintln!(
            "{} runs, {games} stage games in {secs:.2} s ({:.1} M stage games/s)",
            total,
            games as f64 / secs / 1e6
        );
    }
    Ok(())
}

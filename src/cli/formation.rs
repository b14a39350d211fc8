//! `shoal formation`: antiphase synchronization of a fish formation
//! (thesis ch. 4, eqs. 4.2-4.8).
//!
//! One subcommand per mode (`neighbors`, `spectrum`, `simulate`,
//! `monte-carlo`), each on a diamond formation (`--diamond 2,3,4,3,2`,
//! neighbour rule of section 4.2.1) or any directed graph (`--graph FILE`).
//! `simulate` integrates `theta_i' = omega + gamma sum_{j in N_i}
//! sin(theta_i - theta_j)`, prints the convergence summary (text or
//! `--json`) and writes CSV of the phases and of the neighbour phase
//! differences. Labels are 1-based as in section 4.2.2.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde_json::{Value, json};
use shoal_formation::analysis::{self, MonteCarloOptions};
use shoal_formation::dynamics::{
    Arithmetic, DopriOptions, Integrator, Parallelism, PhaseModel, Precision, SimOptions,
    simulate_with,
};
use shoal_formation::formation::Formation;
use shoal_formation::graph::Graph;
use shoal_formation::{FormationError, rng, spectrum};

use super::outfile;
use super::{CliError, CliResult};

/// Arguments of `shoal formation`: the mode is the subcommand.
#[derive(Debug, clap::Args)]
pub struct FormationArgs {
    /// What to compute.
    #[command(subcommand)]
    pub mode: FormationCommand,
}

/// The subcommands of `shoal formation`.
#[derive(Debug, clap::Subcommand)]
pub enum FormationCommand {
    /// Print the neighbour lists N_i (1-based, label order; section 4.2.1).
    Neighbors(InfoArgs),
    /// Print the Laplacian spectrum (Theorem 4.2.4).
    Spectrum(InfoArgs),
    /// Simulate eqs. (4.2)-(4.5) from random initial phases: convergence
    /// summary (text or --json), CSV of phases and phase differences.
    Simulate(SimulateArgs),
    /// Monte Carlo over random initial phases (Theorem 4.2.5; RK4): the
    /// fraction that reaches antiphase and the mean sync time.
    MonteCarlo(MonteCarloArgs),
}

/// The formation: a diamond or a graph file (exactly one).
#[derive(Debug, clap::Args)]
#[group(id = "formation_graph", required = true, multiple = false)]
pub struct GraphArgs {
    /// Diamond formation: column lengths front to back, e.g. 2,3,4,3,2 (Fig. 4.3).
    #[arg(long, value_delimiter = ',')]
    pub diamond: Option<Vec<usize>>,
    /// Graph file instead of a diamond: lines "i j" (1-based) for a directed
    /// edge (i, j), i.e. fish j listens to fish i; "n N" sets the number of
    /// fish; '#' starts a comment.
    #[arg(long)]
    pub graph: Option<PathBuf>,
}

/// `shoal formation neighbors|spectrum`.
#[derive(Debug, clap::Args)]
pub struct InfoArgs {
    /// The formation.
    #[command(flatten)]
    pub formation: GraphArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The phase dynamics and run length, shared by `simulate` and `monte-carlo`.
#[derive(Debug, clap::Args)]
pub struct DynamicsArgs {
    /// Simulated time in seconds.
    #[arg(long, default_value_t = 200.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// RK4 step (or first step of --adaptive).
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    pub dt: f64,
    /// Coupling gain gamma (> 0); eq. (4.3) is 1.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub gamma: f64,
    /// Seed of the random initial phases in [0, 2 pi).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Tolerance of the sync time on max |dtheta mod 2 pi - pi|, in (0, pi].
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    pub tol: f64,
    /// Worker threads (1: serial; results are identical for every count).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
}

/// `shoal formation simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// The formation.
    #[command(flatten)]
    pub formation: GraphArgs,
    /// Dynamics and run length.
    #[command(flatten)]
    pub dynamics: DynamicsArgs,
    /// Common frequency omega (rad/s); 0 is eq. (4.5).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub omega: f64,
    /// Recording interval of the CSV and of the sync time (s).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    pub sample: f64,
    /// Adaptive Dormand-Prince 5(4) instead of RK4, with this tolerance.
    #[arg(long, allow_negative_numbers = true)]
    pub adaptive: Option<f64>,
    /// RK4 arithmetic: `exact` (default), or the opt-in angle-addition
    /// kernel in f64 or f32 (docs/formation.md; RK4 only).
    #[arg(long, value_enum, default_value_t = ArithmeticArg::Exact)]
    pub arithmetic: ArithmeticArg,
    /// Steps between two full sine/cosine re-synchronisations of
    /// `--arithmetic f64|f32` (>= 1; default 64).
    #[arg(long)]
    pub resync_steps: Option<u32>,
    /// Write the phases (time, theta_1..theta_n) as CSV.
    #[arg(long)]
    pub csv_phases: Option<PathBuf>,
    /// Write the neighbour phase differences (time, "i-j" columns, mod 2 pi) as CSV.
    #[arg(long)]
    pub csv_diffs: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `--arithmetic` of `shoal formation simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ArithmeticArg {
    /// The exact kernel (bit-fixed sine/cosine of every stage).
    Exact,
    /// Angle addition in f64.
    F64,
    /// Angle addition in f32 (phases in f64).
    F32,
}

/// `shoal formation monte-carlo` (in the rotating frame, omega = 0 as
/// eq. 4.5: a common frequency does not change the phase differences).
#[derive(Debug, clap::Args)]
pub struct MonteCarloArgs {
    /// The formation.
    #[command(flatten)]
    pub formation: GraphArgs,
    /// Dynamics and run length.
    #[command(flatten)]
    pub dynamics: DynamicsArgs,
    /// Number of random initial conditions.
    #[arg(long)]
    pub runs: usize,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// A formation or setting rejected by shoal-formation (a command-line
/// value: exit status 2).
fn usage_of(e: FormationError) -> CliError {
    CliError::Usage(e.to_string())
}

/// `--tol`: the sync tolerance on max |dtheta mod 2 pi - pi|, which lies in
/// [0, pi]: finite and in (0, pi] (0 or less is never reached, more than pi
/// is reached at t = 0).
fn check_tol(tol: f64) -> CliResult {
    if tol.is_finite() && tol > 0.0 && tol <= std::f64::consts::PI {
        Ok(())
    } else {
        Err(usage(format!(
            "--tol {tol} is outside (0, pi] (a tolerance on max |dtheta mod 2 pi - pi|)"
        )))
    }
}

fn usage(msg: impl Into<String>) -> CliError {
    CliError::Usage(msg.into())
}

/// Parses the graph file format of `--graph`.
pub fn parse_graph(text: &str) -> Result<Graph, CliError> {
    let mut n: Option<usize> = None;
    let mut edges = Vec::new();
    let mut max_label = 0usize;
    for (lineno, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        let bad = || {
            usage(format!(
                "graph line {}: expected \"i j\" or \"n N\", got {raw:?}",
                lineno + 1
            ))
        };
        match fields.as_slice() {
            ["n", v] => n = Some(v.parse().map_err(|_| bad())?),
            [a, b] => {
                let i: usize = a.parse().map_err(|_| bad())?;
                let j: usize = b.parse().map_err(|_| bad())?;
                if i == 0 || j == 0 {
                    return Err(usage(format!(
                        "graph line {}: labels are 1-based",
                        lineno + 1
                    )));
                }
                max_label = max_label.max(i).max(j);
                edges.push((i - 1, j - 1));
            }
            _ => return Err(bad()),
        }
    }
    let n = n.unwrap_or(max_label);
    if max_label > n {
        return Err(usage(format!("graph: label {max_label} exceeds n = {n}")));
    }
    Graph::from_edges(n, &edges).map_err(usage_of)
}

fn one_based(v: &[usize]) -> Vec<usize> {
    v.iter().map(|x| x + 1).collect()
}

fn fmt_f(x: f64) -> String {
    format!("{x:.12e}")
}

fn load_graph(a: &GraphArgs) -> CliResult<Graph> {
    match (&a.diamond, &a.graph) {
        (Some(cols), None) => match Formation::diamond(cols) {
            Ok(f) => Ok(f.graph()),
            // The library's hint names its API; the command line's way to
            // another shape is a graph file.
            Err(FormationError::OffLattice(_)) if cols.windows(2).any(|w| w[0] % 2 == w[1] % 2) => {
                Err(usage(
                    "--diamond: consecutive columns must differ in length by an odd number (e.g. 2,3,4,3,2); for another shape give its neighbour graph with --graph FILE",
                ))
            }
            Err(e) => Err(usage_of(e)),
        },
        (None, Some(path)) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| CliError::io(path.display().to_string(), e))?;
            parse_graph(&text)
        }
        // clap's group makes exactly one of them required.
        _ => Err(usage("give --diamond L1,L2,... or --graph FILE")),
    }
}

/// Most worker threads of `--threads`: each is an OS thread, and more than
/// this only waits for cores.
const MAX_THREADS: usize = 1024;

/// Runs `f` on `threads` worker threads (1: the calling thread, serial).
fn with_threads<T>(
    threads: usize,
    f: impl FnOnce(Parallelism) -> CliResult<T> + Send,
) -> CliResult<T>
where
    T: Send,
{
    match threads {
        0 => Err(usage("--threads must be at least 1")),
        n if n > MAX_THREADS => Err(usage(format!(
            "--threads {n} is above {MAX_THREADS} (one OS thread each)"
        ))),
        1 => f(Parallelism::Serial),
        n => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| CliError::Core(format!("--threads {n}: {e}")))?
            .install(|| f(Parallelism::Rayon)),
    }
}

fn emit_json(v: &Value) -> CliResult {
    println!("{}", super::json_line(v)?);
    Ok(())
}

/// Runs `shoal formation`.
pub fn run(a: FormationArgs) -> CliResult {
    match a.mode {
        FormationCommand::Neighbors(a) => run_neighbors(&a),
        FormationCommand::Spectrum(a) => run_spectrum(&a),
        FormationCommand::Simulate(a) => run_simulate(&a),
        FormationCommand::MonteCarlo(a) => run_monte_carlo(&a),
    }
}

fn run_neighbors(a: &InfoArgs) -> CliResult {
    let graph = load_graph(&a.formation)?;
    let lists = graph.neighbour_lists();
    if a.json {
        let v: Vec<Vec<usize>> = lists.iter().map(|l| one_based(l)).collect();
        emit_json(&json!({ "neighbors": v }))?;
    } else {
        for (i, l) in lists.iter().enumerate() {
            let s: Vec<String> = l.iter().map(|j| (j + 1).to_string()).collect();
            println!("{}: {}", i + 1, s.join(" "));
        }
    }
    Ok(())
}

fn run_spectrum(a: &InfoArgs) -> CliResult {
    let graph = load_graph(&a.formation)?;
    let spec = spectrum::laplacian_spectrum(&graph).map_err(usage_of)?;
    if a.json {
        let v: Vec<Value> = spec.iter().map(|z| json!([z.re, z.im])).collect();
        emit_json(&json!({ "laplacian_eigenvalues": v }))?;
    } else {
        for z in &spec {
            println!("{} {}", fmt_f(z.re), fmt_f(z.im));
        }
    }
    Ok(())
}

fn run_monte_carlo(a: &MonteCarloArgs) -> CliResult {
    check_tol(a.dynamics.tol)?;
    let graph = load_graph(&a.formation)?;
    let d = &a.dynamics;
    let model = PhaseModel::new(graph, 0.0, d.gamma).map_err(usage_of)?;
    let runs = a.runs;
    let r = with_threads(d.threads, |par| {
        let o = MonteCarloOptions {
            runs,
            seed: d.seed,
            t_end: d.duration,
            dt: d.dt,
            tol: d.tol,
            parallel: par == Parallelism::Rayon,
        };
        analysis::monte_carlo(&model, &o).map_err(usage_of)
    })?;
    let times: Vec<f64> = r.sync_times.iter().flatten().copied().collect();
    let mean_sync = if times.is_empty() {
        None
    } else {
        Some(times.iter().sum::<f64>() / times.len() as f64)
    };
    if a.json {
        emit_json(
            &json!({"runs": runs, "converged": r.converged, "fraction": r.fraction,
               "mean_sync_time": mean_sync, "tolerance": d.tol, "duration": d.duration, "seed": d.seed}),
        )?;
    } else {
        println!(
            "runs {runs}, reached antiphase {} ({:.4}), mean sync time {:?}",
            r.converged, r.fraction, mean_sync
        );
    }
    Ok(())
}

fn run_simulate(a: &SimulateArgs) -> CliResult {
    check_tol(a.dynamics.tol)?;
    // Both CSV files are reserved before the work: a bad path fails at once
    // and a failed run leaves neither.
    let [phases_out, diffs_out] =
        outfile::reserve_all([a.csv_phases.as_deref(), a.csv_diffs.as_deref()])?;
    let graph = load_graph(&a.formation)?;
    let d = &a.dynamics;
    let model = PhaseModel::new(graph.clone(), a.omega, d.gamma).map_err(usage_of)?;
    let th0 = rng::initial_phases(d.seed, 0, graph.len());
    let integrator = match a.adaptive {
        Some(tol) => Integrator::DormandPrince(DopriOptions {
            rtol: tol,
            atol: tol,
            h_init: d.dt,
            ..DopriOptions::default()
        }),
        None => Integrator::Rk4 { dt: d.dt },
    };
    let precision = match a.arithmetic {
        ArithmeticArg::Exact => None,
        ArithmeticArg::F64 => Some(Precision::F64),
        ArithmeticArg::F32 => Some(Precision::F32),
    };
    let arithmetic = match (precision, a.resync_steps) {
        (None, Some(_)) => {
            return Err(usage(
                "--resync-steps applies to --arithmetic f64 or f32 only",
            ));
        }
        (None, None) => Arithmetic::Exact,
        (Some(precision), r) => Arithmetic::AngleAddition {
            resync_steps: r.unwrap_or(64),
            precision,
        },
    };
    let traj = with_threads(d.threads, |parallelism| {
        let o = SimOptions {
            t_end: d.duration,
            sample_interval: a.sample,
            integrator,
            parallelism,
        };
        simulate_with(&model, &th0, &o, arithmetic).map_err(usage_of)
    })?;
    let sum = analysis::summarize(&graph, &traj, d.tol).map_err(usage_of)?;
    let mut phases_csv = None;
    if phases_out.is_some() {
        let mut s = String::from("t");
        for i in 0..graph.len() {
            let _ = write!(s, ",theta_{}", i + 1);
        }
        s.push('\n');
        for k in 0..traj.len() {
            let _ = write!(s, "{}", traj.times[k]);
            for x in traj.sample(k) {
                let _ = write!(s, ",{x}");
            }
            s.push('\n');
        }
        phases_csv = Some(s);
    }
    let mut diffs_csv = None;
    if diffs_out.is_some() {
        let edges = analysis::pair_differences(&graph, &th0).map_err(usage_of)?;
        let mut s = String::from("t");
        for e in &edges {
            let _ = write!(s, ",d_{}_{}", e.i + 1, e.j + 1);
        }
        s.push('\n');
        for k in 0..traj.len() {
            let _ = write!(s, "{}", traj.times[k]);
            for e in analysis::pair_differences(&graph, traj.sample(k)).map_err(usage_of)? {
                let _ = write!(s, ",{}", e.diff);
            }
            s.push('\n');
        }
        diffs_csv = Some(s);
    }
    if let (Some(f), Some(s)) = (phases_out, phases_csv) {
        f.commit(s.as_bytes())?;
    }
    if let (Some(f), Some(s)) = (diffs_out, diffs_csv) {
        f.commit(s.as_bytes())?;
    }
    let roots = graph.root_set();
    // The spectrum is informative only; a graph too large for it still runs.
    let rate = spectrum::laplacian_spectrum(&graph)
        .ok()
        .and_then(|s| spectrum::slowest_rate(&s, d.gamma));
    if a.json {
        emit_json(&json!({
                "n": graph.len(),
                "edges": graph.edge_count(),
                "spanning_tree": sum.spanning_tree,
                "root_set": one_based(&roots),
                "connected": graph.is_connected(),
                "antiphase_set_nonempty": sum.antiphase_set_nonempty,
                "duration": traj.times.last().copied().unwrap_or(0.0),
                "seed": d.seed,
                "omega": a.omega,
                "gamma": d.gamma,
                "max_antiphase_error": sum.max_antiphase_error,
                "sync_time": sum.sync_time,
                "tolerance": d.tol,
                "antiphase_order": sum.antiphase_order,
                "slowest_rate": rate,
        }))?;
    } else {
        println!(
            "fish {}, edges {}, spanning tree {} (root set {:?})",
            graph.len(),
            graph.edge_count(),
            sum.spanning_tree,
            one_based(&roots)
        );
        println!("antiphase set E* non-empty: {}", sum.antiphase_set_nonempty);
        println!(
            "max |dtheta mod 2pi - pi| at t = {}: {:.3e}",
            traj.times.last().copied().unwrap_or(0.0),
            sum.max_antiphase_error
        );
        match sum.sync_time {
            Some(t) => println!("synchronized within {} at t = {t}", d.tol),
            None => println!("not synchronized within {}", d.tol),
        }
        if let Some(r) = rate {
            println!("slowest linear rate gamma * min Re lambda(L): {r:.6}");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn graph_file_format() {
        let g = parse_graph("# a pair\nn 3\n1 2\n2 1 # back\n\n2 3\n").unwrap();
        assert_eq!(g.len(), 3);
        assert_eq!(g.neighbour_lists(), vec![vec![1], vec![0], vec![1]]);
        assert!(parse_graph("0 1\n").is_err());
        assert!(parse_graph("1 x\n").is_err());
        assert!(parse_graph("n 2\n1 3\n").is_err());
        assert!(parse_graph("").is_err());
        assert!(parse_graph("1 1\n").is_err());
    }
}

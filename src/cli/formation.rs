//! `shoal formation`: antiphase synchronization of a fish formation
//! (thesis ch. 4, eqs. 4.2-4.8).
//!
//! Simulates `theta_i' = omega + gamma sum_{j in N_i} sin(theta_i - theta_j)`
//! on a diamond formation (`--diamond 2,3,4,3,2`, neighbour rule of section
//! 4.2.1) or on any directed graph (`--graph FILE`), prints the convergence
//! summary (text or `--json`) and writes CSV of the phases and of the
//! neighbour phase differences. Labels are 1-based as in section 4.2.2.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde_json::{Value, json};
use shoal_formation::analysis::{self, MonteCarloOptions};
use shoal_formation::dynamics::{
    DopriOptions, Integrator, Parallelism, PhaseModel, SimOptions, simulate,
};
use shoal_formation::formation::Formation;
use shoal_formation::graph::Graph;
use shoal_formation::{FormationError, rng, spectrum};

use super::{CliError, CliResult};

/// Arguments of `shoal formation`.
#[derive(Debug, clap::Args)]
#[command(group(
    // The options of a simulation run, which --neighbors and --spectrum
    // (print and exit) do not read.
    clap::ArgGroup::new("simulation").multiple(true).args([
        "duration", "dt", "omega", "gamma", "seed", "tol", "sample", "adaptive", "parallel",
        "monte_carlo", "csv_phases", "csv_diffs",
    ])
))]
pub struct FormationArgs {
    /// Diamond formation: column lengths front to back, e.g. 2,3,4,3,2 (Fig. 4.3).
    #[arg(long, value_delimiter = ',', conflicts_with = "graph")]
    pub diamond: Option<Vec<usize>>,
    /// Graph file instead of a diamond: lines "i j" (1-based) for a directed
    /// edge (i, j), i.e. fish j listens to fish i; "n N" sets the number of
    /// fish; '#' starts a comment.
    #[arg(long)]
    pub graph: Option<PathBuf>,
    /// Print the neighbour lists N_i (1-based, label order) and exit.
    #[arg(long, conflicts_with_all = ["spectrum", "simulation"])]
    pub neighbors: bool,
    /// Print the Laplacian spectrum and exit.
    #[arg(long, conflicts_with = "simulation")]
    pub spectrum: bool,
    /// Simulated time in seconds.
    #[arg(long, default_value_t = 200.0)]
    pub duration: f64,
    /// RK4 step (or first step of --adaptive).
    #[arg(long, default_value_t = 0.01)]
    pub dt: f64,
    /// Common frequency omega (rad/s); 0 is eq. (4.5).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub omega: f64,
    /// Coupling gain gamma (> 0); eq. (4.3) is 1.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub gamma: f64,
    /// Seed of the random initial phases in [0, 2 pi).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Tolerance of the sync time on max |dtheta mod 2 pi - pi|.
    #[arg(long, default_value_t = 1e-3)]
    pub tol: f64,
    /// Recording interval of the CSV and of the sync time (s).
    #[arg(long, default_value_t = 0.1)]
    pub sample: f64,
    /// Adaptive Dormand-Prince 5(4) instead of RK4, with this tolerance.
    #[arg(long)]
    pub adaptive: Option<f64>,
    /// Use all cores (identical results).
    #[arg(long)]
    pub parallel: bool,
    /// Monte Carlo over this many random initial conditions (Theorem 4.2.5;
    /// RK4, no CSV).
    #[arg(long, conflicts_with_all = ["sample", "adaptive", "csv_phases", "csv_diffs"])]
    pub monte_carlo: Option<usize>,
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

fn core(e: FormationError) -> CliError {
    CliError::Core(e.to_string())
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
    Graph::from_edges(n, &edges).map_err(core)
}

fn one_based(v: &[usize]) -> Vec<usize> {
    v.iter().map(|x| x + 1).collect()
}

fn fmt_f(x: f64) -> String {
    format!("{x:.12e}")
}

/// Runs `shoal formation`.
pub fn run(a: FormationArgs) -> CliResult {
    let graph = match (&a.diamond, &a.graph) {
        (Some(cols), None) => Formation::diamond(cols).map_err(core)?.graph(),
        (None, Some(path)) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| CliError::io(path.display().to_string(), e))?;
            parse_graph(&text)?
        }
        (None, None) => return Err(usage("give --diamond L1,L2,... or --graph FILE")),
        (Some(_), Some(_)) => return Err(usage("--diamond and --graph are exclusive")),
    };
    let lists = graph.neighbour_lists();
    if a.neighbors {
        if a.json {
            let v: Vec<Vec<usize>> = lists.iter().map(|l| one_based(l)).collect();
            println!("{}", json!({ "neighbors": v }));
        } else {
            for (i, l) in lists.iter().enumerate() {
                let s: Vec<String> = l.iter().map(|j| (j + 1).to_string()).collect();
                println!("{}: {}", i + 1, s.join(" "));
            }
        }
        return Ok(());
    }
    if a.spectrum {
        let spec = spectrum::laplacian_spectrum(&graph).map_err(core)?;
        if a.json {
            let v: Vec<Value> = spec.iter().map(|z| json!([z.re, z.im])).collect();
            println!("{}", json!({ "laplacian_eigenvalues": v }));
        } else {
            for z in &spec {
                println!("{} {}", fmt_f(z.re), fmt_f(z.im));
            }
        }
        return Ok(());
    }
    let model = PhaseModel::new(graph.clone(), a.omega, a.gamma).map_err(core)?;
    let par = if a.parallel {
        Parallelism::Rayon
    } else {
        Parallelism::Serial
    };
    if let Some(runs) = a.monte_carlo {
        let o = MonteCarloOptions {
            runs,
            seed: a.seed,
            t_end: a.duration,
            dt: a.dt,
            tol: a.tol,
            parallel: a.parallel,
        };
        let r = analysis::monte_carlo(&model, &o).map_err(core)?;
        let times: Vec<f64> = r.sync_times.iter().flatten().copied().collect();
        let mean_sync = if times.is_empty() {
            None
        } else {
            Some(times.iter().sum::<f64>() / times.len() as f64)
        };
        if a.json {
            println!(
                "{}",
                json!({"runs": runs, "converged": r.converged, "fraction": r.fraction,
                       "mean_sync_time": mean_sync, "tolerance": a.tol, "duration": a.duration, "seed": a.seed})
            );
        } else {
            println!(
                "runs {runs}, reached antiphase {} ({:.4}), mean sync time {:?}",
                r.converged, r.fraction, mean_sync
            );
        }
        return Ok(());
    }
    let th0 = rng::initial_phases(a.seed, 0, graph.len());
    let integrator = match a.adaptive {
        Some(tol) => Integrator::DormandPrince(DopriOptions {
            rtol: tol,
            atol: tol,
            h_init: a.dt,
            ..DopriOptions::default()
        }),
        None => Integrator::Rk4 { dt: a.dt },
    };
    let o = SimOptions {
        t_end: a.duration,
        sample_interval: a.sample,
        integrator,
        parallelism: par,
    };
    let traj = simulate(&model, &th0, &o).map_err(core)?;
    let sum = analysis::summarize(&graph, &traj, a.tol).map_err(core)?;
    if let Some(path) = &a.csv_phases {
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
        std::fs::write(path, s).map_err(|e| CliError::io(path.display().to_string(), e))?;
    }
    if let Some(path) = &a.csv_diffs {
        let edges = analysis::pair_differences(&graph, &th0).map_err(core)?;
        let mut s = String::from("t");
        for e in &edges {
            let _ = write!(s, ",d_{}_{}", e.i + 1, e.j + 1);
        }
        s.push('\n');
        for k in 0..traj.len() {
            let _ = write!(s, "{}", traj.times[k]);
            for e in analysis::pair_differences(&graph, traj.sample(k)).map_err(core)? {
                let _ = write!(s, ",{}", e.diff);
            }
            s.push('\n');
        }
        std::fs::write(path, s).map_err(|e| CliError::io(path.display().to_string(), e))?;
    }
    let roots = graph.root_set();
    // The spectrum is informative only; a graph too large for it still runs.
    let rate = spectrum::laplacian_spectrum(&graph)
        .ok()
        .and_then(|s| spectrum::slowest_rate(&s, a.gamma));
    if a.json {
        println!(
            "{}",
            json!({
                "n": graph.len(),
                "edges": graph.edge_count(),
                "spanning_tree": sum.spanning_tree,
                "root_set": one_based(&roots),
                "connected": graph.is_connected(),
                "antiphase_set_nonempty": sum.antiphase_set_nonempty,
                "duration": traj.times.last().copied().unwrap_or(0.0),
                "seed": a.seed,
                "omega": a.omega,
                "gamma": a.gamma,
                "max_antiphase_error": sum.max_antiphase_error,
                "sync_time": sum.sync_time,
                "tolerance": a.tol,
                "antiphase_order": sum.antiphase_order,
                "slowest_rate": rate,
            })
        );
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
            Some(t) => println!("synchronized within {} at t = {t}", a.tol),
            None => println!("not synchronized within {}", a.tol),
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

//! `shoal games obstacle | sweep thesis|experiments | fit`: the obstacle-removal game of thesis
//! chapter 6 (shoal-games `obstacle` module).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use serde_json::{Value, json};
use shoal_games::GamesError;
use shoal_games::limits;
use shoal_games::obstacle::evolution::{Evolution, RoleCounts, ThresholdSchedule};
use shoal_games::obstacle::experiments::{self, TABLE_6_3, TABLE_6_3_OBSTACLE_3};
use shoal_games::obstacle::fit::{self, FitResult};
use shoal_games::obstacle::montecarlo::{self, Control, PointResult, SweepResult, unit_rng};

use super::outfile::{OutFile, reserve_all};
use super::{CliError, CliResult};

/// A game or setting rejected by shoal-games: a command-line value (exit
/// status 2).
fn bad_value(e: GamesError) -> CliError {
    CliError::Usage(e.to_string())
}

/// Writes a reserved output (if any) atomically.
fn commit(out: Option<OutFile>, text: &str) -> CliResult {
    match out {
        Some(f) => f.commit(text.as_bytes()),
        None => Ok(()),
    }
}

/// A comma-separated list: every entry must be a value (an empty entry,
/// as in `2,,3` or `0.5,`, is an error, not skipped).
fn parse_list<T: std::str::FromStr>(option: &str, text: &str) -> CliResult<Vec<T>> {
    text.split(',')
        .map(str::trim)
        .map(|s| {
            if s.is_empty() {
                return Err(CliError::Usage(format!(
                    "{option}: `{text}` has an empty entry (values are separated by single commas)"
                )));
            }
            s.parse::<T>()
                .map_err(|_| CliError::Usage(format!("{option}: `{s}` is not a valid value")))
        })
        .collect()
}

fn path_of(p: &Option<PathBuf>) -> Option<&Path> {
    p.as_deref()
}

/// The threshold of `shoal games obstacle`: one of three forms.
#[derive(Debug, clap::Args)]
#[group(id = "task_threshold", multiple = false)]
pub struct ThresholdArgs {
    /// Threshold T in (0, N]. Default 0.4 N.
    #[arg(long, allow_negative_numbers = true)]
    pub threshold: Option<f64>,
    /// Threshold as a fraction of N, T = f N.
    #[arg(long, allow_negative_numbers = true)]
    pub threshold_frac: Option<f64>,
    /// Changing task: `first_task:T,...`, e.g. `1:1,2001:9,4001:1`.
    #[arg(long, allow_hyphen_values = true)]
    pub schedule: Option<String>,
}

/// Arguments of `shoal games obstacle`: one evolution (section 6.2) or the
/// means of `--runs` independent ones.
#[derive(Debug, clap::Args)]
pub struct ObstacleArgs {
    /// A thesis figure's setting: 6.13-6.18 (fixed tasks, N = 10) or
    /// 6.35-6.37 (changed tasks); explicit options below override it.
    #[arg(long)]
    pub preset: Option<String>,
    /// Group size N (>= 2). Default 10.
    #[arg(long)]
    pub fish: Option<usize>,
    /// The task's threshold (at most one of the three; default 0.4 N).
    #[command(flatten)]
    pub task: ThresholdArgs,
    /// Update rate lambda in (0, 1) of eq. (6.4). Default 0.9.
    #[arg(long, allow_negative_numbers = true)]
    pub lambda: Option<f64>,
    /// Steepness beta of eq. (6.2).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub beta: f64,
    /// Tasks per evolution (at most 10^9; tasks x runs at most 10^12).
    #[arg(long, default_value_t = 10_000)]
    pub tasks: u64,
    /// Independent runs, at most 2^24 (the means and intervals are over runs).
    #[arg(long, default_value_t = 1)]
    pub runs: u64,
    /// Master seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Initial personality of every fish, or one per fish (comma list).
    #[arg(long, default_value = "0.5", allow_hyphen_values = true)]
    pub initial: String,
    /// Write the per-task records of run 0 (s_i, I_n, n_C, n_B, success,
    /// roles) to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the per-fish role percentages of run 0 to this CSV file.
    #[arg(long)]
    pub roles_csv: Option<PathBuf>,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
    /// Worker threads, 1 to 1024 (default: all cores; results are identical for every count).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Add the wall-clock time (`wall_seconds`) to the output.
    #[arg(long)]
    pub timings: bool,
}

fn preset_evolution(name: &str) -> CliResult<Evolution> {
    let name = name.trim_start_matches("fig").trim_start_matches('.');
    experiments::fixed_tasks()
        .map_err(bad_value)?
        .into_iter()
        .chain(experiments::changed_tasks().map_err(bad_value)?)
        .find(|c| c.figure == name)
        .map(|c| c.evolution)
        .ok_or_else(|| {
            CliError::Usage(format!(
                "--preset: unknown figure `{name}` (use 6.13-6.18 or 6.35-6.37)"
            ))
        })
}

fn build_evolution(a: &ObstacleArgs) -> CliResult<Evolution> {
    let base = a.preset.as_deref().map(preset_evolution).transpose()?;
    let n = a.fish.or(base.as_ref().map(Evolution::n)).unwrap_or(10);
    // Before anything of size N is allocated (the initial personalities).
    shoal_games::obstacle::task::check_group_size(n).map_err(bad_value)?;
    limits::check_fish(n).map_err(bad_value)?;
    let lambda = a
        .lambda
        .or(base.as_ref().map(Evolution::lambda))
        .unwrap_or(0.9);
    let schedule = if let Some(s) = &a.task.schedule {
        ThresholdSchedule::parse(s).map_err(bad_value)?
    } else if let Some(t) = a.task.threshold {
        ThresholdSchedule::constant(t)
    } else if let Some(f) = a.task.threshold_frac {
        ThresholdSchedule::constant(f * n as f64)
    } else if let Some(b) = &base {
        let scale = n as f64 / b.n() as f64;
        ThresholdSchedule::new(
            b.schedule()
                .segments()
                .iter()
                .map(|&(k, t)| (k, t * scale))
                .collect(),
        )
        .map_err(bad_value)?
    } else {
        ThresholdSchedule::constant(0.4 * n as f64)
    };
    let initial: Vec<f64> = parse_list("--initial", &a.initial)?;
    let initial = match initial.as_slice() {
        [s] => vec![*s; n],
        _ => initial,
    };
    Evolution::new(n, lambda, schedule.threshold_at(1), a.tasks)
        .and_then(|e| e.with_schedule(schedule))
        .and_then(|e| e.with_beta(a.beta))
        .and_then(|e| e.with_initial(initial))
        .map_err(bad_value)
}

fn records_csv(ev: &Evolution, seed: u64, tr: &shoal_games::obstacle::evolution::Trace) -> String {
    let n = ev.n();
    let mut out = format!(
        "# shoal games obstacle: N={} lambda={} beta={} tasks={} seed={} run=0 schedule={:?} initial={:?}; s_i after the task's update; role 0 initiator, 1 follower, 2 free-rider\n",
        n,
        ev.lambda(),
        ev.beta(),
        ev.tasks(),
        seed,
        ev.schedule().segments(),
        ev.initial()
    );
    out.push_str("task,threshold,initiator,n_c,n_b,success");
    for i in 1..=n {
        out.push_str(&format!(",s_{i}"));
    }
    for i in 1..=n {
        out.push_str(&format!(",role_{i}"));
    }
    out.push('\n');
    for k in 0..tr.tasks() {
        out.push_str(&format!(
            "{},{},{},{},{},{}",
            k + 1,
            tr.threshold[k],
            tr.initiator[k] + 1,
            tr.n_c[k],
            tr.n_b[k],
            u8::from(tr.success[k])
        ));
        for s in &tr.personalities[k * n..(k + 1) * n] {
            out.push_str(&format!(",{s}"));
        }
        for r in &tr.roles[k * n..(k + 1) * n] {
            out.push_str(&format!(",{r}"));
        }
        out.push('\n');
    }
    out
}

fn point_json(p: &PointResult) -> Value {
    serde_json::to_value(p).unwrap_or(Value::Null)
}

/// `shoal games obstacle`.
pub fn run_obstacle(a: ObstacleArgs) -> CliResult {
    let ev = build_evolution(&a)?;
    // Every size, the work and the outputs are checked before any work.
    montecarlo::check_sweep(std::slice::from_ref(&ev), a.runs, a.threads).map_err(bad_value)?;
    if a.csv.is_some() {
        ev.check_trace().map_err(bad_value)?;
    }
    let [csv_out, roles_out] = reserve_all([path_of(&a.csv), path_of(&a.roles_csv)])?;
    let result = montecarlo::run_sweep(
        std::slice::from_ref(&ev),
        a.runs,
        a.seed,
        Control {
            threads: a.threads,
            ..Default::default()
        },
    )
    .map_err(bad_value)?;
    let p = &result.points[0];
    // Run 0 again (the same stream as unit (0, 0)): full records only when
    // asked for, role counts (O(N) memory) always.
    if let Some(out) = csv_out {
        let trace = ev
            .try_trace(&mut unit_rng(a.seed, 0, 0))
            .map_err(bad_value)?;
        out.commit(records_csv(&ev, a.seed, &trace).as_bytes())?;
    }
    let mut counts = RoleCounts::new(ev.n());
    ev.run(&mut unit_rng(a.seed, 0, 0), &mut counts);
    let roles = counts.percentages();
    if let Some(file) = roles_out {
        let mut out = String::from("fish,initiator_pct,follower_pct,free_rider_pct\n");
        for (i, r) in roles.iter().enumerate() {
            out.push_str(&format!("{},{},{},{}\n", i + 1, r[0], r[1], r[2]));
        }
        file.commit(out.as_bytes())?;
    }
    if a.json {
        let mut v = point_json(p);
        v["seed"] = json!(a.seed);
        v["schedule"] = json!(ev.schedule().segments());
        v["initial"] = json!(ev.initial());
        v["role_percent_run0"] = json!(roles);
        if a.timings {
            v["wall_seconds"] = json!(result.wall_seconds);
        }
        println!("{}", super::json_pretty(&v)?);
    } else {
        println!(
            "obstacle game: N={} T={} lambda={} beta={} tasks={} runs={} seed={}",
            p.n, p.threshold, p.lambda, p.beta, p.tasks, p.runs, a.seed
        );
        for q in [
            "n_c",
            "n_b",
            "n_c_frac",
            "n_b_frac",
            "mean_s",
            "success_rate",
        ] {
            if let Some(e) = p.estimate(q) {
                if e.half_width.is_finite() {
                    println!("  {q:<13} {:.6} +- {:.6}", e.mean, e.half_width);
                } else {
                    // One run: no confidence interval.
                    println!("  {q:<13} {:.6} +- n/a (one run)", e.mean);
                }
            }
        }
        if a.timings {
            println!("  wall {:.3} s", result.wall_seconds);
        }
    }
    Ok(())
}

/// Arguments of `shoal games sweep`: the setting is the subcommand.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// The setting.
    #[command(subcommand)]
    pub preset: SweepCommand,
}

/// The settings of `shoal games sweep`.
#[derive(Debug, clap::Subcommand)]
pub enum SweepCommand {
    /// Fixed-task evolutions over a grid N x lambda x T/N (section 6.4.2;
    /// default 1080 points x 100 runs x 10^4 tasks).
    Thesis(ThesisSweepArgs),
    /// The model's Table 6.3: N = 2..5, lambda = 0.9, T from Table 6.2
    /// (default 100 tasks, 1000 runs).
    Experiments(ExperimentsSweepArgs),
}

/// What every sweep reads: runs, tasks, beta, seed, threads, outputs.
#[derive(Debug, clap::Args)]
pub struct SweepRunArgs {
    /// Runs per point (default: 100, or 1000 for `experiments`).
    #[arg(long)]
    pub runs: Option<u64>,
    /// Tasks per run (default: 10^4, or 100 for `experiments`).
    #[arg(long)]
    pub tasks: Option<u64>,
    /// Steepness beta of eq. (6.2).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub beta: f64,
    /// Master seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads, 1 to 1024 (default: all cores; results are identical for every count).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the records as CSV to this file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the JSON to this file.
    #[arg(long, short = 'o')]
    pub output: Option<PathBuf>,
    /// Print the JSON on stdout (instead of the text table).
    #[arg(long)]
    pub json: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Add the wall-clock time (`wall_seconds`) and the thread count
    /// (`threads`) to the JSON, the CSV's comment line and the text.
    #[arg(long)]
    pub timings: bool,
}

/// `shoal games sweep thesis`.
#[derive(Debug, clap::Args)]
pub struct ThesisSweepArgs {
    /// Group sizes, comma-separated (default: the thesis's).
    #[arg(long)]
    pub fish: Option<String>,
    /// Update rates, comma-separated.
    #[arg(long, allow_hyphen_values = true)]
    pub lambda: Option<String>,
    /// Thresholds as fractions of N, comma-separated.
    #[arg(long, allow_hyphen_values = true)]
    pub threshold_frac: Option<String>,
    /// Runs, tasks, outputs.
    #[command(flatten)]
    pub run: SweepRunArgs,
}

/// `shoal games sweep experiments`.
#[derive(Debug, clap::Args)]
pub struct ExperimentsSweepArgs {
    /// Runs, tasks, outputs.
    #[command(flatten)]
    pub run: SweepRunArgs,
}

fn sweep_with_progress(
    points: &[Evolution],
    runs: u64,
    seed: u64,
    threads: Option<usize>,
    bar: bool,
) -> CliResult<SweepResult> {
    let done = AtomicU64::new(0);
    let finished = AtomicBool::new(false);
    let units = points.len() as u64 * runs;
    std::thread::scope(|scope| {
        if bar {
            let pb = indicatif::ProgressBar::new(units);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} runs ({eta} left)",
            ) {
                pb.set_style(style);
            }
            let (done, finished) = (&done, &finished);
            scope.spawn(move || {
                while !finished.load(Ordering::Relaxed) {
                    pb.set_position(done.load(Ordering::Relaxed));
                    std::thread::sleep(Duration::from_millis(100));
                }
                pb.set_position(done.load(Ordering::Relaxed));
                pb.finish_and_clear();
            });
        }
        let r = montecarlo::run_sweep(
            points,
            runs,
            seed,
            Control {
                progress: Some(&done),
                cancel: None,
                threads,
            },
        );
        finished.store(true, Ordering::Relaxed);
        r.map_err(bad_value)
    })
}

/// `shoal games sweep`.
pub fn run_sweep(a: SweepArgs) -> CliResult {
    let (preset, a, grid) = match &a.preset {
        SweepCommand::Thesis(t) => ("thesis", &t.run, Some(t)),
        SweepCommand::Experiments(e) => ("experiments", &e.run, None),
    };
    let (points, runs, cases) = if let Some(g) = grid {
        let ns = match &g.fish {
            Some(s) => parse_list::<usize>("--fish", s)?,
            None => experiments::SWEEP_N.to_vec(),
        };
        let ls = match &g.lambda {
            Some(s) => parse_list::<f64>("--lambda", s)?,
            None => experiments::sweep_lambdas(),
        };
        let fs = match &g.threshold_frac {
            Some(s) => parse_list::<f64>("--threshold-frac", s)?,
            None => experiments::sweep_threshold_fracs(),
        };
        let tasks = a.tasks.unwrap_or(experiments::SIM_TASKS);
        let points = montecarlo::grid(&ns, &ls, &fs, tasks, a.beta).map_err(bad_value)?;
        (points, a.runs.unwrap_or(experiments::SWEEP_RUNS), None)
    } else {
        let t = experiments::fitted_thresholds().map_err(bad_value)?;
        let cases = experiments::experimental_setting(t).map_err(bad_value)?;
        let tasks = a.tasks.unwrap_or(experiments::EXPERIMENT_TASKS);
        let points = cases
            .iter()
            .map(|c| {
                Evolution::new(c.n, 0.9, c.evolution.schedule().threshold_at(1), tasks)
                    .and_then(|e| e.with_beta(a.beta))
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(bad_value)?;
        (points, a.runs.unwrap_or(1000), Some(cases))
    };
    // Sizes, work and outputs checked before any work.
    montecarlo::check_sweep(&points, runs, a.threads).map_err(bad_value)?;
    let [csv_out, json_out] = reserve_all([path_of(&a.csv), path_of(&a.output)])?;
    let result = sweep_with_progress(&points, runs, a.seed, a.threads, !a.quiet)?;
    let mut v = serde_json::to_value(&result)?;
    if let (false, Some(m)) = (a.timings, v.as_object_mut()) {
        m.remove("wall_seconds");
        m.remove("threads");
    }
    v["preset"] = json!(preset);
    v["beta"] = json!(a.beta);
    if let Some(cases) = &cases {
        let all: Vec<_> = TABLE_6_3
            .iter()
            .chain(std::iter::once(&TABLE_6_3_OBSTACLE_3))
            .collect();
        if let Some(pts) = v["points"].as_array_mut() {
            for ((p, c), t) in pts.iter_mut().zip(cases).zip(all) {
                p["obstacle"] = json!(c.obstacle);
                p["table_6_3"] = json!({"n_c": t.2, "n_b": t.3, "success_rate": t.4});
            }
        }
    }
    if let Some(out) = csv_out {
        let mut csv = result.to_csv();
        if !a.timings {
            // The comment line without wall_seconds= and threads= (the
            // same seed gives the same bytes).
            let first = csv.find('\n').unwrap_or(csv.len());
            let line = match csv[..first].find(" wall_seconds=") {
                Some(k) => csv[..k].to_string(),
                None => csv[..first].to_string(),
            };
            csv.replace_range(..first, &line);
        }
        out.commit(csv.as_bytes())?;
    }
    let text = super::json_pretty(&v)?;
    commit(json_out, &text)?;
    if a.json {
        println!("{text}");
    } else {
        print!(
            "sweep ({preset}): {} points x {} runs = {} tasks",
            result.points.len(),
            runs,
            result.total_tasks,
        );
        if a.timings {
            print!(
                " in {:.2} s on {} threads ({:.1} M tasks/s)",
                result.wall_seconds,
                result.threads,
                result.total_tasks as f64 / result.wall_seconds / 1e6
            );
        }
        println!();
        println!("     N  lambda      T     n_C/N   mean s     n_B/N  success");
        for p in &result.points {
            println!(
                "{:>6} {:>7} {:>6.2} {:>9.4} {:>8.4} {:>9.4} {:>8.4}",
                p.n,
                p.lambda,
                p.threshold,
                p.mean.n_c_frac,
                p.mean.mean_s,
                p.mean.n_b_frac,
                p.mean.success_rate
            );
        }
    }
    Ok(())
}

/// Arguments of `shoal games fit`: the least-squares threshold of each
/// obstacle (section 6.3.2, Table 6.2).
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Steepness beta of eq. (6.2), fixed during the fit.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub beta: f64,
    /// Success-rate table laid out as Table 6.1 (header `label,n_C...`, one
    /// row per obstacle, rates as fractions or `57%`); default Table 6.1.
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Also scan beta: `lo:hi:step` (goodness of fit as a function of beta).
    #[arg(long, allow_hyphen_values = true)]
    pub scan_beta: Option<String>,
    /// RMSE bound for the "acceptable" beta of the scan (with --scan-beta).
    #[arg(
        long,
        default_value_t = 1e-3,
        allow_negative_numbers = true,
        requires = "scan_beta"
    )]
    pub rmse_max: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

fn fit_json(f: &FitResult) -> Value {
    json!({"label": f.label, "T": f.t, "sse": f.sse, "r2": f.r2, "rmse": f.rmse})
}

/// `shoal games fit`.
pub fn run_fit(a: FitArgs) -> CliResult {
    if !(a.beta.is_finite() && a.beta > 0.0) {
        return Err(CliError::Usage(format!(
            "--beta = {}: the fit needs a finite beta > 0 (T is not identifiable at beta = 0)",
            a.beta
        )));
    }
    if !(a.rmse_max.is_finite() && a.rmse_max > 0.0) {
        return Err(CliError::Usage(format!(
            "--rmse-max = {}: must be a finite number > 0",
            a.rmse_max
        )));
    }
    let (tables, source) = match &a.table {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| CliError::io(path.display().to_string(), e))?;
            (fit::parse_table(&text)?, path.display().to_string())
        }
        None => (fit::table_6_1(), "Table 6.1".to_string()),
    };
    let fits = fit::fit_all(&tables, a.beta).map_err(bad_value)?;
    let mut scan = Vec::new();
    let mut min_beta = None;
    if let Some(spec) = &a.scan_beta {
        let parts: Vec<f64> = spec
            .split(':')
            .map(|s| s.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| CliError::Usage(format!("--scan-beta: `{spec}` is not lo:hi:step")))?;
        let [lo, hi, step] = parts[..] else {
            return Err(CliError::Usage(format!(
                "--scan-beta: `{spec}` is not lo:hi:step"
            )));
        };
        if !(lo > 0.0 && hi >= lo && step > 0.0 && hi.is_finite()) || (hi - lo) / step > 1e5 {
            return Err(CliError::Usage(
                "--scan-beta: need 0 < lo <= hi, step > 0, at most 1e5 steps".into(),
            ));
        }
        let betas: Vec<f64> = (0..=((hi - lo) / step + 1e-9) as usize)
            .map(|k| lo + step * k as f64)
            .collect();
        scan = betas
            .iter()
            .copied()
            .zip(fit::goodness_vs_beta(&tables, &betas).map_err(bad_value)?)
            .collect();
        min_beta = fit::min_acceptable_beta(&tables, a.rmse_max, lo, hi).map_err(bad_value)?;
    }
    if a.json {
        let mut v = json!({
            "beta": a.beta,
            "table": source,
            "obstacles": fits.iter().map(fit_json).collect::<Vec<_>>(),
        });
        if a.scan_beta.is_some() {
            v["scan"] = json!(scan
                .iter()
                .map(|(b, fs)| json!({"beta": b, "obstacles": fs.iter().map(fit_json).collect::<Vec<_>>()}))
                .collect::<Vec<_>>());
            v["rmse_max"] = json!(a.rmse_max);
            v["min_acceptable_beta"] = json!(min_beta);
        }
        println!("{}", super::json_pretty(&v)?);
    } else {
        println!("fit of eq. (6.2) at beta = {} to {source}", a.beta);
        println!(
            "{:<14} {:>10} {:>12} {:>12} {:>12}",
            "", "T", "SSE", "R-square", "RMSE"
        );
        for f in &fits {
            println!(
                "{:<14} {:>10.4} {:>12.4e} {:>12.8} {:>12.4e}",
                f.label, f.t, f.sse, f.r2, f.rmse
            );
        }
        for (b, fs) in &scan {
            let worst = fs.iter().map(|f| f.rmse).fold(0.0, f64::max);
            let sse = fs.iter().map(|f| f.sse).fold(0.0, f64::max);
            println!("beta {b:>8.3}: worst SSE {sse:.3e}, worst RMSE {worst:.3e}");
        }
        if a.scan_beta.is_some() {
            match min_beta {
                Some(b) => println!("worst RMSE < {} for beta >= {b:.4}", a.rmse_max),
                None => println!("worst RMSE never below {} in the scanned range", a.rmse_max),
            }
        }
    }
    Ok(())
}

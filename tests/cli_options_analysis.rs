//! Every option of every leaf subcommand of `shoal cpg`, `shoal formation`
//! and `shoal games` is read (issue 14): the test walks the clap tree
//! (`shoal::cli::Cli::command()`), requires an entry in [`table`] for each
//! leaf and each of its options (a new option without an entry fails, and
//! so does an entry for an option that no longer exists), and runs each
//! entry through the real binary: giving the option changes the output
//! (exit status, stdout and the files written, compared with a baseline run
//! of the same subcommand) or is rejected with exit status 2. The few
//! options that must not change the results (`--threads`, and `--quiet`
//! where the only progress output is a bar that a pipe never shows) are
//! checked to give the same bytes instead.
//!
//! Also: the JSON outputs carry `"schema_version": 1`, and the same seed
//! gives the same bytes (timings only under `--timings`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

use clap::CommandFactory;

/// What giving an option must do.
#[derive(Clone, Copy)]
enum Expect {
    /// Changes stdout, the files written or the exit status.
    Changes,
    /// Changes stderr (progress and throughput lines).
    ChangesStderr,
    /// Is rejected with exit status 2 (the baseline runs).
    Rejected,
    /// Gives the same bytes (results are identical by design).
    Same,
}

/// One entry: the option, what to add to the leaf's baseline for both runs,
/// the option's own arguments, and the expectation.
struct Entry {
    long: &'static str,
    base: &'static [&'static str],
    with: &'static [&'static str],
    expect: Expect,
}

const fn e(long: &'static str, with: &'static [&'static str], expect: Expect) -> Entry {
    Entry {
        long,
        base: &[],
        with,
        expect,
    }
}

const fn eb(
    long: &'static str,
    base: &'static [&'static str],
    with: &'static [&'static str],
    expect: Expect,
) -> Entry {
    Entry {
        long,
        base,
        with,
        expect,
    }
}

/// A leaf subcommand: its path, its baseline arguments, its entries.
struct Leaf {
    path: &'static [&'static str],
    base: &'static [&'static str],
    entries: Vec<Entry>,
}

use Expect::{Changes, ChangesStderr, Rejected, Same};

const FULL_CMD: &[&str] = &["--amplitudes", "0.5,0.5,0.5", "--biases=-0.7,-1.6"];

/// The options every CPG model reads (its command, run and output).
fn cpg_common() -> Vec<Entry> {
    vec![
        e("freq", &["--freq", "2"], Changes),
        e("amplitudes", &["--amplitudes", "0.3,0.4,0.5"], Changes),
        e("biases", &["--biases", "-1,-2"], Changes),
        // Beside a full command (amplitudes and biases, offsets 0 when
        // absent: the transition layer is not used).
        eb("offsets", FULL_CMD, &["--offsets", "0.1,0,0"], Changes),
        e("direction", &["--direction", "-0.3"], Changes),
        eb("clamp", &["--freq", "3.5"], &["--clamp"], Changes),
        e("schedule", &["--schedule", "@IN/sched.toml"], Changes),
        e("speed-table", &["--speed-table", "@IN/table.toml"], Changes),
        e("duration", &["--duration", "0.02"], Changes),
        e("dt", &["--dt", "0.002"], Changes),
        e("output", &["-o", "@OUT/theta.csv"], Changes),
    ]
}

const GRAPH: &[&str] = &["--diamond", "2,3"];
const SIM_BASE: &[&str] = &["--diamond", "2,3", "--duration", "3", "--json"];
const MC_BASE: &[&str] = &[
    "--diamond",
    "2,3",
    "--runs",
    "3",
    "--duration",
    "20",
    "--json",
];

fn formation_graph() -> Vec<Entry> {
    // The baseline has --diamond: a graph file beside it is rejected
    // (tests/formation_cli.rs runs graph files).
    vec![
        // Appended to the baseline's --diamond 2,3: columns 2,3,2.
        e("diamond", &["--diamond", "2"], Changes),
        e("graph", &["--graph", "@IN/graph.txt"], Rejected),
    ]
}

fn dynamics() -> Vec<Entry> {
    vec![
        e("duration", &["--duration", "7"], Changes),
        e("dt", &["--dt", "0.02"], Changes),
        e("gamma", &["--gamma", "1.7"], Changes),
        e("seed", &["--seed", "5"], Changes),
        e("tol", &["--tol", "0.1"], Changes),
        e("threads", &["--threads", "2"], Same),
    ]
}

fn stage(k: bool) -> Vec<Entry> {
    let mut v = vec![
        e("b", &["--b", "2"], Changes),
        e("c", &["--c", "0.5"], Changes),
        e("m", &["--m", "3"], Changes),
        e("strategies", &["--strategies", "ALLC,ALLD,TFT"], Changes),
    ];
    if k {
        v.push(e("k", &["--k", "0.8"], Changes));
    }
    v
}

fn trajectory() -> Vec<Entry> {
    vec![
        // Required, so in the baseline: a second one is rejected.
        e("x0", &["--x0", "0.5,0.25,0.25"], Rejected),
        e("t-end", &["--t-end", "2"], Changes),
        e("dt", &["--dt", "0.02"], Changes),
        e("every", &["--every", "5"], Changes),
        e("output", &["-o", "@OUT/traj.csv"], Changes),
    ]
}

fn sweep_run() -> Vec<Entry> {
    vec![
        // In the baseline (a short run): a second one is rejected.
        e("runs", &["--runs", "3"], Rejected),
        e("tasks", &["--tasks", "20"], Rejected),
        e("beta", &["--beta", "5"], Changes),
        e("seed", &["--seed", "3"], Changes),
        e("threads", &["--threads", "1"], Same),
        e("csv", &["--csv", "@OUT/sweep.csv"], Changes),
        e("output", &["-o", "@OUT/sweep.json"], Changes),
        e("json", &["--json"], Changes),
        // The progress bar is drawn only on a terminal.
        e("quiet", &["--quiet"], Same),
        e("timings", &["--timings"], Changes),
    ]
}

fn table() -> Vec<Leaf> {
    let mut linear = vec![
        e("method", &["--method", "rk4"], Changes),
        e("alpha", &["--alpha", "5"], Changes),
        // Offsets stay 0 without a direction: beta shows beside one.
        eb("beta", &["--direction", "0.3"], &["--beta", "5"], Changes),
        e("mu", &["--mu", "2"], Changes),
    ];
    linear.extend(cpg_common());
    let mut ijspeert = vec![
        e("a-r", &["--a-r", "5"], Changes),
        eb("a-x", &["--direction", "0.3"], &["--a-x", "5"], Changes),
        e("coupling", &["--coupling", "1"], Changes),
    ];
    ijspeert.extend(cpg_common());
    let mut simulate = formation_graph();
    simulate.extend(dynamics());
    simulate.extend([
        e("omega", &["--omega", "-1.5"], Changes),
        // The summary's sync time is on the sample grid; the CSV shows it.
        eb(
            "sample",
            &["--csv-phases", "@OUT/p.csv"],
            &["--sample", "0.5"],
            Changes,
        ),
        e("adaptive", &["--adaptive", "1e-6"], Changes),
        // The opt-in angle-addition kernel: f32 arithmetic changes the
        // phases' last digits; the resync interval shows beside it (alone
        // it is a usage error, tested in tests/formation_cli.rs).
        e("arithmetic", &["--arithmetic", "f32"], Changes),
        eb(
            "resync-steps",
            &["--arithmetic", "f32"],
            &["--resync-steps", "2"],
            Changes,
        ),
        e("csv-phases", &["--csv-phases", "@OUT/phases.csv"], Changes),
        e("csv-diffs", &["--csv-diffs", "@OUT/diffs.csv"], Changes),
        e("json", &["--json"], Rejected),
    ]);
    // `--json` is in the baseline of simulate and monte-carlo; giving it
    // twice is a usage error, and leaving it out is checked by `text`
    // below (the text output differs).
    let mut monte_carlo = formation_graph();
    monte_carlo.extend(dynamics());
    monte_carlo.extend([
        e("runs", &["--runs", "4"], Rejected),
        e("json", &["--json"], Rejected),
    ]);
    let info = || {
        let mut v = formation_graph();
        v.push(e("json", &["--json"], Changes));
        v
    };
    let mut stage_matrix = stage(false);
    stage_matrix.extend([
        e("k", &["--k", "0.3"], Rejected),
        e("json", &["--json"], Changes),
        e("ncc", &["--ncc"], Changes),
    ]);
    let mut eq_stage = stage(true);
    eq_stage.push(e("json", &["--json"], Changes));
    let mut table51 = stage(false);
    table51.extend([
        e("k-min", &["--k-min", "0.3"], Changes),
        e("k-max", &["--k-max", "1"], Changes),
        // Every grid from ~5 points on finds all three bifurcations.
        e("grid", &["--grid", "2"], Changes),
        e("json", &["--json"], Changes),
    ]);
    let mut rep_stage = stage(true);
    rep_stage.extend(trajectory());
    let mut rep_matrix = vec![e("matrix", &["--matrix", "0,2,-1;-1,0,2;2,-1,0"], Rejected)];
    rep_matrix.extend(trajectory());
    let mut fermi = stage(false);
    fermi.extend([
        e("eta", &["--eta", "2"], Changes),
        e("runs", &["--runs", "6"], Rejected),
        e("seed", &["--seed", "2"], Changes),
        e("population", &["--population", "6"], Changes),
        e("beta", &["--beta", "1"], Changes),
        e("k0", &["--k0", "1"], Changes),
        e("k-min", &["--k-min", "0.2"], Changes),
        e("k-max", &["--k-max", "1.2"], Changes),
        e("max-games", &["--max-games", "3"], Changes),
        e("fixed-games", &["--fixed-games", "7"], Changes),
        e("json", &["--json"], Changes),
        e("output", &["-o", "@OUT/fermi.csv"], Changes),
        e("quiet", &["--quiet"], ChangesStderr),
        e("threads", &["--threads", "1"], Same),
        eb("timings", &["--json"], &["--timings"], Changes),
    ]);
    let obstacle = vec![
        e("preset", &["--preset", "6.37"], Changes),
        e("fish", &["--fish", "6"], Changes),
        e("threshold", &["--threshold", "2"], Changes),
        e("threshold-frac", &["--threshold-frac", "0.2"], Changes),
        e("schedule", &["--schedule", "1:1,51:3"], Changes),
        e("lambda", &["--lambda", "0.5"], Changes),
        e("beta", &["--beta", "4"], Changes),
        e("tasks", &["--tasks", "50"], Changes),
        e("runs", &["--runs", "3"], Changes),
        e("seed", &["--seed", "9"], Changes),
        e("initial", &["--initial", "0.2"], Changes),
        e("csv", &["--csv", "@OUT/records.csv"], Changes),
        e("roles-csv", &["--roles-csv", "@OUT/roles.csv"], Changes),
        e("json", &["--json"], Changes),
        e("threads", &["--threads", "1"], Same),
        e("timings", &["--timings"], Changes),
    ];
    let mut thesis = vec![
        e("fish", &["--fish", "3"], Changes),
        e("lambda", &["--lambda", "0.3"], Changes),
        e("threshold-frac", &["--threshold-frac", "0.7"], Changes),
    ];
    thesis.extend(sweep_run());
    let fit = vec![
        e("beta", &["--beta", "8"], Changes),
        e("table", &["--table", "@IN/fit.csv"], Changes),
        e("scan-beta", &["--scan-beta", "4:6:1"], Changes),
        eb(
            "rmse-max",
            &["--scan-beta", "4:6:1"],
            &["--rmse-max", "0.5"],
            Changes,
        ),
        e("json", &["--json"], Changes),
    ];
    vec![
        Leaf {
            path: &["cpg", "linear"],
            base: &[],
            entries: linear,
        },
        Leaf {
            path: &["cpg", "ijspeert"],
            base: &[],
            entries: ijspeert,
        },
        Leaf {
            path: &["cpg", "demo"],
            base: &[],
            entries: vec![],
        },
        Leaf {
            path: &["formation", "neighbors"],
            base: GRAPH,
            entries: info(),
        },
        Leaf {
            path: &["formation", "spectrum"],
            base: GRAPH,
            entries: info(),
        },
        Leaf {
            path: &["formation", "simulate"],
            base: SIM_BASE,
            entries: simulate,
        },
        Leaf {
            path: &["formation", "monte-carlo"],
            base: MC_BASE,
            entries: monte_carlo,
        },
        Leaf {
            path: &["games", "stage-matrix"],
            base: &["--k", "0.3"],
            entries: stage_matrix,
        },
        Leaf {
            path: &["games", "equilibria", "stage"],
            base: &[],
            entries: eq_stage,
        },
        Leaf {
            path: &["games", "equilibria", "matrix"],
            base: &["--matrix", "0,-1,2;2,0,-1;-1,2,0"],
            entries: vec![
                e("matrix", &["--matrix", "0,1;1,0"], Rejected),
                e("json", &["--json"], Changes),
            ],
        },
        Leaf {
            path: &["games", "table"],
            base: &[],
            entries: table51,
        },
        Leaf {
            path: &["games", "replicator", "stage"],
            base: &["--x0", "0.2,0.5,0.3"],
            entries: rep_stage,
        },
        Leaf {
            path: &["games", "replicator", "matrix"],
            base: &["--matrix", "0,-1,2;2,0,-1;-1,2,0", "--x0", "0.2,0.5,0.3"],
            entries: rep_matrix,
        },
        Leaf {
            path: &["games", "fermi"],
            base: &["--runs", "4"],
            entries: fermi,
        },
        Leaf {
            path: &["games", "obstacle"],
            base: &[],
            entries: obstacle,
        },
        Leaf {
            path: &["games", "sweep", "thesis"],
            base: &["--runs", "2", "--tasks", "10"],
            entries: thesis,
        },
        Leaf {
            path: &["games", "sweep", "experiments"],
            base: &["--runs", "2", "--tasks", "10"],
            entries: sweep_run(),
        },
        Leaf {
            path: &["games", "fit"],
            base: &[],
            entries: fit,
        },
    ]
}

/// The leaves under `shoal cpg|formation|games` and their options (long
/// names), from clap's own tree.
fn clap_leaves() -> BTreeMap<Vec<String>, BTreeSet<String>> {
    fn walk(
        cmd: &clap::Command,
        path: &mut Vec<String>,
        out: &mut BTreeMap<Vec<String>, BTreeSet<String>>,
    ) {
        let subs: Vec<&clap::Command> = cmd
            .get_subcommands()
            .filter(|c| c.get_name() != "help")
            .collect();
        if subs.is_empty() {
            let opts = cmd
                .get_arguments()
                .filter(|a| !matches!(a.get_id().as_str(), "help" | "version"))
                .map(|a| {
                    a.get_long()
                        .map(str::to_string)
                        .unwrap_or_else(|| format!("<{}>", a.get_id()))
                })
                .collect();
            out.insert(path.clone(), opts);
        } else {
            assert!(
                cmd.get_arguments()
                    .all(|a| matches!(a.get_id().as_str(), "help" | "version")),
                "{path:?} has subcommands and options of its own"
            );
            for s in subs {
                path.push(s.get_name().to_string());
                walk(s, path, out);
                path.pop();
            }
        }
    }
    let mut root = shoal::cli::Cli::command();
    root.build();
    let mut out = BTreeMap::new();
    for name in ["cpg", "formation", "games"] {
        let cmd = root
            .find_subcommand(name)
            .unwrap_or_else(|| panic!("no `shoal {name}`"));
        let mut path = vec![name.to_string()];
        walk(cmd, &mut path, &mut out);
    }
    out
}

#[test]
fn every_option_has_an_entry() {
    let leaves = clap_leaves();
    let table = table();
    let in_table: BTreeSet<Vec<String>> = table
        .iter()
        .map(|l| l.path.iter().map(|s| s.to_string()).collect())
        .collect();
    let in_clap: BTreeSet<Vec<String>> = leaves.keys().cloned().collect();
    assert_eq!(
        in_table, in_clap,
        "the table's leaves differ from clap's subcommands"
    );
    for leaf in &table {
        let key: Vec<String> = leaf.path.iter().map(|s| s.to_string()).collect();
        let want = &leaves[&key];
        let have: BTreeSet<String> = leaf.entries.iter().map(|e| e.long.to_string()).collect();
        let missing: Vec<_> = want.difference(&have).collect();
        let stale: Vec<_> = have.difference(want).collect();
        assert!(
            missing.is_empty() && stale.is_empty(),
            "shoal {}: options without an entry {missing:?}, entries without an option {stale:?}",
            leaf.path.join(" ")
        );
    }
}

/// The inputs that entries name as `@IN/...`.
fn inputs() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shoal-options-in-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("sched.toml"),
        "[[command]]\nt = 0.0\nfreq = 1.0\n\n[[command]]\nt = 0.005\nfreq = 2.0\ndirection = 0.2\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("table.toml"),
        "[[row]]\nfreq = 0.5\namplitudes = [0.3, 0.3, 0.3]\nbiases = [-1.0, -2.0]\n\n\
         [[row]]\nfreq = 3.0\namplitudes = [0.2, 0.3, 0.4]\nbiases = [-1.0, -2.0]\n",
    )
    .unwrap();
    std::fs::write(dir.join("graph.txt"), "1 2\n2 1\n1 3\n").unwrap();
    std::fs::write(dir.join("fit.csv"), "label,1,2,3,4\nbox,0%,5%,95%,100%\n").unwrap();
    dir
}

/// Exit status, stdout, stderr and the files written into a fresh `@OUT`.
#[derive(Debug, PartialEq)]
struct Run {
    code: Option<i32>,
    stdout: Vec<u8>,
    files: BTreeMap<String, Vec<u8>>,
    stderr: Vec<u8>,
}

fn run(args: &[&str], inputs: &Path, tag: &str) -> Run {
    let out_dir =
        std::env::temp_dir().join(format!("shoal-options-out-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out_dir);
    std::fs::create_dir_all(&out_dir).unwrap();
    let args: Vec<String> = args
        .iter()
        .map(|a| {
            a.replace("@IN", inputs.to_str().unwrap())
                .replace("@OUT", out_dir.to_str().unwrap())
        })
        .collect();
    let out = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(&args)
        .output()
        .expect("run shoal");
    let mut files = BTreeMap::new();
    for f in std::fs::read_dir(&out_dir).unwrap() {
        let f = f.unwrap();
        files.insert(
            f.file_name().to_string_lossy().into_owned(),
            std::fs::read(f.path()).unwrap(),
        );
    }
    let _ = std::fs::remove_dir_all(&out_dir);
    Run {
        code: out.status.code(),
        stdout: out.stdout,
        files,
        stderr: out.stderr,
    }
}

fn check_leaf(leaf: &Leaf, inputs: &Path) -> Vec<String> {
    let mut failures = Vec::new();
    let mut baselines: BTreeMap<Vec<&str>, Run> = BTreeMap::new();
    for entry in &leaf.entries {
        let mut base: Vec<&str> = leaf.path.to_vec();
        base.extend_from_slice(leaf.base);
        base.extend_from_slice(entry.base);
        let tag = format!("{}-{}", leaf.path.join("-"), entry.long);
        if !baselines.contains_key(&base) {
            let b = run(&base, inputs, &tag);
            baselines.insert(base.clone(), b);
        }
        let b = &baselines[&base];
        let mut with = base.clone();
        with.extend_from_slice(entry.with);
        let w = run(&with, inputs, &tag);
        let same_out = b.code == w.code && b.stdout == w.stdout && b.files == w.files;
        let ok = match entry.expect {
            Changes => !same_out && w.code != Some(1),
            ChangesStderr => b.stderr != w.stderr && w.code == Some(0),
            Rejected => w.code == Some(2) && b.code == Some(0),
            Same => same_out && w.code == Some(0),
        };
        if !ok {
            failures.push(format!(
                "{with:?}: expected {}, baseline exit {:?}, run exit {:?}: {}",
                match entry.expect {
                    Changes => "a changed output",
                    ChangesStderr => "a changed stderr",
                    Rejected => "exit status 2 (and a baseline that runs)",
                    Same => "the same output",
                },
                b.code,
                w.code,
                String::from_utf8_lossy(&w.stderr).trim()
            ));
        }
    }
    failures
}

fn check_group(prefix: &str) {
    let inputs = inputs();
    let mut failures = Vec::new();
    for leaf in table().iter().filter(|l| l.path[0] == prefix) {
        failures.extend(check_leaf(leaf, &inputs));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_cpg_option_changes_the_output_or_is_rejected() {
    check_group("cpg");
}

#[test]
fn every_formation_option_changes_the_output_or_is_rejected() {
    check_group("formation");
}

#[test]
fn every_games_option_changes_the_output_or_is_rejected() {
    check_group("games");
}

/// `--json` in the baselines of `formation simulate|monte-carlo` (whose
/// entries reject a second one): without it the output is text.
#[test]
fn formation_json_switches_to_text() {
    let inputs = inputs();
    for (path, base) in [
        (["formation", "simulate"], SIM_BASE),
        (["formation", "monte-carlo"], MC_BASE),
    ] {
        let mut json: Vec<&str> = path.to_vec();
        json.extend_from_slice(base);
        let text: Vec<&str> = json.iter().copied().filter(|a| *a != "--json").collect();
        let (j, t) = (run(&json, &inputs, "json"), run(&text, &inputs, "text"));
        assert_eq!((j.code, t.code), (Some(0), Some(0)));
        assert_ne!(j.stdout, t.stdout, "{path:?}");
    }
}

#[test]
fn json_outputs_have_a_schema_version_and_the_same_seed_gives_the_same_bytes() {
    let inputs = inputs();
    let runs: &[&[&str]] = &[
        &["formation", "neighbors", "--diamond", "2,3", "--json"],
        &["formation", "spectrum", "--diamond", "2,3", "--json"],
        &[
            "formation",
            "simulate",
            "--diamond",
            "2,3",
            "--duration",
            "3",
            "--json",
        ],
        &[
            "formation",
            "monte-carlo",
            "--diamond",
            "2,3",
            "--runs",
            "3",
            "--duration",
            "5",
            "--json",
        ],
        &["games", "stage-matrix", "--k", "0.3", "--json"],
        &["games", "equilibria", "stage", "--json"],
        &[
            "games",
            "equilibria",
            "matrix",
            "--matrix",
            "0,-1;-1,0",
            "--json",
        ],
        &["games", "table", "--grid", "10", "--json"],
        &[
            "games", "fermi", "--eta", "1.5", "--runs", "8", "--seed", "3", "--json", "--quiet",
        ],
        &[
            "games", "obstacle", "--tasks", "200", "--runs", "4", "--seed", "3", "--json",
        ],
        &[
            "games",
            "sweep",
            "experiments",
            "--runs",
            "3",
            "--tasks",
            "20",
            "--json",
            "--csv",
            "@OUT/s.csv",
            "--quiet",
        ],
        &["games", "fit", "--json"],
    ];
    for args in runs {
        let a = run(args, &inputs, "det-a");
        let b = run(args, &inputs, "det-b");
        assert_eq!(
            a.code,
            Some(0),
            "{args:?}: {}",
            String::from_utf8_lossy(&a.stderr)
        );
        assert_eq!(
            a,
            Run {
                stderr: a.stderr.clone(),
                ..b
            },
            "{args:?}: not the same bytes"
        );
        let v: serde_json::Value = serde_json::from_slice(&a.stdout).expect("one JSON document");
        assert_eq!(v["schema_version"], 1, "{args:?}");
        for key in ["seconds", "wall_seconds", "threads"] {
            assert!(v.get(key).is_none(), "{args:?}: {key} without --timings");
        }
        if let Some(csv) = a.files.get("s.csv") {
            let csv = String::from_utf8_lossy(csv);
            assert!(
                !csv.contains("wall_seconds") && !csv.contains("threads="),
                "{csv}"
            );
        }
    }
    // With --timings the wall-clock fields are there.
    for (args, keys) in [
        (
            &[
                "games",
                "fermi",
                "--eta",
                "1.5",
                "--runs",
                "8",
                "--json",
                "--quiet",
                "--timings",
            ][..],
            &["seconds", "threads"][..],
        ),
        (
            &["games", "obstacle", "--tasks", "200", "--json", "--timings"][..],
            &["wall_seconds"][..],
        ),
        (
            &[
                "games",
                "sweep",
                "experiments",
                "--runs",
                "3",
                "--tasks",
                "20",
                "--json",
                "--quiet",
                "--timings",
            ][..],
            &["wall_seconds", "threads"][..],
        ),
    ] {
        let r = run(args, &inputs, "timings");
        let v: serde_json::Value = serde_json::from_slice(&r.stdout).expect("JSON");
        for key in keys {
            assert!(v[key].is_number(), "{args:?}: no {key}");
        }
    }
}

#[test]
fn negative_numbers_after_a_space() {
    let inputs = inputs();
    for args in [
        &["games", "stage-matrix", "--k", "-0.3"][..],
        &["games", "equilibria", "matrix", "--matrix", "-1,2;3,4"][..],
        &["cpg", "linear", "--direction", "-0.3", "--duration", "0.01"][..],
        &[
            "cpg",
            "linear",
            "--biases",
            "-0.7,-1.6",
            "--duration",
            "0.01",
        ][..],
        &[
            "formation",
            "simulate",
            "--diamond",
            "2,3",
            "--omega",
            "-1",
            "--duration",
            "1",
        ][..],
    ] {
        let r = run(args, &inputs, "neg");
        // Parsed as values: either a result or shoal's own value check,
        // never clap's "unexpected argument".
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
    }
    // A negative k is the game's own error (k > 0), a usage error.
    let r = run(&["games", "stage-matrix", "--k", "-0.3"], &inputs, "neg-k");
    assert_eq!(r.code, Some(2));
    let r = run(
        &["games", "equilibria", "matrix", "--matrix", "-1,2;3,4"],
        &inputs,
        "neg-m",
    );
    assert_eq!(r.code, Some(0), "{}", String::from_utf8_lossy(&r.stderr));
}

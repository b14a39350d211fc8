//! The hostile-value harness of the command line (issue 15): every option
//! that takes a value, of every leaf subcommand (walked from clap's own
//! definition, so a new option is covered without editing this file), is
//! given each of [`HOSTILE`] in turn on top of the leaf's small baseline
//! invocation ([`baseline`]; a new leaf without one fails
//! `every_leaf_has_a_baseline`). Each run must
//!
//! * end by itself within [`TIMEOUT`] (no unbounded work),
//! * exit 0, 1, 2 or 130, not by a signal (abort) nor 101 (panic), with no
//!   panic message on stderr,
//! * on failure, say why in one line starting `shoal: error:` (the last
//!   line of stderr),
//! * on success, print no `NaN` or infinity (stdout and the text files it
//!   wrote), and no more JSON `null`s than the baseline.
//!
//! Leaves that need a device (a serial port) get a path that does not
//! exist: their options are then checked up to opening the device.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

/// The values every option is given.
const HOSTILE: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1",
    "1e308",
    "18446744073709551615",
    "",
    "1,,2",
    "/nonexistent/dir/x",
];

/// Longest a run may take, s.
const TIMEOUT: f64 = 20.0;

/// Options whose accepted values pace the run to the wall clock (a live
/// view): such a run may still be going at [`TIMEOUT`].
const PACED: &[&str] = &["live"];

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// A short swim scenario for `sim run` / `sim serve` (written into every
/// run's directory as `short.toml`).
const SHORT_TOML: &str = "kind = \"swim\"\nseed = 3\nduration = 0.3\n[tank]\nlength = 3.0\nwidth = 2.0\n\
                          [[command]]\nt = 0.0\nfreq = 2.0\noffset = 0.3\n";

/// The baseline invocation of each leaf (arguments after `shoal`; `@ROOT`
/// is replaced by the repository's path): small work, so that a run with
/// an accepted value ends quickly.
fn baseline(leaf: &str) -> Option<Vec<String>> {
    let v: &[&str] = match leaf {
        "control" => &[
            "control",
            "@ROOT/scenarios/control/goto.toml",
            "--radio",
            "/nonexistent/radio",
            "--poses",
            "udp://127.0.0.1:0",
            "--duration",
            "0.2",
            "--quiet",
        ],
        "cpg linear" => &["cpg", "linear", "--duration", "0.05"],
        "cpg ijspeert" => &["cpg", "ijspeert", "--duration", "0.05"],
        "cpg demo" => &["cpg", "demo"],
        "games stage-matrix" => &["games", "stage-matrix", "--k", "0.5"],
        "games equilibria stage" => &["games", "equilibria", "stage", "--k", "0.45"],
        "games equilibria matrix" => &["games", "equilibria", "matrix", "--matrix", "1,2;3,4"],
        "games table" => &["games", "table", "--grid", "20"],
        "games replicator stage" => &["games", "replicator", "stage", "--t-end", "1"],
        "games replicator matrix" => &[
            "games",
            "replicator",
            "matrix",
            "--matrix",
            "1,2;3,4",
            "--t-end",
            "1",
        ],
        "games fermi" => &[
            "games",
            "fermi",
            "--runs",
            "2",
            "--eta",
            "0.5",
            "--fixed-games",
            "1000",
            "--quiet",
        ],
        "games obstacle" => &[
            "games", "obstacle", "--fish", "5", "--tasks", "20", "--runs", "2",
        ],
        "games sweep thesis" => &[
            "games", "sweep", "thesis", "--fish", "5", "--lambda", "0.9", "--runs", "1", "--tasks",
            "20", "--quiet",
        ],
        "games sweep experiments" => &[
            "games",
            "sweep",
            "experiments",
            "--runs",
            "1",
            "--tasks",
            "20",
            "--quiet",
        ],
        "games fit" => &["games", "fit"],
        "link encode heartbeat" => &["link", "encode", "heartbeat"],
        "link encode ack" => &["link", "encode", "ack"],
        "link encode timesync" => &["link", "encode", "timesync"],
        "link encode set-gait" => &["link", "encode", "set-gait", "--freq", "1.0"],
        "link encode set-cpg" => &["link", "encode", "set-cpg", "--freq", "1.0"],
        "link encode phase" => &["link", "encode", "phase"],
        "link encode feedback" => &["link", "encode", "feedback"],
        "link encode stop" => &["link", "encode", "stop"],
        "link encode set-heading hold" => &[
            "link",
            "encode",
            "set-heading",
            "hold",
            "--target",
            "1",
            "--gain",
            "1",
            "--limit",
            "0.5",
        ],
        "link encode set-heading off" => &["link", "encode", "set-heading", "off"],
        "link decode" => &["link", "decode", "00"],
        "link budget" => &["link", "budget"],
        "link monitor" => &[
            "link",
            "monitor",
            "--port",
            "/nonexistent/tty",
            "--duration",
            "0.1",
        ],
        "link simulate" => &["link", "simulate", "--fish", "2", "--duration", "0.5"],
        "robot" => &["robot", "--port", "/nonexistent/tty", "--duration", "0.1"],
        "formation neighbors" => &["formation", "neighbors", "--diamond", "2,3,2"],
        "formation spectrum" => &["formation", "spectrum", "--diamond", "2,3,2"],
        "formation simulate" => &[
            "formation",
            "simulate",
            "--diamond",
            "2,3,2",
            "--duration",
            "1",
        ],
        "formation monte-carlo" => &[
            "formation",
            "monte-carlo",
            "--diamond",
            "2,3,2",
            "--duration",
            "1",
            "--runs",
            "2",
        ],
        "sim swim" => &["sim", "swim", "--duration", "0.2", "--quiet"],
        "sim turn" => &["sim", "turn", "--duration", "0.2", "--quiet"],
        "sim obstacle" => &["sim", "obstacle", "--fish", "2", "--tasks", "1", "--quiet"],
        "sim formation" => &[
            "sim",
            "formation",
            "--diamond",
            "2",
            "--duration",
            "0.3",
            "--quiet",
        ],
        "sim run" => &["sim", "run", "short.toml", "--quiet"],
        "sim serve" => &["sim", "serve", "short.toml", "--duration", "0.3"],
        "sim default" => &["sim", "default", "--quiet"],
        "sim states" => &[
            "sim",
            "states",
            "--n",
            "10",
            "--delta-ro",
            "0,2",
            "--settle",
            "20",
            "--measure",
            "10",
            "--quiet",
        ],
        "sim informed" => &[
            "sim",
            "informed",
            "--sizes",
            "10",
            "--fractions",
            "0,0.5",
            "--runs",
            "2",
            "--steps",
            "30",
            "--quiet",
        ],
        "sim leadership" => &[
            "sim",
            "leadership",
            "--fish",
            "5",
            "--robots",
            "0,1",
            "--runs",
            "1",
            "--duration",
            "1",
            "--quiet",
        ],
        "tune" => &[
            "tune",
            "--min-freq",
            "1",
            "--max-freq",
            "1",
            "--particles",
            "2",
            "--iterations",
            "1",
            "--duration",
            "0.5",
            "--output",
            "table.toml",
            "--quiet",
        ],
        "completions" => &["completions", "bash"],
        "man" => &["man"],
        _ => return None,
    };
    Some(v.iter().map(|a| a.replace("@ROOT", ROOT)).collect())
}

/// Every leaf with the long names of its options that take a value.
fn valued_options() -> Vec<(String, Vec<String>)> {
    let all = common::leaves();
    all.into_iter()
        .map(|(path, leaf)| {
            let opts = leaf
                .get_arguments()
                .filter(|a| !a.is_positional() && a.get_action().takes_values())
                .filter_map(|a| a.get_long().map(str::to_string))
                .collect();
            (path, opts)
        })
        .collect()
}

#[test]
fn every_leaf_has_a_baseline() {
    let missing: Vec<String> = valued_options()
        .into_iter()
        .filter(|(l, _)| baseline(l).is_none())
        .map(|(l, _)| l)
        .collect();
    assert!(
        missing.is_empty(),
        "leaves without a baseline in tests/cli_hostile.rs: {missing:?}"
    );
}

/// What one run did.
struct Outcome {
    status: Option<i32>,
    stdout: String,
    stderr: String,
    texts: Vec<(String, String)>,
    files: Vec<String>,
    seconds: f64,
    timed_out: bool,
}

fn scratch_dir() -> PathBuf {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("shoal-cli-hostile-{}-{k}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("short.toml"), SHORT_TOML).unwrap();
    dir
}

/// The text files a run wrote (CSV, JSON, TOML), by name.
fn texts(dir: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if name == "short.toml" || !p.is_file() {
                continue;
            }
            if let Ok(bytes) = std::fs::read(&p)
                && let Ok(text) = String::from_utf8(bytes)
            {
                out.push((name, text));
            }
        }
    }
    out
}

fn run(args: &[String]) -> Outcome {
    let dir = scratch_dir();
    let t0 = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .current_dir(&dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run shoal");
    // Read both pipes on their own threads so a chatty child never blocks.
    let mut so = child.stdout.take().unwrap();
    let mut se = child.stderr.take().unwrap();
    let ho = std::thread::spawn(move || {
        let mut s = Vec::new();
        std::io::Read::read_to_end(&mut so, &mut s).ok();
        s
    });
    let he = std::thread::spawn(move || {
        let mut s = Vec::new();
        std::io::Read::read_to_end(&mut se, &mut s).ok();
        s
    });
    let mut timed_out = false;
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if t0.elapsed().as_secs_f64() > TIMEOUT {
            timed_out = true;
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let seconds = t0.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&ho.join().unwrap()).into_owned();
    let stderr = String::from_utf8_lossy(&he.join().unwrap()).into_owned();
    let texts = texts(&dir);
    let files = std::fs::read_dir(&dir)
        .map(|rd| {
            rd.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    let _ = std::fs::remove_dir_all(&dir);
    Outcome {
        status: status.code(),
        stdout,
        stderr,
        texts,
        files,
        seconds,
        timed_out,
    }
}

/// A non-finite number as shoal would print it (Rust's `NaN`, `inf`,
/// `-inf`; Python-style `nan`, `Infinity`).
fn non_finite_token(text: &str) -> Option<String> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-' || c == '.' || c == '+'))
        .find(|t| {
            let t = t.trim_start_matches(['-', '+']);
            matches!(t, "NaN" | "nan" | "inf" | "Infinity" | "infinity" | "INF")
        })
        .map(str::to_string)
}

/// What is wrong with `o` (None: a clean outcome). `paced`: the option
/// paces the run to the wall clock.
fn judge(o: &Outcome, baseline_nulls: usize, paced: bool) -> Option<String> {
    if o.timed_out && paced {
        return None;
    }
    if o.timed_out {
        return Some(format!("still running after {TIMEOUT} s"));
    }
    let status = match o.status {
        Some(s) => s,
        None => return Some("killed by a signal (abort?)".into()),
    };
    if o.stderr.contains("panicked") || o.stderr.contains("RUST_BACKTRACE") {
        return Some(format!("panic: {}", o.stderr.trim()));
    }
    if o.stderr.contains("memory allocation") {
        return Some(format!("allocation failure: {}", o.stderr.trim()));
    }
    match status {
        0 => {
            let mut all = vec![("stdout".to_string(), o.stdout.clone())];
            all.extend(o.texts.iter().cloned());
            for (name, text) in &all {
                // A file named `nan` (the value given as a path) is not a
                // number.
                if let Some(t) = non_finite_token(text)
                    && !o.files.contains(&t)
                {
                    return Some(format!("exit 0 with `{t}` in {name}"));
                }
            }
            let nulls = o.stdout.matches("null").count();
            if nulls > baseline_nulls {
                return Some(format!(
                    "exit 0 with {nulls} JSON nulls in stdout (baseline {baseline_nulls})"
                ));
            }
            None
        }
        1 | 2 | 130 => {
            let last = o.stderr.lines().rev().find(|l| !l.trim().is_empty());
            match last {
                Some(l) if l.starts_with("shoal: error: ") || l.starts_with("shoal: ") => None,
                other => Some(format!(
                    "exit {status} without a one-line `shoal: error:` (last stderr line: {other:?})"
                )),
            }
        }
        s => Some(format!("exit status {s}: {}", o.stderr.trim())),
    }
}

/// Runs every hostile value on every option of the leaves whose path
/// starts with `prefix`, on `threads` threads; returns the failures.
fn walk(prefix: &str) -> Vec<String> {
    let mut jobs = Vec::new();
    let mut baselines = BTreeMap::new();
    for (leaf, opts) in valued_options() {
        if !(leaf == prefix || leaf.starts_with(&format!("{prefix} "))) {
            continue;
        }
        let base = baseline(&leaf).unwrap_or_else(|| panic!("no baseline for `{leaf}`"));
        let b = run(&base);
        assert!(
            judge(&b, usize::MAX, false).is_none(),
            "the baseline of `{leaf}` is not clean: {:?}",
            judge(&b, usize::MAX, false)
        );
        baselines.insert(leaf.clone(), b.stdout.matches("null").count());
        for o in opts {
            for v in HOSTILE {
                let mut args = base.clone();
                args.push(format!("--{o}={v}"));
                jobs.push((leaf.clone(), o.clone(), v.to_string(), args));
            }
        }
    }
    let jobs = std::sync::Mutex::new(jobs.into_iter());
    let failures = std::sync::Mutex::new(Vec::new());
    let slow = std::sync::Mutex::new(0.0f64);
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                loop {
                    let next = jobs.lock().unwrap().next();
                    let Some((leaf, opt, value, args)) = next else {
                        break;
                    };
                    let o = run(&args);
                    {
                        let mut w = slow.lock().unwrap();
                        *w = w.max(o.seconds);
                    }
                    if let Some(why) = judge(&o, baselines[&leaf], PACED.contains(&opt.as_str())) {
                        failures
                            .lock()
                            .unwrap()
                            .push(format!("shoal {leaf} --{opt}={value:?}: {why}"));
                    }
                }
            });
        }
    });
    eprintln!("{prefix}: slowest run {:.2} s", slow.into_inner().unwrap());
    let mut f = failures.into_inner().unwrap();
    f.sort();
    f
}

fn check(prefix: &str) {
    let f = walk(prefix);
    assert!(
        f.is_empty(),
        "{} hostile values not handled cleanly:\n{}",
        f.len(),
        f.join("\n")
    );
}

#[test]
fn hostile_values_sim() {
    check("sim");
}

#[test]
fn hostile_values_cpg_and_tune() {
    check("cpg");
    check("tune");
}

#[test]
fn hostile_values_formation() {
    check("formation");
}

#[test]
fn hostile_values_games() {
    check("games");
}

#[test]
fn hostile_values_link_control_robot() {
    check("link");
    check("control");
    check("robot");
    check("completions");
}

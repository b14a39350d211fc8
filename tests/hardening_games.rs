//! Hardening of `shoal games` (audit): every size is checked against a
//! documented limit (shoal_games::limits) before any allocation or work,
//! unchecked options and malformed lists are usage errors (exit 2), the
//! messages state the real value and rule, and output files are reserved
//! before the work and written atomically (src/cli/outfile.rs).

use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

fn shoal(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs `args`, expects a usage error (exit 2) quickly, whose message
/// contains every one of `needles`.
fn usage_error(args: &[&str], needles: &[&str]) {
    let t = Instant::now();
    let (code, _, err) = shoal(args);
    assert_eq!(code, 2, "{args:?}: exit {code}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    assert!(
        !err.contains("panicked") && !err.contains("memory allocation"),
        "{args:?}: {err}"
    );
    assert!(
        t.elapsed() < Duration::from_secs(20),
        "{args:?}: took {:?}",
        t.elapsed()
    );
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "shoal-hardening-games-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

// ---- Item 1: sizes checked before any allocation ----

#[test]
fn obstacle_sizes_are_limited_before_allocation() {
    usage_error(
        &[
            "games",
            "obstacle",
            "--fish",
            "100000000000",
            "--tasks",
            "100",
        ],
        &["fish", "100000000000", "4095"],
    );
    usage_error(
        &[
            "games",
            "obstacle",
            "--runs",
            "100000000000",
            "--tasks",
            "10",
        ],
        &["runs", "100000000000", "16777216"],
    );
    // --csv records tasks x N values.
    usage_error(
        &[
            "games",
            "obstacle",
            "--fish",
            "4095",
            "--tasks",
            "1000000",
            "--runs",
            "1",
            "--csv",
            "/dev/null",
        ],
        &["tasks x fish", "67108864"],
    );
    // points x runs of a sweep.
    usage_error(
        &[
            "games",
            "sweep",
            "thesis",
            "--fish",
            "2,3",
            "--lambda",
            "0.5",
            "--threshold-frac",
            "0.5",
            "--runs",
            "16777216",
            "--tasks",
            "1",
            "--quiet",
        ],
        &["points x runs", "16777216"],
    );
}

// ---- Item 2: unchecked options and malformed lists ----

#[test]
fn unchecked_options_are_usage_errors() {
    usage_error(
        &["games", "fit", "--scan-beta", "5:10:1", "--rmse-max", "nan"],
        &["--rmse-max", "NaN"],
    );
    usage_error(
        &["games", "obstacle", "--beta", "inf"],
        &["beta = inf", "finite"],
    );
    usage_error(
        &[
            "games",
            "replicator",
            "stage",
            "--x0",
            "0.3,0.3,0.4",
            "--every",
            "0",
        ],
        &["--every", "at least 1"],
    );
    usage_error(
        &["games", "obstacle", "--threads", "0"],
        &["threads = 0", "at least 1"],
    );
    usage_error(
        &["games", "sweep", "experiments", "--threads", "0", "--quiet"],
        &["threads = 0"],
    );
    usage_error(
        &["games", "fermi", "--threads", "0", "--runs", "1", "--quiet"],
        &["threads = 0"],
    );
    usage_error(
        &[
            "games",
            "fermi",
            "--fixed-games",
            "0",
            "--runs",
            "1",
            "--quiet",
        ],
        &["fixed_games = 0", "at least 1"],
    );
    usage_error(
        &[
            "games",
            "fermi",
            "--max-games",
            "0",
            "--runs",
            "1",
            "--quiet",
        ],
        &["max_games = 0", "at least 1"],
    );
}

#[test]
fn malformed_lists_are_usage_errors() {
    usage_error(
        &["games", "sweep", "thesis", "--fish", "2,,3", "--quiet"],
        &["--fish", "empty entry"],
    );
    usage_error(
        &["games", "sweep", "thesis", "--lambda", "0.5,", "--quiet"],
        &["--lambda", "empty entry"],
    );
    usage_error(
        &["games", "fermi", "--eta", "1.5,,2", "--quiet"],
        &["--eta", "empty entry"],
    );
    usage_error(
        &["games", "obstacle", "--schedule", "1:1,"],
        &["schedule", "empty entry"],
    );
    // Well-formed lists still work (spaces allowed).
    let (code, _, err) = shoal(&[
        "games",
        "sweep",
        "thesis",
        "--fish",
        "2, 3",
        "--lambda",
        "0.5",
        "--threshold-frac",
        "0.5",
        "--runs",
        "2",
        "--tasks",
        "10",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
}

// ---- Item 3: messages state the real value and rule ----

#[test]
fn messages_state_the_real_value() {
    let (code, _, err) = shoal(&[
        "games",
        "stage-matrix",
        "--k",
        "0.7",
        "--b",
        "1",
        "--c",
        "2",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("b = 1, c = 2"), "{err}");
    assert!(!err.contains("k = 1"), "{err}");
    usage_error(&["games", "stage-matrix", "--k", "-0.5"], &["k = -0.5"]);
    let (code, _, err) = shoal(&["games", "obstacle", "--beta=-1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("beta = -1") && err.contains(">= 0"), "{err}");
    assert!(!err.contains("NaN"), "{err}");
    let (code, _, err) = shoal(&["games", "fit", "--beta", "nan"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("NaN"), "{err}");
    assert!(!err.contains("beta = 0 "), "{err}");
}

// ---- Item 4: bounded work ----

#[test]
fn work_and_threads_are_bounded() {
    usage_error(
        &["games", "obstacle", "--threads", "100000"],
        &["threads = 100000", "1024"],
    );
    usage_error(
        &[
            "games",
            "fermi",
            "--threads",
            "100000",
            "--runs",
            "1",
            "--quiet",
        ],
        &["100000", "1024"],
    );
    usage_error(
        &[
            "games",
            "fermi",
            "--fixed-games",
            "18446744073709551615",
            "--quiet",
        ],
        &["fixed_games", "18446744073709551615", "1000000000"],
    );
    usage_error(
        &["games", "obstacle", "--tasks", "1000000000000"],
        &["tasks = 1000000000000", "1000000000"],
    );
    usage_error(
        &[
            "games",
            "obstacle",
            "--tasks",
            "1000000000",
            "--runs",
            "10000",
        ],
        &["total tasks", "1000000000000"],
    );
}

// ---- Item 5: outputs reserved before the work, written atomically ----

#[test]
fn outputs_are_checked_before_the_work() {
    let d = scratch("outputs");
    let ok = d.join("ok.csv");
    let okp = ok.to_str().unwrap();
    let (code, _, err) = shoal(&[
        "games",
        "obstacle",
        "--tasks",
        "100",
        "--csv",
        okp,
        "--roles-csv",
        "/nonexistent/r.csv",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("/nonexistent/r.csv"), "{err}");
    let (code, _, err) = shoal(&[
        "games",
        "sweep",
        "thesis",
        "--fish",
        "3",
        "--lambda",
        "0.5",
        "--threshold-frac",
        "0.5",
        "--runs",
        "2",
        "--tasks",
        "10",
        "--quiet",
        "--csv",
        okp,
        "-o",
        "/nonexistent/x.json",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("/nonexistent/x.json"), "{err}");
    let (code, _, err) = shoal(&[
        "games",
        "fermi",
        "--runs",
        "2",
        "--eta",
        "1",
        "--quiet",
        "-o",
        "/nonexistent/f.csv",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("/nonexistent/f.csv"), "{err}");
    let (code, _, err) = shoal(&[
        "games",
        "replicator",
        "stage",
        "--x0",
        "0.3,0.3,0.4",
        "-o",
        "/nonexistent/t.csv",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("/nonexistent/t.csv"), "{err}");
    // Nothing left behind: no first file, no temporary file.
    assert_eq!(
        std::fs::read_dir(&d).unwrap().count(),
        0,
        "left files in {d:?}"
    );

    // Valid outputs are written in full and nothing else is left.
    let roles = d.join("roles.csv");
    let (code, _, err) = shoal(&[
        "games",
        "obstacle",
        "--tasks",
        "50",
        "--csv",
        okp,
        "--roles-csv",
        roles.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(&ok).unwrap();
    assert_eq!(csv.lines().count(), 52);
    assert_eq!(std::fs::read_to_string(&roles).unwrap().lines().count(), 11);
    let json = d.join("s.json");
    let (code, _, err) = shoal(&[
        "games",
        "sweep",
        "thesis",
        "--fish",
        "3",
        "--lambda",
        "0.5",
        "--threshold-frac",
        "0.5",
        "--runs",
        "2",
        "--tasks",
        "10",
        "--quiet",
        "--csv",
        okp,
        "-o",
        json.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["points"].as_array().unwrap().len(), 1);
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 3);
    std::fs::remove_dir_all(&d).unwrap();
}

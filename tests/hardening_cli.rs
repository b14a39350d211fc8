//! Hardening of the cpg, formation, link, sim and tune commands (issue 15):
//! non-finite results are errors, options have ranges, messages name the
//! right option, and outputs are checked before the work (a failed run
//! leaves no file).

use std::path::{Path, PathBuf};
use std::process::Command;

fn shoal_in(dir: &Path, args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run the shoal binary");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn shoal(args: &[&str]) -> (Option<i32>, String, String) {
    shoal_in(Path::new(env!("CARGO_MANIFEST_DIR")), args)
}

/// An empty scratch directory.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shoal-hardening-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn entries(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn huge_cpg_parameters_are_errors_not_nan() {
    for (args, name) in [
        (&["cpg", "linear", "--mu", "1e308"][..], "mu"),
        (&["cpg", "linear", "--alpha", "1e308"], "alpha"),
        (&["cpg", "linear", "--offsets", "1e308,0,0"], "offset"),
        (
            &[
                "cpg",
                "linear",
                "--amplitudes",
                "1e308,0.5,0.5",
                "--biases",
                "0,0",
            ],
            "amplitude",
        ),
        (&["cpg", "ijspeert", "--coupling", "1e308"], "coupling"),
        (&["cpg", "ijspeert", "--a-r", "1e308"], "a_r"),
        (&["cpg", "ijspeert", "--a-x", "1e308"], "a_x"),
    ] {
        let mut a = args.to_vec();
        a.extend(["--duration", "0.1"]);
        let (code, out, err) = shoal(&a);
        assert_eq!(code, Some(2), "{a:?}: {err}");
        assert!(!out.contains("NaN"), "{a:?}");
        assert!(err.contains(name), "{a:?}: {err}");
    }
}

#[test]
fn a_cpg_state_that_diverges_is_an_error_naming_the_gains() {
    // In range, but RK4 is unstable at this dt: the state became NaN.
    for (args, name) in [
        (&["cpg", "ijspeert", "--a-r", "1e6"][..], "a_r = 1000000"),
        (
            &["cpg", "linear", "--method", "rk4", "--alpha", "1e6"],
            "alpha = 1000000",
        ),
    ] {
        let mut a = args.to_vec();
        a.extend(["--duration", "0.1"]);
        let (code, out, err) = shoal(&a);
        assert_eq!(code, Some(2), "{a:?}: {err}");
        assert!(!out.contains("NaN"), "{a:?}");
        assert!(
            err.contains("non-finite") && err.contains(name),
            "{a:?}: {err}"
        );
    }
}

#[test]
fn cpg_messages_name_the_right_range_and_option() {
    let (code, _, err) = shoal(&["cpg", "linear", "--dt", "5", "--duration", "1"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("outside (0, 1]"), "{err}");
    let (code, _, err) = shoal(&[
        "cpg",
        "linear",
        "--amplitudes",
        "0.5,0.5",
        "--amplitudes",
        "0.5",
        "--biases",
        "0",
        "--duration",
        "0.1",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--amplitudes"), "{err}");
    assert!(!err.contains("offsets"), "{err}");
}

#[test]
fn formation_tolerance_must_be_in_range() {
    for tol in ["nan", "-1", "inf", "0", "4"] {
        let arg = format!("--tol={tol}");
        let (code, out, err) = shoal(&[
            "formation",
            "simulate",
            "--diamond",
            "2,3,2",
            "--duration",
            "2",
            &arg,
        ]);
        assert_eq!(code, Some(2), "{tol}: {out} {err}");
        assert!(
            err.contains("--tol") && err.contains("(0, pi]"),
            "{tol}: {err}"
        );
        let (code, _, err) = shoal(&[
            "formation",
            "monte-carlo",
            "--diamond",
            "2,3,2",
            "--runs",
            "2",
            &arg,
        ]);
        assert_eq!(code, Some(2), "{tol}: {err}");
        assert!(err.contains("--tol"), "{tol}: {err}");
    }
}

#[test]
fn formation_threads_and_tune_frequencies_are_checked_before_the_work() {
    // Used to try to start 2^64 threads (still running after 20 s).
    let (code, _, err) = shoal(&[
        "formation",
        "simulate",
        "--diamond",
        "2,3,2",
        "--duration",
        "2",
        "--threads=18446744073709551615",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--threads") && err.contains("1024"), "{err}");
    // One frequency: an error at once, not after the search.
    let d = scratch("tune1");
    let (code, _, err) = shoal_in(
        &d,
        &[
            "tune",
            "--min-freq",
            "1",
            "--max-freq",
            "1",
            "--quiet",
            "-o",
            "t.toml",
        ],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("two frequencies"), "{err}");
    assert_eq!(entries(&d), Vec::<String>::new());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_diamond_error_names_the_cli_options() {
    let (code, _, err) = shoal(&["formation", "neighbors", "--diamond", "2,2,2"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--diamond") && err.contains("--graph"),
        "{err}"
    );
    assert!(!err.contains("explicit positions"), "{err}");
}

#[test]
fn link_budget_heartbeat_rate_has_a_physical_range() {
    for hz in ["1e308", "1000.5", "-1", "nan"] {
        let arg = format!("--heartbeat-hz={hz}");
        let (code, _, err) = shoal(&["link", "budget", &arg]);
        assert_eq!(code, Some(2), "{hz}: {err}");
        assert!(
            err.contains("heartbeat_hz") && err.contains("[0, 1000]"),
            "{err}"
        );
    }
    let (code, _, _) = shoal(&["link", "budget", "--heartbeat-hz", "1000"]);
    assert_eq!(code, Some(0));
}

#[test]
fn link_decode_reports_an_incomplete_trailing_frame() {
    let (code, out, err) = shoal(&["link", "decode", "--stream", "0003"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("incomplete frame: 1 trailing byte"), "{out}");
    assert!(err.contains("1 incomplete"), "{err}");
    let (code, out, _) = shoal(&["link", "decode", "--stream", "--json", "0003"]);
    assert_eq!(code, Some(0));
    let v: serde_json::Value = serde_json::from_str(out.trim()).expect("one JSON line");
    assert_eq!(v["incomplete_frame"], true, "{out}");
    assert_eq!(v["trailing_bytes"], 1, "{out}");
    // A stream ending on a delimiter has nothing incomplete.
    let (_, out, err) = shoal(&["link", "decode", "--stream", "00"]);
    assert!(
        !out.contains("incomplete") && !err.contains("incomplete"),
        "{out} {err}"
    );
}

#[test]
fn a_bad_second_output_fails_before_the_work_and_leaves_no_file() {
    let d = scratch("outputs");
    let (code, _, err) = shoal_in(
        &d,
        &[
            "sim",
            "swim",
            "--duration",
            "0.5",
            "--quiet",
            "--mcap",
            "ok.mcap",
            "--png",
            "/nonexistent/x.png",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("/nonexistent/x.png"), "{err}");
    assert_eq!(entries(&d), Vec::<String>::new());
    let (code, _, err) = shoal_in(
        &d,
        &[
            "formation",
            "simulate",
            "--diamond",
            "2,3,2",
            "--duration",
            "2",
            "--csv-phases",
            "ok",
            "--csv-diffs",
            "/nonexistent/y",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("/nonexistent/y"), "{err}");
    assert_eq!(entries(&d), Vec::<String>::new());
    let (code, _, err) = shoal_in(&d, &["link", "simulate", "--loss", "2", "--log", "x.mcap"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("loss"), "{err}");
    assert_eq!(entries(&d), Vec::<String>::new());
    let (code, _, err) = shoal_in(
        &d,
        &[
            "cpg",
            "linear",
            "--duration",
            "0.1",
            "--dt",
            "5",
            "-o",
            "out.csv",
        ],
    );
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(entries(&d), Vec::<String>::new());
    // Outside the repository the default output of tune has no directory:
    // an error at once (the search would take minutes), no file left.
    let start = std::time::Instant::now();
    let (code, _, err) = shoal_in(&d, &["tune", "--quiet"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("scenarios/speed_table_sim.toml"), "{err}");
    assert!(start.elapsed().as_secs() < 20, "checked before the search");
    assert_eq!(entries(&d), Vec::<String>::new());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn good_outputs_are_written_whole() {
    let d = scratch("good");
    let (code, _, err) = shoal_in(
        &d,
        &[
            "formation",
            "simulate",
            "--diamond",
            "2,3,2",
            "--duration",
            "2",
            "--csv-phases",
            "p.csv",
            "--csv-diffs",
            "d.csv",
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(entries(&d), vec!["d.csv".to_string(), "p.csv".to_string()]);
    let (code, _, err) = shoal_in(&d, &["cpg", "linear", "--duration", "0.01", "-o", "c.csv"]);
    assert_eq!(code, Some(0), "{err}");
    let (_, stdout, _) = shoal_in(&d, &["cpg", "linear", "--duration", "0.01"]);
    assert_eq!(std::fs::read_to_string(d.join("c.csv")).unwrap(), stdout);
    std::fs::remove_dir_all(&d).unwrap();
}

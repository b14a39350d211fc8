//! Acceptance tests of `shoal formation` (thesis ch. 4, issue "shoal-formation").

use std::process::Command;

use serde_json::Value;

fn shoal(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .output()
        .expect("run shoal");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn json(args: &[&str]) -> Value {
    let (code, out, err) = shoal(args);
    assert_eq!(code, 0, "stderr: {err}");
    serde_json::from_str(out.trim()).expect("one JSON document")
}

#[test]
fn neighbors_json_of_fig43() {
    let v = json(&["formation", "neighbors", "--diamond", "2,3,4,3,2", "--json"]);
    let expected: Value = serde_json::from_str(
        "[[2],[1],[4],[1,3,5],[2,4],[7],[3,6,8],[4,7,9],[5,8],[6,11],[7,10,12],[8,11],[10,14],[11,13]]",
    )
    .unwrap();
    assert_eq!(v["neighbors"], expected);
    assert_eq!(v["schema_version"], 1);
    assert_eq!(v.as_object().unwrap().len(), 2);
}

#[test]
fn summary_json_of_fig44_run() {
    let v = json(&[
        "formation",
        "simulate",
        "--diamond",
        "2,3,4,3,2",
        "--duration",
        "200",
        "--seed",
        "1",
        "--json",
    ]);
    let err = v["max_antiphase_error"].as_f64().unwrap();
    assert!(err < 1e-9, "{err}");
    assert_eq!(v["spanning_tree"], Value::Bool(true));
    let t = v["sync_time"].as_f64().unwrap();
    assert!(t > 0.0 && t < 200.0);
    assert_eq!(v["root_set"], serde_json::json!([1, 2]));
    // Same seed, parallel flag: identical output.
    let w = json(&[
        "formation",
        "simulate",
        "--diamond",
        "2,3,4,3,2",
        "--duration",
        "200",
        "--seed",
        "1",
        "--json",
        "--threads",
        "2",
    ]);
    assert_eq!(v, w);
    // The adaptive integrator reaches the same state.
    let a = json(&[
        "formation",
        "simulate",
        "--diamond",
        "2,3,4,3,2",
        "--duration",
        "200",
        "--seed",
        "1",
        "--json",
        "--adaptive",
        "1e-10",
    ]);
    assert!(a["max_antiphase_error"].as_f64().unwrap() < 1e-8);
    assert!((a["sync_time"].as_f64().unwrap() - t).abs() < 0.25);
}

#[test]
fn csv_outputs_and_graph_file() {
    let dir = std::env::temp_dir().join(format!("shoal-formation-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let g = dir.join("pair.txt");
    std::fs::write(
        &g,
        "# two fish listening to each other, a third following fish 1\n1 2\n2 1\n1 3\n",
    )
    .unwrap();
    let ph = dir.join("phases.csv");
    let df = dir.join("diffs.csv");
    let v = json(&[
        "formation",
        "simulate",
        "--graph",
        g.to_str().unwrap(),
        "--duration",
        "30",
        "--sample",
        "1",
        "--json",
        "--csv-phases",
        ph.to_str().unwrap(),
        "--csv-diffs",
        df.to_str().unwrap(),
    ]);
    assert_eq!(v["n"], 3);
    assert_eq!(v["root_set"], serde_json::json!([1, 2]));
    let phases = std::fs::read_to_string(&ph).unwrap();
    let mut lines = phases.lines();
    assert_eq!(lines.next().unwrap(), "t,theta_1,theta_2,theta_3");
    assert_eq!(phases.lines().count(), 32);
    let diffs = std::fs::read_to_string(&df).unwrap();
    assert_eq!(diffs.lines().next().unwrap(), "t,d_1_2,d_2_1,d_3_1");
    let last: Vec<f64> = diffs
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    for d in &last[1..] {
        assert!((d - std::f64::consts::PI).abs() < 1e-6, "{d}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn errors_exit_2_with_one_line() {
    for args in [
        vec!["formation", "simulate", "--diamond", "2,4"],
        vec!["formation", "simulate", "--diamond", "2,3", "--gamma", "-1"],
        vec!["formation", "simulate", "--diamond", "2,3", "--gamma", "0"],
        vec!["formation", "simulate", "--diamond", "2,3", "--dt", "nan"],
        vec!["formation", "simulate"],
        vec![
            "formation",
            "neighbors",
            "--diamond",
            "2,3",
            "--graph",
            "g.txt",
        ],
        // Too large for memory: errors, not allocation aborts (exit 134).
        vec![
            "formation",
            "simulate",
            "--diamond",
            "1000000000000",
            "--json",
        ],
        vec![
            "formation",
            "simulate",
            "--diamond",
            "2,3",
            "--duration",
            "1e9",
            "--json",
        ],
        vec![
            "formation",
            "monte-carlo",
            "--diamond",
            "2,3",
            "--runs",
            "1000000000",
        ],
        // Options the mode does not read (they used to be ignored).
        vec![
            "formation",
            "neighbors",
            "--diamond",
            "2,3",
            "--duration",
            "nan",
        ],
        vec![
            "formation",
            "spectrum",
            "--diamond",
            "2,3",
            "--csv-phases",
            "x.csv",
        ],
        vec![
            "formation",
            "monte-carlo",
            "--diamond",
            "2,3",
            "--runs",
            "3",
            "--adaptive",
            "1e-6",
        ],
    ] {
        let (code, _, err) = shoal(&args);
        assert_eq!(code, 2, "{args:?}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
    // A file that cannot be read is a runtime error (exit 1).
    let (code, _, err) = shoal(&["formation", "simulate", "--graph", "/nonexistent/graph.txt"]);
    assert_eq!(code, 1);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

#[test]
fn monte_carlo_and_spectrum() {
    let v = json(&[
        "formation",
        "monte-carlo",
        "--diamond",
        "2,3,4,3,2",
        "--runs",
        "8",
        "--duration",
        "100",
        "--dt",
        "0.02",
        "--json",
    ]);
    assert_eq!(v["fraction"].as_f64().unwrap(), 1.0);
    let s = json(&["formation", "spectrum", "--diamond", "2,3", "--json"]);
    let ev: Vec<f64> = s["laplacian_eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|z| z[0].as_f64().unwrap())
        .collect();
    // Column 1: P2 -> {0, 2}; column 2: P3 + diag(0, 1, 1) -> 2 - sqrt(3)... computed by QL.
    assert_eq!(ev.len(), 5);
    assert!(ev[0].abs() < 1e-12);
    assert!(ev.iter().any(|x| (x - 2.0).abs() < 1e-12));
}

/// `--arithmetic f64|f32` (the opt-in angle-addition kernel): the same
/// antiphase state and sync time as the exact kernel on Fig. 4.4's run;
/// `--resync-steps` without it, 0, and with `--adaptive` are one-line
/// errors with exit 2.
#[test]
fn simulate_arithmetic_option() {
    let run = |extra: &[&str]| {
        let mut a = vec![
            "formation",
            "simulate",
            "--diamond",
            "2,3,4,3,2",
            "--duration",
            "200",
            "--json",
        ];
        a.extend_from_slice(extra);
        json(&a)
    };
    let exact = run(&[]);
    assert_eq!(exact, run(&["--arithmetic", "exact"]));
    let t = exact["sync_time"].as_f64().unwrap();
    for (ar, tol) in [("f64", 1e-9), ("f32", 1e-4)] {
        let v = run(&["--arithmetic", ar, "--resync-steps", "16"]);
        let err = v["max_antiphase_error"].as_f64().unwrap();
        assert!(err < tol, "{ar}: {err}");
        let ts = v["sync_time"].as_f64().unwrap();
        assert!((ts - t).abs() <= 0.1 + 1e-9, "{ar}: sync {ts} vs {t}");
    }
    for args in [
        &["--resync-steps", "5"][..],
        &["--arithmetic", "f64", "--resync-steps", "0"],
        &["--arithmetic", "f32", "--adaptive", "1e-6"],
        &["--arithmetic", "f16"],
    ] {
        let mut a = vec!["formation", "simulate", "--diamond", "2,3,4,3,2"];
        a.extend_from_slice(args);
        let (code, out, err) = shoal(&a);
        assert_eq!(code, 2, "{args:?}: {out}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
}

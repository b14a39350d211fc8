//! The command-line acceptance of the chapter-6 issue, through the built
//! `shoal` binary: `shoal games fit | obstacle | sweep` (the full thesis
//! sweep only at reduced size here; the full one is in the benchmark).

use std::process::Command;

use serde_json::Value;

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

fn json(args: &[&str]) -> Value {
    let (code, out, err) = shoal(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: {e}: {out}"))
}

#[test]
fn fit_reproduces_table_6_2() {
    let v = json(&["games", "fit", "--beta", "10", "--json"]);
    let obs = v["obstacles"].as_array().unwrap();
    assert_eq!(obs.len(), 3);
    let expect = [(1.972, 3.097e-5), (2.801, 1.489e-4), (4.818, 1.247e-4)];
    for (o, (t, rmse)) in obs.iter().zip(expect) {
        assert!((o["T"].as_f64().unwrap() - t).abs() < 5e-4, "{o}");
        assert!(
            (o["rmse"].as_f64().unwrap() / rmse - 1.0).abs() < 5e-3,
            "{o}"
        );
        assert!(o["sse"].as_f64().unwrap() > 0.0);
        assert!((o["r2"].as_f64().unwrap() - 1.0).abs() < 1e-6);
    }
}

#[test]
fn fit_another_table_and_scan() {
    let dir = std::env::temp_dir().join(format!("shoal_g6_fit_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("t.csv");
    std::fs::write(&path, "# a box\nlabel,1,2,3,4\nbox,0%,5%,95%,100%\n").unwrap();
    let v = json(&[
        "games",
        "fit",
        "--table",
        path.to_str().unwrap(),
        "--beta",
        "6",
        "--scan-beta",
        "5:20:5",
        "--json",
    ]);
    assert!((v["obstacles"][0]["T"].as_f64().unwrap() - 2.5).abs() < 0.05);
    assert_eq!(v["scan"].as_array().unwrap().len(), 4);
    std::fs::write(&path, "label,1,2\nbox,0.5\n").unwrap();
    let (code, _, err) = shoal(&["games", "fit", "--table", path.to_str().unwrap()]);
    assert_eq!(code, 1, "a bad file is a runtime error");
    assert!(
        err.contains("malformed success-rate table") && err.lines().count() == 1,
        "{err}"
    );
    let (code, _, _) = shoal(&["games", "fit", "--table", "/nonexistent/x.csv"]);
    assert_eq!(code, 1);
}

#[test]
fn obstacle_acceptance_command() {
    let dir = std::env::temp_dir().join(format!("shoal_g6_obs_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("records.csv");
    let v = json(&[
        "games",
        "obstacle",
        "--fish",
        "7",
        "--threshold",
        "3.5",
        "--lambda",
        "0.6",
        "--tasks",
        "10000",
        "--runs",
        "50",
        "--seed",
        "1",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let g = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} missing: {v}"));
    // n_C near T (one above), success high, personalities in (0, 1].
    assert!(g("n_c") > 3.5 && g("n_c") < 5.0, "{v}");
    assert!(g("n_b") > 2.0 && g("n_b") < 4.5, "{v}");
    assert!(g("success_rate") > 0.8 && g("success_rate") <= 1.0, "{v}");
    assert!(g("mean_s") > 0.0 && g("mean_s") < 1.0, "{v}");
    assert_eq!(v["runs"], 50);
    assert!(v["ci95"]["n_c"].as_f64().unwrap() < 0.1);
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 10_002);
    assert!(lines[1].starts_with("task,threshold,initiator,n_c,n_b,success,s_1"));
    assert_eq!(lines[2].split(',').count(), 6 + 14);
    // Same seed, same numbers (the engine is deterministic).
    let w = json(&[
        "games",
        "obstacle",
        "--fish",
        "7",
        "--threshold",
        "3.5",
        "--lambda",
        "0.6",
        "--tasks",
        "10000",
        "--runs",
        "50",
        "--seed",
        "1",
        "--json",
        "--threads",
        "1",
    ]);
    assert_eq!(v["n_c"], w["n_c"]);
    assert_eq!(v["success_rate"], w["success_rate"]);
}

#[test]
fn obstacle_presets_and_schedules() {
    let v = json(&[
        "games", "obstacle", "--preset", "6.37", "--tasks", "5000", "--json",
    ]);
    assert_eq!(v["schedule"].as_array().unwrap().len(), 3);
    assert_eq!(v["lambda"], 0.9);
    let v = json(&[
        "games",
        "obstacle",
        "--schedule",
        "1:2,501:8",
        "--fish",
        "10",
        "--tasks",
        "1000",
        "--json",
    ]);
    assert_eq!(v["schedule"][1][0], 501);
}

#[test]
fn sweep_reduced_thesis_grid() {
    let v = json(&[
        "games",
        "sweep",
        "thesis",
        "--runs",
        "3",
        "--tasks",
        "1000",
        "--fish",
        "2,6",
        "--lambda",
        "0.1,0.9",
        "--threshold-frac",
        "0.1,1.0",
        "--json",
        "--quiet",
    ]);
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 8);
    for p in pts {
        for k in ["n_c_frac", "mean_s", "n_b_frac", "success_rate"] {
            let x = p[k].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&x), "{k} {p}");
        }
    }
    assert_eq!(v["total_tasks"], 8 * 3 * 1000);
    assert_eq!(v["schema_version"], 1);
    // Timings only under --timings: the same seed gives the same bytes.
    assert!(v.get("wall_seconds").is_none() && v.get("threads").is_none());
}

#[test]
fn sweep_experiments_preset() {
    let v = json(&[
        "games",
        "sweep",
        "experiments",
        "--runs",
        "50",
        "--json",
        "--quiet",
    ]);
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 8);
    assert_eq!(pts[0]["n"], 2);
    assert!(pts[7]["table_6_3"]["n_c"].as_f64().unwrap() > 4.0);
}

#[test]
fn typed_errors_exit_2_with_one_line() {
    for args in [
        vec!["games", "obstacle", "--threshold", "0"],
        vec!["games", "obstacle", "--fish", "5", "--threshold", "5.5"],
        vec!["games", "obstacle", "--lambda", "1"],
        vec!["games", "obstacle", "--lambda", "nan"],
        vec!["games", "obstacle", "--fish", "1"],
        vec!["games", "obstacle", "--initial", "1.5"],
        vec!["games", "obstacle", "--schedule", "2:1"],
        vec!["games", "obstacle", "--schedule", "1:1,x:2"],
        vec!["games", "obstacle", "--preset", "6.99"],
        vec![
            "games", "sweep", "thesis", "--fish", "1", "--runs", "1", "--tasks", "10",
        ],
        vec!["games", "sweep", "nope"],
        vec!["games", "sweep", "thesis", "--lambda", "0.5,abc"],
        vec!["games", "sweep", "experiments", "--fish", "2"],
        vec!["games", "fit", "--rmse-max", "0.01"],
        vec!["games", "fit", "--beta", "0"],
        vec!["games", "fit", "--scan-beta", "1:2"],
    ] {
        let (code, _, err) = shoal(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("shoal: error:"), "{args:?}: {err}");
    }
}

//! `shoal games` chapter-5 subcommands through the binary (acceptance
//! commands of the issue, reduced sizes).

use std::process::Command;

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

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text.trim()).expect("valid JSON")
}

#[test]
fn stage_matrix_json_is_eq_5_7() {
    let (rc, out, _) = shoal(&[
        "games",
        "stage-matrix",
        "--b",
        "1.5",
        "--c",
        "1",
        "--m",
        "5",
        "--k",
        "0.3",
        "--strategies",
        "ALLC,TFT,STFT",
        "--json",
    ]);
    assert_eq!(rc, 0);
    let v = json(&out);
    let m = v["matrix"].as_array().unwrap();
    let k = 0.3;
    let expect = [
        [-5.0 * k + 7.5, -5.0 * k + 7.5, -4.0 * k + 6.5],
        [-5.0 * k + 7.5, -5.0 * k + 7.5, 4.5],
        [-4.0 * k + 7.5, 5.5, 0.0],
    ];
    for i in 0..3 {
        for j in 0..3 {
            let x = m[i][j].as_f64().unwrap();
            assert!((x - expect[i][j]).abs() < 1e-12);
        }
    }
    let (rc, out, _) = shoal(&[
        "games",
        "stage-matrix",
        "--k",
        "0.3",
        "--strategies",
        "1,1,1:0.5,0.9,0.2",
        "--json",
    ]);
    assert_eq!(rc, 0);
    assert_eq!(json(&out)["matrix"].as_array().unwrap().len(), 2);
}

#[test]
fn equilibria_json_lists_classified_rest_points() {
    let (rc, out, _) = shoal(&[
        "games",
        "equilibria",
        "stage",
        "--b",
        "1.5",
        "--c",
        "1",
        "--m",
        "5",
        "--k",
        "0.45",
        "--json",
    ]);
    assert_eq!(rc, 0);
    let v = json(&out);
    let rps = v["rest_points"].as_array().unwrap();
    assert_eq!(rps.len(), 6);
    let ess: Vec<_> = rps.iter().filter(|r| r["class"] == "ESS").collect();
    assert_eq!(ess.len(), 1);
    let p = ess[0]["point"].as_array().unwrap();
    assert!(p[1].as_f64().unwrap() == 0.0 && p[0].as_f64().unwrap() > 0.9);
    let seg: Vec<_> = rps.iter().filter(|r| r["kind"] == "segment").collect();
    assert_eq!(seg.len(), 1);
    assert_eq!(seg[0]["endpoints"].as_array().unwrap().len(), 2);
    assert!(rps.iter().all(|r| r["nash"].is_boolean()));
    // k = 1/2: the closed segment {rho3 = 1/10} is an ES set.
    let (_, out, _) = shoal(&["games", "equilibria", "stage", "--k", "0.5", "--json"]);
    let v = json(&out);
    assert!(
        v["rest_points"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r["class"] == "ES set" && r["kind"] == "segment")
    );
}

#[test]
fn fermi_json_and_csv() {
    let (rc, out, _) = shoal(&[
        "games",
        "fermi",
        "--eta",
        "1.0,1.5,2.0",
        "--runs",
        "200",
        "--seed",
        "1",
        "--json",
        "--quiet",
    ]);
    assert_eq!(rc, 0);
    let v = json(&out);
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 3);
    for p in pts {
        let s = &p["shares"];
        let sum: f64 = ["ALLC", "TFT", "STFT"]
            .iter()
            .map(|n| s[*n].as_f64().unwrap())
            .sum();
        assert!((sum - 1.0).abs() < 1e-12);
        assert!(p["epsilon_k"].as_f64().unwrap() <= 1.0);
    }
    // Known values (audit): at eta = 1, eq. (5.17) gives k~ = k + 1 - n_cc/10
    // >= k (n_cc <= 2m = 10), so k only grows: every run ends at k_max,
    // epsilon_k = 0 exactly, and against k = 1.5 STFT takes over (A(1.5) has
    // a_ST,C = 1.5 > a_C,C = 0). At eta = 2 mutual cooperation pulls k down
    // and most runs end at k_min (0.94 over 2000 runs).
    let f = |i: usize, key: &str| pts[i][key].as_f64().unwrap();
    assert_eq!(f(0, "epsilon_k"), 0.0);
    assert_eq!(f(0, "frac_k_max"), 1.0);
    assert!(pts[0]["shares"]["STFT"].as_f64().unwrap() > 0.9);
    assert!(f(0, "epsilon_k") < f(1, "epsilon_k") && f(1, "epsilon_k") < f(2, "epsilon_k"));
    assert!(f(2, "epsilon_k") > 0.85, "{}", f(2, "epsilon_k"));
    let (rc, out, _) = shoal(&["games", "fermi", "--eta", "2.0", "--runs", "50", "--quiet"]);
    assert_eq!(rc, 0);
    assert!(out.starts_with("eta,share_ALLC,share_TFT,share_STFT,epsilon_k"));
}

#[test]
fn replicator_csv_and_table() {
    let (rc, out, _) = shoal(&[
        "games",
        "replicator",
        "stage",
        "--k",
        "0.8",
        "--x0",
        "0.2,0.5,0.3",
        "--t-end",
        "5",
    ]);
    assert_eq!(rc, 0);
    assert!(out.starts_with("t,ALLC,TFT,STFT\n"));
    assert!(out.lines().count() > 10);
    let (rc, out, _) = shoal(&["games", "table", "--grid", "30", "--json"]);
    assert_eq!(rc, 0);
    let b: Vec<f64> = json(&out)["bifurcations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(b, vec![0.4, 0.5, 1.625]);
}

#[test]
fn bad_input_exits_2_with_one_line() {
    for args in [
        vec![
            "games",
            "stage-matrix",
            "--k",
            "0.3",
            "--strategies",
            "ALLC,XYZ",
        ],
        vec!["games", "stage-matrix", "--k", "0.3", "--b", "0.5"],
        vec!["games", "equilibria", "matrix", "--matrix", "1,2;3"],
        // Stage-game options do not apply to a general matrix (they used
        // to be ignored).
        vec![
            "games",
            "equilibria",
            "matrix",
            "--matrix",
            "0,1;1,0",
            "--k",
            "nan",
        ],
        vec![
            "games",
            "replicator",
            "matrix",
            "--matrix",
            "0,1;1,0",
            "--strategies",
            "ALLC,TFT",
            "--x0",
            "0.5,0.5",
        ],
        vec![
            "games",
            "fermi",
            "--eta",
            "1.0",
            "--runs",
            "5",
            "--population",
            "1",
            "--quiet",
        ],
        vec![
            "games", "fermi", "--eta", "1.0", "--runs", "5", "--k-min", "2", "--quiet",
        ],
        vec!["games", "replicator", "stage", "--x0", "0.5,0.6,0.1"],
        // Audit regressions: used to run for minutes (O(m)), write a CSV of
        // NaN, or abort on a 48 TB allocation.
        vec!["games", "stage-matrix", "--k", "0.3", "--m", "4000000000"],
        vec![
            "games",
            "replicator",
            "stage",
            "--x0",
            "0.3,0.3,0.4",
            "--k",
            "1e300",
            "--t-end",
            "1",
        ],
    ] {
        let (rc, _, err) = shoal(&args);
        assert_eq!(rc, 2, "{args:?}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
}

/// Regression (audit): large payoffs used to print no rest point at all
/// (`--k 1e300`) or lose the interior ESS (`[[0, 1e9], [1e9, 0]]`).
#[test]
fn equilibria_with_large_payoffs() {
    let (rc, out, err) = shoal(&[
        "games",
        "equilibria",
        "matrix",
        "--matrix",
        "0,1e9;1e9,0",
        "--json",
    ]);
    assert_eq!(rc, 0, "{err}");
    let v = json(&out);
    let rp = v["rest_points"].as_array().unwrap();
    assert_eq!(rp.len(), 3);
    let ess: Vec<_> = rp.iter().filter(|r| r["class"] == "ESS").collect();
    assert_eq!(ess.len(), 1);
    assert_eq!(ess[0]["point"], serde_json::json!([0.5, 0.5]));
    let (rc, small, _) = shoal(&["games", "equilibria", "stage", "--k", "0.45", "--json"]);
    assert_eq!(rc, 0);
    let (rc, big, _) = shoal(&["games", "equilibria", "stage", "--k", "1e300", "--json"]);
    assert_eq!(rc, 0);
    // Every vertex is a rest point, whatever the payoffs. (Beyond that, at
    // k = 1e300 payoffs of order 1 are below the relative tolerance
    // 1e-9 max|A|, so the classification is that of the limit k -> inf.)
    let n_big = json(&big)["rest_points"].as_array().unwrap().len();
    assert!(n_big >= 3, "{big}");
    assert!(!json(&small)["rest_points"].as_array().unwrap().is_empty());
}

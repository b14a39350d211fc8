//! The acceptance commands of `shoal sim` (issue 7), at reduced size.

use std::process::Command;

fn shoal(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .output()
        .expect("run shoal")
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON summary")
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("shoal-sim-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn swim_prints_speed() {
    let v = json(&shoal(&[
        "sim",
        "swim",
        "--freq",
        "2.5",
        "--offset",
        "0",
        "--duration",
        "6",
        "--json",
    ]));
    let s = v["speed_cm_s"].as_f64().unwrap();
    // 38.2 cm/s in the thesis; the calibration test holds it to 15 %.
    assert!((30.0..46.0).contains(&s), "{s}");
}

#[test]
fn turn_prints_radius() {
    let v = json(&shoal(&[
        "sim",
        "turn",
        "--freq",
        "1.0",
        "--offset",
        "1.0",
        "--duration",
        "14",
        "--json",
    ]));
    let r = v["radius_cm"].as_f64().unwrap();
    assert!((10.0..17.0).contains(&r), "{r}");
    assert!(
        v["yaw_rate_rad_s"].as_f64().unwrap() < 0.0,
        "X > 0 turns right"
    );
}

#[test]
fn obstacle_prints_table_6_3_quantities() {
    let v = json(&shoal(&[
        "sim",
        "obstacle",
        "--fish",
        "3",
        "--obstacle",
        "1",
        "--tasks",
        "2",
        "--seed",
        "1",
        "--json",
    ]));
    for k in ["mean_n_c", "mean_n_b", "success_rate", "mean_task_time_s"] {
        assert!(v[k].is_number(), "{k} missing: {v}");
    }
    let nc = v["mean_n_c"].as_f64().unwrap();
    assert!((1.0..=3.0).contains(&nc));
    let sr = v["success_rate"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&sr));
    let t = v["mean_task_time_s"].as_f64().unwrap();
    assert!(t > 0.0 && t <= 30.0);
}

#[test]
fn unknown_key_in_scenario_is_an_error_with_line() {
    let p = tmp("bad.toml");
    std::fs::write(
        &p,
        "kind = \"swim\"\nduration = 2.0\n\n[camera]\nperiod = 0.04\nnoize = 1\n",
    )
    .unwrap();
    let out = shoal(&["sim", "run", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("noize"), "{err}");
    assert!(err.contains("bad.toml:6:"), "{err}");
}

#[test]
fn scenario_file_runs_and_same_seed_gives_same_bytes() {
    let p = tmp("short.toml");
    std::fs::write(
        &p,
        "kind = \"swim\"\nseed = 3\nduration = 1.5\n[tank]\nlength = 3.0\nwidth = 2.0\n\
         [[command]]\nt = 0.0\nfreq = 2.0\noffset = 0.3\n",
    )
    .unwrap();
    let mut files = Vec::new();
    for k in 0..2 {
        let m = tmp(&format!("run{k}.mcap"));
        let g = tmp(&format!("run{k}.png"));
        let out = shoal(&[
            "sim",
            "run",
            p.to_str().unwrap(),
            "--mcap",
            m.to_str().unwrap(),
            "--png",
            g.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains(m.to_str().unwrap()) && text.contains(g.to_str().unwrap()));
        files.push((std::fs::read(&m).unwrap(), std::fs::read(&g).unwrap()));
    }
    assert!(files[0].0.starts_with(b"\x89MCAP0\r\n"));
    assert!(files[0].1.starts_with(b"\x89PNG\r\n\x1a\n"));
    assert!(files[0].0.len() > 10_000 && files[0].1.len() > 2_000);
    assert_eq!(files[0], files[1], "same seed, same bytes");
}

#[test]
fn default_scenario_writes_mcap_and_png() {
    // `shoal sim default` and `shoal` with no arguments (what `cargo run
    // --release` runs) are the same scenario.
    for (name, args) in [
        ("default", &["sim", "default", "--quiet"][..]),
        ("no-arguments", &[][..]),
    ] {
        default_run_writes_mcap_and_png(name, args);
    }
}

fn default_run_writes_mcap_and_png(name: &str, args: &[&str]) {
    let dir = tmp(name);
    std::fs::create_dir_all(&dir).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for ext in [".mcap", ".png"] {
        let line = text
            .lines()
            .find(|l| l.trim_end().ends_with(ext))
            .expect(ext);
        let path = line.rsplit(' ').next().unwrap();
        assert!(dir.join(path).metadata().unwrap().len() > 1000, "{path}");
    }
}

#[test]
fn formation_prints_antiphase_summary() {
    // Two fish (Fig. 4.6's setting, random phases from seed 2) in 10 s.
    let args = [
        "sim",
        "formation",
        "--diamond",
        "2",
        "--gamma",
        "1.5",
        "--duration",
        "10",
        "--bits",
        "16",
        "--delay",
        "0.02",
        "--seed",
        "2",
        "--json",
    ];
    let v = json(&shoal(&args));
    assert_eq!(v["kind"], "formation");
    assert_eq!(v["fish"], 2);
    let e = v["max_antiphase_error"].as_f64().unwrap();
    assert!(e < 0.1, "{v}");
    let ts = v["sync_time"].as_f64().unwrap();
    assert!(ts > 2.0 && ts < 10.0, "{v}");
    assert!(v["speed_cm_s"].as_f64().unwrap() > 10.0, "{v}");
    assert_eq!(v["radio"]["frames_sent"], 2 * 5 * 10);
    // Same seed, same summary; the control run does not synchronize.
    assert_eq!(json(&shoal(&args)), v);
    let mut control = args.to_vec();
    control.push("--uncoupled");
    let c = json(&shoal(&control));
    assert!(c["sync_time"].is_null(), "{c}");
    // The shipped scenario file runs; bad values exit 2.
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/formation.toml");
    let f = json(&shoal(&["sim", "run", file, "--dt", "0.002", "--json"]));
    assert_eq!(f["fish"], 7);
    assert!(f["max_antiphase_error"].as_f64().unwrap() < 0.1, "{f}");
    // In the thesis's 3 m tank the run ends at the far wall.
    let w = json(&shoal(&[
        "sim",
        "formation",
        "--tank-length",
        "3",
        "--dt",
        "0.002",
        "--json",
    ]));
    assert_eq!(w["ended_at_wall"], true, "{w}");
    assert!(w["sim_time_s"].as_f64().unwrap() < 12.0, "{w}");
    let out = shoal(&["sim", "formation", "--bits", "17", "--json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bits"));
}

#[test]
fn an_option_the_simulation_does_not_read_is_a_usage_error_from_clap() {
    // These used to be accepted and ignored (`--freq nan` ran the obstacle
    // scenario as if it were not there), then rejected by a hand-made
    // table; now each subcommand has only the options it reads.
    for (args, option) in [
        (&["sim", "obstacle", "--freq", "nan"][..], "--freq"),
        (&["sim", "obstacle", "--freq", "1"][..], "--freq"),
        (&["sim", "obstacle", "--duration", "5"][..], "--duration"),
        (&["sim", "swim", "--fish", "3"][..], "--fish"),
        (&["sim", "turn", "--gamma", "1.5"][..], "--gamma"),
        (&["sim", "formation", "--offset", "0.5"][..], "--offset"),
        (&["sim", "default", "--seed", "3"][..], "--seed"),
        (
            &["sim", "run", "scenarios/swim.toml", "--tasks", "3"][..],
            "--tasks",
        ),
        (
            &["sim", "swim", "--poses-to", "udp://127.0.0.1:9"][..],
            "--poses-to",
        ),
        (&["sim", "serve", "x.toml", "--freq", "1"][..], "--freq"),
        (&["sim", "serve", "x.toml", "--realtime"][..], "--realtime"),
    ] {
        let out = shoal(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.contains(&format!("unexpected argument '{option}'")),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn json_summaries_carry_a_schema_version_and_repeat_byte_for_byte() {
    for args in [
        &["sim", "swim", "--duration", "0.5", "--json"][..],
        &[
            "sim",
            "turn",
            "--duration",
            "0.5",
            "--offset",
            "-0.5",
            "--json",
        ],
        &["sim", "obstacle", "--fish", "2", "--tasks", "1", "--json"],
        &[
            "sim",
            "formation",
            "--diamond",
            "2",
            "--duration",
            "0.5",
            "--coupling-start",
            "0.2",
            "--json",
        ],
    ] {
        let a = shoal(args);
        let b = shoal(args);
        assert!(
            a.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&a.stderr)
        );
        assert_eq!(a.stdout, b.stdout, "{args:?}: same seed, same bytes");
        let v = json(&a);
        assert_eq!(v["schema_version"], 1, "{args:?}");
        assert!(
            String::from_utf8_lossy(&a.stdout).starts_with("{\n  \"schema_version\": 1,"),
            "{args:?}: schema_version first"
        );
    }
}

/// A phase-matching scenario with `extra` lines in `[phase_matching]`.
fn phase_matching_file(name: &str, extra: &str) -> std::path::PathBuf {
    let p = tmp(name);
    std::fs::write(
        &p,
        format!(
            "kind = \"phase_matching\"\nduration = 6.0\n[wake]\n[phase_matching]\ndistances = [1.3, 1.4, 1.5, 1.6]\nphases = 8\nperiods = 6\n{extra}"
        ),
    )
    .unwrap();
    p
}

/// Exit status 2 and one line `shoal: error: ...` containing `what`.
fn usage_error(out: &std::process::Output, what: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].starts_with("shoal: error: "), "{err}");
    assert!(lines[0].contains(what), "{what}: {err}");
}

#[test]
fn phase_matching_prints_the_fitted_slope() {
    // Issue 18, at reduced resolution (4 distances x 8 lags).
    let p = phase_matching_file("pm_ok.toml", "");
    let v = json(&shoal(&["sim", "run", p.to_str().unwrap(), "--json"]));
    let pm = &v["phase_matching"];
    assert_eq!(v["kind"], "phase_matching");
    assert!(pm["slope_rad_per_m"].as_f64().unwrap() > 0.0, "{pm}");
    assert!(pm["r_squared"].as_f64().unwrap() > 0.9, "{pm}");
    assert_eq!(pm["rows"].as_array().unwrap().len(), 4);
    // The text output has the fit and the table.
    let out = shoal(&["sim", "run", p.to_str().unwrap(), "--quiet"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for s in ["fit phi* = a + b d", "R^2", "2 pi f / U_wake", "d (BL)"] {
        assert!(text.contains(s), "{s}: {text}");
    }
}

#[test]
fn phase_matching_bad_values_are_one_line_usage_errors() {
    for (name, extra, what) in [
        ("pm_nan.toml", "freq = nan\n", "phase_matching.freq"),
        ("pm_neg.toml", "speed = -0.3\n", "phase_matching.speed"),
        ("pm_range.toml", "freq = 9.0\n", "phase_matching.freq"),
        ("pm_lags.toml", "power = \"gross\"\n", "unknown variant"),
        (
            "pm_lateral.toml",
            "lateral = 2.5\n",
            "phase_matching.lateral",
        ),
        (
            "pm_lateral_nan.toml",
            "lateral = nan\n",
            "phase_matching.lateral",
        ),
    ] {
        let p = phase_matching_file(name, extra);
        usage_error(&shoal(&["sim", "run", p.to_str().unwrap()]), what);
    }
    // Wake values, in any scenario.
    let p = tmp("wake_bad.toml");
    std::fs::write(
        &p,
        "kind = \"swim\"\nduration = 1.0\n[wake]\ndecay_time = -2.0\n[[command]]\nt = 0.0\nfreq = 2.0\noffset = 0.0\n",
    )
    .unwrap();
    usage_error(
        &shoal(&["sim", "run", p.to_str().unwrap()]),
        "wake.decay_time",
    );
    // A sweep writes no log or render and is not paced: refused, not ignored.
    let p = phase_matching_file("pm_opts.toml", "");
    let f = p.to_str().unwrap();
    usage_error(&shoal(&["sim", "run", f, "--mcap", "x.mcap"]), "no MCAP");
    usage_error(&shoal(&["sim", "run", f, "--png", "x.png"]), "no MCAP");
    usage_error(&shoal(&["sim", "run", f, "--realtime"]), "--realtime");
}

#[test]
fn swim_with_energy_reports_the_cost_of_transport() {
    let p = tmp("swim_energy.toml");
    std::fs::write(
        &p,
        "kind = \"swim\"\nduration = 4.0\n[energy]\nsettle = 2.0\n[[command]]\nt = 0.0\nfreq = 2.5\noffset = 0.0\n",
    )
    .unwrap();
    let v = json(&shoal(&["sim", "run", p.to_str().unwrap(), "--json"]));
    let e = &v["energy"][0];
    assert!(e["cost_of_transport_j_m"].as_f64().unwrap() > 0.0, "{v}");
    assert!(e["mean_power_w"].as_f64().unwrap() > 0.0, "{v}");
    let out = shoal(&["sim", "run", p.to_str().unwrap(), "--quiet"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("COT J/m"));
}

#[test]
fn formation_energy_prints_its_table_and_bad_values_exit_2() {
    // A small comparison: the pair under antiphase, 2 seeds, 4 s runs.
    let file = tmp("formation_energy.toml");
    let base = "kind = \"formation_energy\"\nduration = 4.0\n[wake]\n[formation_energy]\ngroups = [\"pair\"]\nseeds = 2\nspeed = 0.39\nsettle = 2.0\n[[formation_energy.controllers]]\nkind = \"antiphase\"\n";
    std::fs::write(&file, base).unwrap();
    let path = file.to_str().unwrap();
    let v = json(&shoal(&["sim", "run", path, "--json"]));
    assert_eq!(v["kind"], "formation_energy");
    let r = &v["formation_energy"]["results"][0];
    assert_eq!(r["group"], "pair");
    assert_eq!(r["controller"], "antiphase");
    assert!(r["fish"][1]["cot_j_m"]["mean"].as_f64().unwrap() > 0.0);
    let text = shoal(&["sim", "run", path]);
    assert!(text.status.success());
    let out = String::from_utf8_lossy(&text.stdout);
    assert!(
        out.contains("group mean") && out.contains("cost of transport"),
        "{out}"
    );
    for bad in [
        base.replace("seeds = 2", "seeds = 1"),
        base.replace("[wake]\n", ""),
        base.replace("kind = \"antiphase\"", "kind = \"antiphase\"\ngain = 1.0"),
    ] {
        std::fs::write(&file, &bad).unwrap();
        let o = shoal(&["sim", "run", path]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.starts_with("shoal: error:"), "{err}");
    }
}

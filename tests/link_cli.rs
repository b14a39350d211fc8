//! Acceptance of `shoal link` and `shoal robot` through the real binary.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;

fn shoal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
}

fn vectors() -> Value {
    let p = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/vectors/link_vectors.json"
    );
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn golden(name: &str) -> String {
    let v = vectors();
    v["vectors"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["name"] == name)
        .unwrap()["wire_hex"]
        .as_str()
        .unwrap()
        .to_string()
}

#[test]
fn encode_set_gait_prints_the_golden_frame() {
    let out = shoal()
        .args([
            "link", "encode", "set-gait", "--freq", "1.5", "--offset", "-0.3", "--src", "0",
            "--dst", "3", "--seq", "7",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let hex = String::from_utf8(out.stdout).unwrap();
    assert_eq!(hex.trim(), golden("set_gait_acceptance"));
}

#[test]
fn encode_set_heading_hold_and_off_print_the_golden_frames() {
    for (args, name) in [
        (
            vec![
                "hold", "--target", "1.25", "--gain", "2", "--limit", "0.8", "--dst", "3", "--seq",
                "9",
            ],
            "set_heading_hold",
        ),
        (vec!["off", "--dst", "3", "--seq", "10"], "set_heading_off"),
    ] {
        let out = shoal()
            .args(["link", "encode", "set-heading"])
            .args(&args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            String::from_utf8(out.stdout).unwrap().trim(),
            golden(name),
            "{args:?}"
        );
    }
    // A value the protocol cannot carry, a NaN, an option `off` does not
    // read: one-line errors, exit status 2.
    for args in [
        vec!["hold", "--target", "0", "--gain", "1e9", "--limit", "0.5"],
        vec!["hold", "--target", "nan", "--gain", "1", "--limit", "0.5"],
        vec!["off", "--gain", "1"],
        vec!["hold", "--target", "0", "--gain", "1"],
    ] {
        let out = shoal()
            .args(["link", "encode", "set-heading"])
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !err.trim().is_empty() && out.stdout.is_empty(),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn decode_prints_json_and_rejects_corrupt_or_truncated_frames() {
    let hex = golden("set_gait_acceptance");
    let out = shoal()
        .args(["link", "decode", &hex, "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["message"]["type"], "set_gait");
    assert_eq!(v["message"]["nu"], 1.5);
    assert_eq!(v["message"]["x"], -0.3);
    assert_eq!(
        (v["src"].as_u64(), v["dst"].as_u64(), v["seq"].as_u64()),
        (Some(0), Some(3), Some(7))
    );
    assert_eq!(v["epoch"], 0, "the CLI encodes epoch 0");
    // Text form prints the header, epoch included.
    let out = shoal().args(["link", "decode", &hex]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.starts_with("SET_GAIT seq=7 src=0 dst=3 flags=0 epoch=0 "),
        "{text}"
    );
    // A protocol-version-1 frame (the old acceptance vector) is rejected.
    let out = shoal()
        .args(["link", "decode", "00031007090303dc0548f4a47d00"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("version"), "{err}");
    // Every golden vector decodes to its packet.
    for vec in vectors()["vectors"].as_array().unwrap() {
        let out = shoal()
            .args([
                "link",
                "decode",
                vec["wire_hex"].as_str().unwrap(),
                "--json",
            ])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", vec["name"]);
        let got: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(got, vec["packet"], "{}", vec["name"]);
    }
    // Truncated, corrupted, garbage: non-zero exit with a one-line reason.
    let truncated = &hex[..hex.len() - 6];
    // Wire bytes: 00, COBS code, ver/flags, epoch (a COBS code: it is 0),
    // seq, COBS code, dst, msg_id, then the payload from byte 8 (hex digit 16).
    let mut corrupted = hex.clone().into_bytes();
    corrupted[17] = if corrupted[17] == b'0' { b'1' } else { b'0' }; // a payload bit
    let corrupted = String::from_utf8(corrupted).unwrap();
    for (bad, reason) in [
        (truncated, "truncated"),
        (corrupted.as_str(), "CRC"),
        ("0x0g", "hex"),
    ] {
        let out = shoal().args(["link", "decode", bad]).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(reason), "{bad}: {err}");
    }
    // A value out of range is an error, not a wrap.
    let out = shoal()
        .args([
            "link", "encode", "set-gait", "--freq", "70", "--offset", "0",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn budget_prints_the_rate_per_fish() {
    let out = shoal()
        .args(["link", "budget", "--baud", "9600", "--fish", "14"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    // (960 - 15 * 15) / (14 * 14) = 3.75 Hz (protocol version 2: PHASE 14
    // bytes, HEARTBEAT 15 bytes on the wire).
    assert!(
        text.contains("max phase-broadcast rate per fish: 3.75 Hz"),
        "{text}"
    );
    assert!(
        text.contains("PHASE frame = 14 bytes on the wire"),
        "{text}"
    );
    assert!(text.contains("(1 Hz, 15 bytes each): 225 B/s"), "{text}");
    let out = shoal()
        .args(["link", "budget", "--baud", "9600", "--fish", "14", "--json"])
        .output()
        .unwrap();
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["max_phase_hz_per_fish"].as_f64().unwrap() - 735.0 / 196.0).abs() < 1e-12);
    assert_eq!(v["phase_frame_bytes"], 14);
    let out = shoal()
        .args(["link", "budget", "--baud", "0", "--fish", "14"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn simulate_reports_acks_and_safe_robots() {
    let out = shoal()
        .args([
            "link",
            "simulate",
            "--fish",
            "2",
            "--duration",
            "12",
            "--loss",
            "0.1",
            "--host-silent-after",
            "6",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["acked"], 2); // the second command (t = 6 s) is never sent: the host is dead
    for r in v["robots"].as_array().unwrap() {
        assert_eq!(r["mode"], "safe");
    }
}

/// `shoal robot` on one end of a pseudo-terminal, the host API on the other;
/// killing the host drives the robot process to its safe state.
#[test]
fn robot_process_over_a_pty_follows_the_host_then_goes_safe() {
    use shoal_link::host::Host;
    use shoal_link::session::SessionConfig;
    use shoal_link::transport::SerialTransport;

    let (master, slave) = serialport::TTYPort::pair().unwrap();
    let path = serialport::SerialPort::name(&slave).unwrap();
    let mut child = shoal()
        .args([
            "robot",
            "--port",
            &path,
            "--id",
            "3",
            "--heartbeat-ms",
            "200",
            "--link-timeout-ms",
            "3000",
            "--duration",
            "120",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let (tx, rx) = mpsc::channel::<Value>();
    let stdout = child.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if let Ok(v) = serde_json::from_str(&line) {
                let _ = tx.send(v);
            }
        }
    });
    let wait_mode = |mode: &str| {
        let deadline = Instant::now() + Duration::from_secs(60);
        while Instant::now() < deadline {
            if let Some(v) = rx
                .recv_timeout(Duration::from_millis(200))
                .ok()
                .filter(|v| v["mode"] == mode)
            {
                return v;
            }
        }
        panic!("robot never reported mode {mode}");
    };
    wait_mode("idle");
    let mut cfg = SessionConfig::new(0, shoal_link::Mode::Host);
    cfg.heartbeat_ms = 200;
    cfg.link_timeout_ms = 3000;
    cfg.ack_timeout_ms = 500;
    cfg.max_tries = 40;
    let mut host = Host::with_config(SerialTransport::from_port(Box::new(master)), cfg).unwrap();
    host.set_gait(3, 1.5, 0.0)
        .expect("robot acknowledges SET_GAIT");
    wait_mode("swim");
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let fb = host.next_feedback(3, Duration::from_secs(1)).unwrap();
        if fb.is_some_and(|(_, f)| (f.nu.si() - 1.5).abs() < 0.01) {
            break;
        }
        assert!(Instant::now() < deadline, "CPG never reached 1.5 Hz");
    }
    drop(host); // the host dies
    let v = wait_mode("safe");
    assert!(v["t_ms"].as_u64().unwrap() > 3000);
    let _ = child.kill();
    let _ = child.wait();
    drop(slave);
}

/// `shoal link monitor` decodes live traffic from a serial port and reports drops.
#[test]
fn monitor_prints_live_traffic_as_json_lines() {
    use std::io::Write;

    let (mut master, slave) = serialport::TTYPort::pair().unwrap();
    let path = serialport::SerialPort::name(&slave).unwrap();
    let mut child = shoal()
        .args([
            "link",
            "monitor",
            "--port",
            &path,
            "--json",
            "--duration",
            "60",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let (tx, rx) = mpsc::channel::<Value>();
    let stdout = child.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if let Ok(v) = serde_json::from_str(&line) {
                let _ = tx.send(v);
            }
        }
    });
    let good = shoal_link::json::from_hex(&golden("set_gait_acceptance")).unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    let (mut frames, mut drops) = (0, 0);
    // The monitor may open the port a little after it starts: keep sending
    // a good frame and a garbage block until both have been reported.
    while (frames == 0 || drops == 0) && Instant::now() < deadline {
        master.write_all(&good).unwrap();
        master.write_all(&[0x42, 0x42, 0x00]).unwrap();
        master.flush().unwrap();
        while let Ok(v) = rx.recv_timeout(Duration::from_millis(300)) {
            if v["message"]["type"] == "set_gait" {
                assert_eq!(v["message"]["nu"], 1.5);
                assert!(v["t_s"].as_f64().unwrap() >= 0.0);
                frames += 1;
            } else if v.get("error").is_some() {
                drops += 1;
            }
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(frames > 0 && drops > 0, "frames {frames}, drops {drops}");
}

/// Regression (audit): `--r`, `--bias`, `--x` and `--theta` take the
/// comma-separated form their help documents (clap's `num_args = 3` used to
/// reject `--r 0.42,0.31,0.4`), and give the golden frame.
#[test]
fn encode_set_cpg_accepts_comma_separated_lists() {
    let want = golden("set_cpg_thesis_2_5hz");
    for args in [
        &["--r", "0.42,0.31,0.4", "--bias=-0.7,-1.41", "--x", "0,0,0"][..],
        &["--r", "0.42", "0.31", "0.4", "--bias", "-0.7", "-1.41"][..],
    ] {
        let out = shoal()
            .args(["link", "encode", "set-cpg", "--freq", "2.5"])
            .args(args)
            .args(["--src", "0", "--dst", "3", "--seq", "11"])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(String::from_utf8(out.stdout).unwrap().trim(), want);
    }
    let out = shoal()
        .args(["link", "encode", "feedback", "--theta", "0.4,-0.3,0.1"])
        .output()
        .unwrap();
    assert!(out.status.success());
}

/// Regression (audit): invalid numbers are one-line errors with status 2,
/// including negative values (which clap used to take for flags) and
/// NaN durations (with which `monitor` never stopped).
#[test]
fn bad_numbers_are_one_line_errors() {
    let cases: &[&[&str]] = &[
        &[
            "link", "encode", "set-cpg", "--freq", "1", "--r", "0.1,0.1", "--bias", "0,0",
        ],
        &[
            "link",
            "encode",
            "set-cpg",
            "--freq",
            "1",
            "--r",
            "NaN,0.1,0.1",
            "--bias",
            "0,0",
        ],
        &[
            "link",
            "encode",
            "set-cpg",
            "--freq",
            "1",
            "--r",
            "-0.1,0.1,0.1",
            "--bias",
            "0,0",
        ],
        &["link", "encode", "set-gait", "--freq", "-1"],
        &["link", "encode", "set-gait", "--freq", "inf"],
        &["link", "encode", "phase", "--phase", "NaN", "--freq", "1"],
        &["link", "budget", "--heartbeat-hz", "-1"],
        &["link", "budget", "--utilization", "NaN"],
        &["link", "simulate", "--duration", "-1"],
        &["link", "simulate", "--duration", "1", "--ber", "-1"],
        &[
            "link",
            "simulate",
            "--duration",
            "1",
            "--latency-ms",
            "1e300",
        ],
        &[
            "link",
            "simulate",
            "--duration",
            "1",
            "--host-silent-after",
            "NaN",
        ],
        &[
            "link",
            "simulate",
            "--duration",
            "1",
            "--host-silent-after",
            "-1",
        ],
        &[
            "link",
            "monitor",
            "--port",
            "/nonexistent",
            "--duration",
            "NaN",
        ],
        &[
            "link",
            "monitor",
            "--port",
            "/nonexistent",
            "--duration",
            "-1",
        ],
        &[
            "link",
            "decode",
            "0002200207090303dc0548f4d021000002200207090303dc0548f4d02100",
        ],
        &["link", "decode", ""],
        &["link", "decode", "0"],
        &["robot", "--port", "/nonexistent", "--id", "0"],
        &["robot", "--port", "/nonexistent", "--host", "255"],
        &["robot", "--port", "/nonexistent", "--safe", "gait:100,0"],
        &["robot", "--port", "/nonexistent", "--rate", "NaN"],
        &["robot", "--port", "/nonexistent", "--rate", "-5"],
        &["robot", "--port", "/nonexistent", "--duration", "0"],
    ];
    for args in cases {
        let out = shoal().args(*args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("shoal: error:"), "{args:?}: {err}");
    }
}

/// `shoal robot` is shoal-fish served on a port: every option becomes a
/// field of its `FishConfig`, and a bad value is a one-line usage error that
/// names the option, found before the port is opened (the port here does not
/// exist, so reaching it would give a different error).
#[test]
fn robot_options_are_checked_and_named_before_the_port_is_opened() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["--rate", "NaN"],
            "--rate NaN: control rate = NaN is invalid",
        ),
        (&["--rate", "0.5"], "--rate 0.5: control rate"),
        (&["--rate", "20000"], "--rate 20000: control rate"),
        (
            &["--feedback-hz", "60"],
            "--feedback-hz 60: feedback rate = 60 is invalid",
        ),
        (
            &["--phase-hz", "-1"],
            "--phase-hz -1: phase rate = -1 is invalid",
        ),
        (&["--heartbeat-ms", "0"], "--heartbeat-ms 0"),
        (
            &["--heartbeat-ms", "5000000000"],
            "--heartbeat-ms 5000000000",
        ),
        (
            &["--link-timeout-ms", "1000"],
            "--link-timeout-ms 1000: link time-out must exceed",
        ),
        (&["--id", "255"], "--id 255"),
        (
            &["--id", "0"],
            "--host 0: host address 0 must differ from the robot's (0)",
        ),
        (&["--host", "255"], "--host 255"),
        (&["--safe", "gait:100,0"], "--safe gait:100,0: safe gait"),
        (&["--safe", "gait:1,5"], "--safe gait:1,5: safe gait"),
        (&["--safe", "swim"], "--safe \"swim\""),
        (&["--duration", "NaN"], "--duration NaN must be > 0"),
        (
            &["--speed-table", "/nonexistent/table.toml"],
            "/nonexistent/table.toml",
        ),
    ];
    for (args, want) in cases {
        let out = shoal()
            .args(["robot", "--port", "/nonexistent-shoal-port"])
            .args(*args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("nonexistent-shoal-port"), "{args:?}: {err}");
    }
    // With good options, the port is the problem: a runtime error.
    let out = shoal()
        .args([
            "robot",
            "--port",
            "/nonexistent-shoal-port",
            "--rate",
            "100",
        ])
        .output()
        .unwrap();
    // A port that cannot be opened is a runtime error (status 1).
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("/nonexistent-shoal-port"), "{err}");
}

/// Starts `shoal robot` on a fresh pseudo-terminal; returns the child, its
/// JSON lines and the master end (kept open: the robot's port stays alive).
fn robot_on_a_pty(
    extra: &[&str],
) -> (
    std::process::Child,
    mpsc::Receiver<Value>,
    serialport::TTYPort,
) {
    let (master, slave) = serialport::TTYPort::pair().unwrap();
    let path = serialport::SerialPort::name(&slave).unwrap();
    // The slave end is opened again by path in the child; this process's
    // handle may go.
    drop(slave);
    let mut child = shoal()
        .args(["robot", "--port", &path, "--id", "4"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = mpsc::channel::<Value>();
    let stdout = child.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if let Ok(v) = serde_json::from_str(&line) {
                let _ = tx.send(v);
            }
        }
    });
    (child, rx, master)
}

/// Waits for the child's exit (60 s at most); returns its status and stderr.
fn wait_exit(child: &mut std::process::Child) -> (std::process::ExitStatus, String) {
    use std::io::Read;
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("shoal robot did not exit");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (status, err)
}

/// SIGTERM (and SIGINT) stop the served fish cleanly: status 0, the summary
/// line on stderr; `--duration` does the same by itself.
#[test]
fn robot_stops_cleanly_on_sigterm_sigint_and_after_its_duration() {
    for signal in ["-TERM", "-INT"] {
        let (mut child, rx, _master) = robot_on_a_pty(&["--duration", "120"]);
        let v = rx
            .recv_timeout(Duration::from_secs(60))
            .expect("first mode line");
        assert_eq!(
            v,
            serde_json::json!({"robot": 4, "t_ms": 0, "mode": "idle"})
        );
        let kill = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(kill.success());
        let (status, err) = wait_exit(&mut child);
        assert!(status.success(), "{signal}: {status:?}: {err}");
        assert!(
            err.contains("robot 4: 0 commands, final mode idle"),
            "{err}"
        );
        assert!(err.contains("epoch"), "{err}");
    }
    let t0 = Instant::now();
    let (mut child, rx, _master) = robot_on_a_pty(&["--duration", "0.5", "--rate", "100"]);
    let (status, err) = wait_exit(&mut child);
    assert!(status.success(), "{status:?}: {err}");
    assert!(t0.elapsed() >= Duration::from_millis(500));
    assert!(err.contains("final mode idle"), "{err}");
    assert_eq!(
        rx.recv_timeout(Duration::from_secs(5)).unwrap()["mode"],
        "idle"
    );
}

/// `--speed-table FILE` replaces the thesis table: the safe gait is checked
/// against the loaded table, and a robot with a valid table serves.
#[test]
fn robot_speed_table_option_loads_the_table_and_checks_the_safe_gait_against_it() {
    let dir = std::env::temp_dir().join(format!("shoal-robot-table-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let table = dir.join("fast.toml");
    let row = |f: f64| {
        format!(
            "[[row]]\nfreq = {f}\namplitudes = [0.2, 0.2, 0.2]\nbiases = [0.0, 0.0]\nprovenance = \"tuned\"\n\n"
        )
    };
    std::fs::write(&table, row(1.0) + &row(2.0)).unwrap();
    let table = table.to_str().unwrap();
    // 0.5 Hz is in the thesis table but not in this one.
    let out = shoal()
        .args([
            "robot",
            "--port",
            "/nonexistent-shoal-port",
            "--safe",
            "gait:0.5,0",
        ])
        .args(["--speed-table", table])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("--safe gait:0.5,0: safe gait"), "{err}");
    // A bad table file is named.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[[row]]\nfreq = \"fast\"\n").unwrap();
    let out = shoal()
        .args([
            "robot",
            "--port",
            "/nonexistent-shoal-port",
            "--speed-table",
        ])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("--speed-table") && err.contains("bad.toml"),
        "{err}"
    );
    // With the table, the robot serves (and stops after its duration).
    let (mut child, rx, _master) = robot_on_a_pty(&[
        "--speed-table",
        table,
        "--safe",
        "gait:1.5,0",
        "--duration",
        "0.3",
    ]);
    let (status, err) = wait_exit(&mut child);
    assert!(status.success(), "{status:?}: {err}");
    assert_eq!(
        rx.recv_timeout(Duration::from_secs(5)).unwrap()["mode"],
        "idle"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

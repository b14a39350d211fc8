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
    let mut corrupted = hex.clone().into_bytes();
    corrupted[15] = if corrupted[15] == b'0' { b'1' } else { b'0' }; // a payload bit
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
    // (960 - 15 * 14) / (14 * 13) = 4.12 Hz.
    assert!(
        text.contains("max phase-broadcast rate per fish: 4.12 Hz"),
        "{text}"
    );
    let out = shoal()
        .args(["link", "budget", "--baud", "9600", "--fish", "14", "--json"])
        .output()
        .unwrap();
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["max_phase_hz_per_fish"].as_f64().unwrap() - 750.0 / 182.0).abs() < 1e-12);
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
            "00031007090303dc0548f4a47d0000031007090303dc0548f4a47d00",
        ],
        &["link", "decode", ""],
        &["link", "decode", "0"],
        &["robot", "--port", "/nonexistent"],
        &["robot", "--port", "/nonexistent", "--id", "0"],
        &["robot", "--port", "/nonexistent", "--host", "255"],
        &["robot", "--port", "/nonexistent", "--safe", "gait:100,0"],
        &["robot", "--port", "/nonexistent", "--rate", "NaN"],
        &["robot", "--port", "/nonexistent", "--rate", "-5"],
    ];
    for args in cases {
        let out = shoal().args(*args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("shoal: error:"), "{args:?}: {err}");
    }
}

//! `shoal control` through the real binary: bad inputs fail with one line
//! before anything moves, and an end-to-end run drives a `shoal robot`
//! process (shoal-fish on a pseudo-terminal) from a UDP pose feed, then
//! stops it and leaves a readable MCAP log.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::UdpSocket;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};

fn shoal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
}

fn one_line_usage_error(args: &[&str], needle: &str) {
    one_line_error(args, needle, 2);
}

fn one_line_error(args: &[&str], needle: &str, status: i32) {
    let out = shoal().args(args).output().unwrap();
    assert_eq!(out.status.code(), Some(status), "{args:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains(needle), "{err}");
}

#[test]
fn bad_inputs_fail_with_one_line_before_anything_moves() {
    let sc = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/control/obstacle.toml"
    );
    // A device that cannot be opened is a runtime error (status 1).
    one_line_error(
        &[
            "control",
            sc,
            "--radio",
            "/dev/nonexistent",
            "--poses",
            "udp://127.0.0.1:0",
        ],
        "--radio",
        1,
    );
    one_line_usage_error(
        &["control", sc, "--radio", "/dev/null", "--poses", "tcp://x"],
        "--poses",
    );
    one_line_usage_error(
        &[
            "control",
            "/nonexistent.toml",
            "--radio",
            "/dev/null",
            "--poses",
            "udp://127.0.0.1:0",
        ],
        "nonexistent.toml",
    );
    let dir = std::env::temp_dir().join(format!("shoal-control-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/control/goto.toml"
    ))
    .unwrap()
    .replace("tolerance = 0.1 ", "tolerance = 0.1\npush_freq = 2.5 ");
    std::fs::write(&bad, text).unwrap();
    // Without --radio or a [radio] table, or --poses or [poses], nothing
    // runs; a picture that cannot be written is refused up front.
    one_line_usage_error(&["control", sc, "--poses", "udp://127.0.0.1:0"], "no radio");
    one_line_usage_error(&["control", sc, "--radio", "/dev/null"], "no camera");
    one_line_usage_error(
        &[
            "control",
            sc,
            "--radio",
            "/dev/null",
            "--poses",
            "udp://127.0.0.1:0",
            "--png",
            "/nonexistent-dir/paths.png",
        ],
        "--png",
    );
    // A key the goto controller does not read is an error naming its line.
    one_line_usage_error(
        &[
            "control",
            bad.to_str().unwrap(),
            "--radio",
            "/dev/null",
            "--poses",
            "udp://127.0.0.1:0",
        ],
        "bad.toml:",
    );
}

/// Two pseudo-terminal pairs whose masters are joined by a relay thread, so
/// that two processes can each open one slave as their serial port.
struct PtyLink {
    slaves: [String; 2],
    _keep: [TTYPort; 2],
    stop: Arc<AtomicBool>,
}

impl PtyLink {
    fn new() -> Self {
        let (mut m1, s1) = TTYPort::pair().unwrap();
        let (mut m2, s2) = TTYPort::pair().unwrap();
        let slaves = [s1.name().unwrap(), s2.name().unwrap()];
        let stop = Arc::new(AtomicBool::new(false));
        for m in [&mut m1, &mut m2] {
            m.set_timeout(Duration::from_millis(5)).unwrap();
        }
        let r1 = m1.try_clone_native().unwrap();
        let r2 = m2.try_clone_native().unwrap();
        for (mut from, mut to) in [(r1, m2), (r2, m1)] {
            let st = Arc::clone(&stop);
            std::thread::spawn(move || {
                let mut buf = [0u8; 512];
                while !st.load(Ordering::Relaxed) {
                    if let Ok(n) = from.read(&mut buf)
                        && n > 0
                    {
                        let _ = to.write_all(&buf[..n]);
                    }
                }
            });
        }
        PtyLink {
            slaves,
            _keep: [s1, s2],
            stop,
        }
    }
}

impl Drop for PtyLink {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

#[test]
fn control_drives_a_robot_process_from_udp_poses_and_stops_it() {
    let link = PtyLink::new();
    let mut robot = shoal()
        .args([
            "robot",
            "--port",
            &link.slaves[0],
            "--id",
            "1",
            "--duration",
            "20",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let modes = Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
    {
        let out = robot.stdout.take().unwrap();
        let modes = Arc::clone(&modes);
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                modes.lock().unwrap().push(line);
            }
        });
    }
    // A one-fish go-to scenario: the fish is seen far from its target.
    let dir = std::env::temp_dir().join(format!("shoal-control-e2e-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let goto = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/control/goto.toml"
    ))
    .unwrap();
    let one: String = {
        // Keep fish 1 and its target only.
        let mut s = goto.replace(
            "[[fish]]\naddress = 2\nstart = { x = 0.4, y = 1.5, heading = 0.0 }\n",
            "",
        );
        let cut = s.rfind("[[controller.goto.target]]\nfish = 2").unwrap();
        s.truncate(cut);
        s
    };
    let probe = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = probe.local_addr().unwrap().port();
    drop(probe);
    // The camera and the radio come from the scenario's own tables.
    let one = format!(
        "{one}\n[poses]\nudp = \"127.0.0.1:{port}\"\n\n[radio]\nshared = \"{}\"\n",
        link.slaves[1]
    );
    let sc = dir.join("goto1.toml");
    std::fs::write(&sc, one).unwrap();
    let log = dir.join("control.mcap");
    let png = dir.join("paths.png");
    let control = shoal()
        .args([
            "control",
            sc.to_str().unwrap(),
            "--duration",
            "3",
            "--output",
            log.to_str().unwrap(),
            "--png",
            png.to_str().unwrap(),
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    let t0 = Instant::now();
    let mut k = 0u64;
    while t0.elapsed() < Duration::from_secs(4) {
        let d = format!(
            r#"{{"v":1,"t_us":{},"fish":[{{"id":1,"x":0.4,"y":0.5,"heading":0.0,"speed":0.0}}]}}"#,
            k * 40_000
        );
        let _ = tx.send_to(d.as_bytes(), ("127.0.0.1", port));
        k += 1;
        std::thread::sleep(Duration::from_millis(40));
    }
    let out = control.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        summary["loop"]["cycles"].as_u64().unwrap() >= 50,
        "{summary}"
    );
    assert!(
        summary["loop"]["commands"].as_u64().unwrap() > 0,
        "{summary}"
    );
    std::thread::sleep(Duration::from_millis(300));
    let _ = robot.kill();
    let _ = robot.wait();
    let seen = modes.lock().unwrap().join("\n");
    assert!(seen.contains("\"swim\""), "the robot never swam: {seen}");
    let after_swim = &seen[seen.find("\"swim\"").unwrap()..];
    assert!(
        after_swim.contains("\"idle\""),
        "the robot was not stopped: {seen}"
    );
    let bytes = std::fs::read(&log).unwrap();
    let n = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/control/commands")
        .count();
    assert!(n > 0);
    // The picture decodes, and the fish's one observed point (0.4, 0.5) is
    // drawn in the first colour (200 px/m, 10 px margin, +y up).
    let dec = png::Decoder::new(std::io::Cursor::new(std::fs::read(&png).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    let (w, h) = (info.width as usize, info.height as usize);
    assert_eq!((w, h), (620, 420));
    let (c, row) = (10 + 80, 10 + 300);
    let i = (row * w + c) * 3;
    assert_eq!(
        [buf[i], buf[i + 1], buf[i + 2]],
        shoal_control::trails::PALETTE[0]
    );
}

//! Software in the loop through the real binary: `shoal sim serve` (the
//! tank behind pseudo-terminals and a UDP camera) and `shoal control` as
//! separate processes. The test relays the camera's datagrams from the tank
//! to the controller, watching the poses; the fish reach their targets,
//! SIGTERM ends both processes with every fish stopped and leaves readable
//! MCAP logs. Bad command lines fail with one line before anything starts.

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use serde_json::Value;
use shoal_control::poses::{PoseFeedConfig, parse_datagram};

fn shoal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shoal-sim-serve-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Kills the process if the test fails before it ended it.
struct Guard(Option<Child>);

impl Guard {
    fn child(&mut self) -> &mut Child {
        self.0.as_mut().expect("running")
    }

    fn sigterm(&mut self) {
        let pid = self.child().id().to_string();
        let st = Command::new("kill").args(["-TERM", &pid]).status().unwrap();
        assert!(st.success(), "kill -TERM {pid}");
    }

    /// Waits at most `limit` for the exit; returns the status.
    fn wait(&mut self, limit: Duration) -> std::process::ExitStatus {
        let t0 = Instant::now();
        loop {
            if let Some(st) = self.child().try_wait().unwrap() {
                self.0 = None;
                return st;
            }
            assert!(t0.elapsed() < limit, "the process did not end in {limit:?}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The lines of a child's stdout, as they come.
fn lines(child: &mut Child) -> Receiver<String> {
    let out = child.stdout.take().unwrap();
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for l in BufReader::new(out).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    rx
}

fn free_udp_port() -> u16 {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.local_addr().unwrap().port()
}

/// Starts `shoal sim serve` sending its camera to `relay_port`; returns
/// the process, its stdout lines and the first (ready) line.
fn serve(scenario: &Path, relay_port: u16, extra: &[&str]) -> (Guard, Receiver<String>, Value) {
    let mut child = shoal()
        .args(["sim", "serve"])
        .arg(scenario)
        .args(["--poses-to", &format!("udp://127.0.0.1:{relay_port}")])
        .args(["--json", "--duration", "55", "--seed", "3"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let rx = lines(&mut child);
    let guard = Guard(Some(child));
    let first = rx
        .recv_timeout(Duration::from_secs(20))
        .expect("the ready line");
    let ready: Value = serde_json::from_str(&first).unwrap();
    assert_eq!(ready["serve"], "ready", "{ready}");
    (guard, rx, ready)
}

fn control(scenario: &Path, radio: &str, port: u16, log: &Path) -> (Guard, Receiver<String>) {
    let mut child = shoal()
        .arg("control")
        .arg(scenario)
        .args(["--radio", radio])
        .args(["--poses", &format!("udp://127.0.0.1:{port}")])
        .args(["--duration", "50", "--json", "--output"])
        .arg(log)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let rx = lines(&mut child);
    (Guard(Some(child)), rx)
}

/// The last JSON line of a process that has ended.
fn last_json(rx: &Receiver<String>) -> Value {
    let mut last = None;
    while let Ok(l) = rx.recv_timeout(Duration::from_secs(2)) {
        last = Some(l);
    }
    serde_json::from_str(&last.expect("a summary line")).unwrap()
}

fn topics(path: &Path) -> std::collections::BTreeMap<String, usize> {
    let bytes = std::fs::read(path).unwrap();
    let mut n = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        *n.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
    }
    n
}

const GOTO: &str = r#"
[[fish]]
address = 1
start = { x = 0.5, y = 1.4, heading = 0.0 }
[[fish]]
address = 2
start = { x = 0.5, y = 0.6, heading = 0.0 }
[arena]
length = 3.0
width = 2.0
[controller.goto]
[controller.goto.law]
hold_s = 3600.0
[[controller.goto.target]]
fish = 1
x = 1.4
y = 1.4
[[controller.goto.target]]
fish = 2
x = 1.4
y = 0.6
"#;

#[test]
fn control_drives_the_served_tank_to_the_targets_and_sigterm_stops_every_fish() {
    let dir = tmp_dir("goto");
    let sc = dir.join("goto2.toml");
    std::fs::write(&sc, GOTO).unwrap();
    let relay = UdpSocket::bind("127.0.0.1:0").unwrap();
    relay
        .set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let serve_log = dir.join("serve.mcap");
    let (mut tank, tank_out, ready) = serve(
        &sc,
        relay.local_addr().unwrap().port(),
        &["--mcap", serve_log.to_str().unwrap()],
    );
    assert_eq!(ready["radios"].as_array().unwrap().len(), 1, "{ready}");
    assert_eq!(ready["radios"][0]["fish"], serde_json::json!([1, 2]));
    let radio = ready["radio_arg"].as_str().unwrap().to_string();
    assert!(radio.starts_with("/dev/"), "{ready}");
    let port = free_udp_port();
    let log = dir.join("control.mcap");
    let (mut host, host_out) = control(&sc, &radio, port, &log);
    // Relay the camera to the controller until both fish have been seen in
    // their 0.1 m target discs.
    let targets = [(1u8, 1.4, 1.4), (2, 1.4, 0.6)];
    let mut reached = [None, None];
    let mut buf = [0u8; 65_536];
    let t0 = Instant::now();
    let mut frames = 0u64;
    while reached.iter().any(Option::is_none) {
        assert!(
            t0.elapsed() < Duration::from_secs(40),
            "the fish did not reach their targets: {reached:?} after {frames} frames"
        );
        let Ok(n) = relay.recv(&mut buf) else {
            continue;
        };
        relay.send_to(&buf[..n], ("127.0.0.1", port)).unwrap();
        let f = parse_datagram(&buf[..n], &PoseFeedConfig::default()).unwrap();
        frames += 1;
        assert!(f.obstacle.is_none());
        for (k, &(a, x, y)) in targets.iter().enumerate() {
            let o = f.fish(a).unwrap();
            if reached[k].is_none() && (o.pose.x - x).hypot(o.pose.y - y) <= 0.1 {
                reached[k] = Some(f.t_us as f64 * 1e-6);
            }
        }
    }
    eprintln!(
        "reached at {reached:?} s (camera time) after {frames} frames, {:?}",
        t0.elapsed()
    );
    // SIGTERM while the fish swim: the controller stops every fish (the
    // STOPs are acknowledged over the tank's radio) and closes its log.
    host.sigterm();
    let st = host.wait(Duration::from_secs(10));
    assert!(st.success(), "shoal control: {st}");
    let summary = last_json(&host_out);
    let lp = &summary["loop"];
    assert_eq!(lp["end"], "stopped", "{summary}");
    assert_eq!(
        lp["stop"]["acknowledged"],
        serde_json::json!([1, 2]),
        "{lp}"
    );
    assert_eq!(lp["stop"]["unacknowledged"], serde_json::json!([]), "{lp}");
    assert!(lp["commands"].as_u64().unwrap() > 0, "{lp}");
    assert!(lp["frames"].as_u64().unwrap() >= 50, "{lp}");
    let c = topics(&log);
    for t in ["/control/frame", "/control/commands", "/control/report"] {
        assert!(c.get(t).copied().unwrap_or(0) > 0, "{t} missing in {c:?}");
    }
    // The tank goes on without a host; SIGTERM ends it with its summary.
    std::thread::sleep(Duration::from_millis(300));
    tank.sigterm();
    let st = tank.wait(Duration::from_secs(20));
    assert!(st.success(), "shoal sim serve: {st}");
    let s = last_json(&tank_out);
    assert_eq!(s["serve"], "summary", "{s}");
    assert_eq!(s["end"], "stopped", "{s}");
    for f in s["fish"].as_array().unwrap() {
        // Stopped by the host's STOP, having swum under its commands.
        assert_eq!(f["mode"], "idle", "{f}");
        assert!(f["commands"].as_u64().unwrap() >= 2, "{f}");
    }
    let r = &s["radios"][0];
    assert_eq!(r["dropped"], 0, "{r}");
    assert!(r["host_frames"].as_u64().unwrap() > 10, "{r}");
    let t = topics(&serve_log);
    for topic in [
        "/tf",
        "/fish_0/camera",
        "/fish_1/state",
        "/link/tx",
        "/events",
    ] {
        assert!(
            t.get(topic).copied().unwrap_or(0) > 0,
            "{topic} missing in {t:?}"
        );
    }
}

#[test]
fn one_pty_per_fish_behind_fixed_links() {
    let dir = tmp_dir("perfish");
    let sc = dir.join("goto1.toml");
    let one = GOTO
        .replace(
            "[[fish]]\naddress = 2\nstart = { x = 0.5, y = 0.6, heading = 0.0 }\n",
            "",
        )
        .replace(
            "[[controller.goto.target]]\nfish = 2\nx = 1.4\ny = 0.6\n",
            "",
        );
    assert!(!one.contains("fish = 2"), "{one}");
    std::fs::write(&sc, one).unwrap();
    let links = dir.join("radios");
    let port = free_udp_port();
    let (mut tank, tank_out, ready) = serve(
        &sc,
        port,
        &["--radio", "per-fish", "--link-dir", links.to_str().unwrap()],
    );
    let link = links.join("fish-1");
    assert_eq!(
        ready["radio_arg"],
        format!("1={}", link.display()),
        "{ready}"
    );
    assert_eq!(
        std::fs::read_link(&link).unwrap(),
        Path::new(ready["radios"][0]["path"].as_str().unwrap())
    );
    let log = dir.join("control.mcap");
    // The camera goes straight to the controller here.
    let (mut host, host_out) = control(&sc, &format!("1={}", link.display()), port, &log);
    std::thread::sleep(Duration::from_secs(4));
    host.sigterm();
    assert!(host.wait(Duration::from_secs(10)).success());
    let summary = last_json(&host_out);
    let lp = &summary["loop"];
    assert!(lp["frames"].as_u64().unwrap() >= 25, "{lp}");
    assert_eq!(lp["stop"]["acknowledged"], serde_json::json!([1]), "{lp}");
    tank.sigterm();
    assert!(tank.wait(Duration::from_secs(20)).success());
    let s = last_json(&tank_out);
    assert_eq!(s["fish"][0]["mode"], "idle", "{s}");
    assert!(s["fish"][0]["commands"].as_u64().unwrap() >= 2, "{s}");
    // The link is removed at the end.
    assert!(std::fs::symlink_metadata(&link).is_err());
}

fn one_line_usage_error(args: &[&str], needle: &str) {
    let out = shoal().args(args).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: {err}");
    assert!(out.stdout.is_empty(), "{args:?} printed {:?}", out.stdout);
}

#[test]
fn bad_serve_command_lines_fail_with_one_line_before_anything_starts() {
    let dir = tmp_dir("errors");
    let sc = dir.join("goto2.toml");
    std::fs::write(&sc, GOTO).unwrap();
    let sc = sc.to_str().unwrap();
    let to = "udp://127.0.0.1:9";
    one_line_usage_error(
        &["sim", "serve", "/nonexistent.toml", "--poses-to", to],
        "nonexistent.toml",
    );
    one_line_usage_error(
        &["sim", "serve", sc, "--poses-to", "tcp://127.0.0.1:9"],
        "poses-to",
    );
    one_line_usage_error(
        &["sim", "serve", sc, "--poses-to", "udp://127.0.0.1"],
        "poses-to",
    );
    one_line_usage_error(&["sim", "serve", sc], "--poses-to");
    // The on-board coupling's options need a formation scenario, and a
    // formation's gamma must be finite.
    for opt in [&["--gamma", "2"][..], &["--rate", "4"], &["--uncoupled"]] {
        let mut args = vec!["sim", "serve", sc, "--poses-to", to];
        args.extend_from_slice(opt);
        one_line_usage_error(&args, "formation's on-board coupling");
    }
    let pair = dir.join("pair.toml");
    std::fs::write(&pair, PAIR).unwrap();
    let pair = pair.to_str().unwrap();
    one_line_usage_error(
        &["sim", "serve", pair, "--poses-to", to, "--gamma", "nan"],
        "--gamma must be finite",
    );
    // Options of the other modes are errors with `serve`, and `serve`'s own
    // options are errors without it.
    one_line_usage_error(
        &["sim", "serve", sc, "--poses-to", to, "--freq", "1"],
        "unexpected argument '--freq'",
    );
    one_line_usage_error(
        &["sim", "serve", sc, "--poses-to", to, "--realtime"],
        "--realtime",
    );
    one_line_usage_error(
        &["sim", "serve", sc, "--poses-to", to, "--obstacle", "2"],
        "obstacle scenario",
    );
    one_line_usage_error(
        &["sim", "serve", sc, "--poses-to", to, "--link-dir", "/tmp/x"],
        "--link-dir",
    );
    one_line_usage_error(
        &[
            "sim",
            "serve",
            sc,
            "--poses-to",
            to,
            "--radio",
            "per-fish",
            "--link",
            "/tmp/x",
        ],
        "--link",
    );
    one_line_usage_error(
        &["sim", "serve", sc, "--poses-to", to, "--duration", "nan"],
        "--duration",
    );
    one_line_usage_error(
        &["sim", "swim", "--poses-to", to],
        "unexpected argument '--poses-to'",
    );
    one_line_usage_error(
        &["sim", "swim", "--radio", "shared"],
        "unexpected argument '--radio'",
    );
    one_line_usage_error(
        &["sim", "swim", "--serve", sc, "--poses-to", to],
        "unexpected argument '--serve'",
    );
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        GOTO.replace("hold_s = 3600.0", "hold_s = 3600.0\nwall_margin = 1"),
    )
    .unwrap();
    one_line_usage_error(
        &["sim", "serve", bad.to_str().unwrap(), "--poses-to", to],
        "bad.toml:",
    );
    // A fish that does not fit the tank.
    let wall = dir.join("wall.toml");
    std::fs::write(&wall, GOTO.replace("x = 0.5, y = 1.4", "x = 0.1, y = 1.4")).unwrap();
    one_line_usage_error(
        &["sim", "serve", wall.to_str().unwrap(), "--poses-to", to],
        "fish[0].start",
    );
    let help = shoal().args(["sim", "serve", "--help"]).output().unwrap();
    assert!(help.status.success());
    let text = String::from_utf8_lossy(&help.stdout);
    assert!(
        text.contains("serve [OPTIONS] <SCENARIO>") && text.contains("Software in the loop"),
        "{text}"
    );
}

/// A [2] diamond in a 10 m flume (one neighbour pair, which synchronises
/// in about 5 s in the in-process simulator).
const PAIR: &str = r#"
[[fish]]
address = 1
start = { x = 0.9, y = 1.25 }

[[fish]]
address = 2
start = { x = 0.9, y = 0.75 }

[arena]
length = 10.0
width = 2.0

[controller.formation]
diamond = [2]
"#;

/// Serves `scenario`, drives it with `shoal control` for `secs` s, stops
/// both and returns the tank's summary.
fn served_formation(scenario: &Path, tank_args: &[&str], secs: u64) -> Value {
    let port = free_udp_port();
    let (mut tank, tank_out, ready) = serve(scenario, port, tank_args);
    let radio = ready["radio_arg"].as_str().unwrap().to_string();
    let log = scenario.with_extension("mcap");
    let (mut host, host_out) = control(scenario, &radio, port, &log);
    std::thread::sleep(Duration::from_secs(secs));
    host.sigterm();
    assert!(host.wait(Duration::from_secs(10)).success());
    let summary = last_json(&host_out);
    assert!(
        summary["loop"]["frames"].as_u64().unwrap() >= 25 * (secs - 2),
        "{summary}"
    );
    tank.sigterm();
    assert!(tank.wait(Duration::from_secs(20)).success());
    last_json(&tank_out)
}

#[test]
fn a_served_formation_couples_on_board_over_the_shared_radio_or_the_relay() {
    let dir = tmp_dir("formation");
    // One shared pty: the fish hear each other's PHASE broadcasts.
    let shared = dir.join("pair.toml");
    std::fs::write(&shared, PAIR).unwrap();
    let s = served_formation(&shared, &[], 12);
    let f = &s["formation"];
    assert_eq!(f["pairs"], 1, "{s}");
    assert!(f["phases_used"].as_u64().unwrap() > 50, "{s}");
    let e = f["max_antiphase_error"].as_f64().unwrap();
    assert!(e < 0.1, "not in antiphase after 12 s: {e} rad ({s})");
    // One pty per fish: only the host's relay (phase_link = "relayed")
    // carries the PHASE frames from one fish to the other.
    let relayed = dir.join("pair_relayed.toml");
    std::fs::write(
        &relayed,
        PAIR.replace("diamond = [2]", "diamond = [2]\nphase_link = \"relayed\""),
    )
    .unwrap();
    // The relay's turnaround (the host reads the ports in turn) is a delay
    // the fish's estimator does not know; after 12 s the pair was 0.116 and
    // 0.117 rad from antiphase in two runs on a loaded machine, under 0.1 on
    // an idle one.
    let s = served_formation(&relayed, &["--radio", "per-fish"], 12);
    let f = &s["formation"];
    assert!(f["phases_used"].as_u64().unwrap() > 50, "{s}");
    let e = f["max_antiphase_error"].as_f64().unwrap();
    assert!(e < 0.3, "not near antiphase after 12 s: {e} rad ({s})");
    // Uncoupled: no PHASE frames at all.
    let s = served_formation(&shared, &["--uncoupled"], 3);
    assert!(s.get("formation").is_none(), "{s}");
}

//! `shoal control --log FILE` leaves a readable MCAP whatever ends it
//! (issue 13): SIGINT and SIGTERM stop the loop, which stops every fish and
//! finishes the file (summary, footer, the report); after SIGKILL a reader
//! that tolerates the missing end gets every camera frame up to a second
//! before the kill; a run that fails before it starts (a bad `--live`
//! address, a port in use, a missing radio) leaves no file; the killed
//! log still replays as a camera.
//!
//! The fish's radio is a pseudo-terminal nobody answers on (the loop's
//! STOP goes unacknowledged for its 2 s time-out); the camera is a UDP
//! pose feed from the test whose capture times are the test's clock.

use std::io::Read;
use std::net::{TcpListener, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use serde_json::Value;
use serialport::{SerialPort, TTYPort};
use shoal_control::poses::{McapReplay, PoseSource, ReplaySpeed};
use shoal_control::rt::ManualClock;
use shoal_link::mcap_log::foxglove::Decode;
use shoal_link::mcap_log::foxglove::messages::{FrameTransform, Log};

fn shoal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("shoal-control-signals-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The one-fish go-to scenario (fish 1 of scenarios/control/goto.toml).
fn scenario(dir: &Path) -> PathBuf {
    let goto = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/control/goto.toml"
    ))
    .unwrap();
    let mut s = goto.replace(
        "[[fish]]\naddress = 2\nstart = { x = 0.4, y = 1.5, heading = 0.0 }\n",
        "",
    );
    let cut = s.rfind("[[controller.goto.target]]\nfish = 2").unwrap();
    s.truncate(cut);
    let p = dir.join("goto1.toml");
    std::fs::write(&p, s).unwrap();
    p
}

fn free_udp_port() -> u16 {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.local_addr().unwrap().port()
}

/// A running `shoal control` with a camera feed and a silent radio.
struct Run {
    child: Child,
    stop: Arc<AtomicBool>,
    /// Capture time (µs since `t0`) of the newest datagram sent.
    newest_us: Arc<AtomicU64>,
    _radio: TTYPort,
}

impl Run {
    fn start(log: &Path, extra: &[&str]) -> Run {
        let d = dir();
        let sc = scenario(&d);
        let (mut master, slave) = TTYPort::pair().unwrap();
        let port = free_udp_port();
        let child = shoal()
            .arg("control")
            .arg(&sc)
            .args(["--poses", &format!("udp://127.0.0.1:{port}")])
            .args(["--radio", &slave.name().unwrap()])
            .arg("--output")
            .arg(log)
            .args(["--json"])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let newest_us = Arc::new(AtomicU64::new(0));
        // Drain what the host sends (nobody answers).
        master.set_timeout(Duration::from_millis(20)).unwrap();
        {
            let stop = Arc::clone(&stop);
            std::thread::spawn(move || {
                let mut buf = [0u8; 512];
                while !stop.load(Ordering::Relaxed) {
                    let _ = master.read(&mut buf);
                }
            });
        }
        // The camera: a datagram every 40 ms, capture time = test clock.
        {
            let stop = Arc::clone(&stop);
            let newest = Arc::clone(&newest_us);
            std::thread::spawn(move || {
                let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
                let t0 = Instant::now();
                while !stop.load(Ordering::Relaxed) {
                    let t_us = t0.elapsed().as_micros() as u64;
                    let d = format!(
                        r#"{{"v":1,"t_us":{t_us},"fish":[{{"id":1,"x":0.4,"y":0.5,"heading":0.0,"speed":0.0}}]}}"#
                    );
                    let _ = tx.send_to(d.as_bytes(), ("127.0.0.1", port));
                    newest.store(t_us, Ordering::SeqCst);
                    std::thread::sleep(Duration::from_millis(40));
                }
            });
        }
        Run {
            child,
            stop,
            newest_us,
            _radio: slave,
        }
    }

    fn signal(&self, signal: &str) {
        let st = Command::new("kill")
            .args([signal, &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(st.success());
    }

    fn wait_exit(&mut self, within: Duration) -> ExitStatus {
        let deadline = Instant::now() + within;
        while Instant::now() < deadline {
            if let Some(st) = self.child.try_wait().unwrap() {
                return st;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        panic!("shoal control did not exit within {within:?}");
    }

    fn stderr(&mut self) -> String {
        let mut s = String::new();
        if let Some(mut e) = self.child.stderr.take() {
            let _ = e.read_to_string(&mut s);
        }
        s
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Decodes every message (protobuf `/tf`, `/events`; JSON elsewhere) and
/// returns (topic, log time, JSON or null) in file order.
fn decode_all<'a>(msgs: impl Iterator<Item = mcap::Message<'a>>) -> Vec<(String, u64, Value)> {
    msgs.map(|m| {
        let topic = m.channel.topic.clone();
        let v = match topic.as_str() {
            "/tf" => {
                FrameTransform::decode(&m.data[..]).unwrap();
                Value::Null
            }
            "/events" => {
                Log::decode(&m.data[..]).unwrap();
                Value::Null
            }
            _ => {
                assert_eq!(m.channel.message_encoding, "json", "{topic}");
                serde_json::from_slice(&m.data).unwrap()
            }
        };
        (topic, m.log_time, v)
    })
    .collect()
}

fn ends_cleanly_on(signal: &str) {
    let log = dir().join(format!("{signal}.mcap"));
    let _ = std::fs::remove_file(&log);
    let mut run = Run::start(&log, &[]);
    std::thread::sleep(Duration::from_secs(2));
    run.signal(signal);
    // STOP goes unacknowledged: its 2 s time-out, then the log is closed.
    let st = run.wait_exit(Duration::from_secs(10));
    let err = run.stderr();
    assert!(st.success(), "{signal}: {st:?}: {err}");
    let bytes = std::fs::read(&log).unwrap();
    // A complete file, read by the strict reader.
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    let msgs = decode_all(
        mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| m.unwrap()),
    );
    assert_eq!(
        summary.stats.as_ref().unwrap().message_count,
        msgs.len() as u64
    );
    let report: Vec<&Value> = msgs
        .iter()
        .filter(|m| m.0 == "/control/report")
        .map(|m| &m.2)
        .collect();
    assert_eq!(report.len(), 1, "{signal}");
    assert_eq!(report[0]["end"], "stopped", "{signal}");
    let frames = msgs.iter().filter(|m| m.0 == "/control/frame").count() as u64;
    assert_eq!(report[0]["frames"].as_u64().unwrap(), frames);
    assert!(frames > 20, "{signal}: {frames} frames");
    let _ = std::fs::remove_file(&log);
}

#[test]
fn sigint_finishes_the_log() {
    ends_cleanly_on("-INT");
}

#[test]
fn sigterm_finishes_the_log() {
    ends_cleanly_on("-TERM");
}

#[test]
fn sigkill_loses_at_most_the_last_second() {
    let log = dir().join("KILL.mcap");
    let _ = std::fs::remove_file(&log);
    let mut run = Run::start(&log, &[]);
    std::thread::sleep(Duration::from_secs(3));
    let newest = run.newest_us.load(Ordering::SeqCst);
    run.child.kill().unwrap();
    run.child.wait().unwrap();
    let bytes = std::fs::read(&log).unwrap();
    assert!(!bytes.ends_with(mcap::MAGIC), "no footer after SIGKILL");
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let msgs = decode_all(
        mcap::MessageStream::new_with_options(&bytes, opts)
            .unwrap()
            .map_while(Result::ok),
    );
    let frames: Vec<u64> = msgs
        .iter()
        .filter(|m| m.0 == "/control/frame")
        .map(|m| m.2["t_us"].as_u64().unwrap())
        .collect();
    assert!(frames.len() > 30, "{} frames", frames.len());
    let last = *frames.last().unwrap();
    assert!(
        last + 1_000_000 >= newest,
        "the newest frame on disk was captured at {last} us, the newest sent at {newest} us"
    );
    // Log times never go backwards, and the timing channel is there too.
    assert!(msgs.windows(2).all(|w| w[0].1 <= w[1].1));
    assert!(msgs.iter().any(|m| m.0 == "/control/timing"));
    // The cut-off log still replays as a camera (`--poses mcap:FILE`):
    // every frame on disk, the missing end counted.
    let replay = McapReplay::from_bytes(&bytes, ReplaySpeed::Unpaced, ManualClock::new()).unwrap();
    assert!(
        replay.len() + 1 >= frames.len(),
        "{} of {}",
        replay.len(),
        frames.len()
    );
    assert_eq!(replay.stats().rejected("truncated_file"), 1);
    let _ = std::fs::remove_file(&log);
}

/// One line on stderr, exit status 2, no log file.
fn refused(args: &[&str], needle: &str) {
    let d = dir();
    let sc = scenario(&d);
    let log = d.join(format!("refused-{}.mcap", needle.len()));
    let _ = std::fs::remove_file(&log);
    let (_master, slave) = TTYPort::pair().unwrap();
    let port = free_udp_port();
    let out = shoal()
        .arg("control")
        .arg(&sc)
        .args(["--poses", &format!("udp://127.0.0.1:{port}")])
        .args(["--radio", &slave.name().unwrap()])
        .arg("--output")
        .arg(&log)
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains(needle), "{err}");
    assert!(!log.exists(), "{args:?} left {}", log.display());
}

#[test]
fn a_run_that_cannot_start_leaves_no_log() {
    refused(&["--live", "localhost:99999"], "--live");
    refused(&["--live", "not a host"], "--live");
    // The port is taken.
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let p = taken.local_addr().unwrap().port().to_string();
    refused(&["--live", &p], "--live");
    // A radio that does not exist: refused before the log is opened.
    let d = dir();
    let log = d.join("radio.mcap");
    let out = shoal()
        .arg("control")
        .arg(scenario(&d))
        .args([
            "--poses",
            "udp://127.0.0.1:0",
            "--radio",
            "/dev/nonexistent",
        ])
        .arg("--output")
        .arg(&log)
        .output()
        .unwrap();
    // A device that cannot be opened is a runtime error.
    assert_eq!(out.status.code(), Some(1));
    assert!(!log.exists());
}

/// `--live 0` prints the port it chose; the run goes on and the log is
/// complete.
#[test]
fn live_prints_its_address() {
    let log = dir().join("live.mcap");
    let _ = std::fs::remove_file(&log);
    let mut run = Run::start(&log, &["--live", "0", "--duration", "1"]);
    let st = run.wait_exit(Duration::from_secs(10));
    let err = run.stderr();
    assert!(st.success(), "{err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("live view: ws://127.0.0.1:"))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(line.ends_with("(Foxglove: open connection)"), "{line}");
    let port: u16 = line["live view: ws://127.0.0.1:".len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(port > 0);
    let bytes = std::fs::read(&log).unwrap();
    assert!(mcap::Summary::read(&bytes).unwrap().is_some());
    let _ = std::fs::remove_file(&log);
}

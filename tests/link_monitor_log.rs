//! `shoal link monitor --log FILE` leaves a readable MCAP whatever ends it
//! (issue 13): SIGINT and SIGTERM finish the file (summary, footer, status
//! 0) with every frame received; after SIGKILL a reader that tolerates the
//! missing end gets every frame received up to a second before the kill; a
//! run that cannot start leaves no file.

use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;
use serialport::TTYPort;
use shoal_link::{Heartbeat, MAX_WIRE, Message, Mode, Packet, Voltage};

fn shoal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
}

fn log_path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shoal-monitor-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_file(&p);
    p
}

/// Frame number `k` (< 65536): a heartbeat whose seq and status carry `k`.
fn frame(k: u32) -> Vec<u8> {
    let p = Packet::new(
        (k & 0xff) as u8,
        3,
        0,
        Message::Heartbeat(Heartbeat {
            mode: Mode::Idle,
            status: (k >> 8) as u8,
            battery: Voltage(74),
            rx_errors: 0,
        }),
    );
    let mut buf = [0u8; MAX_WIRE];
    let n = p.encode(&mut buf).unwrap();
    buf[..n].to_vec()
}

/// The frame number of a JSON packet: the monitor's line (`message` is the
/// decoded message) or a logged `shoal.link.Packet` (`message` is its name,
/// `fields` its fields).
fn number(v: &Value) -> u32 {
    let fields = if v["message"].is_string() {
        &v["fields"]
    } else {
        &v["message"]
    };
    v["seq"].as_u64().unwrap() as u32 | (fields["status"].as_u64().unwrap() as u32) << 8
}

struct Run {
    child: Child,
    master: TTYPort,
    _slave: TTYPort,
    lines: mpsc::Receiver<Value>,
    next: u32,
    /// The first frame the monitor reported: every frame from it on reaches it.
    first: u32,
    /// When each frame from `first` on was written.
    sent: Vec<(u32, Instant)>,
}

impl Run {
    /// Starts the monitor on a pty and writes frames until it reports one.
    fn start(log: &PathBuf) -> Run {
        let (master, slave) = TTYPort::pair().unwrap();
        let port = serialport::SerialPort::name(&slave).unwrap();
        let mut child = shoal()
            .args(["link", "monitor", "--port", &port, "--json", "--output"])
            .arg(log)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let (tx, lines) = mpsc::channel::<Value>();
        let stdout = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if let Ok(v) = serde_json::from_str(&line) {
                    let _ = tx.send(v);
                }
            }
        });
        let mut run = Run {
            child,
            master,
            _slave: slave,
            lines,
            next: 0,
            first: 0,
            sent: Vec::new(),
        };
        // The monitor may open (and flush) the port a little after it starts.
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            assert!(Instant::now() < deadline, "the monitor reported no frame");
            run.send_one();
            if let Ok(v) = run.lines.recv_timeout(Duration::from_millis(20)) {
                run.first = number(&v);
                break;
            }
        }
        run.sent.retain(|&(k, _)| k >= run.first);
        run
    }

    fn send_one(&mut self) {
        self.master.write_all(&frame(self.next)).unwrap();
        self.master.flush().unwrap();
        self.sent.push((self.next, Instant::now()));
        self.next += 1;
    }

    /// Writes a frame every 30 ms for `secs` seconds.
    fn feed(&mut self, secs: f64) {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        while Instant::now() < end {
            self.send_one();
            std::thread::sleep(Duration::from_millis(30));
        }
    }

    /// Waits until the monitor has reported frame `self.next - 1`.
    fn wait_reported(&self) {
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Ok(v) = self.lines.recv_timeout(Duration::from_millis(100))
                && number(&v) == self.next - 1
            {
                return;
            }
        }
        panic!("the monitor did not report frame {}", self.next - 1);
    }

    fn signal(&self, signal: &str) {
        let st = Command::new("kill")
            .args([signal, &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(st.success());
    }

    fn wait_exit(&mut self) -> ExitStatus {
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Some(st) = self.child.try_wait().unwrap() {
                return st;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        panic!("the monitor did not exit within 5 s of the signal");
    }
}

/// The frame numbers of the logged packets, in order.
fn numbers<'a>(messages: impl Iterator<Item = mcap::Message<'a>>) -> Vec<u32> {
    messages
        .map(|m| {
            assert_eq!(m.channel.topic, "/link/rx");
            assert_eq!(m.channel.message_encoding, "json");
            let s = m.channel.schema.as_ref().unwrap();
            assert_eq!(
                (s.name.as_str(), s.encoding.as_str()),
                ("shoal.link.Packet", "jsonschema")
            );
            let v: Value = serde_json::from_slice(&m.data).unwrap();
            assert_eq!(v["message"], "heartbeat");
            number(&v)
        })
        .collect()
}

fn ends_cleanly_on(signal: &str) {
    let t0 = Instant::now();
    let log = log_path(&format!("{signal}.mcap"));
    let mut run = Run::start(&log);
    run.feed(3.0);
    run.wait_reported();
    run.signal(signal);
    let st = run.wait_exit();
    assert!(st.success(), "{signal}: {st:?}");
    let bytes = std::fs::read(&log).unwrap();
    // A complete file: summary and footer, read by the strict reader.
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    let want: Vec<u32> = (run.first..run.next).collect();
    assert!(want.len() > 80, "{} frames", want.len());
    assert_eq!(
        summary.stats.as_ref().unwrap().message_count,
        want.len() as u64
    );
    let got = numbers(
        mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| m.unwrap()),
    );
    assert_eq!(got, want, "{signal}");
    let _ = std::fs::remove_file(&log);
    eprintln!(
        "{signal}: {} frames, {:.1} s",
        got.len(),
        t0.elapsed().as_secs_f64()
    );
}

#[test]
fn sigint_finishes_the_log_with_every_frame() {
    ends_cleanly_on("-INT");
}

#[test]
fn sigterm_finishes_the_log_with_every_frame() {
    ends_cleanly_on("-TERM");
}

#[test]
fn sigkill_loses_at_most_the_last_second() {
    let t0 = Instant::now();
    let log = log_path("KILL.mcap");
    let mut run = Run::start(&log);
    // Traffic right up to the kill.
    run.feed(3.0);
    let killed = Instant::now();
    run.child.kill().unwrap();
    run.child.wait().unwrap();
    let bytes = std::fs::read(&log).unwrap();
    // No footer: the strict reader refuses the file.
    assert!(!bytes.ends_with(mcap::MAGIC));
    // A reader that tolerates the missing end reads complete records up to
    // the last flush (take what reads before the first error, in case the
    // kill came in the middle of a write).
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let got = numbers(
        mcap::MessageStream::new_with_options(&bytes, opts)
            .unwrap()
            .map_while(Result::ok),
    );
    let want: Vec<u32> = run
        .sent
        .iter()
        .filter(|&&(_, at)| at + Duration::from_secs(1) <= killed)
        .map(|&(k, _)| k)
        .collect();
    assert!(want.len() > 50, "{} frames", want.len());
    assert!(
        got.len() >= want.len() && got[..want.len()] == want[..],
        "sent up to 1 s before the kill: {}..={}; read {:?}..{:?} ({})",
        want[0],
        want[want.len() - 1],
        got.first(),
        got.last(),
        got.len()
    );
    // And nothing out of order or invented after them.
    let all: Vec<u32> = (run.first..run.next).collect();
    assert_eq!(got[..], all[..got.len()]);
    let _ = std::fs::remove_file(&log);
    eprintln!(
        "KILL: {} of {} frames read back ({} required), {:.1} s",
        got.len(),
        all.len(),
        want.len(),
        t0.elapsed().as_secs_f64()
    );
}

#[test]
fn a_run_that_cannot_start_leaves_no_log() {
    for (name, args) in [
        ("port.mcap", &["--port", "/nonexistent-shoal-port"][..]),
        (
            "duration.mcap",
            &["--port", "/nonexistent-shoal-port", "--duration=-1"][..],
        ),
    ] {
        let log = log_path(name);
        let out = shoal()
            .args(["link", "monitor"])
            .args(args)
            .arg("--output")
            .arg(&log)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?}");
        assert!(!log.exists(), "{args:?} left {}", log.display());
    }
}

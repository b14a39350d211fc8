//! `shoal sim --mcap FILE` writes its log while the run goes on (issue 13):
//! SIGINT and SIGTERM end the run early with the log closed (status 130,
//! the summary marked interrupted, the `shoal.end` record saying so);
//! after SIGKILL a reader that tolerates the missing end gets every message
//! up to about a second before the kill; a run that cannot start leaves no
//! file.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn shoal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
}

fn log_path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shoal-sim-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_file(&p);
    p
}

/// A 60 s swim paced to the wall clock, logging to `path`.
fn start(path: &PathBuf) -> (std::process::Child, Instant) {
    let child = shoal()
        .args([
            "sim",
            "swim",
            "--duration",
            "60",
            "--realtime",
            "--quiet",
            "--mcap",
        ])
        .arg(path)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    (child, Instant::now())
}

fn signal(pid: u32, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill {sig}");
}

/// Log times (ns) of the messages a reader gets from `bytes` (`lenient`:
/// tolerating a missing end, up to the first broken record).
fn times(bytes: &[u8], lenient: bool) -> Vec<u64> {
    let stream = if lenient {
        mcap::MessageStream::new_with_options(bytes, mcap::read::Options::IgnoreEndMagic.into())
    } else {
        mcap::MessageStream::new(bytes)
    };
    let stream = stream.unwrap();
    if lenient {
        stream.map_while(Result::ok).map(|m| m.log_time).collect()
    } else {
        stream.map(|m| m.unwrap().log_time).collect()
    }
}

fn end_record(bytes: &[u8]) -> std::collections::BTreeMap<String, String> {
    mcap::read::LinearReader::new(bytes)
        .unwrap()
        .filter_map(|r| match r.unwrap() {
            mcap::records::Record::Metadata(m) if m.name == "shoal.end" => Some(m.metadata),
            _ => None,
        })
        .next()
        .expect("a shoal.end record")
}

#[test]
fn sigint_and_sigterm_end_the_run_with_the_log_closed() {
    for sig in ["-INT", "-TERM"] {
        let path = log_path(&format!("term{sig}.mcap"));
        let (child, _) = start(&path);
        std::thread::sleep(Duration::from_millis(2500));
        signal(child.id(), sig);
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(130), "{sig}: {stderr}");
        assert!(stderr.contains("interrupted at t = "), "{stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(stdout.contains("MCAP log"), "{stdout}");
        let bytes = std::fs::read(&path).unwrap();
        // A strict reader reads it whole (summary and footer are there).
        let t = times(&bytes, false);
        let last = *t.iter().max().unwrap();
        assert!(last >= 1_000_000_000, "{sig}: last message at {last} ns");
        let end = end_record(&bytes);
        assert_eq!(end["interrupted"], "true");
        let sim: f64 = end["simulated_time_s"].parse().unwrap();
        assert!(sim > 1.0 && sim < 10.0, "{sim}");
    }
}

#[test]
fn after_sigkill_the_log_reads_up_to_about_a_second_before() {
    let path = log_path("kill.mcap");
    let (mut child, started) = start(&path);
    std::thread::sleep(Duration::from_millis(3500));
    signal(child.id(), "-KILL");
    let killed = started.elapsed();
    child.wait().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert!(
        mcap::MessageStream::new(&bytes)
            .map(|s| s.into_iter().any(|m| m.is_err()))
            .unwrap_or(true),
        "a killed log has no end"
    );
    let t = times(&bytes, true);
    let last = *t.iter().max().unwrap() as f64 * 1e-9;
    // The run's clock started after the process did (at most the kill
    // time); flushed every simulated second, paced to the wall clock.
    assert!(
        last >= killed.as_secs_f64() - 2.0,
        "last message at {last} s, killed at {killed:?}"
    );
    assert!(t.len() > 100, "{} messages", t.len());
}

#[test]
fn a_run_that_cannot_start_leaves_no_log() {
    let path = log_path("never.mcap");
    // A live address that does not parse: a usage error before anything.
    let out = shoal()
        .args([
            "sim",
            "swim",
            "--duration",
            "1",
            "--live",
            "nowhere:99999",
            "--mcap",
        ])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--live \"nowhere:99999\""), "{err}");
    assert!(!path.exists());
    // A directory that does not exist: a runtime error (status 1).
    let out = shoal()
        .args([
            "sim",
            "swim",
            "--duration",
            "1",
            "--quiet",
            "--mcap",
            "/nonexistent/x.mcap",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/x.mcap"));
    // A port already taken: the live view cannot start, and the log it
    // would have gone with is removed (a runtime error, status 1).
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let out = shoal()
        .args(["sim", "swim", "--duration", "1", "--quiet", "--live"])
        .arg(format!("127.0.0.1:{port}"))
        .arg("--mcap")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains(&format!("--live 127.0.0.1:{port}")));
    assert!(!path.exists());
}

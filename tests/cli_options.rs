//! Every option of every leaf subcommand of `shoal sim`, `control`,
//! `robot`, `link`, `tune`, `completions` and `man` is in [`TABLE`]: giving
//! it changes the command's output (stdout, stderr, exit status and the
//! files it writes, against the leaf's baseline invocation), or is rejected
//! with exit status 2 where the baseline is not, so that no option is
//! accepted and ignored. A new option without an entry fails
//! `every_option_has_an_entry`. Options that need a device (a serial port,
//! a radio) are listed with the reason and the test that covers them.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

mod common;

/// The commands this table covers (the others have their own).
const OWNED: &[&str] = &[
    "sim",
    "control",
    "robot",
    "link",
    "tune",
    "completions",
    "man",
];

/// How an option is exercised.
enum How {
    /// These arguments, appended to the baseline, change its output.
    Changes(&'static [&'static str]),
    /// These arguments, appended to the baseline, make the run take at
    /// least this many seconds (pacing to the wall clock).
    Slower(&'static [&'static str], f64),
    /// These arguments, appended to the baseline, are rejected with exit
    /// status 2 (a value the command reads and checks).
    Rejected(&'static [&'static str]),
    /// Removing these arguments from the baseline changes its output.
    Removes(&'static [&'static str]),
    /// Not exercised here, with the reason.
    Skip(#[allow(dead_code)] &'static str),
}
use How::*;

/// Each leaf's baseline: its arguments (after `shoal`) and how its output
/// is compared (`Exact`, or `Serve`: the ready line without its ptys and
/// pid, the keys of the summary, the files written).
fn baseline(leaf: &str) -> Option<(&'static [&'static str], Compare)> {
    use Compare::*;
    Some(match leaf {
        "sim swim" => (&["sim", "swim", "--duration", "0.5", "--json"][..], Exact),
        "sim turn" => (
            &[
                "sim",
                "turn",
                "--duration",
                "0.5",
                "--offset",
                "0.5",
                "--json",
            ],
            Exact,
        ),
        "sim obstacle" => (
            &["sim", "obstacle", "--fish", "2", "--tasks", "1", "--json"],
            Exact,
        ),
        "sim formation" => (
            &[
                "sim",
                "formation",
                "--diamond",
                "2",
                "--duration",
                "0.6",
                "--coupling-start",
                "0.1",
                "--json",
                "--png",
                "f.png",
            ],
            Exact,
        ),
        "sim run" => (&["sim", "run", "short.toml", "--json"], Exact),
        "sim serve" => (
            &[
                "sim",
                "serve",
                GOTO_ABS,
                "--poses-to",
                "udp://127.0.0.1:9",
                "--duration",
                "0.3",
                "--json",
            ],
            Serve,
        ),
        "sim default" => (&["sim", "default", "--quiet"], Exact),
        "sim states" => (
            &[
                "sim",
                "states",
                "--n",
                "10",
                "--delta-ro",
                "0,2",
                "--settle",
                "20",
                "--measure",
                "10",
                "--json",
            ],
            Exact,
        ),
        "sim informed" => (
            &[
                "sim",
                "informed",
                "--sizes",
                "10",
                "--fractions",
                "0,0.5",
                "--runs",
                "2",
                "--steps",
                "30",
                "--json",
            ],
            Exact,
        ),
        "sim leadership" => (
            &[
                "sim",
                "leadership",
                "--fish",
                "5",
                "--robots",
                "0,1",
                "--runs",
                "1",
                "--duration",
                "1",
                "--json",
            ],
            Exact,
        ),
        "control" => (
            &[
                "control",
                GOTO_ABS,
                "--radio",
                "/nonexistent-shoal-port",
                "--poses",
                "udp://127.0.0.1:0",
            ],
            Exact,
        ),
        "robot" => (&["robot", "--port", "/nonexistent-shoal-port"], Exact),
        "link encode heartbeat" => (&["link", "encode", "heartbeat"], Exact),
        "link encode ack" => (
            &["link", "encode", "ack", "--msg-id", "1", "--ack-seq", "1"],
            Exact,
        ),
        "link encode timesync" => (&["link", "encode", "timesync", "--t1", "1"], Exact),
        "link encode set-gait" => (&["link", "encode", "set-gait", "--freq", "1"], Exact),
        "link encode set-cpg" => (
            &[
                "link",
                "encode",
                "set-cpg",
                "--freq",
                "1",
                "--r",
                "0.1,0.1,0.1",
                "--bias",
                "0,0",
            ],
            Exact,
        ),
        "link encode phase" => (
            &["link", "encode", "phase", "--phase", "1", "--freq", "1"],
            Exact,
        ),
        "link encode feedback" => (&["link", "encode", "feedback"], Exact),
        "link encode stop" => (&["link", "encode", "stop"], Exact),
        "link encode set-heading hold" => (
            &[
                "link",
                "encode",
                "set-heading",
                "hold",
                "--target",
                "1",
                "--gain",
                "1",
                "--limit",
                "0.5",
            ],
            Exact,
        ),
        "link encode set-heading off" => (&["link", "encode", "set-heading", "off"], Exact),
        "link decode" => (&["link", "decode", "0002200207090303dc0548f4d02100"], Exact),
        "link budget" => (&["link", "budget"], Exact),
        "link monitor" => (
            &["link", "monitor", "--port", "/nonexistent-shoal-port"],
            Exact,
        ),
        "link simulate" => (
            &["link", "simulate", "--duration", "1", "--loss", "0.2"],
            Exact,
        ),
        "tune" => (
            &[
                "tune",
                "--output",
                "t.toml",
                "--min-freq",
                "2",
                "--max-freq",
                "2.5",
                "--step",
                "0.5",
                "--particles",
                "2",
                "--iterations",
                "1",
                "--duration",
                "3",
                "--quiet",
            ],
            Exact,
        ),
        "completions" => (&["completions", "bash"], Exact),
        "man" => (&["man"], Exact),
        _ => return None,
    })
}

const GOTO_ABS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/control/goto.toml");

/// How two runs' outputs are compared.
#[derive(Clone, Copy)]
enum Compare {
    /// Byte for byte (stdout, stderr, status, files).
    Exact,
    /// `shoal sim serve`: paced to the wall clock, its numbers vary from
    /// run to run.
    Serve,
}

/// `--quiet` turns off a progress bar, which is drawn only on a terminal
/// (these runs' stderr is a pipe).
const PROGRESS: &str = "the progress bar is drawn only on a terminal";
/// `--seed` of `sim swim`/`turn` (the camera's noise).
#[allow(dead_code)]
const SWIM_SEED: &str = "the camera's noise only";
/// `--realtime`/`--live` pace the whole run to the wall clock.
const OBSTACLE_REALTIME: &str = "paces a task of up to 30 simulated s to the wall clock; the same options of `sim swim` are exercised";
const DEFAULT_REALTIME: &str = "paces the whole demo to the wall clock (minutes); the same options of `sim swim` are exercised";
/// Needs a radio device that answers.
const RADIO: &str =
    "needs a radio that answers: tests/control_cli.rs, control_log_signals.rs, sim_serve.rs";
/// Needs a serial port.
const PORT: &str = "needs a serial port: tests/link_cli.rs, link_monitor_log.rs (pseudo-terminals)";

/// (leaf, option id) -> how it is exercised.
const TABLE: &[(&str, &str, How)] = &[
    ("sim swim", "freq", Changes(&["--freq=1.5"])),
    ("sim swim", "offset", Changes(&["--offset=-0.3"])),
    ("sim swim", "duration", Changes(&["--duration=0.6"])),
    ("sim swim", "seed", Changes(&["--seed=7"])),
    ("sim swim", "dt", Changes(&["--dt=0.002"])),
    ("sim swim", "json", Removes(&["--json"])),
    ("sim swim", "mcap", Changes(&["--mcap=o.mcap"])),
    ("sim swim", "png", Changes(&["--png=o.png"])),
    ("sim swim", "realtime", Slower(&["--realtime"], 0.45)),
    ("sim swim", "live", Changes(&["--live=127.0.0.1:0"])),
    ("sim swim", "quiet", Skip(PROGRESS)),
    ("sim turn", "freq", Changes(&["--freq=1.5"])),
    ("sim turn", "offset", Changes(&["--offset=-0.3"])),
    ("sim turn", "duration", Changes(&["--duration=0.6"])),
    ("sim turn", "seed", Changes(&["--seed=7"])),
    ("sim turn", "dt", Changes(&["--dt=0.002"])),
    ("sim turn", "json", Removes(&["--json"])),
    ("sim turn", "mcap", Changes(&["--mcap=o.mcap"])),
    ("sim turn", "png", Changes(&["--png=o.png"])),
    ("sim turn", "realtime", Slower(&["--realtime"], 0.45)),
    ("sim turn", "live", Changes(&["--live=127.0.0.1:0"])),
    ("sim turn", "quiet", Skip(PROGRESS)),
    ("sim obstacle", "fish", Changes(&["--fish=3"])),
    ("sim obstacle", "obstacle", Changes(&["--obstacle=3"])),
    ("sim obstacle", "tasks", Changes(&["--tasks=2"])),
    ("sim obstacle", "seed", Changes(&["--seed=7"])),
    ("sim obstacle", "dt", Changes(&["--dt=0.004"])),
    ("sim obstacle", "json", Removes(&["--json"])),
    ("sim obstacle", "mcap", Changes(&["--mcap=o.mcap"])),
    ("sim obstacle", "png", Changes(&["--png=o.png"])),
    ("sim obstacle", "realtime", Skip(OBSTACLE_REALTIME)),
    ("sim obstacle", "live", Skip(OBSTACLE_REALTIME)),
    ("sim obstacle", "quiet", Skip(PROGRESS)),
    ("sim formation", "diamond", Changes(&["--diamond=1,2"])),
    ("sim formation", "freq", Changes(&["--freq=1.5"])),
    ("sim formation", "gamma", Changes(&["--gamma=3"])),
    ("sim formation", "bits", Changes(&["--bits=4"])),
    ("sim formation", "delay", Changes(&["--delay=0.1"])),
    ("sim formation", "rate", Changes(&["--rate=10"])),
    (
        "sim formation",
        "coupling_start",
        Changes(&["--coupling-start=0.3"]),
    ),
    ("sim formation", "uncoupled", Changes(&["--uncoupled"])),
    (
        "sim formation",
        "tank_length",
        Changes(&["--tank-length=3"]),
    ),
    ("sim formation", "duration", Changes(&["--duration=0.7"])),
    ("sim formation", "seed", Changes(&["--seed=7"])),
    ("sim formation", "dt", Changes(&["--dt=0.002"])),
    ("sim formation", "json", Removes(&["--json"])),
    ("sim formation", "mcap", Changes(&["--mcap=o.mcap"])),
    ("sim formation", "png", Removes(&["--png", "f.png"])),
    ("sim formation", "realtime", Slower(&["--realtime"], 0.45)),
    ("sim formation", "live", Changes(&["--live=127.0.0.1:0"])),
    ("sim formation", "quiet", Skip(PROGRESS)),
    ("sim run", "seed", Changes(&["--seed=7"])),
    ("sim run", "dt", Changes(&["--dt=0.002"])),
    ("sim run", "json", Removes(&["--json"])),
    ("sim run", "mcap", Changes(&["--mcap=o.mcap"])),
    ("sim run", "png", Changes(&["--png=o.png"])),
    ("sim run", "realtime", Slower(&["--realtime"], 0.45)),
    ("sim run", "live", Changes(&["--live=127.0.0.1:0"])),
    ("sim run", "quiet", Skip(PROGRESS)),
    (
        "sim serve",
        "poses_to",
        Changes(&["--poses-to=udp://127.0.0.1:10"]),
    ),
    ("sim serve", "radio", Changes(&["--radio=per-fish"])),
    ("sim serve", "ready", Changes(&["--ready=r.json"])),
    ("sim serve", "link", Changes(&["--link=pty"])),
    ("sim serve", "link_dir", Rejected(&["--link-dir=d"])),
    ("sim serve", "obstacle", Rejected(&["--obstacle=2"])),
    ("sim serve", "gamma", Rejected(&["--gamma=2"])),
    ("sim serve", "rate", Rejected(&["--rate=4"])),
    ("sim serve", "uncoupled", Rejected(&["--uncoupled"])),
    ("sim serve", "duration", Slower(&["--duration=1.2"], 1.15)),
    (
        "sim serve",
        "seed",
        Skip(
            "the camera's noise only: in the datagrams and the MCAP's observations, which vary with the wall clock anyway (tests/sim_serve.rs)",
        ),
    ),
    ("sim serve", "dt", Changes(&["--dt=0.004"])),
    ("sim serve", "json", Removes(&["--json"])),
    ("sim serve", "timings", Changes(&["--timings"])),
    ("sim serve", "mcap", Changes(&["--mcap=o.mcap"])),
    ("sim serve", "png", Changes(&["--png=o.png"])),
    ("sim serve", "live", Changes(&["--live=127.0.0.1:0"])),
    ("sim default", "realtime", Skip(DEFAULT_REALTIME)),
    ("sim default", "live", Skip(DEFAULT_REALTIME)),
    ("sim default", "quiet", Skip(PROGRESS)),
    ("sim states", "space", Changes(&["--space=2d"])),
    ("sim states", "n", Changes(&["--n=12"])),
    ("sim states", "delta_ro", Changes(&["--delta-ro=0,3"])),
    ("sim states", "delta_ra", Changes(&["--delta-ra=5"])),
    ("sim states", "settle", Changes(&["--settle=30"])),
    ("sim states", "measure", Changes(&["--measure=12"])),
    ("sim states", "hysteresis", Changes(&["--hysteresis"])),
    ("sim states", "runs", Changes(&["--runs=2"])),
    ("sim states", "seed", Changes(&["--seed=7"])),
    ("sim states", "threads", Rejected(&["--threads=0"])),
    ("sim states", "json", Removes(&["--json"])),
    ("sim states", "quiet", Skip(PROGRESS)),
    ("sim informed", "sizes", Changes(&["--sizes=12"])),
    ("sim informed", "fractions", Changes(&["--fractions=0,0.3"])),
    ("sim informed", "omega", Changes(&["--omega=2"])),
    ("sim informed", "steps", Changes(&["--steps=40"])),
    ("sim informed", "runs", Changes(&["--runs=3"])),
    ("sim informed", "seed", Changes(&["--seed=7"])),
    ("sim informed", "threads", Rejected(&["--threads=0"])),
    ("sim informed", "json", Removes(&["--json"])),
    ("sim informed", "quiet", Skip(PROGRESS)),
    ("sim leadership", "fish", Changes(&["--fish=6"])),
    ("sim leadership", "robots", Changes(&["--robots=0,2"])),
    (
        "sim leadership",
        "acceptance",
        Changes(&["--acceptance=0.5"]),
    ),
    ("sim leadership", "duration", Changes(&["--duration=1.5"])),
    ("sim leadership", "runs", Changes(&["--runs=2"])),
    ("sim leadership", "seed", Changes(&["--seed=7"])),
    ("sim leadership", "threads", Rejected(&["--threads=0"])),
    ("sim leadership", "json", Removes(&["--json"])),
    ("sim leadership", "quiet", Skip(PROGRESS)),
    (
        "control",
        "radio",
        Changes(&["--radio=/nonexistent-other-port"]),
    ),
    ("control", "poses", Rejected(&["--poses=tcp://127.0.0.1:1"])),
    ("control", "log", Skip(RADIO)),
    ("control", "live", Skip(RADIO)),
    (
        "control",
        "png",
        Rejected(&["--png=/nonexistent-dir/x.png"]),
    ),
    ("control", "duration", Rejected(&["--duration=nan"])),
    ("control", "json", Skip(RADIO)),
    ("control", "timings", Rejected(&["--timings"])),
    ("control", "quiet", Skip(RADIO)),
    (
        "robot",
        "port",
        Changes(&["--port=/nonexistent-other-port"]),
    ),
    ("robot", "baud", Changes(&["--baud=0"])),
    ("robot", "id", Rejected(&["--id=0"])),
    ("robot", "host", Rejected(&["--host=255"])),
    ("robot", "rate", Rejected(&["--rate=NaN"])),
    ("robot", "feedback_hz", Rejected(&["--feedback-hz=60"])),
    ("robot", "phase_hz", Rejected(&["--phase-hz=-1"])),
    ("robot", "heartbeat_ms", Rejected(&["--heartbeat-ms=0"])),
    (
        "robot",
        "link_timeout_ms",
        Rejected(&["--link-timeout-ms=1000"]),
    ),
    ("robot", "safe", Rejected(&["--safe=gait:100,0"])),
    (
        "robot",
        "speed_table",
        Rejected(&["--speed-table=/nonexistent/t.toml"]),
    ),
    ("robot", "duration", Rejected(&["--duration=0"])),
    ("robot", "log", Skip(PORT)),
    ("robot", "live", Skip(PORT)),
    ("link encode heartbeat", "mode", Changes(&["--mode=safe"])),
    ("link encode heartbeat", "status", Changes(&["--status=1"])),
    (
        "link encode heartbeat",
        "battery",
        Changes(&["--battery=7.4"]),
    ),
    (
        "link encode heartbeat",
        "rx_errors",
        Changes(&["--rx-errors=3"]),
    ),
    ("link encode heartbeat", "src", Changes(&["--src=2"])),
    ("link encode heartbeat", "dst", Changes(&["--dst=3"])),
    ("link encode heartbeat", "seq", Changes(&["--seq=4"])),
    ("link encode heartbeat", "flags", Changes(&["--flags=1"])),
    ("link encode ack", "msg_id", Changes(&["--msg-id=2"])),
    ("link encode ack", "ack_seq", Changes(&["--ack-seq=2"])),
    ("link encode ack", "result", Changes(&["--result=rejected"])),
    ("link encode ack", "src", Changes(&["--src=2"])),
    ("link encode ack", "dst", Changes(&["--dst=3"])),
    ("link encode ack", "seq", Changes(&["--seq=4"])),
    ("link encode ack", "flags", Changes(&["--flags=1"])),
    ("link encode timesync", "t1", Changes(&["--t1=2"])),
    ("link encode timesync", "t2", Changes(&["--t2=2"])),
    ("link encode timesync", "src", Changes(&["--src=2"])),
    ("link encode timesync", "dst", Changes(&["--dst=3"])),
    ("link encode timesync", "seq", Changes(&["--seq=4"])),
    ("link encode timesync", "flags", Changes(&["--flags=1"])),
    ("link encode set-gait", "freq", Changes(&["--freq=2"])),
    (
        "link encode set-gait",
        "offset",
        Changes(&["--offset=-0.3"]),
    ),
    ("link encode set-gait", "src", Changes(&["--src=2"])),
    ("link encode set-gait", "dst", Changes(&["--dst=3"])),
    ("link encode set-gait", "seq", Changes(&["--seq=4"])),
    ("link encode set-gait", "flags", Changes(&["--flags=1"])),
    ("link encode set-cpg", "freq", Changes(&["--freq=2"])),
    ("link encode set-cpg", "r", Changes(&["--r=0.2,0.1,0.1"])),
    ("link encode set-cpg", "bias", Changes(&["--bias=0.5,0"])),
    ("link encode set-cpg", "x", Changes(&["--x=0.1,0,0"])),
    ("link encode set-cpg", "src", Changes(&["--src=2"])),
    ("link encode set-cpg", "dst", Changes(&["--dst=3"])),
    ("link encode set-cpg", "seq", Changes(&["--seq=4"])),
    ("link encode set-cpg", "flags", Changes(&["--flags=1"])),
    ("link encode phase", "phase", Changes(&["--phase=2"])),
    ("link encode phase", "freq", Changes(&["--freq=2"])),
    ("link encode phase", "src", Changes(&["--src=2"])),
    ("link encode phase", "dst", Changes(&["--dst=3"])),
    ("link encode phase", "seq", Changes(&["--seq=4"])),
    ("link encode phase", "flags", Changes(&["--flags=1"])),
    ("link encode feedback", "t_ms", Changes(&["--t-ms=5"])),
    ("link encode feedback", "phase", Changes(&["--phase=1"])),
    ("link encode feedback", "freq", Changes(&["--freq=1"])),
    (
        "link encode feedback",
        "offset",
        Changes(&["--offset=-0.2"]),
    ),
    (
        "link encode feedback",
        "theta",
        Changes(&["--theta=0.1,0,0"]),
    ),
    ("link encode feedback", "mode", Changes(&["--mode=safe"])),
    ("link encode feedback", "src", Changes(&["--src=2"])),
    ("link encode feedback", "dst", Changes(&["--dst=3"])),
    ("link encode feedback", "seq", Changes(&["--seq=4"])),
    ("link encode feedback", "flags", Changes(&["--flags=1"])),
    ("link encode stop", "src", Changes(&["--src=2"])),
    ("link encode stop", "dst", Changes(&["--dst=3"])),
    ("link encode stop", "seq", Changes(&["--seq=4"])),
    ("link encode stop", "flags", Changes(&["--flags=1"])),
    (
        "link encode set-heading hold",
        "target",
        Changes(&["--target=2"]),
    ),
    (
        "link encode set-heading hold",
        "gain",
        Changes(&["--gain=2"]),
    ),
    (
        "link encode set-heading hold",
        "limit",
        Changes(&["--limit=0.25"]),
    ),
    ("link encode set-heading hold", "src", Changes(&["--src=2"])),
    ("link encode set-heading hold", "dst", Changes(&["--dst=3"])),
    ("link encode set-heading hold", "seq", Changes(&["--seq=4"])),
    (
        "link encode set-heading hold",
        "flags",
        Changes(&["--flags=1"]),
    ),
    ("link encode set-heading off", "src", Changes(&["--src=2"])),
    ("link encode set-heading off", "dst", Changes(&["--dst=3"])),
    ("link encode set-heading off", "seq", Changes(&["--seq=4"])),
    (
        "link encode set-heading off",
        "flags",
        Changes(&["--flags=1"]),
    ),
    ("link decode", "json", Changes(&["--json"])),
    ("link decode", "stream", Changes(&["--stream"])),
    ("link budget", "baud", Changes(&["--baud=19200"])),
    ("link budget", "fish", Changes(&["--fish=5"])),
    (
        "link budget",
        "utilization",
        Changes(&["--utilization=0.5"]),
    ),
    (
        "link budget",
        "heartbeat_hz",
        Changes(&["--heartbeat-hz=2"]),
    ),
    ("link budget", "json", Changes(&["--json"])),
    (
        "link monitor",
        "port",
        Changes(&["--port=/nonexistent-other-port"]),
    ),
    ("link monitor", "baud", Changes(&["--baud=0"])),
    ("link monitor", "duration", Rejected(&["--duration=NaN"])),
    ("link monitor", "json", Skip(PORT)),
    ("link monitor", "log", Skip(PORT)),
    ("link simulate", "fish", Changes(&["--fish=2"])),
    ("link simulate", "duration", Changes(&["--duration=2"])),
    ("link simulate", "baud", Changes(&["--baud=19200"])),
    ("link simulate", "loss", Changes(&["--loss=0.3"])),
    ("link simulate", "ber", Changes(&["--ber=0.001"])),
    ("link simulate", "latency_ms", Changes(&["--latency-ms=50"])),
    (
        "link simulate",
        "host_silent_after",
        Changes(&["--host-silent-after=0.5"]),
    ),
    ("link simulate", "seed", Changes(&["--seed=2"])),
    ("link simulate", "log", Changes(&["--output=s.mcap"])),
    ("tune", "out", Changes(&["--output=u.toml"])),
    ("tune", "min_freq", Changes(&["--min-freq=1.5"])),
    ("tune", "max_freq", Changes(&["--max-freq=3"])),
    ("tune", "step", Changes(&["--step=0.25"])),
    ("tune", "particles", Changes(&["--particles=3"])),
    ("tune", "iterations", Changes(&["--iterations=2"])),
    ("tune", "duration", Changes(&["--duration=3.5"])),
    ("tune", "seed", Changes(&["--seed=2"])),
    ("tune", "servo_tracking", Changes(&["--servo-tracking=0"])),
    (
        "tune",
        "servo_limit_freq",
        Changes(&["--servo-limit-freq=1.5"]),
    ),
    ("tune", "quiet", Skip(PROGRESS)),
];

/// The owned leaves and their options (not `--help`, not positionals).
fn options() -> Vec<(String, String)> {
    let all = common::leaves();
    let mut out = Vec::new();
    for (path, leaf) in all {
        if !OWNED.contains(&path.split(' ').next().unwrap_or("")) {
            continue;
        }
        for a in leaf.get_arguments() {
            if a.is_positional() || matches!(a.get_id().as_str(), "help" | "version") {
                continue;
            }
            out.push((path.clone(), a.get_id().to_string()));
        }
    }
    out
}

#[test]
fn every_option_has_an_entry() {
    let table: Vec<(&str, &str)> = TABLE.iter().map(|(l, o, _)| (*l, *o)).collect();
    let missing: Vec<String> = options()
        .into_iter()
        .filter(|(l, o)| !table.contains(&(l.as_str(), o.as_str())))
        .map(|(l, o)| format!("(\"{l}\", \"{o}\", ...)"))
        .collect();
    assert!(
        missing.is_empty(),
        "options without an entry in TABLE:\n{}",
        missing.join("\n")
    );
    let known = options();
    for (l, o) in table {
        assert!(
            known.iter().any(|(kl, ko)| kl == l && ko == o),
            "TABLE lists `{l} --{o}`, which does not exist"
        );
        assert!(baseline(l).is_some(), "no baseline for `{l}`");
    }
}

/// A short scenario file for `sim run` (written into every run's directory).
const SHORT_TOML: &str = "kind = \"swim\"\nseed = 3\nduration = 0.5\n[tank]\nlength = 3.0\nwidth = 2.0\n\
                          [[command]]\nt = 0.0\nfreq = 2.0\noffset = 0.3\n";

/// What a run did.
#[derive(Debug, PartialEq)]
struct Observed {
    status: Option<i32>,
    stdout: String,
    stderr: String,
    /// Every file the run left in its directory, with its bytes (`Serve`:
    /// the names only).
    files: BTreeMap<String, Vec<u8>>,
}

fn walk(dir: &Path, base: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        let name = p.strip_prefix(base).unwrap().display().to_string();
        if p.is_dir() {
            walk(&p, base, out);
        } else if name != "short.toml" {
            out.insert(name, std::fs::read(&p).unwrap_or_default());
        }
    }
}

/// `--key=value` replaces the baseline's `--key VALUE` (or `--key=...`);
/// anything else is appended.
fn merge(base: &[&str], extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    for e in extra {
        if let Some((key, value)) = e.split_once('=')
            && let Some(i) = args.iter().position(|a| a == key)
        {
            args[i + 1] = value.to_string();
            continue;
        }
        args.push(e.to_string());
    }
    args
}

fn without(base: &[&str], remove: &[&str]) -> Vec<String> {
    base.iter()
        .filter(|a| !remove.contains(a))
        .map(|s| s.to_string())
        .collect()
}

/// `/dev/pts/12` -> `/dev/pts/#`.
fn no_pts(s: &str) -> String {
    let mut out = String::new();
    let mut rest = s;
    while let Some(i) = rest.find("/dev/pts/") {
        out.push_str(&rest[..i + 9]);
        out.push('#');
        rest = rest[i + 9..].trim_start_matches(|c: char| c.is_ascii_digit());
    }
    out.push_str(rest);
    out
}

fn no_digits(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_digit() {
            if !out.ends_with('#') {
                out.push('#');
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// Runs `shoal ARGS` in a fresh directory; the output and the wall time.
fn run(args: &[String], compare: Compare) -> (Observed, f64) {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("shoal-cli-options-{}-{k}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("short.toml"), SHORT_TOML).unwrap();
    let t0 = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .current_dir(&dir)
        .output()
        .expect("run shoal");
    let seconds = t0.elapsed().as_secs_f64();
    let mut files = BTreeMap::new();
    walk(&dir, &dir, &mut files);
    let _ = std::fs::remove_dir_all(&dir);
    let mut o = Observed {
        status: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        files,
    };
    if let Compare::Serve = compare {
        // The ready line without its pid; the summary's keys; the files'
        // names; every number elsewhere varies with the wall clock.
        let lines: Vec<String> = o
            .stdout
            .lines()
            .enumerate()
            .map(
                |(i, l)| match serde_json::from_str::<serde_json::Value>(l) {
                    Ok(serde_json::Value::Object(mut m)) if i == 0 => {
                        m.remove("pid");
                        no_pts(&serde_json::Value::Object(m).to_string())
                    }
                    Ok(serde_json::Value::Object(m)) => {
                        m.keys().cloned().collect::<Vec<_>>().join(",")
                    }
                    _ => no_digits(l),
                },
            )
            .collect();
        o.stdout = lines.join("\n");
        o.stderr = no_digits(&o.stderr);
        for v in o.files.values_mut() {
            v.clear();
        }
    }
    (o, seconds)
}

/// Exercises every entry of TABLE whose leaf starts with `prefix`.
fn exercise(prefix: &str) {
    let mut baselines: BTreeMap<&str, Observed> = BTreeMap::new();
    let mut failures = Vec::new();
    for (leaf, option, how) in TABLE {
        if !(*leaf == prefix || leaf.starts_with(&format!("{prefix} "))) {
            continue;
        }
        let (base, compare) = baseline(leaf).expect("a baseline");
        if !baselines.contains_key(leaf) {
            let (a, _) = run(&without(base, &[]), compare);
            let (b, _) = run(&without(base, &[]), compare);
            assert_eq!(a, b, "`shoal {}`: the baseline repeats", base.join(" "));
            assert_ne!(
                a.status,
                Some(2),
                "`shoal {}`: {}",
                base.join(" "),
                a.stderr
            );
            baselines.insert(leaf, a);
        }
        let want = &baselines[leaf];
        let (args, ok) = match how {
            Skip(_) => continue,
            Changes(extra) => {
                let args = merge(base, extra);
                let (got, _) = run(&args, compare);
                let ok = got.status != Some(2) && got != *want;
                (args, ok.then_some(()).ok_or(got))
            }
            Removes(remove) => {
                let args = without(base, remove);
                let (got, _) = run(&args, compare);
                let ok = got.status != Some(2) && got != *want;
                (args, ok.then_some(()).ok_or(got))
            }
            Slower(extra, seconds) => {
                let args = merge(base, extra);
                let (got, t) = run(&args, compare);
                let ok = got.status != Some(2) && t >= *seconds;
                (args, ok.then_some(()).ok_or(got))
            }
            Rejected(extra) => {
                let args = merge(base, extra);
                let (got, _) = run(&args, compare);
                let ok = got.status == Some(2) && got.stderr.trim_end().lines().count() == 1;
                (args, ok.then_some(()).ok_or(got))
            }
        };
        if let Err(got) = ok {
            failures.push(format!(
                "`{leaf} --{option}`: `shoal {}` -> status {:?}, stderr {:?}",
                args.join(" "),
                got.status,
                got.stderr.trim_end()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "options accepted and ignored (or not rejected):\n{}",
        failures.join("\n")
    );
}

#[test]
fn sim_swim_turn_options_change_the_output() {
    exercise("sim swim");
    exercise("sim turn");
}

#[test]
fn sim_obstacle_formation_run_default_options_change_the_output() {
    exercise("sim obstacle");
    exercise("sim formation");
    exercise("sim run");
    exercise("sim default");
}

#[test]
fn sim_agent_sweep_options_change_the_output() {
    exercise("sim states");
    exercise("sim informed");
    exercise("sim leadership");
}

#[test]
fn sim_serve_options_change_the_output() {
    exercise("sim serve");
}

#[test]
fn link_options_change_the_output() {
    exercise("link");
}

#[test]
fn control_robot_tune_options_change_the_output() {
    exercise("control");
    exercise("robot");
    exercise("tune");
    exercise("completions");
    exercise("man");
}

//! The host loop's latency (issue 12) without the simulator: the real-time
//! loop ([`rt::run`] on the wall clock, 25 Hz) runs a formation (or GoTo)
//! controller against a UDP pose feed sent on 127.0.0.1 by a camera thread
//! (25 Hz, every fish, poses moving) and a [`LinkRadio`] over in-memory
//! transports to N `shoal_fish::FishController`s served in threads, as in
//! `tests/rt_realtime.rs`. There is no tank physics: the poses are
//! synthetic and do not respond to the commands.
//!
//! ```text
//! cargo run --release -p shoal-control --example loop_latency -- \
//!     [--fish 5|14] [--seconds 60] [--controller formation|goto] [--json]
//! ```
//!
//! Prints the loop report: latency (frame arrival to commands handed to
//! the radio), jitter, cycle time and controller cost as p50/p99/max µs,
//! and the overruns.

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use shoal_control::poses::{PoseFeedConfig, UdpPoses};
use shoal_control::radio::{LinkRadio, RadioConfig};
use shoal_control::rt::{LoopConfig, LoopReport, run};
use shoal_control::stats::StatSummary;
use shoal_control::{
    Arena, BuiltController, ControllerSpec, FishSpec, FormationParams, GoToLaw, GoToParams,
    GoToTarget, LoopSpec, Scenario,
};
use shoal_fish::serve::serve;
use shoal_fish::{FishConfig, FishController, SpeedTable};
use shoal_link::transport::{Transport, memory_pair};

struct Args {
    fish: usize,
    seconds: f64,
    controller: String,
    json: bool,
}

fn usage() -> ! {
    eprintln!(
        "usage: loop_latency [--fish 5|14] [--seconds N] [--controller formation|goto] [--json]"
    );
    std::process::exit(2)
}

fn args() -> Args {
    let mut a = Args {
        fish: 5,
        seconds: 60.0,
        controller: "formation".into(),
        json: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let mut value = || it.next().unwrap_or_else(|| usage());
        match k.as_str() {
            "--fish" => a.fish = value().parse().unwrap_or_else(|_| usage()),
            "--seconds" => a.seconds = value().parse().unwrap_or_else(|_| usage()),
            "--controller" => a.controller = value(),
            "--json" => a.json = true,
            _ => usage(),
        }
    }
    if !(a.fish == 5 || a.fish == 14)
        || !(a.seconds.is_finite() && a.seconds > 0.0)
        || !(a.controller == "formation" || a.controller == "goto")
    {
        usage();
    }
    a
}

/// The controller under test, built through a [`Scenario`] as `shoal run`
/// would: a [2, 3] or [3, 4, 3, 4] diamond in a 10 m flume without a
/// duration, or GoTo to targets the synthetic poses never reach.
fn controller(kind: &str, n: usize) -> BuiltController {
    let fish = (1..=n as u8)
        .map(|address| FishSpec {
            address,
            s: None,
            start: None,
        })
        .collect();
    let (arena, controller) = if kind == "formation" {
        let diamond = if n == 5 { vec![2, 3] } else { vec![3, 4, 3, 4] };
        (
            Arena {
                length: 10.0,
                width: 2.0,
            },
            ControllerSpec::Formation(FormationParams {
                diamond,
                duration: None,
                ..Default::default()
            }),
        )
    } else {
        (
            Arena {
                length: 3.0,
                width: 2.0,
            },
            ControllerSpec::GoTo(GoToParams {
                target: (1..=n as u8)
                    .map(|fish| GoToTarget {
                        fish,
                        x: 2.6,
                        y: 0.2 + 1.6 * f64::from(fish - 1) / (n - 1) as f64,
                        heading: 0.0,
                    })
                    .collect(),
                timeout: None,
                law: GoToLaw::default(),
            }),
        )
    };
    Scenario {
        fish,
        arena,
        timing: LoopSpec::default(),
        controller,
        poses: None,
        radio: None,
    }
    .build()
    .unwrap_or_else(|e| panic!("{e}"))
}

fn spawn_fish(id: u8, t: impl Transport + 'static, stop: Arc<AtomicBool>) -> JoinHandle<()> {
    std::thread::spawn(move || {
        let mut cfg = FishConfig::<f64>::new(id);
        cfg.epoch = 40 + id;
        let mut fish = FishController::<f64>::new(cfg, SpeedTable::thesis()).unwrap();
        serve(t, &mut fish, &stop, |_, _| {}, |_| {});
    })
}

/// The camera: every fish, 25 Hz on a fixed schedule, weaving along x
/// between 0.5 and 1.5 m (never near the far wall or a GoTo target).
fn camera(to: SocketAddr, n: usize, stop: Arc<AtomicBool>) {
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    let t0 = Instant::now();
    let mut k: u64 = 0;
    let mut d = String::with_capacity(64 * n + 32);
    while !stop.load(Ordering::SeqCst) {
        let t = k as f64 * 0.04;
        d.clear();
        d.push_str(&format!(r#"{{"t_us":{},"fish":["#, (t * 1e6) as u64));
        for i in 0..n {
            let w = 0.3 * t + i as f64;
            if i > 0 {
                d.push(',');
            }
            d.push_str(&format!(
                r#"{{"id":{},"x":{:.4},"y":{:.4},"heading":{:.4}}}"#,
                i + 1,
                1.0 + 0.5 * w.sin(),
                2.0 * (i as f64 + 0.5) / n as f64 + 0.03 * (2.0 * w).sin(),
                0.3 * w.cos()
            ));
        }
        d.push_str("]}");
        let _ = tx.send_to(d.as_bytes(), to);
        k += 1;
        let next = t0 + Duration::from_millis(40 * k);
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
    }
}

fn line(name: &str, s: &StatSummary) {
    println!(
        "  {name:<16} p50 {:>6} µs  p99 {:>6} µs  max {:>6} µs  mean {:>8.1} µs  (n = {})",
        s.p50_us, s.p99_us, s.max_us, s.mean_us, s.count
    );
}

fn print(a: &Args, r: &LoopReport) {
    println!(
        "loop_latency: {} fish, {} controller, {:.1} s, 25 Hz, ended: {:?}",
        a.fish, r.controller_name, r.duration_s, r.end
    );
    println!(
        "  cycles {}  frames {}  superseded {}  without frame {}  overruns {}  missed {}  pose time-outs {}  commands {}",
        r.cycles,
        r.frames,
        r.frames_superseded,
        r.cycles_without_frame,
        r.overruns,
        r.missed_cycles,
        r.pose_timeouts,
        r.commands
    );
    line("latency", &r.latency);
    line("jitter", &r.jitter);
    line("cycle time", &r.cycle_time);
    line("controller cost", &r.controller_cost);
    if let Some(s) = &r.stop {
        println!("  final STOP acknowledged by {:?}", s.acknowledged);
    }
    if let Some(e) = &r.stop_error {
        println!("  final STOP failed: {e}");
    }
}

fn main() {
    let a = args();
    let n = a.fish;
    let fish_stop = Arc::new(AtomicBool::new(false));
    let mut ports: Vec<(u8, Box<dyn Transport>)> = Vec::new();
    let mut fish = Vec::new();
    for id in 1..=n as u8 {
        let (h, f) = memory_pair();
        ports.push((id, Box::new(h)));
        fish.push(spawn_fish(id, f, fish_stop.clone()));
    }
    let mut rc = RadioConfig::new(115_200);
    rc.session.epoch = 9;
    let mut radio = LinkRadio::per_fish(ports, rc).unwrap();
    let mut poses = UdpPoses::bind(
        "127.0.0.1:0",
        PoseFeedConfig {
            fish: Some((1..=n as u8).collect()),
            ..Default::default()
        },
    )
    .unwrap();
    let addr = poses.local_addr().unwrap();
    let cam_stop = Arc::new(AtomicBool::new(false));
    let cs = cam_stop.clone();
    let cam = std::thread::spawn(move || camera(addr, n, cs));

    let mut ctrl = controller(&a.controller, n);
    let cfg = LoopConfig {
        max_duration: Some(Duration::from_secs_f64(a.seconds)),
        ..LoopConfig::at_rate(25.0).unwrap()
    };
    let stop = AtomicBool::new(false);
    let report = run(&mut ctrl, &mut poses, &mut radio, &cfg, None, &stop).unwrap();
    cam_stop.store(true, Ordering::SeqCst);
    fish_stop.store(true, Ordering::SeqCst);
    cam.join().unwrap();
    for h in fish {
        h.join().unwrap();
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report).unwrap());
    } else {
        print(&a, &report);
    }
}

//! Replaying camera frames from MCAP logs: the simulator's `/fish_i/camera`
//! channels (written here exactly as `crates/sim2d/src/log.rs` writes them)
//! and the loop's own `/control/frame` channel, paced on a manual clock.

use std::io::Cursor;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use schemars::JsonSchema;
use serde::Serialize;
use serde_json::json;
use shoal_control::log::ControlLog;
use shoal_control::poses::{McapReplay, PoseSource, ReplaySpeed};
use shoal_control::radio::{DryRadio, WireCommand};
use shoal_control::rt::{Clock, EndReason, LoopConfig, ManualClock, run_with_clock};
use shoal_control::{Addressed, Command, Controller, Event, Frame, Progress, Telemetry};
use shoal_link::mcap_log::foxglove::messages::{
    Log, Pose, PosesInFrame, Quaternion, SceneUpdate, Vector3,
};
use shoal_link::mcap_log::{McapLogger, Time, stamp};

/// The simulator's `/fish_i/camera` message (the fields the replay reads;
/// `crates/sim2d/src/log.rs` has the full type).
#[derive(Serialize, JsonSchema)]
struct CameraObservation {
    timestamp: Time,
    x: f64,
    y: f64,
    heading: f64,
    speed: f64,
}

/// A simulator-style log (written as `crates/sim2d/src/log.rs` writes it:
/// Foxglove's SDK, protobuf `/obstacle` and `/scene`, JSON cameras): two
/// fish at 25 Hz for `n` frames, an obstacle every 20 ms.
fn sim_log(n: u64) -> Vec<u8> {
    let mut log = McapLogger::new(Cursor::new(Vec::new())).unwrap();
    let cam: Vec<_> = (0..2)
        .map(|i| {
            log.json_channel::<CameraObservation>(
                &format!("/fish_{i}/camera"),
                "shoal.sim.CameraObservation",
            )
        })
        .collect();
    let ob = log.channel::<PosesInFrame>("/obstacle");
    let scene = log.channel::<SceneUpdate>("/scene");
    for k in 0..2 * n {
        let t = k * 20_000_000;
        let h = 0.25f64 / 2.0;
        let pose = Pose {
            position: Some(Vector3 {
                x: 1.0 + k as f64 * 0.001,
                y: 0.5,
                z: 0.0,
            }),
            orientation: Some(Quaternion {
                x: 0.0,
                y: 0.0,
                z: h.sin(),
                w: h.cos(),
            }),
        };
        let m = PosesInFrame {
            timestamp: Some(stamp(t)),
            frame_id: "tank".into(),
            poses: vec![pose],
        };
        log.log(&ob, t, &m);
        log.log(&scene, t, &SceneUpdate::default());
        if k % 2 == 0 {
            for (i, ch) in cam.iter().enumerate() {
                let m = CameraObservation {
                    timestamp: Time::from_ns(t),
                    x: 0.1 * k as f64,
                    y: i as f64,
                    heading: 0.5,
                    speed: 0.3,
                };
                log.log(ch, t, &m);
            }
        }
    }
    log.finish().unwrap().into_inner()
}

#[test]
fn simulator_camera_channels_replay_at_their_recorded_times() {
    let clock = ManualClock::new();
    let mut r = McapReplay::from_bytes(
        &sim_log(10),
        ReplaySpeed::Recorded { factor: 1.0 },
        clock.clone(),
    )
    .unwrap();
    assert_eq!(r.len(), 10);
    let mut times = Vec::new();
    while let Some(f) = r.next(Duration::from_secs(1)).unwrap() {
        times.push(clock.now());
        assert_eq!(f.fish.len(), 2);
        assert_eq!(f.fish(1).unwrap().pose.y, 0.0);
        assert_eq!(f.fish(2).unwrap().pose.y, 1.0);
        assert_eq!(f.fish(2).unwrap().speed, 0.3);
        let k = f.t_us / 20_000;
        assert_eq!(f.t_us, k * 20_000);
        let ob = f.obstacle.expect("obstacle");
        assert!((ob.x - (1.0 + k as f64 * 0.001)).abs() < 1e-12);
        assert!((ob.heading - 0.25).abs() < 1e-12);
    }
    assert!(r.is_finished());
    // Frame k at 40k ms after the first.
    let expect: Vec<Duration> = (0..10).map(|k| Duration::from_millis(40 * k)).collect();
    assert_eq!(times, expect);
    assert_eq!(r.stats().accepted, 10);
    assert_eq!(r.stats().received, 20);

    // Twice as fast.
    let clock = ManualClock::new();
    let mut r = McapReplay::from_bytes(
        &sim_log(3),
        ReplaySpeed::Recorded { factor: 2.0 },
        clock.clone(),
    )
    .unwrap();
    while r.next(Duration::from_secs(1)).unwrap().is_some() {}
    assert_eq!(clock.now(), Duration::from_millis(40));
    // A short wait returns nothing but spends the time.
    let clock = ManualClock::new();
    let mut r = McapReplay::from_bytes(
        &sim_log(3),
        ReplaySpeed::Recorded { factor: 1.0 },
        clock.clone(),
    )
    .unwrap();
    assert!(r.next(Duration::ZERO).unwrap().is_some());
    assert!(r.next(Duration::from_millis(10)).unwrap().is_none());
    assert_eq!(clock.now(), Duration::from_millis(10));
}

#[test]
fn broken_files_are_typed_errors() {
    let clock = ManualClock::new();
    let speed = ReplaySpeed::Recorded { factor: 1.0 };
    let e = McapReplay::from_bytes(b"not an mcap file", speed, clock.clone())
        .err()
        .unwrap();
    assert!(e.to_string().contains("cannot replay"), "{e}");
    // A valid file without camera channels.
    let mut log = McapLogger::new(Cursor::new(Vec::new())).unwrap();
    let ch = log.channel::<Log>("/events");
    log.log_text(&ch, 0, 2, "x", "y");
    let bytes = log.finish().unwrap().into_inner();
    let e = McapReplay::from_bytes(&bytes, speed, clock.clone())
        .err()
        .unwrap();
    assert!(e.to_string().contains("no camera frames"), "{e}");
    // Cut off (a crash before the footer): what came before is replayed.
    let full = sim_log(10);
    for cut in [
        full.len() / 3,
        full.len() / 2,
        full.len() * 2 / 3,
        full.len() - 1,
    ] {
        match McapReplay::from_bytes(&full[..cut], speed, clock.clone()) {
            Ok(r) => {
                assert!(!r.is_empty() && r.len() <= 10, "{}", r.len());
                assert_eq!(r.stats().rejected("truncated_file"), 1, "cut at {cut}");
            }
            Err(e) => assert!(e.to_string().contains("cannot replay"), "{e}"),
        }
    }
    let e = McapReplay::from_bytes(&sim_log(2), ReplaySpeed::Recorded { factor: 0.0 }, clock)
        .err()
        .unwrap();
    assert!(e.to_string().contains("factor"), "{e}");
    let e = McapReplay::open("/nonexistent/run.mcap", speed)
        .err()
        .unwrap();
    assert!(e.to_string().contains("/nonexistent/run.mcap"), "{e}");
}

/// Goes to 1 Hz on the first frame, the frame's x as offset.
struct Echo(u32);

impl Controller for Echo {
    fn name(&self) -> &'static str {
        "echo"
    }
    fn step(&mut self, frame: &Frame, _: &Telemetry, out: &mut Vec<Addressed>) -> Progress {
        self.0 += 1;
        for o in &frame.fish {
            out.push(Addressed {
                fish: o.fish,
                command: Command::Gait {
                    nu: 1.0,
                    x: (o.pose.x * 0.1).min(1.0),
                },
            });
        }
        Progress::Running
    }
    fn take_events(&mut self) -> Vec<Event> {
        Vec::new()
    }
    fn summary(&self) -> serde_json::Value {
        json!({"steps": self.0})
    }
}

#[test]
fn a_dry_run_over_a_replay_logs_frames_that_replay_again() {
    let clock = ManualClock::new();
    let mut poses = McapReplay::from_bytes(
        &sim_log(25),
        ReplaySpeed::Recorded { factor: 1.0 },
        clock.clone(),
    )
    .unwrap();
    let mut radio = DryRadio::new(&[1, 2]);
    let mut log = ControlLog::in_memory().unwrap();
    let report = run_with_clock(
        &mut Echo(0),
        &mut poses,
        &mut radio,
        &clock,
        &LoopConfig::default(),
        Some(&mut log),
        &AtomicBool::new(false),
    )
    .unwrap();
    assert_eq!(report.end, EndReason::PosesEnded);
    assert_eq!(report.frames, 25);
    assert_eq!(report.frames_superseded, 0);
    assert_eq!(report.overruns, 0);
    assert_eq!(report.latency.max_us, 0); // nothing costs time on a manual clock
    assert_eq!(radio.stop_alls(), 1);
    assert_eq!(radio.last_sent(1), Some(WireCommand::Stop));
    // Replay what the loop logged: the same frames.
    let bytes = log.into_bytes().unwrap();
    let again = ManualClock::new();
    let mut r = McapReplay::from_bytes(&bytes, ReplaySpeed::Unpaced, again.clone()).unwrap();
    assert_eq!(r.len(), 25);
    let mut k = 0;
    while let Some(f) = r.next(Duration::ZERO).unwrap() {
        assert_eq!(f.t_us, k * 40_000);
        assert_eq!(f.fish.len(), 2);
        k += 1;
    }
    assert_eq!(k, 25);
    assert_eq!(again.now(), Duration::ZERO);
}

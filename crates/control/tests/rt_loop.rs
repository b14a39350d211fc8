//! The loop on a manual clock with a scripted pose source, a scripted
//! controller (whose steps cost scripted time) and a recording radio: the
//! timing statistics are exact, a silent pose feed stops every fish, the
//! stop flag stops every fish and leaves a complete, readable MCAP log.

use std::collections::{BTreeMap, VecDeque};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use shoal_control::log::ControlLog;
use shoal_control::poses::{PoseSource, PoseStats};
use shoal_control::radio::{FishLinkState, LinkEvent, Radio, SendReport, StopReport};
use shoal_control::rt::{
    Clock, ControlIoError, EndReason, LoopConfig, ManualClock, Schedule, run_with_clock,
};
use shoal_control::{
    Addressed, Command, Controller, Event, FishLink, Frame, Observation, Pose, Progress, Telemetry,
};

fn ms(v: u64) -> Duration {
    Duration::from_millis(v)
}

/// Frames that arrive at scripted times of the manual clock.
struct ScriptedPoses {
    clock: ManualClock,
    frames: VecDeque<(Duration, Frame)>,
    accepted: u64,
}

impl ScriptedPoses {
    fn new(clock: &ManualClock, arrivals: impl IntoIterator<Item = Duration>) -> Self {
        let frames = arrivals
            .into_iter()
            .map(|at| {
                let t_us = at.as_micros() as u64;
                let fish = [1u8, 2]
                    .iter()
                    .map(|&fish| Observation {
                        fish,
                        pose: Pose {
                            x: t_us as f64 * 1e-6,
                            y: fish as f64,
                            heading: 0.0,
                        },
                        speed: 0.1,
                    })
                    .collect();
                (
                    at,
                    Frame {
                        t_us,
                        fish,
                        obstacle: Some(Pose::default()),
                    },
                )
            })
            .collect();
        ScriptedPoses {
            clock: clock.clone(),
            frames,
            accepted: 0,
        }
    }
}

impl PoseSource for ScriptedPoses {
    fn next(&mut self, timeout: Duration) -> Result<Option<Frame>, ControlIoError> {
        let now = self.clock.now();
        match self.frames.front() {
            Some(&(at, _)) if at <= now + timeout => {
                self.clock.sleep_until(at);
                self.accepted += 1;
                Ok(self.frames.pop_front().map(|(_, f)| f))
            }
            _ => {
                self.clock.sleep_until(now + timeout);
                Ok(None)
            }
        }
    }
    fn stats(&self) -> PoseStats {
        PoseStats {
            accepted: self.accepted,
            ..Default::default()
        }
    }
}

/// Commands both fish every step; each step costs scripted clock time.
struct Scripted {
    clock: ManualClock,
    costs: BTreeMap<usize, Duration>,
    steps: usize,
    done_after: Option<usize>,
    raise: Option<(usize, Arc<AtomicBool>)>,
    seen: Vec<u64>,
}

impl Scripted {
    fn new(clock: &ManualClock) -> Self {
        Scripted {
            clock: clock.clone(),
            costs: BTreeMap::new(),
            steps: 0,
            done_after: None,
            raise: None,
            seen: Vec::new(),
        }
    }
}

impl Controller for Scripted {
    fn name(&self) -> &'static str {
        "scripted"
    }
    fn step(&mut self, frame: &Frame, link: &Telemetry, out: &mut Vec<Addressed>) -> Progress {
        assert_eq!(link.fish.len(), 2);
        let cost = self.costs.get(&self.steps).copied().unwrap_or(ms(1));
        self.clock.advance(cost);
        self.seen.push(frame.t_us);
        for fish in [1, 2] {
            out.push(Addressed {
                fish,
                command: Command::Gait {
                    nu: 1.0 + 0.001 * self.steps as f64,
                    x: 0.0,
                },
            });
        }
        self.steps += 1;
        if let Some((k, flag)) = &self.raise
            && self.steps == *k
        {
            flag.store(true, Ordering::SeqCst);
        }
        if self.done_after == Some(self.steps) {
            Progress::Done
        } else {
            Progress::Running
        }
    }
    fn take_events(&mut self) -> Vec<Event> {
        if self.steps == 1 {
            vec![Event {
                t_us: 0,
                kind: "task_start".into(),
                fish: None,
                text: "go".into(),
            }]
        } else {
            Vec::new()
        }
    }
    fn summary(&self) -> serde_json::Value {
        serde_json::json!({"steps": self.steps})
    }
}

/// Records every command with the clock time it was handed over.
struct Recording {
    clock: ManualClock,
    fish: Vec<u8>,
    sent: Vec<(Duration, Addressed)>,
    stop_alls: Vec<Duration>,
}

impl Recording {
    fn new(clock: &ManualClock) -> Self {
        Recording {
            clock: clock.clone(),
            fish: vec![1, 2],
            sent: Vec::new(),
            stop_alls: Vec::new(),
        }
    }
    fn first_stop(&self, fish: u8) -> Option<Duration> {
        self.sent
            .iter()
            .find(|(_, a)| a.fish == fish && a.command == Command::Stop)
            .map(|(t, _)| *t)
    }
}

impl Radio for Recording {
    fn fish(&self) -> &[u8] {
        &self.fish
    }
    fn send(&mut self, commands: &[Addressed]) -> Result<SendReport, ControlIoError> {
        let now = self.clock.now();
        self.sent.extend(commands.iter().map(|a| (now, *a)));
        Ok(SendReport {
            sent: commands.len() as u32,
            ..Default::default()
        })
    }
    fn poll(&mut self, _timeout: Duration) -> Result<(), ControlIoError> {
        Ok(())
    }
    fn telemetry(&self) -> Telemetry {
        Telemetry {
            fish: self
                .fish
                .iter()
                .map(|&fish| FishLink {
                    fish,
                    link_up: true,
                    last_command_accepted: Some(true),
                    safe: false,
                })
                .collect(),
        }
    }
    fn stop_all(&mut self, _timeout: Duration) -> Result<StopReport, ControlIoError> {
        let now = self.clock.now();
        self.stop_alls.push(now);
        for &fish in &self.fish {
            self.sent.push((
                now,
                Addressed {
                    fish,
                    command: Command::Stop,
                },
            ));
        }
        Ok(StopReport {
            acknowledged: self.fish.clone(),
            frames: 2,
            ..Default::default()
        })
    }
    fn take_events(&mut self) -> Vec<LinkEvent> {
        Vec::new()
    }
    fn link_states(&self) -> Vec<FishLinkState> {
        Vec::new()
    }
}

/// Every message of an MCAP file: (topic, log time, JSON); the protobuf
/// `/events` (foxglove.Log) and `/tf` (foxglove.FrameTransform) decoded
/// into the JSON of their fields the tests look at.
fn read_log(bytes: &[u8]) -> Vec<(String, u64, serde_json::Value)> {
    use shoal_link::mcap_log::foxglove::Decode;
    use shoal_link::mcap_log::foxglove::messages::{FrameTransform, Log};
    let summary = mcap::Summary::read(bytes)
        .unwrap()
        .expect("a summary section");
    assert!(summary.stats.is_some());
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| {
            let m = m.expect("readable message");
            let v = match m.channel.topic.as_str() {
                "/events" => {
                    let l = Log::decode(&m.data[..]).unwrap();
                    serde_json::json!({"name": l.name, "message": l.message, "level": l.level})
                }
                "/tf" => {
                    let tf = FrameTransform::decode(&m.data[..]).unwrap();
                    serde_json::json!({"child_frame_id": tf.child_frame_id})
                }
                _ => serde_json::from_slice(&m.data).unwrap(),
            };
            (m.channel.topic.clone(), m.log_time, v)
        })
        .collect()
}

#[test]
fn cycle_timing_statistics_are_exact_on_a_manual_clock() {
    let clock = ManualClock::new();
    // Camera frames 10 ms into every 40 ms period.
    let mut poses = ScriptedPoses::new(&clock, (0..15).map(|k| ms(10 + 40 * k)));
    let mut ctl = Scripted::new(&clock);
    // Step 5 (frame 5 at 210 ms) overruns into the next period; step 8
    // (frame 8 at 330 ms) takes 100 ms: one scheduled start is skipped and
    // frame 9 is replaced by frame 10 before it is processed.
    ctl.costs.insert(5, ms(45));
    ctl.costs.insert(8, ms(100));
    ctl.done_after = Some(14);
    let mut radio = Recording::new(&clock);
    let mut log = ControlLog::in_memory().unwrap();
    let stop = AtomicBool::new(false);
    // The fixed schedule (the frame-locked default is tested below).
    let cfg = LoopConfig {
        schedule: Schedule::Fixed,
        ..LoopConfig::default()
    };
    let report = run_with_clock(
        &mut ctl,
        &mut poses,
        &mut radio,
        &clock,
        &cfg,
        Some(&mut log),
        &stop,
    )
    .unwrap();

    assert_eq!(report.end, EndReason::Done);
    assert_eq!(report.controller_name, "scripted");
    assert_eq!(report.cycles, 14);
    assert_eq!(report.frames, 14);
    assert_eq!(report.frames_superseded, 1);
    assert_eq!(report.cycles_without_frame, 0);
    assert_eq!(report.overruns, 2);
    assert_eq!(report.missed_cycles, 1);
    assert_eq!(report.pose_timeouts, 0);
    let frames: Vec<u64> = (0..15)
        .filter(|&k| k != 9)
        .map(|k| (10 + 40 * k) * 1000)
        .collect();
    assert_eq!(ctl.seen, frames);
    // Latency = the step's cost: twelve 1 ms, one 45 ms, one 100 ms.
    assert_eq!(report.latency.count, 14);
    assert_eq!(report.latency.p50_us, 1_000);
    assert_eq!(report.latency.p99_us, 100_000);
    assert_eq!(report.latency.max_us, 100_000);
    assert!((report.latency.mean_us - 157_000.0 / 14.0).abs() < 1e-6);
    assert_eq!(report.controller_cost, report.latency);
    // Jitter: cycle 6 starts at 255 ms instead of 240, cycle 9 at 430
    // instead of 400; every other cycle on time.
    assert_eq!(report.jitter.count, 14);
    assert_eq!(report.jitter.p50_us, 0);
    assert_eq!(report.jitter.max_us, 30_000);
    assert!((report.jitter.mean_us - 45_000.0 / 14.0).abs() < 1e-6);
    // Cycle time: scheduled start to end of work (11 ms for on-time cycles).
    assert_eq!(report.cycle_time.p50_us, 11_000);
    assert_eq!(report.cycle_time.max_us, 110_000);
    assert_eq!(report.commands, 28);
    assert_eq!(report.controller["steps"], 14);
    assert_eq!(report.controller_events, 1);
    // The end: every fish stopped once, after the last step.
    assert_eq!(radio.stop_alls, vec![ms(571)]);
    assert!(report.stop.as_ref().unwrap().all_acknowledged());
    assert!(report.log_error.is_none());

    let msgs = read_log(&log.into_bytes().unwrap());
    let count = |t: &str| msgs.iter().filter(|m| m.0 == t).count();
    assert_eq!(count("/control/frame"), 14);
    assert_eq!(count("/control/commands"), 14);
    assert_eq!(count("/control/timing"), 14);
    assert_eq!(count("/control/events"), 1);
    assert_eq!(count("/control/report"), 1);
    assert_eq!(count("/tf"), 14 * 3);
    let overruns: Vec<u64> = msgs
        .iter()
        .filter(|m| m.0 == "/control/timing" && m.2["overrun"] == true)
        .map(|m| m.2["cycle"].as_u64().unwrap())
        .collect();
    assert_eq!(overruns, vec![5, 8]);
    let t9 = msgs
        .iter()
        .find(|m| m.0 == "/control/timing" && m.2["cycle"] == 9)
        .unwrap();
    assert_eq!(t9.2["scheduled_us"], 400_000);
    assert_eq!(t9.2["jitter_us"], 30_000);
    assert_eq!(t9.2["frames"], 2);
    let rep = msgs.iter().find(|m| m.0 == "/control/report").unwrap();
    assert_eq!(rep.2["end"], "done");
    assert_eq!(rep.2["latency"]["p99_us"], 100_000);
    // Log times never go backwards.
    assert!(msgs.windows(2).all(|w| w[0].1 <= w[1].1));
}

/// Runs 100 frames arriving `offset` into every 40 ms period (cost 1 ms a
/// step) and returns the report.
fn run_frames_at(offset_ms: u64, schedule: Schedule) -> shoal_control::rt::LoopReport {
    let clock = ManualClock::new();
    let mut poses = ScriptedPoses::new(&clock, (0..100).map(|k| ms(offset_ms + 40 * k)));
    let mut ctl = Scripted::new(&clock);
    ctl.done_after = Some(99);
    let mut radio = Recording::new(&clock);
    let stop = AtomicBool::new(false);
    let cfg = LoopConfig {
        schedule,
        ..LoopConfig::default()
    };
    run_with_clock(&mut ctl, &mut poses, &mut radio, &clock, &cfg, None, &stop).unwrap()
}

#[test]
fn the_frame_locked_schedule_meets_the_camera_whatever_its_phase() {
    // Frames 39 ms into each period: 1 ms before the fixed schedule's next
    // start, the worst phase (the frame misses the deadline of its own
    // cycle and waits 1 ms for the next). Frames 35 ms in: after the 32 ms
    // deadline, they wait 5 ms.
    for (offset, waited) in [(39u64, 1_000u64), (35, 5_000)] {
        let fixed = run_frames_at(offset, Schedule::Fixed);
        assert_eq!(fixed.frames, 99);
        assert_eq!(fixed.latency.p50_us, waited + 1_000, "{offset}");
        let locked = run_frames_at(offset, Schedule::frame_locked(ms(40)));
        assert_eq!(locked.frames, 99);
        // Locked: after the first few cycles every frame arrives while
        // the cycle waits for it, so the latency is the step's 1 ms.
        assert_eq!(locked.latency.p50_us, 1_000, "{offset}");
        assert!(locked.latency.p99_us <= waited + 1_000, "{offset}");
        assert_eq!(locked.overruns, 0);
        assert!(locked.cycles_without_frame <= 1, "{locked:?}");
    }
    // In phase already (10 ms in, the lead): both schedules are the same.
    let f = run_frames_at(10, Schedule::Fixed);
    let l = run_frames_at(10, Schedule::frame_locked(ms(40)));
    assert_eq!((f.latency, f.jitter), (l.latency, l.jitter));
}

#[test]
fn a_silent_pose_feed_stops_every_fish_within_a_second() {
    let clock = ManualClock::new();
    // Ten frames (the last at 370 ms), silence, frames again from 2010 ms.
    let arrivals = (0..10).chain(50..60).map(|k| ms(10 + 40 * k));
    let mut poses = ScriptedPoses::new(&clock, arrivals);
    let mut ctl = Scripted::new(&clock);
    let mut radio = Recording::new(&clock);
    let mut log = ControlLog::in_memory().unwrap();
    let cfg = LoopConfig {
        max_duration: Some(ms(2500)),
        ..Default::default()
    };
    let stop = AtomicBool::new(false);
    let report = run_with_clock(
        &mut ctl,
        &mut poses,
        &mut radio,
        &clock,
        &cfg,
        Some(&mut log),
        &stop,
    )
    .unwrap();
    assert_eq!(report.end, EndReason::MaxDuration);
    assert_eq!(report.pose_timeouts, 1);
    assert_eq!(report.frames, 20);
    let last_frame = ms(370);
    for fish in [1, 2] {
        let t = radio.first_stop(fish).expect("a STOP");
        let after = t - last_frame;
        // The time-out (500 ms) plus at most one cycle.
        assert!(
            after > ms(500) && after <= ms(540),
            "fish {fish}: {after:?}"
        );
        // Nothing but STOP while the feed is silent.
        assert!(
            radio
                .sent
                .iter()
                .filter(|(at, a)| *at >= t && *at < ms(2010) && a.fish == fish)
                .all(|(_, a)| a.command == Command::Stop)
        );
        // Gaits again once frames are back.
        assert!(radio.sent.iter().any(|(at, a)| *at >= ms(2010)
            && a.fish == fish
            && matches!(a.command, Command::Gait { .. })));
    }
    let msgs = read_log(&log.into_bytes().unwrap());
    let names: Vec<&str> = msgs
        .iter()
        .filter(|m| m.0 == "/events")
        .filter_map(|m| m.2["name"].as_str())
        .collect();
    assert!(names.contains(&"loop.pose_timeout"), "{names:?}");
    assert!(names.contains(&"loop.pose_resumed"), "{names:?}");
}

#[test]
fn the_stop_flag_stops_every_fish_and_finishes_the_log() {
    let clock = ManualClock::new();
    let mut poses = ScriptedPoses::new(&clock, (0..100).map(|k| ms(10 + 40 * k)));
    let mut ctl = Scripted::new(&clock);
    let stop = Arc::new(AtomicBool::new(false));
    // "SIGTERM" during the 6th step.
    ctl.raise = Some((6, stop.clone()));
    let mut radio = Recording::new(&clock);
    let mut log = ControlLog::in_memory().unwrap();
    let report = run_with_clock(
        &mut ctl,
        &mut poses,
        &mut radio,
        &clock,
        &LoopConfig::default(),
        Some(&mut log),
        &stop,
    )
    .unwrap();
    assert_eq!(report.end, EndReason::Stopped);
    assert_eq!(report.cycles, 6);
    assert_eq!(radio.stop_alls.len(), 1);
    // The last command of every fish is STOP.
    for fish in [1, 2] {
        let last = radio
            .sent
            .iter()
            .rev()
            .find(|(_, a)| a.fish == fish)
            .unwrap();
        assert_eq!(last.1.command, Command::Stop);
    }
    assert!(log.is_finished());
    let msgs = read_log(&log.into_bytes().unwrap());
    let rep = msgs.iter().find(|m| m.0 == "/control/report").unwrap();
    assert_eq!(rep.2["end"], "stopped");
    assert_eq!(rep.2["stop"]["acknowledged"], serde_json::json!([1, 2]));
    assert!(
        msgs.iter()
            .any(|m| m.0 == "/events" && m.2["name"] == "loop.stopped")
    );
}

#[test]
fn bad_loop_settings_are_typed_errors() {
    assert!(LoopConfig::at_rate(25.0).unwrap().validate().is_ok());
    assert_eq!(LoopConfig::at_rate(25.0).unwrap().period, ms(40));
    for hz in [0.0, -1.0, f64::NAN, 1e6] {
        assert!(LoopConfig::at_rate(hz).is_err(), "{hz}");
    }
    let clock = ManualClock::new();
    let cfg = LoopConfig {
        frame_deadline: ms(40),
        ..Default::default()
    };
    let e = run_with_clock(
        &mut Scripted::new(&clock),
        &mut ScriptedPoses::new(&clock, []),
        &mut Recording::new(&clock),
        &clock,
        &cfg,
        None,
        &AtomicBool::new(false),
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("frame_deadline"), "{e}");
    let cfg = LoopConfig {
        pose_timeout: ms(10),
        ..Default::default()
    };
    assert!(cfg.validate().is_err());
    // The lock's lead must fall before the frame deadline, its gain in (0, 1].
    for (lead, gain, field) in [
        (ms(32), 0.5, "schedule.lead"),
        (ms(10), 0.0, "schedule.gain"),
        (ms(10), 1.5, "schedule.gain"),
        (ms(10), f64::NAN, "schedule.gain"),
    ] {
        let cfg = LoopConfig {
            schedule: Schedule::FrameLocked { lead, gain },
            ..Default::default()
        };
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
}

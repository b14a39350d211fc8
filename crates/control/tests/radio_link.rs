//! `LinkRadio` against shoal-fish's on-board program: the fish run
//! `FishController` in real time (`shoal_fish::serve`) on the other end of
//! in-memory transports, one shared channel (a broadcast hub, the thesis's
//! single radio) or one channel per fish. Commands reach the fish, acks
//! come back, equal commands are not resent, STOP from `stop_all` is
//! acknowledged, and the byte budget holds.
//!
//! Every wait polls a condition with a generous deadline, so a loaded
//! 2-core machine slows the tests down without failing them.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use shoal_control::radio::{LinkEvent, LinkRadio, Radio, RadioConfig, WireCommand};
use shoal_control::{Addressed, Command};
use shoal_fish::serve::serve;
use shoal_fish::{FishConfig, FishController, Mode, SpeedTable};
use shoal_link::transport::{Transport, memory_pair};
use shoal_link::{Decoder, Message};

const WAIT: Duration = Duration::from_secs(30);

/// A broadcast medium: every write of one endpoint is read by all others.
#[derive(Default)]
struct Medium {
    queues: Mutex<Vec<VecDeque<u8>>>,
    ready: Condvar,
}

struct HubEnd {
    medium: Arc<Medium>,
    me: usize,
}

fn hub(n: usize) -> Vec<HubEnd> {
    let medium = Arc::new(Medium {
        queues: Mutex::new(vec![VecDeque::new(); n]),
        ready: Condvar::new(),
    });
    (0..n)
        .map(|me| HubEnd {
            medium: medium.clone(),
            me,
        })
        .collect()
}

impl Transport for HubEnd {
    fn write_all(&mut self, bytes: &[u8]) -> shoal_link::Result<()> {
        let mut q = self.medium.queues.lock().unwrap();
        for (k, queue) in q.iter_mut().enumerate() {
            if k != self.me {
                queue.extend(bytes);
            }
        }
        self.medium.ready.notify_all();
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> shoal_link::Result<usize> {
        let mut q = self.medium.queues.lock().unwrap();
        if q[self.me].is_empty() && !timeout.is_zero() {
            q = self.medium.ready.wait_timeout(q, timeout).unwrap().0;
        }
        let mine = &mut q[self.me];
        let n = buf.len().min(mine.len());
        for (b, v) in buf.iter_mut().zip(mine.drain(..n)) {
            *b = v;
        }
        Ok(n)
    }
}

/// What the test sees of a served fish.
#[derive(Debug, Default, Clone)]
struct Seen {
    mode: Option<Mode>,
    cmd_nu: f64,
    cmd_x: f64,
    modes: Vec<Mode>,
}

struct Fish {
    seen: Arc<Mutex<Seen>>,
    handle: JoinHandle<()>,
}

fn spawn_fish(id: u8, transport: impl Transport + 'static, stop: Arc<AtomicBool>) -> Fish {
    let seen = Arc::new(Mutex::new(Seen::default()));
    let s = seen.clone();
    let handle = std::thread::spawn(move || {
        let mut cfg = FishConfig::<f64>::new(id);
        cfg.epoch = id;
        let mut fish = FishController::<f64>::new(cfg, SpeedTable::thesis()).expect("fish");
        let s2 = s.clone();
        serve(
            transport,
            &mut fish,
            &stop,
            move |_, m| s2.lock().unwrap().modes.push(m),
            |snap| {
                let mut g = s.lock().unwrap();
                g.mode = Some(snap.status.mode);
                g.cmd_nu = snap.status.cmd_nu;
                g.cmd_x = snap.status.cmd_x;
            },
        );
    });
    Fish { seen, handle }
}

/// Waits until the fish's own snapshot satisfies `cond` (the snapshot is
/// taken after the tick that wrote the ACK, so it may lag the radio).
fn wait_seen(f: &Fish, what: &str, cond: impl Fn(&Seen) -> bool) -> Seen {
    let deadline = Instant::now() + WAIT;
    loop {
        let s = f.seen.lock().unwrap().clone();
        if cond(&s) {
            return s;
        }
        assert!(
            Instant::now() < deadline,
            "timed out waiting for {what}: {s:?}"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn config() -> RadioConfig {
    let mut c = RadioConfig::new(115_200);
    c.session.epoch = 7;
    c
}

fn gait(fish: u8, nu: f64, x: f64) -> Addressed {
    Addressed {
        fish,
        command: Command::Gait { nu, x },
    }
}

/// Polls the radio until `cond` holds.
fn poll_until(radio: &mut LinkRadio, what: &str, mut cond: impl FnMut(&LinkRadio) -> bool) {
    let deadline = Instant::now() + WAIT;
    while !cond(radio) {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        radio.poll(Duration::from_millis(10)).expect("poll");
    }
}

fn accepted(radio: &LinkRadio, fish: u8) -> Option<bool> {
    radio
        .telemetry()
        .fish
        .iter()
        .find(|f| f.fish == fish)
        .and_then(|f| f.last_command_accepted)
}

fn acks(radio: &LinkRadio, fish: u8) -> u64 {
    radio
        .link_states()
        .iter()
        .find(|s| s.fish == fish)
        .map(|s| s.acks_accepted)
        .unwrap_or(0)
}

#[test]
fn commands_reach_fish_on_a_shared_radio_and_stop_all_is_acknowledged() {
    let stop = Arc::new(AtomicBool::new(false));
    let mut ends = hub(3);
    let f2 = spawn_fish(2, ends.pop().unwrap(), stop.clone());
    let f1 = spawn_fish(1, ends.pop().unwrap(), stop.clone());
    let mut radio = LinkRadio::shared(ends.pop().unwrap(), &[1, 2], config()).unwrap();
    assert_eq!(radio.fish(), &[1, 2]);

    let r = radio.send(&[gait(1, 1.0, 0.0), gait(2, 1.5, 0.2)]).unwrap();
    assert_eq!((r.sent, r.deduplicated, r.invalid), (2, 0, 0));
    poll_until(&mut radio, "both gaits acknowledged", |r| {
        accepted(r, 1) == Some(true) && accepted(r, 2) == Some(true)
    });
    poll_until(&mut radio, "both fish up and swimming", |r| {
        r.telemetry().fish.iter().all(|f| f.link_up)
            && r.link_states()
                .iter()
                .all(|s| s.mode == Some("swim") && !s.safe)
    });
    let s1 = wait_seen(&f1, "fish 1 swimming", |s| s.mode == Some(Mode::Swim));
    let s2 = wait_seen(&f2, "fish 2 swimming", |s| s.mode == Some(Mode::Swim));
    assert!((s1.cmd_nu - 1.0).abs() < 1e-9 && s1.cmd_x.abs() < 1e-9);
    assert!((s2.cmd_nu - 1.5).abs() < 1e-9 && (s2.cmd_x - 0.2).abs() < 1e-9);

    // Equal after quantization (1 mHz, 1e-4 rad): not resent.
    let r = radio
        .send(&[gait(1, 1.0004, 0.00004), gait(2, 1.5, 0.2)])
        .unwrap();
    assert_eq!((r.sent, r.deduplicated), (0, 2));
    // Bad values and unknown fish are counted, never sent, never a panic.
    let r = radio
        .send(&[
            gait(1, f64::NAN, 0.0),
            gait(2, 1.0, 99.0),
            gait(9, 1.0, 0.0),
        ])
        .unwrap();
    assert_eq!((r.sent, r.invalid), (0, 3));
    // Outside the transition layer: the fish says "rejected".
    let before = acks(&radio, 1);
    radio.send(&[gait(1, 5.0, 0.0)]).unwrap();
    poll_until(&mut radio, "the 5 Hz gait rejected", |r| {
        accepted(r, 1) == Some(false)
    });
    assert_eq!(acks(&radio, 1), before);
    assert!((f1.seen.lock().unwrap().cmd_nu - 1.0).abs() < 1e-9);

    let events = radio.take_events();
    for fish in [1, 2] {
        assert!(events.contains(&LinkEvent::LinkUp { fish }), "{events:?}");
    }
    assert!(events.iter().any(|e| matches!(
        e,
        LinkEvent::Acked {
            fish: 1,
            command: "set_gait",
            result: "rejected",
            ..
        }
    )));
    assert!(
        events
            .iter()
            .any(|e| matches!(e, LinkEvent::Invalid { fish: 9, .. }))
    );

    let report = radio.stop_all(Duration::from_secs(10)).unwrap();
    assert_eq!(report.acknowledged, vec![1, 2], "{report:?}");
    assert!(report.all_acknowledged());
    assert!(report.frames >= 2);
    // The fish stopped (idle) and the radio knows it.
    poll_until(&mut radio, "both fish idle", |r| {
        r.link_states().iter().all(|s| s.mode == Some("idle"))
    });
    for f in [&f1, &f2] {
        let s = wait_seen(f, "the fish idle", |s| s.mode == Some(Mode::Idle));
        assert!(s.modes.contains(&Mode::Swim));
    }
    for s in radio.link_states() {
        assert!(s.link_up);
        assert_eq!(s.command_failures, 0);
        assert!(s.acks_accepted >= 2, "{s:?}");
        assert_eq!(s.last_sent.as_deref(), Some("stop"));
        assert!(s.frames_received > 0);
    }
    stop.store(true, Ordering::SeqCst);
    f1.handle.join().unwrap();
    f2.handle.join().unwrap();
}

#[test]
fn one_port_per_fish() {
    let stop = Arc::new(AtomicBool::new(false));
    let mut ports: Vec<(u8, Box<dyn Transport>)> = Vec::new();
    let mut fish = Vec::new();
    for id in [4u8, 5, 6] {
        let (host_end, fish_end) = memory_pair();
        ports.push((id, Box::new(host_end)));
        fish.push(spawn_fish(id, fish_end, stop.clone()));
    }
    let mut radio = LinkRadio::per_fish(ports, config()).unwrap();
    assert_eq!(radio.port_stats().len(), 3);
    radio
        .send(&[gait(4, 1.0, 0.0), gait(5, 2.0, -0.5), gait(6, 0.5, 0.3)])
        .unwrap();
    poll_until(&mut radio, "three gaits acknowledged", |r| {
        [4, 5, 6].iter().all(|&f| accepted(r, f) == Some(true))
    });
    for (f, nu) in fish.iter().zip([1.0, 2.0, 0.5]) {
        wait_seen(f, "the commanded frequency", |s| s.cmd_nu == nu);
    }
    let report = radio.stop_all(Duration::from_secs(10)).unwrap();
    assert_eq!(report.acknowledged, vec![4, 5, 6]);
    stop.store(true, Ordering::SeqCst);
    for f in fish {
        f.handle.join().unwrap();
    }
}

#[test]
fn stop_all_reports_fish_that_never_answer() {
    // Fish 1 is served; fish 2 is listed but nobody answers for it.
    let stop = Arc::new(AtomicBool::new(false));
    let mut ends = hub(2);
    let f1 = spawn_fish(1, ends.pop().unwrap(), stop.clone());
    let mut cfg = config();
    cfg.session.ack_timeout_ms = 50;
    cfg.session.max_tries = 2;
    let mut radio = LinkRadio::shared(ends.pop().unwrap(), &[1, 2], cfg).unwrap();
    let t0 = Instant::now();
    let report = radio.stop_all(Duration::from_millis(800)).unwrap();
    assert_eq!(report.acknowledged, vec![1]);
    assert_eq!(report.unacknowledged, vec![2]);
    // Fish 2's STOP was retried by the session and sent again after the
    // tries ran out: 800 ms / (2 tries x 50 ms) -> several frames.
    assert!(report.frames >= 4, "{report:?}");
    assert!(t0.elapsed() >= Duration::from_millis(750));
    let failures = radio
        .link_states()
        .iter()
        .find(|s| s.fish == 2)
        .unwrap()
        .command_failures;
    assert!(failures >= 2, "{failures}");
    stop.store(true, Ordering::SeqCst);
    f1.handle.join().unwrap();
}

#[test]
fn commands_are_rate_limited_to_the_byte_budget() {
    // 10 fish on a 9600-baud channel, fish traffic not reserved here:
    // 0.8 x 960 - 11 x 15 = 603 B/s for commands and ACKs; a 100 ms burst
    // (60 B) admits two SET_GAIT + ACK (29 B each) at once.
    let (host_end, mut air) = memory_pair();
    let mut cfg = RadioConfig::new(9600);
    cfg.fish_feedback_hz = 0.0;
    cfg.fish_phase_hz = 0.0;
    cfg.burst = Duration::from_millis(100);
    cfg.session.epoch = 1;
    let fish: Vec<u8> = (1..=10).collect();
    let budget = cfg.command_budget(10).unwrap();
    assert!((budget.command_bytes_per_s - 603.0).abs() < 1e-9);
    let mut radio = LinkRadio::shared(host_end, &fish, cfg).unwrap();
    let t0 = Instant::now();
    let cmds: Vec<Addressed> = fish.iter().map(|&f| gait(f, 1.0, 0.0)).collect();
    let r = radio.send(&cmds).unwrap();
    assert_eq!(r.sent, 2, "{r:?}");
    assert_eq!(r.waiting, 8);
    // Newer commands replace waiting ones; equal ones are not queued twice.
    let r = radio.send(&cmds).unwrap();
    assert_eq!(r.deduplicated, 10, "{r:?}");
    // Everything goes out within about (8 x 29 B) / 603 B/s = 0.38 s.
    let deadline = Instant::now() + WAIT;
    loop {
        radio.poll(Duration::from_millis(5)).unwrap();
        let sent: u64 = radio.link_states().iter().map(|s| s.commands_sent).sum();
        if sent == 10 {
            break;
        }
        assert!(Instant::now() < deadline, "only {sent} sent");
    }
    let elapsed = t0.elapsed().as_secs_f64();
    // Count what went on the air: the commands, retries included (nobody
    // answers), never more than the budget plus one burst.
    let mut dec = Decoder::new();
    let mut buf = [0u8; 4096];
    let mut command_bytes = 0usize;
    let mut commands = 0;
    let mut dst = Vec::new();
    let end = Instant::now() + Duration::from_millis(50);
    while Instant::now() < end {
        let n = air.read(&mut buf, Duration::from_millis(5)).unwrap();
        for p in dec.feed(&buf[..n]).flatten() {
            if p.message.is_command() {
                command_bytes += p.wire_len() + 14;
                commands += 1;
                dst.push(p.header.dst);
            }
        }
    }
    let elapsed_total = t0.elapsed().as_secs_f64();
    assert!(commands >= 10);
    assert!(
        command_bytes as f64 <= 60.3 + 29.0 + 603.0 * elapsed_total,
        "{command_bytes} B in {elapsed_total:.3} s"
    );
    assert!(
        elapsed > 0.3,
        "8 waiting commands need ~0.38 s, took {elapsed:.3}"
    );
    // Every fish got its command (round robin, none starved).
    for f in &fish {
        assert!(dst.contains(f), "fish {f} never commanded: {dst:?}");
    }
    let deferred: u64 = radio.link_states().iter().map(|s| s.deferred).sum();
    assert_eq!(deferred, 8);
}

#[test]
fn bad_radio_settings_are_typed_errors() {
    let (a, _b) = memory_pair();
    let e = LinkRadio::shared(a, &[0], config()).err().unwrap();
    assert!(e.to_string().contains("not a fish address"), "{e}");
    let (a, _b) = memory_pair();
    let e = LinkRadio::shared(a, &[3, 3], config()).err().unwrap();
    assert!(e.to_string().contains("twice"), "{e}");
    let (a, _b) = memory_pair();
    let e = LinkRadio::shared(a, &(1..=14).collect::<Vec<_>>(), RadioConfig::new(9600))
        .err()
        .unwrap();
    assert!(e.to_string().contains("nothing left for commands"), "{e}");
    let e = LinkRadio::open_shared("/dev/nonexistent-shoal-radio", &[1], config())
        .err()
        .unwrap();
    assert!(
        e.to_string().contains("/dev/nonexistent-shoal-radio"),
        "{e}"
    );
    assert_eq!(
        WireCommand::from_command(Command::Stop).unwrap().message(),
        Message::Stop
    );
}

/// Reads everything `end` receives within `wait` and decodes it.
fn packets_seen(end: &mut dyn Transport, wait: Duration) -> Vec<shoal_link::Packet> {
    let mut dec = Decoder::new();
    let mut out = Vec::new();
    let mut buf = [0u8; 512];
    let deadline = Instant::now() + wait;
    while Instant::now() < deadline {
        let n = end.read(&mut buf, Duration::from_millis(5)).unwrap();
        for &b in &buf[..n] {
            if let Some(Ok(p)) = dec.push(b) {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn per_fish_radios_relay_phase_frames_only_when_told() {
    // Fish 1 and 2 on their own ports (memory pairs; the fish ends are
    // driven by hand). Fish 1 sends a PHASE broadcast: with `relay_phase`
    // it comes out of fish 2's port with fish 1's header; without, not.
    for relay in [true, false] {
        let (h1, mut f1) = memory_pair();
        let (h2, mut f2) = memory_pair();
        let mut c = config();
        c.relay_phase = relay;
        let mut radio = LinkRadio::per_fish(
            vec![
                (1, Box::new(h1) as Box<dyn Transport>),
                (2, Box::new(h2) as Box<dyn Transport>),
            ],
            c,
        )
        .unwrap();
        let phase = shoal_link::Packet::new(
            9,
            1,
            shoal_link::BROADCAST,
            Message::Phase(shoal_link::Phase::default()),
        );
        f1.send_packet(&phase).unwrap();
        for _ in 0..20 {
            radio.poll(Duration::from_millis(2)).unwrap();
        }
        let seen: Vec<_> = packets_seen(&mut f2, Duration::from_millis(100))
            .into_iter()
            .filter(|p| matches!(p.message, Message::Phase(_)))
            .collect();
        let stats = radio.port_stats();
        if relay {
            assert_eq!(seen.len(), 1, "{seen:?}");
            assert_eq!((seen[0].header.src, seen[0].header.seq), (1, 9));
            assert_eq!((stats[0].phase_relayed, stats[1].phase_relayed), (0, 1));
            // Fish 1's own port never gets its frame back.
            assert!(
                packets_seen(&mut f1, Duration::from_millis(50))
                    .iter()
                    .all(|p| !matches!(p.message, Message::Phase(_)))
            );
        } else {
            assert!(seen.is_empty(), "{seen:?}");
            assert_eq!(stats[1].phase_relayed, 0);
        }
    }
    // The relayed frames are reserved in the budget.
    let plain = LinkRadio::per_fish(
        vec![
            (1, Box::new(memory_pair().0) as Box<dyn Transport>),
            (2, Box::new(memory_pair().0) as Box<dyn Transport>),
            (3, Box::new(memory_pair().0) as Box<dyn Transport>),
        ],
        config(),
    )
    .unwrap();
    let mut c = config();
    c.relay_phase = true;
    let relayed = LinkRadio::per_fish(
        vec![
            (1, Box::new(memory_pair().0) as Box<dyn Transport>),
            (2, Box::new(memory_pair().0) as Box<dyn Transport>),
            (3, Box::new(memory_pair().0) as Box<dyn Transport>),
        ],
        c.clone(),
    )
    .unwrap();
    let (p, r) = (plain.port_stats()[0].budget, relayed.port_stats()[0].budget);
    let phase_bytes =
        shoal_link::Packet::new(0, 0, 0, Message::Phase(Default::default())).wire_len() as f64;
    assert!(
        (r.fish_bytes_per_s - p.fish_bytes_per_s - 2.0 * c.fish_phase_hz * phase_bytes).abs()
            < 1e-9
    );
    assert!(r.command_bytes_per_s < p.command_bytes_per_s);
}

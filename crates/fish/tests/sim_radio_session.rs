//! A host session and shoal-fish controllers on the simulated radio, in
//! simulated time (`shoal_fish::simulate`): deterministic, lossy, and fast.
//! Moved from shoal-link (where a second copy of the on-board loop, the
//! virtual robot firmware, ran these checks) with every check kept.

use shoal_fish::simulate::{
    GaitStep, SimLinkConfig, SimulateError, simulate_link, simulate_link_unlogged,
};
use shoal_fish::{FishConfig, FishController, FishError, Mode, SafeAction, SpeedTable};
use shoal_link::mcap_log::foxglove::Decode;
use shoal_link::mcap_log::foxglove::messages::Log;
use shoal_link::mcap_log::{McapLogger, Telemetry};
use shoal_link::session::Event;

#[test]
fn lossy_radio_commands_get_through_by_retries_and_host_death_makes_robots_safe() {
    let mut cfg = SimLinkConfig::new(3, 20.0, 7);
    cfg.radio.baud = 115_200;
    cfg.radio.latency_ns = 3_000_000;
    cfg.radio.loss = 0.2;
    cfg.radio.bit_error_rate = 2e-4;
    cfg.radio.shared_medium = false;
    cfg.schedule = vec![
        GaitStep {
            t_s: 0.5,
            nu: 1.0,
            x: 0.0,
        },
        GaitStep {
            t_s: 6.0,
            nu: 2.0,
            x: -0.5,
        },
    ];
    cfg.host_silent_after_s = Some(12.0);
    let r = simulate_link_unlogged(&cfg).unwrap();
    // Determinism: the same seed gives the same run.
    assert_eq!(r, simulate_link_unlogged(&cfg).unwrap());
    // Every command (2 per fish) was acknowledged, some only after retries.
    assert_eq!(r.acked, 6, "{:?}", r.host_events);
    assert_eq!(r.failed, 0);
    assert!(r.tries > 6, "20% loss each way must need retries");
    assert!(r.radio.lost > 0 && r.radio.bits_flipped > 0);
    assert!(
        r.host_decoder.errors() > 0,
        "bit errors are dropped and counted"
    );
    assert!(
        r.gaps.iter().all(|g| *g > 0),
        "losses show up as sequence gaps"
    );
    // The fish's losses show up on their side too.
    assert!(
        r.robots
            .iter()
            .all(|f| f.status.decoder.errors() > 0 || f.status.link.gaps > 0)
    );
    // The CPGs followed the second command before the host died ...
    let late: Vec<_> = r
        .samples
        .iter()
        .filter(|s| (10.0..12.0).contains(&s.0))
        .collect();
    assert_eq!(late.len(), 3 * 20);
    for s in late {
        assert!((s.2 - 2.0).abs() < 0.01, "{s:?}");
    }
    // ... and went to the safe state after the host fell silent.
    for (k, f) in r.robots.iter().enumerate() {
        let s = &f.status;
        assert_eq!(s.mode, Mode::Safe, "fish {}", k + 1);
        assert_eq!(
            (s.cmd_nu, s.cmd_x),
            (0.5, 0.0),
            "safe = stop at the table's lowest nu"
        );
        assert!(!s.host_link_up);
        assert_eq!(s.link.link_losses, 1);
        let modes: Vec<Mode> = f.transitions.iter().map(|t| t.1).collect();
        assert_eq!(modes, [Mode::Idle, Mode::Swim, Mode::Safe]);
        let &(t_safe, _) = f.transitions.last().unwrap();
        let heard = f.host_last_heard_ms.unwrap();
        assert!(
            heard < 12_000 && heard > 9_000,
            "host last heard at {heard} ms"
        );
        // Lost after 4.5 s of silence (within a control tick).
        assert!(
            (heard + 4_500..=heard + 4_520).contains(&t_safe),
            "safe at {t_safe} ms, host last heard at {heard} ms"
        );
        assert!(
            s.r.iter().all(|r| r.abs() < 0.01),
            "amplitudes decayed: {:?}",
            s.r
        );
    }
    assert!(
        r.host_events
            .iter()
            .any(|(_, e)| matches!(e, Event::LinkUp { peer: 1 }))
    );
}

#[test]
fn phase_budget_holds_on_a_shared_9600_baud_channel() {
    // 14 fish broadcasting 3.5 Hz < the budget's 3.75 Hz (protocol version
    // 2: 14-byte PHASE, 15-byte HEARTBEAT frames): the channel keeps up (no
    // backlog), so the host receives about 14 * 3.5 phases per second.
    let b = shoal_link::budget(&shoal_link::BudgetConfig::new(9600, 14)).unwrap();
    assert!((b.max_phase_hz - 3.75).abs() < 1e-12);
    let mut cfg = SimLinkConfig::new(14, 10.0, 1);
    shoal_fish::serve::set_rates(&mut cfg.robot, 50.0, 0.0, 3.5).unwrap();
    assert_eq!(cfg.robot.phase_period_us, 285_714);
    cfg.schedule.clear();
    let r = simulate_link_unlogged(&cfg).unwrap();
    let expected = 14.0 * 3.5 * 10.0;
    assert!((r.phases as f64) > 0.95 * expected, "{} phases", r.phases);
    assert!((r.phases as f64) <= expected + 14.0, "{} phases", r.phases);
    assert_eq!(r.host_decoder.errors(), 0);
    assert_eq!(r.feedback, 0);
    // Every fish hears the others' broadcasts (they are not its neighbours:
    // ignored, but decoded without error).
    for f in &r.robots {
        assert_eq!(f.status.decoder.errors(), 0);
        assert_eq!(f.status.link.tx_dropped, 0, "the outgoing queue kept up");
    }
}

#[test]
fn logged_run_is_deterministic_mcap() {
    let cfg = SimLinkConfig::new(2, 3.0, 5);
    let run = || {
        let mut log = McapLogger::new(std::io::Cursor::new(Vec::new())).unwrap();
        let r = simulate_link(&cfg, Some(&mut log)).unwrap();
        (r, log.finish().unwrap().into_inner())
    };
    let (r1, a) = run();
    let (r2, b) = run();
    assert_eq!(r1, r2);
    assert_eq!(a, b);
    let msgs: Vec<_> = mcap::MessageStream::new(&a)
        .unwrap()
        .map(|m| m.unwrap())
        .collect();
    let tel = msgs
        .iter()
        .filter(|m| m.channel.topic == "/fish_1/telemetry")
        .count();
    assert_eq!(tel, 31); // t = 0, 0.1, ..., 3.0 s
    assert!(msgs.iter().any(|m| m.channel.topic == "/link/rx"));
    // `/events` is foxglove.Log in protobuf, `/link/rx` and the telemetry
    // JSON with schemars' schemas.
    let events: Vec<String> = msgs
        .iter()
        .filter(|m| m.channel.topic == "/events")
        .map(|m| {
            assert_eq!(m.channel.message_encoding, "protobuf");
            assert_eq!(m.channel.schema.as_ref().unwrap().name, "foxglove.Log");
            Log::decode(&m.data[..]).unwrap().message
        })
        .collect();
    for m in msgs.iter().filter(|m| m.channel.topic != "/events") {
        assert_eq!(m.channel.message_encoding, "json");
        let s = m.channel.schema.as_ref().unwrap();
        assert_eq!(s.encoding, "jsonschema");
        let schema: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
        assert_eq!(schema["type"], "object", "{}", s.name);
        assert!(schema["properties"].is_object(), "{}", s.name);
    }
    let tel1 = msgs
        .iter()
        .find(|m| m.channel.topic == "/fish_1/telemetry")
        .unwrap();
    assert_eq!(
        tel1.channel.schema.as_ref().unwrap().name,
        "shoal.Telemetry"
    );
    let t: Telemetry = serde_json::from_slice(&tel1.data).unwrap();
    assert_eq!(t.fish, 1);
    assert!(events.iter().any(|e| e.contains("mode swim")), "{events:?}");
    // The unlogged run reports the same.
    assert_eq!(simulate_link_unlogged(&cfg).unwrap(), r1);
}

/// Regression (audit): a NaN or negative "host silent after" time used to
/// run silently as if the host never spoke, and an absurd latency was
/// accepted; both are parameter errors now.
#[test]
fn invalid_silence_time_and_latency_are_errors() {
    for t in [f64::NAN, -1.0, f64::INFINITY] {
        let mut cfg = SimLinkConfig::new(1, 1.0, 1);
        cfg.host_silent_after_s = Some(t);
        assert!(
            matches!(
                simulate_link_unlogged(&cfg),
                Err(SimulateError::Parameter(_))
            ),
            "{t}"
        );
    }
    let mut cfg = SimLinkConfig::new(1, 1.0, 1);
    cfg.radio.latency_ns = u64::MAX;
    assert!(matches!(
        simulate_link_unlogged(&cfg),
        Err(SimulateError::Parameter(_))
    ));
    let mut cfg = SimLinkConfig::new(1, 1.0, 1);
    cfg.host_silent_after_s = Some(0.0);
    assert!(simulate_link_unlogged(&cfg).is_ok());
    for (fish, duration) in [(0, 1.0), (255, 1.0), (1, 0.0), (1, f64::NAN), (1, 3601.0)] {
        let cfg = SimLinkConfig::new(fish, duration, 1);
        assert!(
            matches!(
                simulate_link_unlogged(&cfg),
                Err(SimulateError::Parameter(_))
            ),
            "{fish} fish, {duration} s"
        );
    }
    // A gait the codec cannot carry, a bad time in the schedule.
    let mut cfg = SimLinkConfig::new(1, 1.0, 1);
    cfg.schedule[0].nu = 70.0;
    assert!(matches!(
        simulate_link_unlogged(&cfg),
        Err(SimulateError::Link(shoal_link::Error::OutOfRange { .. }))
    ));
    let mut cfg = SimLinkConfig::new(1, 1.0, 1);
    cfg.schedule[0].t_s = f64::NAN;
    assert!(matches!(
        simulate_link_unlogged(&cfg),
        Err(SimulateError::Parameter(_))
    ));
    // A fish configuration the controller refuses.
    let mut cfg = SimLinkConfig::new(1, 1.0, 1);
    cfg.robot.link_timeout_ms = cfg.robot.heartbeat_ms;
    assert!(matches!(
        simulate_link_unlogged(&cfg),
        Err(SimulateError::Fish(FishError::Config {
            field: "link_timeout_ms",
            ..
        }))
    ));
}

/// A gait outside the transition layer's range is acknowledged as rejected
/// and changes nothing; the fish stays idle.
#[test]
fn a_gait_outside_the_speed_table_is_rejected_over_the_radio() {
    let mut cfg = SimLinkConfig::new(1, 2.0, 3);
    cfg.schedule[0].nu = 5.0;
    let r = simulate_link_unlogged(&cfg).unwrap();
    assert_eq!(r.acked, 1);
    assert!(r.host_events.iter().any(|(_, e)| matches!(
        e,
        Event::Acked {
            result: shoal_link::AckResult::Rejected,
            ..
        }
    )));
    let f = &r.robots[0];
    assert_eq!(f.status.mode, Mode::Idle);
    assert_eq!(f.transitions, [(0, Mode::Idle)]);
    assert!(f.status.r.iter().all(|r| *r == 0.0));
}

/// Regression (audit): a robot whose host address is its own or broadcast,
/// or whose safe gait the transition layer rejects (found out only when the
/// host fell silent), was accepted at start-up.
#[test]
fn robot_config_is_checked_at_start_up() {
    let new = |c: FishConfig<f64>| FishController::<f64>::new(c, SpeedTable::thesis());
    let ok = FishConfig::new(3);
    assert!(new(ok).is_ok());
    let mut c = ok;
    c.host = 3;
    assert!(matches!(
        new(c),
        Err(FishError::Config { field: "host", .. })
    ));
    let mut c = ok;
    c.host = 255;
    assert!(matches!(
        new(c),
        Err(FishError::Config { field: "host", .. })
    ));
    let mut c = ok;
    c.safe = SafeAction::Gait { nu: 100.0, x: 0.0 };
    assert!(matches!(new(c), Err(FishError::Cpg(_))));
    let mut c = ok;
    c.safe = SafeAction::Gait { nu: 1.0, x: 0.2 };
    assert!(new(c).is_ok());
}

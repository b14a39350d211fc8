//! Host and virtual robots on the simulated radio, in simulated time:
//! deterministic, lossy, and fast.

use shoal_link::Mode;
use shoal_link::mcap_log::McapLogger;
use shoal_link::session::Event;
use shoal_link::simulate::{GaitStep, SimLinkConfig, simulate_link, simulate_link_unlogged};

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
    // Every command (2 per robot) was acknowledged, some only after retries.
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
    // The CPGs followed the second command before the host died ...
    for s in r.samples.iter().filter(|s| (10.0..12.0).contains(&s.0)) {
        assert!((s.2 - 2.0).abs() < 0.01, "{s:?}");
    }
    // ... and went to the safe state after the host fell silent.
    for (k, s) in r.robots.iter().enumerate() {
        assert_eq!(s.mode, Mode::Safe, "robot {}", k + 1);
        let &(t_safe, _) = s.transitions.last().unwrap();
        let heard = s.host_last_heard_ms.unwrap();
        assert!(
            heard < 12_000 && heard > 9_000,
            "host last heard at {heard} ms"
        );
        // Lost after 4.5 s of silence (within a control tick).
        assert!(
            (heard + 4_500..=heard + 4_520).contains(&t_safe),
            "safe at {t_safe} ms"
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
    // 14 fish broadcasting 4 Hz < the budget's 4.12 Hz: the channel keeps up
    // (no backlog), so the host receives about 14 * 4 phases per second.
    let mut cfg = SimLinkConfig::new(14, 10.0, 1);
    cfg.robot.feedback_hz = 0.0;
    cfg.robot.phase_hz = 4.0;
    cfg.schedule.clear();
    let r = simulate_link_unlogged(&cfg).unwrap();
    let expected = 14.0 * 4.0 * 10.0;
    assert!((r.phases as f64) > 0.95 * expected, "{} phases", r.phases);
    assert_eq!(r.host_decoder.errors(), 0);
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
                Err(shoal_link::Error::Parameter(_))
            ),
            "{t}"
        );
    }
    let mut cfg = SimLinkConfig::new(1, 1.0, 1);
    cfg.radio.latency_ns = u64::MAX;
    assert!(matches!(
        simulate_link_unlogged(&cfg),
        Err(shoal_link::Error::Parameter(_))
    ));
    let mut cfg = SimLinkConfig::new(1, 1.0, 1);
    cfg.host_silent_after_s = Some(0.0);
    assert!(simulate_link_unlogged(&cfg).is_ok());
}

/// Regression (audit): a robot whose host address is its own or broadcast,
/// or whose safe gait the transition layer rejects (found out only when the
/// host fell silent), was accepted at start-up.
#[test]
fn robot_config_is_checked_at_start_up() {
    use shoal_link::robot::{RobotConfig, RobotFirmware, SafeAction};
    let ok = RobotConfig::new(3);
    assert!(RobotFirmware::new(ok.clone()).is_ok());
    let mut c = ok.clone();
    c.host = 3;
    assert!(matches!(
        RobotFirmware::new(c),
        Err(shoal_link::Error::Parameter(_))
    ));
    let mut c = ok.clone();
    c.host = 255;
    assert!(matches!(
        RobotFirmware::new(c),
        Err(shoal_link::Error::Parameter(_))
    ));
    let mut c = ok.clone();
    c.safe = SafeAction::Gait { nu: 100.0, x: 0.0 };
    assert!(matches!(
        RobotFirmware::new(c),
        Err(shoal_link::Error::Parameter(_))
    ));
    let mut c = ok;
    c.safe = SafeAction::Gait { nu: 1.0, x: 0.2 };
    assert!(RobotFirmware::new(c).is_ok());
}

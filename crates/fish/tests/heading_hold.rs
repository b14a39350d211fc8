//! The on-board heading hold (issue 18 part 4): off by default (a heading
//! reading changes nothing), the wrap-around of the heading error, the
//! offset it steers with inside the CPG (checked against shoal-cpg's
//! `advance_steered`), SET_HEADING over the link with its validation, and
//! what STOP, SET_CPG and the safe state do to it.

use shoal_cpg::feedback::HeadingFeedback;
use shoal_cpg::{Cpg, LinearCpg, TimeStep, TransitionLayer};
use shoal_fish::{FishConfig, FishController, Mode};
use shoal_link::{Ack, AckResult, Decoder, MAX_WIRE, Message, Packet, SetCpg, SetGait, SetHeading};

const PERIOD_US: u64 = 20_000;

type Fish = FishController<f64, 16, 6>;

fn fish() -> Fish {
    let mut cfg = FishConfig::new(1);
    cfg.host = 0;
    FishController::new(cfg, shoal_cpg::SpeedTable::thesis()).unwrap()
}

/// Sends `m` from the host (seq `seq`) in a tick at `t_us`; returns the ACK
/// result the fish sent back.
fn command(f: &mut Fish, seq: u8, m: Message, t_us: u64) -> AckResult {
    let mut wire = [0u8; MAX_WIRE];
    let n = Packet::new(seq, 0, 1, m).encode(&mut wire).unwrap();
    let mut tx = [0u8; 16 * MAX_WIRE];
    let out = f.tick(t_us, &wire[..n], &mut tx);
    let mut d = Decoder::new();
    let mut result = None;
    d.feed_packets(&tx[..out.tx_len], |p| {
        if let Message::Ack(Ack { result: r, .. }) = p.message {
            result = Some(r);
        }
    });
    result.expect("an ACK")
}

fn run(f: &mut Fish, from: u64, to: u64, yaw: impl Fn(u64) -> f64) -> Vec<[f64; 3]> {
    let mut tx = [0u8; 16 * MAX_WIRE];
    (from..to)
        .map(|k| {
            f.set_heading(yaw(k)).unwrap();
            f.tick(k * PERIOD_US, &[], &mut tx).angles
        })
        .collect()
}

#[test]
fn hold_is_off_by_default_and_a_heading_reading_changes_nothing() {
    let mut a = fish();
    let mut b = fish();
    assert_eq!(a.command_gait(1.0, 0.3), AckResult::Accepted);
    assert_eq!(b.command_gait(1.0, 0.3), AckResult::Accepted);
    let s = a.status();
    assert!(!s.heading_hold);
    assert_eq!((s.heading, s.heading_error, s.steer_x), (0.0, 0.0, 0.0));
    let mut tx = [0u8; 16 * MAX_WIRE];
    for k in 1..500u64 {
        // b reads a wildly varying heading; a reads none.
        b.set_heading((k as f64 * 0.37).sin() * 40.0).unwrap();
        let ta = a.tick(k * PERIOD_US, &[], &mut tx).angles;
        let tb = b.tick(k * PERIOD_US, &[], &mut tx).angles;
        assert_eq!(ta.map(f64::to_bits), tb.map(f64::to_bits), "tick {k}");
    }
    assert_eq!(b.status().steer_x, 0.0);
    assert!(b.set_heading(f64::NAN).is_err());
    assert!(b.set_heading(f64::INFINITY).is_err());
}

#[test]
fn heading_error_wraps_around() {
    let pi = std::f64::consts::PI;
    let mut f = fish();
    assert_eq!(f.command_gait(1.0, 0.0), AckResult::Accepted);
    // Target 3.0 rad, heading -3.0 rad: the short way is clockwise through
    // pi (error 6 - 2 pi = -0.283 rad), so X > 0 (turn right).
    f.set_heading_hold(3.0, 1.0, 1.0).unwrap();
    run(&mut f, 1, 2, |_| -3.0);
    let s = f.status();
    assert!(
        (s.heading_error - (6.0 - 2.0 * pi)).abs() < 1e-12,
        "{}",
        s.heading_error
    );
    assert!(
        (s.steer_x - (2.0 * pi - 6.0)).abs() < 1e-12,
        "{}",
        s.steer_x
    );
    // The same with the heading given unwrapped (a gyro that integrated 5
    // turns) and the target beyond 2 pi.
    f.set_heading_hold(3.0 + 4.0 * pi, 1.0, 1.0).unwrap();
    run(&mut f, 2, 3, |_| -3.0 - 10.0 * pi);
    let s = f.status();
    assert!(
        (s.heading_error - (6.0 - 2.0 * pi)).abs() < 1e-9,
        "{}",
        s.heading_error
    );
    assert!(s.heading.abs() <= pi && s.heading_target.abs() <= pi);
    // Target pi, heading -pi + 0.1: error -0.1 (not 2 pi - 0.1).
    f.set_heading_hold(pi, 1.0, 1.0).unwrap();
    run(&mut f, 3, 4, |_| -pi + 0.1);
    assert!((f.status().heading_error + 0.1).abs() < 1e-12);
    // Saturation at the limit.
    f.set_heading_hold(1.0, 5.0, 0.4).unwrap();
    run(&mut f, 4, 5, |_| 0.0);
    assert_eq!(f.status().steer_x, -0.4);
}

#[test]
fn hold_steers_inside_the_cpg_as_advance_steered() {
    // The controller with the hold equals shoal-cpg's LinearCpg commanded
    // with X = 0 and stepped by advance_steered with HeadingFeedback's
    // shift, bit for bit.
    let mut f = fish();
    assert_eq!(f.command_gait(1.5, 0.6), AckResult::Accepted);
    f.set_heading_hold(0.5, 2.0, 0.8).unwrap();
    let layer = TransitionLayer::<f64, 16>::default();
    let mut cpg = LinearCpg::new(layer.command(1.5, 0.0).unwrap()).unwrap();
    let law = HeadingFeedback::new(2.0, 0.8, [1.0, 1.0, 0.0]).unwrap();
    let dt = TimeStep::new(0.02).unwrap();
    let yaw = |k: u64| 0.3 * (k as f64 * 0.05).sin();
    let got = run(&mut f, 1, 300, yaw);
    for (i, k) in (1..300u64).enumerate() {
        cpg.advance_steered(dt, &[0.0; 3], &law.shift(0.5 - yaw(k)));
        assert_eq!(
            got[i].map(f64::to_bits),
            cpg.theta().map(f64::to_bits),
            "tick {k}"
        );
    }
    // The gait's own X (0.6) is kept for when the hold goes off.
    assert_eq!(f.status().cmd_x, 0.6);
    f.clear_heading_hold();
    let s = f.status();
    assert!(!s.heading_hold && s.steer_x == 0.0);
    assert_eq!(f.cpg().command().offsets(), &[0.6, 0.6, 0.0]);
}

#[test]
fn set_heading_over_the_link_validated_and_ended_by_stop_and_set_cpg() {
    let mut f = fish();
    let gait = Message::SetGait(SetGait::new(1.0, 0.2).unwrap());
    assert_eq!(command(&mut f, 1, gait, 0), AckResult::Accepted);
    let hold = |g: f64, l: f64| Message::SetHeading(SetHeading::new(1.0, g, l).unwrap());
    // Gain 0, gain above 50, limit 0, limit beyond the layer's 1 rad.
    assert_eq!(
        command(&mut f, 2, hold(0.0, 0.5), PERIOD_US),
        AckResult::Rejected
    );
    assert_eq!(
        command(&mut f, 3, hold(50.001, 0.5), 2 * PERIOD_US),
        AckResult::Rejected
    );
    assert_eq!(
        command(&mut f, 4, hold(1.0, 0.0), 3 * PERIOD_US),
        AckResult::Rejected
    );
    assert_eq!(
        command(&mut f, 5, hold(1.0, 1.2), 4 * PERIOD_US),
        AckResult::Rejected
    );
    assert!(!f.status().heading_hold);
    assert_eq!(
        command(&mut f, 6, hold(1.0, 0.5), 5 * PERIOD_US),
        AckResult::Accepted
    );
    let s = f.status();
    assert!(s.heading_hold && (s.heading_target - 1.0).abs() < 1e-12);
    assert_eq!(f.cpg().command().offsets(), &[0.0, 0.0, 0.0]);
    // A SET_GAIT while holding changes the frequency, not the steering.
    let g2 = Message::SetGait(SetGait::new(1.5, -0.3).unwrap());
    assert_eq!(command(&mut f, 7, g2, 6 * PERIOD_US), AckResult::Accepted);
    assert_eq!(f.cpg().command().offsets(), &[0.0, 0.0, 0.0]);
    assert_eq!(f.status().cmd_nu, 1.5);
    // Off: the last SET_GAIT's X again.
    let off = Message::SetHeading(SetHeading::off());
    assert_eq!(command(&mut f, 8, off, 7 * PERIOD_US), AckResult::Accepted);
    assert_eq!(f.cpg().command().offsets(), &[-0.3, -0.3, 0.0]);
    // STOP ends the hold.
    assert_eq!(
        command(&mut f, 9, hold(1.0, 0.5), 8 * PERIOD_US),
        AckResult::Accepted
    );
    assert_eq!(
        command(&mut f, 10, Message::Stop, 9 * PERIOD_US),
        AckResult::Accepted
    );
    assert!(!f.status().heading_hold);
    assert_eq!(f.mode(), Mode::Idle);
    // SET_CPG (every offset explicit) ends it too.
    assert_eq!(
        command(&mut f, 11, gait, 10 * PERIOD_US),
        AckResult::Accepted
    );
    assert_eq!(
        command(&mut f, 12, hold(1.0, 0.5), 11 * PERIOD_US),
        AckResult::Accepted
    );
    let cpg = SetCpg::new(1.0, [0.2, 0.2, 0.3], [-0.7, -1.4], [0.1, 0.1, 0.0]).unwrap();
    assert_eq!(
        command(&mut f, 13, Message::SetCpg(cpg), 12 * PERIOD_US),
        AckResult::Accepted
    );
    assert!(!f.status().heading_hold);
}

#[test]
fn safe_state_suspends_the_hold_and_the_next_gait_resumes_it() {
    let mut f = fish();
    assert_eq!(f.command_gait(1.0, 0.2), AckResult::Accepted);
    // Hear the host once so that its silence later is a link loss.
    let gait = Message::SetGait(SetGait::new(1.0, 0.2).unwrap());
    assert_eq!(command(&mut f, 1, gait, 0), AckResult::Accepted);
    f.set_heading_hold(1.0, 1.0, 0.5).unwrap();
    // 6 s of host silence (time-out 4.5 s): safe state (stop), no steering.
    run(&mut f, 1, 300, |_| 0.0);
    let s = f.status();
    assert_eq!(s.mode, Mode::Safe);
    assert!(s.heading_hold);
    assert_eq!(s.steer_x, 0.0);
    // The host is back: SET_GAIT -> swim, and the hold steers again.
    assert_eq!(
        command(&mut f, 2, gait, 300 * PERIOD_US),
        AckResult::Accepted
    );
    run(&mut f, 301, 303, |_| 0.0);
    let s = f.status();
    assert_eq!(s.mode, Mode::Swim);
    assert_eq!(s.steer_x, -0.5);
    assert_eq!(f.cpg().command().offsets(), &[0.0, 0.0, 0.0]);
}

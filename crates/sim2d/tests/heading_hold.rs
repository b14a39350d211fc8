//! The on-board heading hold in the tank (issue 18 part 4): the fish's
//! board reads the simulated head's yaw and steers its offset inside the
//! CPG. Below the critical gain the closed loop converges to the target;
//! above the Routh-Hurwitz critical gain 2 beta / kappa of
//! `shoal_cpg::feedback::HeadingLoop` (kappa identified from the turn runs,
//! `shoal_sim2d::heading::KAPPA_1HZ`) it oscillates with a sustained
//! amplitude. The cross-check also pins where the physics' own onset lies:
//! far below the Routh-Hurwitz bound (docs/fish.md, "Heading hold").

use shoal_sim2d::heading::{HeadingSummary, KAPPA_1HZ};
use shoal_sim2d::{Quiet, Scenario, run};

fn shipped() -> Scenario {
    Scenario::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/heading_hold.toml"
    ))
    .unwrap()
}

fn hold(gain: f64) -> HeadingSummary {
    let mut s = shipped();
    let h = s.heading.as_mut().unwrap();
    h.gain = gain;
    h.allow_unstable = true;
    run(&s, &mut Quiet).unwrap().summary.heading.unwrap()
}

#[test]
fn shipped_scenario_turns_to_and_holds_the_heading() {
    let out = run(&shipped(), &mut Quiet).unwrap();
    let h = out.summary.heading.clone().unwrap();
    // Gain 1, target 90 degrees: the fish starts ~97 degrees off and its
    // beat-averaged heading is within 1 degree of the target after 10 s
    // (measured: settles below 5 degrees at 6 s, final mean 0.06 degrees).
    assert!(h.initial_error_deg > 80.0, "{h:?}");
    assert!(h.settle_time_s.is_some_and(|t| t < 10.0), "{h:?}");
    assert!(h.final_max_abs_error_deg < 1.0, "{h:?}");
    assert!((h.kappa - KAPPA_1HZ).abs() < 1e-12 && h.critical_gain > 25.0);
    assert!(h.max_pole_re < 0.0);
    // It still swims (the hold steers, it does not stop the fish).
    assert!(out.summary.speed_cm_s.unwrap() > 10.0);
    assert_eq!(out.summary.link.unwrap().commands_accepted, 2);
    // The frames (and so the MCAP log's /fish_0/state) carry the on-board
    // error and steering offset once the hold is set, not before.
    assert!(out.frames[0].fish[0].heading.is_none());
    let (e, x) = out.frames.last().unwrap().fish[0].heading.unwrap();
    assert!(e.abs() < 0.5 && x.abs() <= 1.0, "{e} {x}");
    let mut buf = std::io::Cursor::new(Vec::new());
    buf = shoal_sim2d::log::write_mcap(&out, buf).unwrap();
    let bytes = buf.into_inner();
    let needle = b"\"heading_error\"";
    assert!(bytes.windows(needle.len()).any(|w| w == needle));
}

#[test]
fn converges_below_and_oscillates_above_the_critical_gain() {
    let stable = hold(2.0);
    let kc = stable.critical_gain;
    // Routh-Hurwitz on s^3 + 2 beta s^2 + beta^2 s + beta^2 k kappa with
    // beta = 11.68/s (1 Hz) and kappa = 0.908/s: k_c = 25.73.
    assert!((kc - 2.0 * 11.68 / 0.908).abs() < 1e-9, "{kc}");
    // (1) k = 2 < k_c: the beat-averaged error is below 1 degree after
    // 10 s and the head swings less within a beat than when swimming
    // freely (33 degrees peak to peak at k = 0).
    assert!(stable.settle_time_s.is_some_and(|t| t < 10.0), "{stable:?}");
    assert!(stable.final_max_abs_error_deg < 1.0, "{stable:?}");
    assert!(stable.final_raw_swing_deg < 20.0, "{stable:?}");
    // (2) k = 1.2 k_c: a sustained oscillation, the offset saturating
    // every beat and the head swinging by more than 90 degrees peak to peak,
    // as large in the last quarter of the run as in the one before.
    let unstable = hold(1.2 * kc);
    assert!(unstable.max_pole_re > 0.0);
    assert!(unstable.final_raw_swing_deg > 90.0, "{unstable:?}");
    assert!(
        unstable.final_raw_swing_deg > 0.9 * unstable.previous_raw_swing_deg,
        "{unstable:?}"
    );
    assert!(unstable.final_raw_swing_deg > 4.0 * stable.final_raw_swing_deg);
}

#[test]
fn physics_onset_is_far_below_the_routh_hurwitz_bound() {
    // The cross-check of Routh-Hurwitz against the physics: the simulated
    // fish already oscillates at k = 3 (k_c / 8.6). The model psi' =
    // -kappa x misses the head's yaw within each beat, which the sensor
    // feeds back; the onset lies in (2, 3].
    let at3 = hold(3.0);
    assert!(at3.max_pole_re < 0.0, "Routh-Hurwitz calls k = 3 stable");
    assert!(at3.final_raw_swing_deg > 90.0, "{at3:?}");
    assert!(hold(2.0).final_raw_swing_deg < 20.0);
}

#[test]
fn scenario_validation_uses_the_routh_hurwitz_bound() {
    let mut s = shipped();
    s.heading.as_mut().unwrap().gain = 30.0;
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("critical gain") && e.contains("25.7"), "{e}");
    s.heading.as_mut().unwrap().allow_unstable = true;
    s.validate().unwrap();
    for (field, bad) in [("gain", 0.0), ("gain", 51.0), ("limit", 1.5), ("t", 99.0)] {
        let mut s = shipped();
        let h = s.heading.as_mut().unwrap();
        match field {
            "gain" => h.gain = bad,
            "limit" => h.limit = bad,
            _ => h.t = bad,
        }
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains(&format!("heading.{field}")), "{e}");
    }
    // kappa was identified at 1 Hz: another gait must give it.
    let mut s = shipped();
    s.command[0].freq = 2.0;
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("heading.kappa"), "{e}");
    s.heading.as_mut().unwrap().kappa = Some(1.2);
    s.validate().unwrap();
    // [heading] is for swim runs only.
    let mut s = shipped();
    s.kind = shoal_sim2d::Kind::Turn;
    assert!(s.validate().unwrap_err().to_string().contains("heading"));
}

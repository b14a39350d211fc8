//! The wake, the energy record and the vortex-phase-matching sweep (issue
//! 18, docs/wake.md): tests that can fail.

use shoal_sim2d::energy::EnergyParams;
use shoal_sim2d::phase_matching::PhaseMatchingScenario;
use shoal_sim2d::{
    FishParams, Kind, Pilot, Pose2, Quiet, Scenario, SimError, WakeParams, World,
    default_speed_table, run,
};

/// One fish driven by its controller at `freq` for `secs`, with the wake
/// on (or not); returns the world.
fn swim(freq: f64, secs: f64, wake: Option<WakeParams>) -> World {
    let dt = 1e-3;
    let mut w = World::new(dt).unwrap();
    if let Some(p) = wake {
        w.set_wake(p).unwrap();
    }
    w.add_fish(FishParams::default(), Pose2::default()).unwrap();
    let mut pilot = Pilot::new(default_speed_table().unwrap(), dt).unwrap();
    pilot.command(freq, 0.0).unwrap();
    for _ in 0..(secs / dt).round() as u64 {
        w.set_targets(0, pilot.tick()).unwrap();
        w.step().unwrap();
    }
    w
}

#[test]
fn a_swimming_fish_sheds_two_vortices_per_tail_beat() {
    let f = 2.5;
    let w4 = swim(f, 4.0, Some(WakeParams::default()));
    let w8 = swim(f, 8.0, Some(WakeParams::default()));
    let wake = w8.wake().unwrap();
    // Two extremes per beat: 2 f per second once the gait is established.
    let shed = wake.shed_count(0) - w4.wake().unwrap().shed_count(0);
    assert!((shed as i64 - (2.0 * f * 4.0) as i64).abs() <= 1, "{shed}");
    // The ring buffer holds at most `capacity` of them.
    assert_eq!(wake.len(), WakeParams::default().capacity);
    // Alternating signs along the street, a thrust wake: the vortices on
    // the fish's left (+y, heading +x) are clockwise.
    let mut left = 0;
    for v in wake.vortices() {
        if v.age < 1.0 && v.position[1].abs() > 0.01 {
            assert!(
                v.position[1] * v.initial_circulation < 0.0,
                "{v:?} is on the wrong row"
            );
            left += usize::from(v.position[1] > 0.0);
        }
    }
    assert!(left >= 2, "{left}");
}

#[test]
fn the_wake_off_by_default_and_a_lone_fish_does_not_feel_its_own() {
    // No [wake]: the scenario has none, so the golden outputs stand.
    let s = Scenario::single(Kind::Swim, 2.5, 0.0, 3.0);
    assert!(s.wake.is_none() && s.energy.is_none());
    let a = run(&s, &mut Quiet).unwrap();
    // A lone fish with the wake on (not self-induced) swims bit for bit
    // as without it: the other fish's vortices are the only ones it feels.
    let mut sw = s.clone();
    sw.wake = Some(WakeParams::default());
    let b = run(&sw, &mut Quiet).unwrap();
    assert_eq!(
        serde_json::to_string(&a.frames).unwrap(),
        serde_json::to_string(&b.frames).unwrap()
    );
    // Self-induced, it does feel it.
    sw.wake = Some(WakeParams {
        self_induced: true,
        ..WakeParams::default()
    });
    let c = run(&sw, &mut Quiet).unwrap();
    assert_ne!(a.frames.last().unwrap(), c.frames.last().unwrap());
}

#[test]
fn a_servo_held_still_does_no_work() {
    // Targets 0, fish at rest in still water: no joint speed, no power.
    let mut w = World::new(1e-3).unwrap();
    w.add_fish(FishParams::default(), Pose2::default()).unwrap();
    w.run_steps(500).unwrap();
    let f = &w.fish()[0];
    assert_eq!(f.work(), [0.0; 3]);
    assert_eq!(f.positive_work(), [0.0; 3]);
    assert_eq!(f.power(), [0.0; 3]);
}

/// One fish swimming at `freq` with step `dt`: settles 3 s, then returns
/// (the world's work over the next `beats` beats, sum of
/// tau_k (theta_{k+1} - theta_k) over them from the public angles and
/// torques, the rectangle rule of tau_k theta'_k).
fn work_three_ways(freq: f64, dt: f64, beats: f64) -> (f64, f64, f64) {
    let mut w = World::new(dt).unwrap();
    w.add_fish(FishParams::default(), Pose2::default()).unwrap();
    let mut pilot = Pilot::new(default_speed_table().unwrap(), dt).unwrap();
    pilot.command(freq, 0.0).unwrap();
    for _ in 0..(3.0 / dt).round() as u64 {
        w.set_targets(0, pilot.tick()).unwrap();
        w.step().unwrap();
    }
    // After a step, angles(), torques() and joint_speeds() are those of
    // that step's start; work() counts up to that start.
    let sum = |v: [f64; 3]| v.iter().sum::<f64>();
    let w0 = sum(w.fish()[0].work());
    let f = &w.fish()[0];
    let mut last = (f.angles(), f.torques(), f.joint_speeds());
    let (mut by_angles, mut by_speeds) = (0.0, 0.0);
    for _ in 0..(beats / freq / dt).round() as u64 {
        w.set_targets(0, pilot.tick()).unwrap();
        w.step().unwrap();
        let f = &w.fish()[0];
        let (theta, tau, omega) = (f.angles(), f.torques(), f.joint_speeds());
        for (j, th) in theta.iter().enumerate() {
            by_angles += last.1[j] * (th - last.0[j]);
            by_speeds += last.1[j] * last.2[j] * dt;
        }
        last = (theta, tau, omega);
    }
    (sum(w.fish()[0].work()) - w0, by_angles, by_speeds)
}

#[test]
fn servo_work_is_torque_times_angle_and_converges_in_dt() {
    let (w1, a1, s1) = work_three_ways(2.0, 1e-3, 10.0);
    // Bookkeeping and sign: the world's work is sum tau_k delta theta_k.
    assert!((w1 - a1).abs() <= 1e-9 * a1.abs(), "{w1} vs {a1}");
    assert!(w1 > 0.0, "a swimming fish does work on the water");
    // First order in dt, from above; the rectangle rule of tau theta'
    // converges from below to the same limit (docs/wake.md).
    let (w2, _, s2) = work_three_ways(2.0, 5e-4, 10.0);
    assert!(w1 > w2 && s1 < s2, "{w1} {w2} {s1} {s2}");
    let limit = 2.0 * w2 - w1;
    assert!((w1 - limit).abs() < 0.03 * limit, "{w1} vs {limit}");
    assert!(
        (2.0 * s2 - s1 - limit).abs() < 0.01 * limit,
        "{s1} {s2} {limit}"
    );
}

#[test]
fn positive_work_bounds_net_work() {
    let dt = 1e-3;
    let mut w = World::new(dt).unwrap();
    w.add_fish(FishParams::default(), Pose2::default()).unwrap();
    let mut pilot = Pilot::new(default_speed_table().unwrap(), dt).unwrap();
    pilot.command(2.5, 0.0).unwrap();
    for _ in 0..4000 {
        w.set_targets(0, pilot.tick()).unwrap();
        w.step().unwrap();
    }
    let f = &w.fish()[0];
    for j in 0..3 {
        assert!(f.positive_work()[j] >= f.work()[j], "{j}");
        assert!(f.positive_work()[j] > 0.0, "{j}");
    }
}

#[test]
fn a_swim_run_with_energy_reports_its_cost_of_transport() {
    let mut s = Scenario::single(Kind::Swim, 2.5, 0.0, 6.0);
    s.energy = Some(EnergyParams { settle: 3.0 });
    let out = run(&s, &mut Quiet).unwrap();
    let e = out.summary.energy.as_ref().expect("energy summary");
    assert_eq!(e.len(), 1);
    let e = e[0];
    assert!((e.interval_s - 3.0).abs() < 0.05, "{e:?}");
    // About 0.39 m/s for 3 s.
    assert!((1.0..1.3).contains(&e.distance_m), "{e:?}");
    assert!(e.mean_positive_power_w >= e.mean_power_w && e.mean_power_w > 0.0);
    let cot = e.cost_of_transport_j_m.unwrap();
    assert!((cot - e.positive_work_j / e.distance_m).abs() < 1e-12);
    let m = FishParams::default().body.total_mass();
    assert!((e.cost_of_transport.unwrap() - cot / (m * 9.806_65)).abs() < 1e-12);
    // One energy sample per frame.
    let rec = out.energy.as_ref().unwrap();
    assert_eq!(rec.frames.len(), out.frames.len());
    // The energy record changes nothing else: the frames are those of the
    // run without it.
    let plain = run(&Scenario::single(Kind::Swim, 2.5, 0.0, 6.0), &mut Quiet).unwrap();
    assert_eq!(plain.frames, out.frames);
    assert!(plain.summary.energy.is_none() && plain.energy.is_none());
}

#[test]
fn energy_is_refused_where_it_would_be_ignored_or_wrong() {
    let mut s = Scenario::single(Kind::Swim, 2.5, 0.0, 6.0);
    s.energy = Some(EnergyParams { settle: 6.0 });
    assert!(matches!(s.validate(), Err(SimError::Parameter { .. })));
    s.energy = Some(EnergyParams { settle: f64::NAN });
    assert!(s.validate().is_err());
    let mut o = Scenario::obstacle(Default::default(), 1);
    o.energy = Some(EnergyParams::default());
    assert!(o.validate().is_err());
}

/// The coarse sweep of the integration test: 4 distances x 8 lags.
fn coarse() -> Scenario {
    let pm = PhaseMatchingScenario {
        distances: vec![1.3, 1.4, 1.5, 1.6],
        phases: 8,
        periods: 6,
        ..PhaseMatchingScenario::default()
    };
    Scenario::phase_matching(pm, 6.0)
}

#[test]
fn the_optimal_lag_grows_linearly_with_distance_at_the_wake_wavenumber() {
    let out = run(&coarse(), &mut Quiet).unwrap();
    let p = out.summary.phase_matching.clone().unwrap();
    assert_eq!(p.rows.len(), 4);
    // Stated thresholds (docs/wake.md): positive slope, R^2 > 0.9, within
    // 30 % of 2 pi f / U_wake.
    assert!(p.slope_rad_per_m > 0.0, "{p:?}");
    assert!(p.r_squared > 0.9, "R^2 = {}", p.r_squared);
    assert!(
        (0.7..1.3).contains(&p.slope_ratio),
        "slope {} vs 2 pi f / U_wake {}",
        p.slope_rad_per_m,
        p.predicted_slope_rad_per_m
    );
    // The follower saves power at its best lag, and the lag matters.
    for r in &p.rows {
        assert!(r.relative_min_power < 1.0, "{r:?}");
        assert!(r.modulation > 0.005, "{r:?}");
    }
    // Deterministic, whatever the number of threads.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run(&coarse(), &mut Quiet).unwrap());
    assert_eq!(
        serde_json::to_string(&out.summary).unwrap(),
        serde_json::to_string(&one.summary).unwrap()
    );
}

/// Beside the leader's street (G = 0.31 BL, the paper's offset) this 2-D
/// point-vortex wake loses the phase relation: the periodic part of a
/// vortex street's field decays as exp(-2 pi y / lambda) off the street
/// (lambda / 2 pi = 0.025 m here), so the follower's power no longer
/// depends on the lag through the travelling wake (docs/wake.md, "Beside
/// the street"). Pinned so that the documented departure stays true.
#[test]
fn beside_the_street_the_optimal_lag_no_longer_travels_with_the_wake() {
    let mut s = coarse();
    s.phase_matching.as_mut().unwrap().lateral = 0.31;
    let out = run(&s, &mut Quiet).unwrap();
    let p = out.summary.phase_matching.clone().unwrap();
    assert_eq!(p.lateral_bl, 0.31);
    assert_eq!(p.rows.len(), 4);
    // In line the same grid gives b / (2 pi f / U_wake) in (0.7, 1.3)
    // (the test above); here at most 0.3 in size.
    assert!(
        p.slope_ratio.abs() < 0.3,
        "slope {} rad/m vs 2 pi f / U_wake {}",
        p.slope_rad_per_m,
        p.predicted_slope_rad_per_m
    );
    // The optimal lags stay within 1 rad of each other (in line they span
    // more than 4 rad over these 0.12 m).
    let lags: Vec<f64> = p
        .rows
        .iter()
        .map(|r| r.optimal_phase_unwrapped_rad)
        .collect();
    let span = lags.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - lags.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(span < 1.0, "{lags:?}");
}

#[test]
fn the_shipped_phase_matching_scenario_parses_and_bad_values_name_their_line() {
    let s = Scenario::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/phase_matching.toml"
    ))
    .unwrap();
    assert_eq!(s.kind, Kind::PhaseMatching);
    assert_eq!(s.wake, Some(WakeParams::default()));
    // The offset sweep: the same grid and wake, the follower 0.31 BL aside.
    let o = Scenario::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/phase_matching_offset.toml"
    ))
    .unwrap();
    let (pm, po) = (
        s.phase_matching.clone().unwrap(),
        o.phase_matching.clone().unwrap(),
    );
    assert_eq!(po.lateral, 0.31);
    assert_eq!(pm.lateral, 0.0);
    assert_eq!(
        po,
        shoal_sim2d::phase_matching::PhaseMatchingScenario {
            lateral: 0.31,
            ..pm
        }
    );
    assert_eq!(o.wake, s.wake);
    let base = "kind = \"phase_matching\"\nduration = 8.0\n[wake]\n[phase_matching]\n";
    assert!(Scenario::from_toml_str(base, "ok.toml").is_ok());
    for (extra, line) in [
        ("freq = nan\n", 5),
        ("distances = [1.5, 1.2]\n", 5),
        ("phases = 1\n", 5),
        ("speed = -1.0\n", 5),
        ("lateral = -0.5\n", 5),
    ] {
        let text = format!("{base}{extra}");
        let e = Scenario::from_toml_str(&text, "pm.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&format!("pm.toml:{line}:")), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }
    for text in [
        "kind = \"phase_matching\"\nduration = 8.0\n",
        "kind = \"phase_matching\"\nduration = 8.0\n[wake]\ncore_radius = -1\n",
        "kind = \"phase_matching\"\nduration = 8.0\n[wake]\n[output]\nmcap = \"x.mcap\"\n",
        "kind = \"phase_matching\"\nduration = 2.0\n[wake]\n",
        "kind = \"swim\"\n[phase_matching]\n[[command]]\nt = 0\nfreq = 1\noffset = 0\n",
    ] {
        assert!(Scenario::from_toml_str(text, "bad.toml").is_err(), "{text}");
    }
}

#[test]
fn a_held_fish_stays_on_its_line_and_its_joints_move_as_their_speeds_say() {
    // hold_fish: the sting of the phase-matching sweep, in a 0.39 m/s
    // current. The head stays within a millimetre and 0.03 rad; the
    // links' speeds agree with their angle increments (a kinematic head
    // in rapier 0.36 halves them).
    let dt = 1e-3;
    let mut w = World::new(dt).unwrap();
    w.add_fish(FishParams::default(), Pose2::default()).unwrap();
    w.hold_fish(0).unwrap();
    w.set_current([-0.39, 0.0]).unwrap();
    let mut pilot = Pilot::new(default_speed_table().unwrap(), dt).unwrap();
    pilot.command(2.5, 0.0).unwrap();
    let mut last = w.fish()[0].angles();
    let mut worst: f64 = 0.0;
    for k in 0..5000 {
        w.set_targets(0, pilot.tick()).unwrap();
        w.step().unwrap();
        let (p, _) = w.fish_pose(0).unwrap();
        assert!(
            p.x.hypot(p.y) < 1e-3 && p.heading.abs() < 0.03,
            "{k}: {p:?}"
        );
        let f = &w.fish()[0];
        if k > 2000 {
            for (j, prev) in last.iter().enumerate() {
                let rate = (f.angles()[j] - prev) / dt;
                worst = worst.max((rate - f.joint_speeds()[j]).abs());
            }
        }
        last = f.angles();
    }
    assert!(worst < 0.1, "{worst} rad/s");
    // The current is bounded and finite, and it is the flow a fish feels
    // without a wake.
    assert!(w.set_current([f64::NAN, 0.0]).is_err());
    assert!(w.set_current([6.0, 0.0]).is_err());
    assert_eq!(w.flow_at(0, [0.0, 0.0]), [-0.39, 0.0]);
}

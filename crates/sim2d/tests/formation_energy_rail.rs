//! The thrust balance of the formation-energy comparison (issue 18, part 5;
//! docs/formation-energy.md, "Thrust balance: fish on a rail"): fish on a
//! rail in the flume keep their station by an amplitude scale. Tests that
//! can fail, at reduced resolution (2-3 seeds, 24-30 s runs, the flume
//! speed given).

use shoal_sim2d::formation_energy::{
    Balance, Controller, Estimate, FormationEnergyScenario, FormationEnergySummary, Group, Pattern,
    RailSettings, rail_speed,
};
use shoal_sim2d::{
    FishParams, Hold, Pose2, Quiet, Scenario, SimError, World, default_speed_table, run,
};

/// The free-swimming speed at 2.5 Hz (docs/formation-energy.md).
const FREE_SPEED: f64 = 0.3907;

fn model() -> Controller {
    Controller::Model {
        intercept_rad: -10.7,
        slope_rad_per_m: 37.78,
        pattern: Pattern::Ahead,
    }
}

fn rail() -> Balance {
    Balance::Rail(RailSettings::default())
}

fn reduced(
    groups: Vec<Group>,
    controllers: Vec<Controller>,
    seeds: usize,
    duration: f64,
    speed: f64,
) -> Scenario {
    let fe = FormationEnergyScenario {
        groups,
        controllers,
        seeds,
        speed: Some(speed),
        settle: duration - 8.0,
        balance: rail(),
        ..FormationEnergyScenario::default()
    };
    Scenario::formation_energy(fe, duration, 1)
}

fn summary(s: &Scenario) -> FormationEnergySummary {
    run(s, &mut Quiet)
        .unwrap()
        .summary
        .formation_energy
        .expect("formation_energy summary")
}

/// The paired differences a_k - b_k (replicate k has the same initial
/// phases in every group and controller) and their 95 % interval.
fn diff(a: &[f64], b: &[f64]) -> Estimate {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    Estimate::of(&d)
}

fn the_rail_speed() -> f64 {
    rail_speed(
        &FishParams::default(),
        &default_speed_table().unwrap(),
        2.5,
        1e-3,
    )
    .unwrap()
}

#[test]
fn a_solo_fish_holds_station_with_scale_one_at_its_rail_speed_and_needs_more_above() {
    // Two methods: the rail fish's self-propelled speed in still water at
    // scale 1, and the scale the PI settles at in the flume at that speed.
    let u = the_rail_speed();
    // The rail (no yaw, no lateral recoil) swims slower than the free fish
    // (measured 0.305 m/s against 0.391).
    assert!(u > 0.2 && u < 0.95 * FREE_SPEED, "{u}");
    let out = summary(&reduced(
        vec![Group::Solo],
        vec![Controller::Antiphase {}],
        3,
        24.0,
        u,
    ));
    let st = out.results[0].fish[0].station.as_ref().unwrap();
    // Measured 0.9999 +- 0.0107: within 0.03 of 1, the mean error within
    // 5 mm, every seed's RMS error below 10 mm.
    assert!(
        (st.amplitude_scale.mean - 1.0).abs() < 0.03,
        "{:?}",
        st.amplitude_scale
    );
    assert!(st.error_m.mean.abs() < 0.005, "{:?}", st.error_m);
    assert!(st.rms_error_max_m < 0.010, "{st:?}");
    // A faster flume needs a larger amplitude (5 % faster: measured 1.19;
    // 10 % faster: 1.35, the amplitude buys little speed), and the station
    // is still kept.
    let fast = summary(&reduced(
        vec![Group::Solo],
        vec![Controller::Antiphase {}],
        2,
        24.0,
        1.05 * u,
    ));
    let sf = fast.results[0].fish[0].station.as_ref().unwrap();
    assert!(
        sf.amplitude_scale.mean > 1.1 && sf.amplitude_scale.mean < 1.3,
        "{sf:?}"
    );
    assert!(sf.error_m.mean.abs() < 0.005, "{sf:?}");
    assert!(sf.rms_error_max_m < 0.010, "{sf:?}");
    // And it costs more per metre.
    assert!(
        fast.results[0].fish[0].cot_j_m.mean > out.results[0].fish[0].cot_j_m.mean,
        "{:?} vs {:?}",
        fast.results[0].fish[0].cot_j_m,
        out.results[0].fish[0].cot_j_m
    );
}

#[test]
fn in_this_wake_model_the_pair_follower_needs_more_amplitude_and_costs_more() {
    // The prediction was the opposite (a follower in the wake needs less
    // amplitude); the model's wake is the tails' vortices only, a jet with
    // no drag wake, so the follower swims into a headwind. This test checks
    // what the model shows (docs/formation-energy.md).
    let u = the_rail_speed();
    let out = summary(&reduced(
        vec![Group::Solo, Group::Pair],
        vec![Controller::Antiphase {}, model()],
        3,
        30.0,
        u,
    ));
    let solo = &out.get(Group::Solo, "antiphase").unwrap().fish[0];
    let solo_scale = &solo.station.as_ref().unwrap().amplitude_scale_per_seed;
    for c in ["antiphase", "model"] {
        let pair = out.get(Group::Pair, c).unwrap();
        let (lead, fol) = (&pair.fish[0], &pair.fish[1]);
        let (sl, sf) = (
            lead.station.as_ref().unwrap(),
            fol.station.as_ref().unwrap(),
        );
        // Station kept: mean error within 15 mm, RMS below 25 mm.
        for st in [sl, sf] {
            assert!(st.error_m.mean.abs() < 0.015, "{c}: {st:?}");
            assert!(st.rms_error_max_m < 0.025, "{c}: {st:?}");
        }
        // The leader barely feels the follower: scale within 0.05 of 1.
        assert!((sl.amplitude_scale.mean - 1.0).abs() < 0.05, "{c}: {sl:?}");
        // The follower: at least 0.2 more scale than the solo fish and a
        // higher cost of transport (paired intervals above 0).
        let ds = diff(&sf.amplitude_scale_per_seed, solo_scale);
        assert!(ds.lower() > 0.2, "{c}: scale difference {ds:?}");
        let dc = diff(&fol.cot_per_seed, &solo.cot_per_seed);
        assert!(dc.lower() > 0.0, "{c}: CoT difference {dc:?}");
        // In a headwind of the leader's wake (more than 10 mm/s).
        assert!(sf.wake_axial_m_s.mean < -0.010, "{c}: {sf:?}");
        assert!(sl.wake_axial_m_s.mean.abs() < 0.005, "{c}: {sl:?}");
    }
}

#[test]
fn the_rail_comparison_is_deterministic_for_any_thread_count_and_the_seed_matters() {
    let s = reduced(
        vec![Group::Pair],
        vec![Controller::Antiphase {}],
        2,
        12.0,
        0.3,
    );
    let a = summary(&s);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| summary(&s));
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&one).unwrap()
    );
    let st = a.results[0].fish[1].station.as_ref().unwrap();
    assert_ne!(
        st.amplitude_scale_per_seed[0],
        st.amplitude_scale_per_seed[1]
    );
    let mut s2 = s.clone();
    s2.seed = 2;
    let b = summary(&s2);
    assert_ne!(
        b.results[0].fish[1]
            .station
            .as_ref()
            .unwrap()
            .amplitude_scale_per_seed,
        st.amplitude_scale_per_seed
    );
    // Held fish report no station keeping.
    let mut held = s.clone();
    if let Some(fe) = held.formation_energy.as_mut() {
        fe.balance = Balance::Held;
    }
    assert!(summary(&held).results[0].fish[1].station.is_none());
}

#[test]
fn the_shipped_rail_scenario_parses_and_bad_rail_values_are_one_line_errors() {
    let s = Scenario::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/formation_energy_rail.toml"
    ))
    .unwrap();
    let fe = s.formation_energy.clone().unwrap();
    assert_eq!(fe.groups, vec![Group::Solo, Group::Pair, Group::Diamond]);
    assert_eq!(fe.balance, rail());
    assert_eq!(fe.speed, None);
    let base = "kind = \"formation_energy\"\nduration = 20.0\n[wake]\n[formation_energy]\n";
    let held = Scenario::from_toml_str(&format!("{base}balance = \"held\"\n"), "ok.toml").unwrap();
    assert_eq!(held.formation_energy.unwrap().balance, Balance::Held);
    let ok = format!("{base}balance = {{ rail = {{ kp = 2.0 }} }}\n");
    let r = Scenario::from_toml_str(&ok, "ok.toml").unwrap();
    assert_eq!(
        r.formation_energy.unwrap().balance,
        Balance::Rail(RailSettings {
            kp: 2.0,
            ..RailSettings::default()
        })
    );
    for rail in [
        "kp = -1.0",
        "ki = nan",
        "kp = 0.0, ki = 0.0",
        "release = 12.0",
        "command_period = 0.05",
        "command_period = 3.0",
        "scale_min = 0.0",
        "scale_max = 2.5",
        "camera_noise = 0.1",
        "colour = 1",
    ] {
        let text = format!("{base}balance = {{ rail = {{ {rail} }} }}\n");
        let e = Scenario::from_toml_str(&text, "fe.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("fe.toml:"), "{rail}: {e}");
        assert!(!e.contains('\n'), "{rail}: {e}");
    }
    let e = Scenario::from_toml_str(&format!("{base}balance = \"clamped\"\n"), "fe.toml")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("fe.toml:") && !e.contains('\n'), "{e}");
    // A step too long for the rail's explicit damping is a typed error of
    // the world (the scenario's dt, at most 5 ms, is always short enough).
    let mut w = World::new(0.008).unwrap();
    let i = w.add_fish(FishParams::default(), Pose2::default()).unwrap();
    assert!(matches!(
        w.hold_fish_as(i, Hold::Rail),
        Err(SimError::Parameter { .. })
    ));
    w.hold_fish_as(i, Hold::Clamped).unwrap();
}

#[test]
fn the_diamond_followers_beside_the_jets_need_less_amplitude_and_cost_less() {
    // Column 1 of the diamond swims half a step to the side of the fish
    // ahead, outside their jets, in a tailwind: there the prediction holds
    // (measured in the full scenario: scale 0.94-0.97, 6-10 % less cost of
    // transport than the solo fish under the model's lags).
    let u = the_rail_speed();
    let out = summary(&reduced(
        vec![Group::Solo, Group::Diamond],
        vec![model()],
        3,
        30.0,
        u,
    ));
    let solo = &out.get(Group::Solo, "model").unwrap().fish[0];
    let solo_scale = &solo.station.as_ref().unwrap().amplitude_scale_per_seed;
    for f in out
        .get(Group::Diamond, "model")
        .unwrap()
        .fish
        .iter()
        .filter(|f| f.column == 1)
    {
        let st = f.station.as_ref().unwrap();
        assert!(st.error_m.mean.abs() < 0.015, "{f:?}");
        assert!(st.rms_error_max_m < 0.025, "{f:?}");
        let ds = diff(&st.amplitude_scale_per_seed, solo_scale);
        // Measured at this resolution: -0.027 +- 0.008 (fish 4) and below.
        assert!(
            ds.upper() < -0.01,
            "fish {}: scale difference {ds:?}",
            f.fish
        );
        let dc = diff(&f.cot_per_seed, &solo.cot_per_seed);
        // At least 2 % below the solo fish (the full scenario: 6-10 %; at
        // this resolution fish 2: 6.7 +- 2.3 %, fish 3: 10.2 +- 1.7 %).
        assert!(
            dc.upper() < -0.02 * solo.cot_j_m.mean,
            "fish {}: CoT difference {dc:?}",
            f.fish
        );
        assert!(st.wake_axial_m_s.mean > 0.0, "{f:?}");
    }
}

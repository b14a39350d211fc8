//! Scenarios end to end at reduced size: obstacle physics (Table 6.1's
//! shape), the game in the loop (Table 6.3's quantities), determinism, and
//! the outputs (MCAP, PNG).

use shoal_sim2d::scenario::{CommandStep, ObstacleScenario};
use shoal_sim2d::{Kind, Quiet, Scenario, run};

fn pushers(number: u8, k: usize, tasks: usize) -> shoal_sim2d::RunOutput {
    let cfg = ObstacleScenario {
        number,
        fish: k.max(1),
        tasks,
        fixed_pushers: Some(k),
        ..Default::default()
    };
    let mut s = Scenario::obstacle(cfg, 11);
    s.dt = 2e-3;
    run(&s, &mut Quiet).unwrap()
}

#[test]
fn one_fish_cannot_remove_obstacle_1_three_always_can() {
    // Table 6.1: 0 % with n_C = 1, 100 % with n_C = 3 (obstacle 1).
    let one = pushers(1, 1, 2);
    assert_eq!(one.summary.success_rate, Some(0.0));
    let three = pushers(1, 3, 2);
    assert_eq!(three.summary.success_rate, Some(1.0));
    // The obstacle really moved into the feeding area.
    let last = three.frames.last().unwrap().obstacle.unwrap();
    assert!(last.x - 1.5 >= 0.15 - 1e-9);
}

#[test]
fn heavier_obstacle_takes_longer() {
    let a = pushers(1, 4, 1).summary.mean_task_time_s.unwrap();
    let c = pushers(3, 4, 1).summary.mean_task_time_s.unwrap();
    assert!(c > a, "{c} vs {a}");
}

#[test]
fn obstacle_game_runs_and_is_deterministic() {
    let cfg = ObstacleScenario {
        number: 1,
        fish: 3,
        tasks: 3,
        ..Default::default()
    };
    let mut s = Scenario::obstacle(cfg, 5);
    s.dt = 2e-3;
    let a = run(&s, &mut Quiet).unwrap();
    let b = run(&s, &mut Quiet).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.tasks.len(), 3);
    for t in &a.tasks {
        // Exactly one initiator; n_C counts it and its followers.
        assert!(t.initiator.is_some());
        assert!((1..=3).contains(&t.n_c));
        // Only the initiator's personality changed, by eq. (6.4).
        assert!(t.personalities.iter().all(|&p| p > 0.0 && p <= 1.0));
    }
    let first = &a.tasks[0];
    let i = first.initiator.unwrap();
    let expect = if first.success {
        0.9 + 0.5 * 0.1
    } else {
        0.5 * 0.1
    };
    assert!((first.personalities[i] - expect).abs() < 1e-12);
    for (j, &p) in first.personalities.iter().enumerate() {
        if j != i {
            assert_eq!(p, 0.5);
        }
    }
    // A different seed gives a different run.
    s.seed = 6;
    let c = run(&s, &mut Quiet).unwrap();
    assert_ne!(a.camera, c.camera);
}

#[test]
fn outputs_render_and_log() {
    let mut s = Scenario::single(Kind::Swim, 2.0, 0.0, 2.0);
    s.tank = Some(Default::default());
    s.command.push(CommandStep {
        t: 1.0,
        freq: 1.0,
        offset: -0.5,
    });
    let out = run(&s, &mut Quiet).unwrap();
    // Camera at 40 ms: 50 frames in 2 s.
    assert!(
        (49..=51).contains(&out.camera.len()),
        "{}",
        out.camera.len()
    );
    let png = shoal_sim2d::render::render_png(&out, 200.0).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
    let mcap = shoal_sim2d::log::write_mcap(&out, std::io::Cursor::new(Vec::new()))
        .unwrap()
        .into_inner();
    assert!(mcap.starts_with(b"\x89MCAP0\r\n"));
    let again = shoal_sim2d::log::write_mcap(
        &run(&s, &mut Quiet).unwrap(),
        std::io::Cursor::new(Vec::new()),
    )
    .unwrap()
    .into_inner();
    assert_eq!(mcap, again);
    // Two command events.
    assert_eq!(out.events.iter().filter(|e| e.kind == "command").count(), 2);
}

#[test]
fn tune_finds_a_reproducible_gait_and_a_loadable_table() {
    use shoal_sim2d::FishParams;
    use shoal_sim2d::tune::{TuneSettings, gait_speed, to_table, tune};
    let s = TuneSettings {
        freqs: vec![1.0, 2.5],
        particles: 4,
        iterations: 3,
        duration: 4.0,
        settle: 2.0,
        ..TuneSettings::default()
    };
    let p = FishParams::default();
    let rows = tune(&p, &s, &|_| {}).unwrap();
    assert_eq!(rows.len(), 2);
    for r in &rows {
        // APSO keeps the best: the per-iteration best never decreases.
        assert!(r.history.windows(2).all(|w| w[1] >= w[0]));
        // The reported speed is the simulator's speed of the reported gait.
        let x = [
            r.amplitudes[0],
            r.amplitudes[1],
            r.amplitudes[2],
            r.biases[0],
            r.biases[1],
        ];
        assert_eq!(gait_speed(&p, r.freq, &x, &s).unwrap(), r.speed);
        assert!(r.speed > 0.05);
    }
    let table = to_table(&rows).unwrap();
    let text = table.to_toml_string();
    let back = shoal_cpg::SpeedTable::<f64>::from_toml_str(&text).unwrap();
    assert_eq!(back.rows().len(), 2);
    // Same seed, same result, whatever the thread count.
    assert_eq!(tune(&p, &s, &|_| {}).unwrap(), rows);
}

#[test]
fn too_short_a_run_reports_no_speed_and_says_why() {
    // 3 s at 1 Hz: the speed is measured from t = 2 s over two beats, which
    // do not fit; the summary must not claim 0 cm/s.
    let mut s = Scenario::single(Kind::Swim, 1.0, 0.0, 3.0);
    s.dt = 2e-3;
    let out = run(&s, &mut Quiet).unwrap();
    assert_eq!(out.summary.speed_cm_s, None);
    assert!(
        out.events
            .iter()
            .any(|e| e.kind == "warning" && e.text.contains("too short"))
    );
    // Long enough: a positive speed and no warning.
    let mut s = Scenario::single(Kind::Swim, 1.0, 0.0, 8.0);
    s.dt = 2e-3;
    let out = run(&s, &mut Quiet).unwrap();
    assert!(out.summary.speed_cm_s.unwrap() > 5.0);
    assert!(out.events.iter().all(|e| e.kind != "warning"));
}

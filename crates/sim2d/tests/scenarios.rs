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
fn the_obstacle_run_is_shoal_controls_controller_in_the_tank() {
    // The host of the simulated task is shoal-control's ObstacleTask: its
    // own summary (what `shoal control --json` reports) has the run's
    // tasks, roles and personalities, and its events are the run's.
    let cfg = ObstacleScenario {
        number: 1,
        fish: 3,
        tasks: 2,
        ..Default::default()
    };
    let mut s = Scenario::obstacle(cfg, 5);
    s.dt = 2e-3;
    let out = run(&s, &mut Quiet).unwrap();
    let c = out.controller.as_ref().expect("controller summary");
    assert_eq!(c["controller"], "obstacle");
    assert_eq!(c["tasks_done"], 2);
    assert_eq!(c["state"], "finished");
    let tasks = c["tasks"].as_array().unwrap();
    for (t, ct) in out.tasks.iter().zip(tasks) {
        assert_eq!(ct["n_c"].as_u64().unwrap() as usize, t.n_c);
        assert_eq!(ct["success"].as_bool().unwrap(), t.success);
        // Addresses are indices + 1.
        let init = ct["initiator"].as_u64().map(|a| a as usize - 1);
        assert_eq!(init, t.initiator);
        let roles: Vec<&str> = ct["fish"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["role"].as_str().unwrap())
            .collect();
        assert_eq!(roles.iter().filter(|r| **r == "initiator").count(), 1);
        let c_players = roles
            .iter()
            .filter(|r| **r == "initiator" || **r == "follower")
            .count();
        assert_eq!(c_players, t.n_c);
    }
    for kind in ["task_start", "initiator", "task_end"] {
        assert_eq!(
            out.events.iter().filter(|e| e.kind == kind).count(),
            2,
            "{kind}"
        );
    }
    // The controller decides once per 40 ms camera frame: every initiation
    // is at a frame time, a multiple of 40 ms.
    for e in out.events.iter().filter(|e| e.kind == "initiator") {
        let k = e.t / 0.04;
        assert!((k - k.round()).abs() < 1e-6, "{}", e.t);
    }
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

#[test]
fn commands_travel_as_frames_only_when_they_change() {
    // A swim with two commands: two SET_GAIT frames on the radio, both
    // accepted by the fish's controller; the log has them on /link/tx.
    let mut s = Scenario::single(Kind::Swim, 2.0, 0.0, 3.0);
    s.dt = 2e-3;
    s.command.push(CommandStep {
        t: 1.5,
        freq: 1.0,
        offset: 0.3,
    });
    let out = run(&s, &mut Quiet).unwrap();
    let link = out.summary.link.unwrap();
    assert_eq!(link.commands_sent, 2, "{link:?}");
    assert_eq!(link.commands_accepted, 2, "{link:?}");
    assert_eq!(link.command_retries + link.commands_failed, 0, "{link:?}");
    assert_eq!(out.link_tx.len(), 2);
    // The fish swims with the command only after the frame arrived: at the
    // first logged frame nothing is in force, later the second command is.
    assert_eq!(out.frames[0].fish[0].command, (0.0, 0.0));
    let last = out.frames.last().unwrap().fish[0].command;
    assert!(
        (last.0 - 1.0).abs() < 1e-12 && (last.1 - 0.3).abs() < 1e-12,
        "{last:?}"
    );
    let mcap = shoal_sim2d::log::write_mcap(&out, std::io::Cursor::new(Vec::new()))
        .unwrap()
        .into_inner();
    let needle = b"/link/tx";
    assert!(mcap.windows(needle.len()).any(|w| w == needle));
    // Free-riders only: every fish is sent one STOP in the whole run (at the
    // first task's start), however many camera frames and task starts ask
    // for it again.
    let cfg = ObstacleScenario {
        number: 1,
        fish: 3,
        tasks: 2,
        time_limit: 2.0,
        fixed_pushers: Some(0),
        ..Default::default()
    };
    let mut s = Scenario::obstacle(cfg, 3);
    s.dt = 2e-3;
    let out = run(&s, &mut Quiet).unwrap();
    let link = out.summary.link.unwrap();
    assert_eq!(link.commands_sent, 3, "{link:?}");
    assert_eq!(link.commands_accepted, 3, "{link:?}");
    assert!(out.camera.len() > 100);
}

#[test]
fn the_radio_and_board_settings_are_validated_with_their_line() {
    let base = "kind = \"obstacle\"\n[obstacle]\nnumber = 1\nfish = 5\n";
    for (extra, line, word) in [
        // 1200 baud cannot carry 5 fish commanded every 40 ms.
        ("[radio]\nbaud = 1200\n", 6, "cannot carry"),
        ("[radio]\nloss = 1.0\n", 6, "loss"),
        ("[radio]\nbogus = 1\n", 6, "bogus"),
        ("[board]\ncontrol_period = 0.0005\n", 6, "control_period"),
        ("[board]\ncontrol_period = 0.0200005\n", 6, "microseconds"),
    ] {
        let text = format!("{base}{extra}");
        let e = Scenario::from_toml_str(&text, "r.toml")
            .expect_err(extra)
            .to_string();
        assert!(e.starts_with(&format!("r.toml:{line}:")), "{e}");
        assert!(e.contains(word), "{e}");
    }
    let e = Scenario::from_toml_str("kind = \"swim\"\ndt = 0.0010005\n", "d.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("d.toml:2:") && e.contains("microseconds"),
        "{e}"
    );
    // The defaults are a valid 115200 baud radio and the physics step.
    let s =
        Scenario::from_toml_str(&format!("{base}[radio]\nlatency = 0.005\n"), "r.toml").unwrap();
    assert_eq!(s.radio.unwrap().baud, 115_200);
}

#[test]
fn a_lossy_command_radio_is_retried_and_a_50_hz_board_holds_its_targets() {
    // Half the deliveries lost: the session retries until the fish
    // acknowledges; a 50 Hz board steps its CPG every 20 ms and the servos
    // hold the targets in between (logged every step here).
    let go = |board: &str| {
        let text = format!(
            "kind = \"swim\"\nseed = 4\nduration = 3.0\ndt = 0.002\nlog_period = 0.002\n\
             [radio]\nloss = 0.5\nlatency = 0.01\n{board}\
             [[command]]\nt = 0.0\nfreq = 2.0\noffset = 0.0\n"
        );
        run(
            &Scenario::from_toml_str(&text, "l.toml").unwrap(),
            &mut Quiet,
        )
        .unwrap()
    };
    let held = |out: &shoal_sim2d::RunOutput| {
        let f: Vec<_> = out.frames.iter().filter(|f| f.t > 1.5).collect();
        let same = f
            .windows(2)
            .filter(|w| w[0].fish[0].targets == w[1].fish[0].targets)
            .count();
        same as f64 / (f.len() - 1) as f64
    };
    let fast = go("");
    let slow = go("[board]\ncontrol_period = 0.02\n");
    for out in [&fast, &slow] {
        let link = out.summary.link.unwrap();
        assert_eq!(link.commands_sent, 1);
        assert_eq!(link.commands_accepted, 1, "{link:?}");
        assert!(link.frames_lost > 0, "{link:?}");
        assert_eq!(link.safe_states, 0);
        assert!(out.frames.last().unwrap().fish[0].com[0] > 0.2);
    }
    // 9 of 10 steps hold the target at 50 Hz; none at the physics step.
    assert!(held(&slow) > 0.85, "{}", held(&slow));
    assert!(held(&fast) < 0.05, "{}", held(&fast));
}

//! The shipped scenario files (`scenarios/control/`): each parses,
//! validates and builds its controller, and says what the thesis says.

use shoal_control::{
    CircleMode, CircleParams, ControlError, ControllerSpec, FormationParams, ObstacleParams,
    Scenario, SequenceParams,
};

fn path(name: &str) -> String {
    format!(
        "{}/../../scenarios/control/{name}",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn load(name: &str) -> Scenario {
    Scenario::load(path(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn every_shipped_file_builds_its_controller() {
    for (name, controller) in [
        ("goto.toml", "goto"),
        ("sequence_fig35.toml", "sequence"),
        ("circle.toml", "circle"),
        ("formation.toml", "formation"),
        ("obstacle.toml", "obstacle"),
    ] {
        let s = load(name);
        assert_eq!(s.controller.name(), controller, "{name}");
        let c = s.controller().unwrap();
        assert_eq!(c.name(), controller, "{name}");
        // Round trip through TOML.
        let t = s.to_toml().unwrap();
        assert_eq!(Scenario::from_toml_str(&t, name).unwrap(), s, "{name}");
    }
}

#[test]
fn the_files_are_the_thesis_experiments() {
    let s = load("sequence_fig35.toml");
    match &s.controller {
        ControllerSpec::Sequence(p) => assert_eq!(*p, SequenceParams::fig_3_5()),
        other => panic!("{other:?}"),
    }
    let s = load("circle.toml");
    match &s.controller {
        ControllerSpec::Circle(p) => assert_eq!(*p, CircleParams::fig_3_7b()),
        other => panic!("{other:?}"),
    }
    let s = load("formation.toml");
    match &s.controller {
        ControllerSpec::Formation(p) => {
            let d = FormationParams::default();
            assert_eq!(p.diamond, d.diamond);
            assert_eq!(p.freq, d.freq);
            // The start poses sit on the lanes.
            let lanes = p.lanes(&s.arena).unwrap();
            for (f, y) in s.fish.iter().zip(lanes) {
                assert_eq!(f.start.unwrap().y, y);
            }
        }
        other => panic!("{other:?}"),
    }
    let s = load("obstacle.toml");
    match &s.controller {
        ControllerSpec::Obstacle(p) => {
            // Section 6.3.3: N = 5, 100 tasks, 30 s, lambda = 0.9, s = 0.5;
            // the rest is the simulator's.
            assert_eq!(*p, ObstacleParams::default());
            assert_eq!(s.fish.len(), 5);
            assert!(s.fish.iter().all(|f| f.s == Some(0.5)));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn errors_name_the_file_and_line() {
    let text = std::fs::read_to_string(path("circle.toml")).unwrap();
    // An open-loop circle takes no radius: unknown key at its line.
    let bad = text.replace("x = -0.5 ", "radius = 0.5\nx = -0.5 ");
    let line = bad.lines().position(|l| l.starts_with("radius")).unwrap() + 1;
    let e = Scenario::from_toml_str(&bad, "circle.toml").unwrap_err();
    assert!(matches!(e, ControlError::Scenario { .. }));
    let msg = e.to_string();
    assert!(msg.starts_with(&format!("circle.toml:{line}:1:")), "{msg}");
    assert!(msg.contains("radius"), "{msg}");
    // Both modes at once.
    let both = format!(
        "{text}\n[controller.circle.mode.closed_loop]\ncentre = [1.5, 1.0]\nradius = 0.5\n"
    );
    let msg = Scenario::from_toml_str(&both, "circle.toml")
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("circle.toml:"), "{msg}");
    // An out-of-range value at its line.
    let bad = text.replace("duration = 30.0", "duration = -1.0");
    let line = bad.lines().position(|l| l.starts_with("duration")).unwrap() + 1;
    let msg = Scenario::from_toml_str(&bad, "circle.toml")
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with(&format!(
            "circle.toml:{line}:1: invalid `controller.circle.duration`"
        )),
        "{msg}"
    );
    // A closed loop circle that leaves the arena.
    let closed = text.replace(
        "[controller.circle.mode.open_loop]\nnu = 1.0                   # Hz\nx = -0.5                   # rad (< 0: left)",
        "[controller.circle.mode.closed_loop]\ncentre = [0.3, 1.0]\nradius = 0.5",
    );
    assert_ne!(closed, text);
    let msg = Scenario::from_toml_str(&closed, "c.toml")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("leaves"), "{msg}");
    let ok = closed.replace("centre = [0.3, 1.0]", "centre = [1.5, 1.0]");
    let s = Scenario::from_toml_str(&ok, "c.toml").unwrap();
    assert!(matches!(
        s.controller,
        ControllerSpec::Circle(CircleParams {
            mode: CircleMode::ClosedLoop(_),
            ..
        })
    ));
    // The obstacle's return_law without return_to_start is an error.
    let text = std::fs::read_to_string(path("obstacle.toml")).unwrap();
    let bad = format!("{text}\n[controller.obstacle.return_law]\nnu = 1.0\n");
    let msg = Scenario::from_toml_str(&bad, "o.toml")
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("return_law") && msg.contains("return_to_start"),
        "{msg}"
    );
    // Formation: the diamond must match the fish.
    let text = std::fs::read_to_string(path("formation.toml")).unwrap();
    let bad = text.replace("diamond = [2, 3, 2]", "diamond = [1, 2, 1]");
    let line = bad.lines().position(|l| l.starts_with("diamond")).unwrap() + 1;
    let msg = Scenario::from_toml_str(&bad, "f.toml")
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with(&format!("f.toml:{line}:1:")), "{msg}");
}

#[test]
fn a_scenario_drives_its_controller() {
    // The sequence of the shipped file, through the trait object.
    let s = load("sequence_fig35.toml");
    let mut c = s.controller().unwrap();
    let tel = shoal_control::Telemetry::default();
    let mut out = Vec::new();
    let mut commands = Vec::new();
    for k in 0..=400u64 {
        out.clear();
        let f = shoal_control::Frame {
            t_us: k * 40_000,
            ..Default::default()
        };
        let p = c.step(&f, &tel, &mut out);
        commands.push(out[0].command);
        if p == shoal_control::Progress::Done {
            break;
        }
    }
    assert_eq!(commands.len(), 401);
    assert_eq!(
        commands[100],
        shoal_control::Command::Gait { nu: 1.0, x: 0.0 }
    );
    assert_eq!(commands[400], shoal_control::Command::Stop);
    let ev = c.take_events();
    assert_eq!(ev.iter().filter(|e| e.kind == "command").count(), 4);
}

#[test]
fn the_formation_phase_link_must_suit_the_radio() {
    let text = std::fs::read_to_string(path("formation.toml")).unwrap();
    let per_fish = format!(
        "[radio]\nper_fish = [{}]\n",
        (1..=7)
            .map(|a| format!("{{ address = {a}, device = \"/dev/f{a}\" }}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let with = |link: &str, radio: &str| {
        let t = text.replace(
            "[controller.formation]\n",
            &format!("[controller.formation]\nphase_link = \"{link}\"\n"),
        );
        Scenario::from_toml_str(&format!("{t}\n{radio}"), "f.toml")
    };
    // The default: broadcast on a shared radio, nothing relayed.
    let s = load("formation.toml");
    assert!(!s.relay_phase(true).unwrap());
    assert!(s.relay_phase(false).is_err());
    let s = with("broadcast", "[radio]\nshared = \"/dev/r\"\n").unwrap();
    assert!(!s.relay_phase(true).unwrap());
    let s = with("relayed", &per_fish).unwrap();
    assert!(s.relay_phase(false).unwrap());
    let e = with("relayed", "[radio]\nshared = \"/dev/r\"\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("controller.formation.phase_link") && e.contains("twice"),
        "{e}"
    );
    let e = with("broadcast", &per_fish).unwrap_err().to_string();
    assert!(e.contains("do not hear each other"), "{e}");
    let e = with("shouted", "").unwrap_err().to_string();
    assert!(e.contains("shouted"), "{e}");
    // Other controllers never relay.
    assert!(!load("goto.toml").relay_phase(false).unwrap());
}

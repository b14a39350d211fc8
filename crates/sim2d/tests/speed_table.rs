//! The `speed_table` key of scenario files and the obstacle game's
//! `decision_time_unit` (validation with file and line, and their effect).

use shoal_sim2d::{Quiet, Scenario, run};

fn tmp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("shoal-sim2d-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SWIM: &str = "kind = \"swim\"\nduration = 6.0\ndt = 0.002\n";

#[test]
fn speed_table_is_relative_to_the_scenario_and_is_used() {
    let dir = tmp_dir("table");
    // The thesis table of shoal-cpg, written as a file next to the scenario.
    let text = shoal_cpg::SpeedTable::<f64>::thesis().to_toml_string();
    std::fs::write(dir.join("thesis_table.toml"), text).unwrap();
    let with = format!(
        "{SWIM}speed_table = \"thesis_table.toml\"\n\n[[command]]\nt = 0.0\nfreq = 1.0\noffset = 0.0\n"
    );
    let path = dir.join("swim.toml");
    std::fs::write(&path, &with).unwrap();
    let s = Scenario::load(path.to_str().unwrap()).unwrap();
    let resolved = s.speed_table.clone().unwrap();
    assert_eq!(
        std::path::Path::new(&resolved),
        dir.join("thesis_table.toml").as_path()
    );
    let without = format!("{SWIM}\n[[command]]\nt = 0.0\nfreq = 1.0\noffset = 0.0\n");
    let d = Scenario::from_toml_str(&without, "default.toml").unwrap();
    assert!(d.speed_table.is_none());
    // The default is the shipped simulator-tuned table; the file's gait
    // (larger amplitudes at 1 Hz) swims faster.
    let a = run(&s, &mut Quiet).unwrap().summary.speed_cm_s.unwrap();
    let b = run(&d, &mut Quiet).unwrap().summary.speed_cm_s.unwrap();
    assert!(a > b + 2.0, "{a} vs {b}");
    assert_eq!(
        d.load_speed_table().unwrap(),
        shoal_sim2d::default_speed_table().unwrap()
    );
    assert_eq!(
        s.load_speed_table().unwrap(),
        shoal_sim2d::SimTable::thesis()
    );
}

#[test]
fn bad_speed_table_names_file_and_line() {
    let dir = tmp_dir("bad");
    std::fs::write(dir.join("broken.toml"), "[[row]]\nfreq = 1.0\n").unwrap();
    for (table, what) in [("missing.toml", "missing.toml"), ("broken.toml", "broken")] {
        let text = format!(
            "{SWIM}speed_table = \"{table}\"\n[[command]]\nt = 0.0\nfreq = 1.0\noffset = 0.0\n"
        );
        let path = dir.join("s.toml");
        std::fs::write(&path, &text).unwrap();
        let p = path.to_str().unwrap();
        let e = Scenario::load(p).unwrap_err().to_string();
        assert!(e.starts_with(&format!("{p}:4:1:")), "{e}");
        assert!(e.contains("speed_table") && e.contains(what), "{e}");
    }
    let text =
        format!("{SWIM}speed_table = \" \"\n[[command]]\nt = 0.0\nfreq = 1.0\noffset = 0.0\n");
    let e = Scenario::from_toml_str(&text, "x.toml")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("x.toml:4:"), "{e}");
}

#[test]
fn decision_time_unit_is_validated_with_its_line() {
    let text = "kind = \"obstacle\"\n[obstacle]\nnumber = 1\ndecision_time_unit = -1.0\n";
    let e = Scenario::from_toml_str(text, "o.toml")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("o.toml:4:"), "{e}");
    assert!(e.contains("decision_time_unit"), "{e}");
    let ok = "kind = \"obstacle\"\n[obstacle]\nnumber = 1\ndecision_time_unit = 1.0\n";
    let s = Scenario::from_toml_str(ok, "o.toml").unwrap();
    assert_eq!(s.obstacle.unwrap().decision_time_unit, 1.0);
}

#[test]
fn initiators_appear_later_with_a_slower_decision_clock() {
    // Same seed, same draws of t_D: the initiation time scales with the unit
    // (the host decides once per 40 ms camera frame, so the fast clock's
    // initiation is a frame after the task's start).
    let first_initiation = |unit: f64| {
        let text = format!(
            "kind = \"obstacle\"\ndt = 0.002\n[obstacle]\nnumber = 1\nfish = 3\ntasks = 1\ndecision_time_unit = {unit}\n"
        );
        let s = Scenario::from_toml_str(&text, "o.toml").unwrap();
        let out = run(&s, &mut Quiet).unwrap();
        out.events
            .iter()
            .find(|e| e.kind == "initiator")
            .map(|e| e.t)
            .unwrap()
    };
    let (fast, slow) = (first_initiation(0.04), first_initiation(10.0));
    assert!(slow > 10.0 * fast, "{fast} vs {slow}");
}

//! Physical ranges of scenario files (issue 15): each out-of-range value is
//! an error naming the file, the line of the key and the range.

use shoal_sim2d::Scenario;

const COMMAND: &str = "[[command]]\nt = 0.0\nfreq = 1.0\noffset = 0.0\n";

fn err(text: &str) -> String {
    Scenario::from_toml_str(text, "s.toml")
        .expect_err("out of range")
        .to_string()
}

#[test]
fn a_huge_tank_is_an_error_naming_the_line_and_the_range() {
    let text = format!("kind = \"swim\"\n[tank]\nlength = 1e308\nwidth = 2.0\n{COMMAND}");
    let e = err(&text);
    assert!(e.starts_with("s.toml:3:"), "{e}");
    assert!(e.contains("[0.2, 1000]"), "{e}");
    let text = format!("kind = \"swim\"\n[tank]\nlength = 3.0\nwidth = 1e308\n{COMMAND}");
    let e = err(&text);
    assert!(e.starts_with("s.toml:4:"), "{e}");
}

#[test]
fn a_wall_thicker_than_the_tank_allows_is_an_error() {
    let text = format!("kind = \"swim\"\n[tank]\nlength = 3.0\nwidth = 2.0\nwall = 5\n{COMMAND}");
    let e = err(&text);
    assert!(e.starts_with("s.toml:5:"), "{e}");
    assert!(e.contains("wall"), "{e}");
    assert!(e.contains("(0, 0.5]"), "{e}");
}

#[test]
fn the_first_command_must_start_at_zero() {
    let text = "kind = \"swim\"\n[[command]]\nt = 5.0\nfreq = 1.0\noffset = 0.0\n";
    let e = err(text);
    assert!(e.starts_with("s.toml:3:"), "{e}");
    assert!(e.contains("t = 0"), "{e}");
}

#[test]
fn the_shipped_tanks_are_in_range() {
    for text in [
        format!("kind = \"swim\"\n[tank]\nlength = 3.0\nwidth = 2.0\nwall = 0.05\n{COMMAND}"),
        format!("kind = \"swim\"\n[tank]\nlength = 10.0\nwidth = 2.0\nwall = 0.05\n{COMMAND}"),
    ] {
        Scenario::from_toml_str(&text, "ok.toml").expect("in range");
    }
}

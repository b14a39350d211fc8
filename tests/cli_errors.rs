//! The command line's error contract: anything that does not parse is one
//! line on stderr and exit status 2, a runtime error exit status 1;
//! `--help` and `--version` succeed.

use std::process::Command;

fn shoal(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .output()
        .expect("run the shoal binary");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn unparsable_command_lines_are_one_line_and_exit_2() {
    for args in [
        &["bogus"][..],
        &["cpg", "linear", "--freq", "abc"],
        &["cpg", "foo"],
        &["cpg", "linear", "--frq", "1"],
        &["sim", "obstacle", "--freq", "1"],
        &["sim", "swim", "--fish", "3"],
    ] {
        let (code, _, err) = shoal(args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("shoal: error: "), "{args:?}: {err}");
    }
    let (_, _, err) = shoal(&["cpg", "linear", "--frq", "1"]);
    assert!(err.contains("--freq"), "names the similar option: {err}");
}

#[test]
fn help_and_version_succeed() {
    let (code, out, _) = shoal(&["--help"]);
    assert_eq!(code, Some(0));
    assert!(out.contains("Usage"));
    let (code, out, _) = shoal(&["--version"]);
    assert_eq!(code, Some(0));
    assert!(out.contains(env!("CARGO_PKG_VERSION")));
}

#[test]
fn a_closed_stdout_ends_quietly() {
    use std::io::Read;
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(["cpg", "linear", "--duration", "50", "--dt", "0.0001"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run the shoal binary");
    let mut stdout = child.stdout.take().expect("stdout");
    let mut first = [0u8; 64];
    stdout.read_exact(&mut first).expect("some CSV");
    drop(stdout); // the reader goes away, as `| head` does
    let out = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    // The CSV writer stops quietly (0); output through `println!` ends with
    // the SIGPIPE status (141) from the panic hook in main.rs.
    assert!(matches!(out.status.code(), Some(0 | 141)), "{err}");
}

#[test]
fn sizes_too_large_for_memory_are_one_line_errors_not_aborts() {
    // Each of these aborted on allocation (exit 134) or panicked on a
    // capacity overflow (exit 101) before the size limits.
    for args in [
        &["tune", "--particles", "1000000000000", "--quiet"][..],
        &["tune", "--particles", "18446744073709551615", "--quiet"],
        &["tune", "--iterations", "1000000000000", "--quiet"],
        &["tune", "--particles", "0", "--quiet"],
    ] {
        let (code, _, err) = shoal(args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains("must be in 1..="), "{args:?}: {err}");
    }
}

#[test]
fn a_list_in_clap_s_message_stays_on_the_one_line() {
    // clap puts missing required arguments and the members of a
    // conflicting group on indented lines after a line ending in ':'.
    let (code, _, err) = shoal(&["robot"]);
    assert_eq!(code, Some(2));
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("not provided: --port"), "{err}");
    let (code, _, err) = shoal(&["sim", "serve"]);
    assert_eq!(code, Some(2));
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("<SCENARIO>"), "{err}");
}

#[test]
fn runtime_errors_exit_1_and_usage_errors_exit_2() {
    // A file that cannot be read is a runtime error.
    let (code, _, err) = shoal(&["sim", "run", "/nonexistent/scenario.toml"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.starts_with("shoal: error: "), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    // An output path that cannot be written is one too.
    let (code, _, err) = shoal(&[
        "sim",
        "swim",
        "--duration",
        "0.1",
        "--quiet",
        "--mcap",
        "/nonexistent/dir/x.mcap",
    ]);
    assert_eq!(code, Some(1), "{err}");
    // A bad value is a usage error, whether clap or shoal finds it.
    let (code, _, err) = shoal(&["sim", "formation", "--bits", "17"]);
    assert_eq!(code, Some(2), "{err}");
    let (code, _, err) = shoal(&["sim", "swim", "--freq", "nan"]);
    assert_eq!(code, Some(2), "{err}");
}

#[test]
fn negative_numbers_after_a_space_are_values() {
    let (code, _, err) = shoal(&[
        "sim",
        "turn",
        "--offset",
        "-0.3",
        "--duration",
        "0.2",
        "--quiet",
    ]);
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn completions_and_man_page() {
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let (code, out, err) = shoal(&["completions", shell]);
        assert_eq!(code, Some(0), "{shell}: {err}");
        assert!(out.contains("sim") && out.contains("obstacle"), "{shell}");
    }
    let (code, _, _) = shoal(&["completions", "tcsh"]);
    assert_eq!(code, Some(2));
    let (code, out, err) = shoal(&["man"]);
    assert_eq!(code, Some(0), "{err}");
    // clap_mangen's roff: two lines defining the quote string, then the
    // title macro.
    let th = out
        .lines()
        .find(|l| !l.starts_with(".ie") && !l.starts_with(".el"));
    assert!(th.is_some_and(|l| l.starts_with(".TH shoal")), "{th:?}");
    assert!(out.contains("completions"));
}

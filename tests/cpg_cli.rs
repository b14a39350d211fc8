//! Acceptance checks of `shoal cpg` (issue 2, "Command line" and
//! "Acceptance"), run through the real binary.

use std::process::{Command, Output};

use shoal_cpg::dynamic::{DynCommand, Model, Schedule, simulate};
use shoal_cpg::{ModelSpec, TransitionLayer};

fn shoal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .output()
        .expect("run shoal")
}

fn parse_csv(text: &str) -> (String, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines.next().expect("header").to_string();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().expect("number"))
                .collect()
        })
        .collect();
    (header, rows)
}

const ACCEPTANCE: [&str; 13] = [
    "cpg",
    "linear",
    "--freq",
    "1.0",
    "--amplitudes",
    "0.5,0.5,0.5",
    "--biases=-0.7,-1.6",
    "--offsets",
    "0,0,0",
    "--duration",
    "5",
    "--dt",
    "0.001",
];

fn check_acceptance(model: &str) {
    let mut args = ACCEPTANCE;
    args[1] = model;
    let out = shoal(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (header, rows) = parse_csv(&String::from_utf8(out.stdout).unwrap());
    assert_eq!(header, "t,theta1,theta2,theta3");
    assert_eq!(rows.len(), 5001);
    assert_eq!(rows[0], vec![0.0; 4], "starts from the zero state");
    // Bit-identical to the library (and so to shoal.cpg.simulate).
    let cmd = DynCommand::new(1.0, vec![0.5; 3], vec![0.0; 3], vec![-0.7, -1.6]).unwrap();
    let sim = simulate(
        &Model::from(model.parse::<ModelSpec>().unwrap()),
        &Schedule::constant(cmd).unwrap(),
        5.0,
        0.001,
    )
    .unwrap();
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[0].to_bits(), sim.t[k].to_bits());
        for i in 0..3 {
            assert_eq!(
                row[i + 1].to_bits(),
                sim.row(k)[i].to_bits(),
                "row {k} joint {i}"
            );
        }
    }
    // And it is a CPG: after 5 s every joint swings with amplitude ~0.5.
    let last: Vec<f64> = rows[4000..].iter().map(|r| r[1]).collect();
    let max = last.iter().cloned().fold(f64::MIN, f64::max);
    assert!(
        (max - 0.5).abs() < 0.02,
        "max theta1 in the last second {max}"
    );
}

#[test]
fn acceptance_linear() {
    check_acceptance("linear");
}

#[test]
fn acceptance_ijspeert() {
    check_acceptance("ijspeert");
}

#[test]
fn space_separated_negative_lists_and_rk4() {
    let out = shoal(&[
        "cpg",
        "linear",
        "--method",
        "rk4",
        "--amplitudes",
        "0.5,0.5",
        "--biases",
        "-0.7",
        "--offsets",
        "0,0",
        "--duration",
        "0.01",
        "--dt",
        "0.001",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (header, rows) = parse_csv(&String::from_utf8(out.stdout).unwrap());
    assert_eq!(header, "t,theta1,theta2");
    assert_eq!(rows.len(), 11);
}

fn assert_one_line_error(args: &[&str], needle: &str) {
    assert_one_line_error_code(args, needle, 2);
}

/// A runtime error (a file that cannot be read) exits with 1, a usage
/// error with 2.
fn assert_one_line_error_code(args: &[&str], needle: &str, code: i32) {
    let out = shoal(args);
    assert_eq!(out.status.code(), Some(code), "{args:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err:?}");
    assert!(err.contains(needle), "{err:?} should mention {needle:?}");
    assert!(out.stdout.is_empty());
}

#[test]
fn bad_input_exits_with_one_line() {
    assert_one_line_error(
        &["cpg", "linear", "--freq", "nan"],
        "frequency must be finite",
    );
    assert_one_line_error(&["cpg", "linear", "--dt", "0"], "dt must be positive");
    assert_one_line_error(&["cpg", "linear", "--dt", "-0.1"], "dt must be positive");
    assert_one_line_error(
        &["cpg", "linear", "--duration", "inf"],
        "duration must be finite",
    );
    assert_one_line_error(&["cpg", "linear", "--freq", "3.5"], "outside [0.5, 3]");
    assert_one_line_error(
        &[
            "cpg",
            "linear",
            "--amplitudes",
            "0.5,-0.5,0.5",
            "--biases=-0.7,-1.6",
            "--offsets",
            "0,0,0",
        ],
        "amplitude must be non-negative",
    );
    assert_one_line_error(
        &[
            "cpg",
            "linear",
            "--amplitudes",
            "0.5,0.5,0.5",
            "--biases=-0.7",
            "--offsets",
            "0,0,0",
        ],
        "expected 2 values, got 1",
    );
    assert_one_line_error(
        &["cpg", "linear", "--amplitudes", "0.5", "--offsets", "0"],
        "at least 2 joints",
    );
    assert_one_line_error(
        &["cpg", "linear", "--direction", "1.5"],
        "direction command X",
    );
    // Each model's subcommand has only its own constants and methods.
    assert_one_line_error(&["cpg", "ijspeert", "--alpha", "3"], "'--alpha'");
    assert_one_line_error(&["cpg", "linear", "--a-r", "3"], "'--a-r'");
    assert_one_line_error(&["cpg", "ijspeert", "--method", "exact"], "'--method'");
    assert_one_line_error(&["cpg", "--model", "linear"], "'--model'");
    assert_one_line_error_code(
        &["cpg", "linear", "--speed-table", "/nonexistent.toml"],
        "/nonexistent.toml",
        1,
    );
    assert_one_line_error_code(
        &["cpg", "ijspeert", "--schedule", "/nonexistent.toml"],
        "/nonexistent.toml",
        1,
    );
    // The schedule sets the commands: --freq beside it used to be ignored.
    assert_one_line_error(
        &[
            "cpg",
            "linear",
            "--schedule",
            "/nonexistent.toml",
            "--freq",
            "2",
        ],
        "--freq",
    );
    // So is --clamp or --speed-table beside a command the transition layer
    // does not build.
    for extra in [&["--clamp"][..], &["--speed-table", "t.toml"][..]] {
        let mut args = vec![
            "cpg",
            "linear",
            "--amplitudes",
            "0.5,0.5,0.5",
            "--biases=-0.7,-1.6",
        ];
        args.extend_from_slice(extra);
        assert_one_line_error(&args, extra[0]);
    }
}

#[test]
fn clamp_is_reported() {
    let out = shoal(&[
        "cpg",
        "linear",
        "--freq",
        "3.5",
        "--clamp",
        "--duration",
        "0.01",
    ]);
    assert!(out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("warning") && err.contains("3.5"), "{err}");
}

#[test]
fn help_documents_every_option() {
    let common = [
        "--freq",
        "--amplitudes",
        "--biases",
        "--offsets",
        "--direction",
        "--clamp",
        "--schedule",
        "--speed-table",
        "--duration",
        "--dt",
        "--output",
    ];
    for (model, own, foreign) in [
        (
            "linear",
            &["--method", "--alpha", "--beta", "--mu"][..],
            &["--a-r", "--a-x", "--coupling"][..],
        ),
        (
            "ijspeert",
            &["--a-r", "--a-x", "--coupling"][..],
            &["--method", "--alpha", "--mu"][..],
        ),
    ] {
        let out = shoal(&["cpg", model, "--help"]);
        assert!(out.status.success());
        let help = String::from_utf8(out.stdout).unwrap();
        for opt in common.iter().chain(own) {
            assert!(help.contains(opt), "cpg {model} --help lacks {opt}");
        }
        for opt in foreign {
            assert!(!help.contains(opt), "cpg {model} --help has {opt}");
        }
    }
    let out = shoal(&["cpg", "--help"]);
    let help = String::from_utf8(out.stdout).unwrap();
    assert!(help.contains("linear") && help.contains("ijspeert") && help.contains("demo"));
}

#[test]
fn schedule_file_through_the_transition_layer() {
    let dir = std::env::temp_dir().join(format!("shoal-cpg-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sched.toml");
    std::fs::write(
        &path,
        "[[command]]\nt = 0.0\nfreq = 2.5\n\n[[command]]\nt = 0.5\nfreq = 1.0\ndirection = -0.3\n\n\
         [[command]]\nt = 1.0\nfreq = 1.0\namplitudes = [0.5, 0.5, 0.5]\nbiases = [-0.7, -1.6]\noffsets = [0.1, 0.0, 0.0]\n",
    )
    .unwrap();
    let csv = dir.join("out.csv");
    let out = shoal(&[
        "cpg",
        "linear",
        "--schedule",
        path.to_str().unwrap(),
        "--duration",
        "1.5",
        "--dt",
        "0.001",
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stdout.is_empty());
    let (_, rows) = parse_csv(&std::fs::read_to_string(&csv).unwrap());
    let sched = Schedule::load(&path, &TransitionLayer::default()).unwrap();
    assert_eq!(sched.entries()[1].command.offsets, vec![-0.3, -0.3, 0.0]);
    let sim = simulate(&Model::linear(), &sched, 1.5, 0.001).unwrap();
    assert_eq!(rows.len(), sim.len());
    for (k, row) in rows.iter().enumerate() {
        for i in 0..3 {
            assert_eq!(row[i + 1].to_bits(), sim.row(k)[i].to_bits());
        }
    }
    // A bad schedule names the entry.
    std::fs::write(
        &path,
        "[[command]]\nt = 0.0\nfreq = 1.0\n[[command]]\nt = 1.0\nfreq = 9.0\n",
    )
    .unwrap();
    let out = shoal(&["cpg", "linear", "--schedule", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "a bad file is a runtime error");
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("schedule command 2") && err.contains("frequency"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn demo_prints_the_fig35_sequence_and_takes_no_other_option() {
    let out = shoal(&["cpg", "demo"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("Fig. 3.5 sequence"), "{text}");
    assert!(text.contains("continuity"), "{text}");
    // Other options used to be ignored with --demo; now they are errors.
    let out = shoal(&["cpg", "demo", "--freq", "nan"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--freq"), "{err}");
}

/// The subcommand and `--method` are the text form of shoal-cpg's
/// `ModelSpec` (the one the Python layer parses).
#[test]
fn subcommands_parse_into_the_model_spec() {
    use clap::Parser;
    use shoal::cli::{Cli, Command as Sub};
    for (args, text) in [
        (&["cpg", "linear"][..], Some("linear")),
        (
            &["cpg", "linear", "--method", "exact"][..],
            Some("linear:exact"),
        ),
        (
            &["cpg", "linear", "--method", "rk4"][..],
            Some("linear:rk4"),
        ),
        (&["cpg", "ijspeert"][..], Some("ijspeert:rk4")),
        (&["cpg", "demo"][..], None),
    ] {
        let cli =
            Cli::try_parse_from(std::iter::once("shoal").chain(args.iter().copied())).unwrap();
        let Some(Sub::Cpg(cpg)) = cli.command else {
            panic!("{args:?}")
        };
        let want = text.map(|t| t.parse::<ModelSpec>().unwrap());
        assert_eq!(cpg.model.spec(), want, "{args:?}");
    }
    assert!("ijspeert:exact".parse::<ModelSpec>().is_err());
}

//! Hardening (audit): every size and amount of work is checked against
//! `shoal_games::limits` before any allocation, as a typed error naming
//! the parameter and the limit; messages state the real value.

use shoal_games::GamesError;
use shoal_games::fermi::{FermiParams, RunLength, fermi_sweep};
use shoal_games::limits::*;
use shoal_games::obstacle::evolution::{Evolution, ThresholdSchedule, Trace};
use shoal_games::obstacle::montecarlo::{Control, check_sweep, grid, run_sweep};
use shoal_games::reactive::{ALLC, STFT, StageGame, TFT};

fn too_large(r: Result<impl std::fmt::Debug, GamesError>, name: &str, limit: u64) {
    match r {
        Err(GamesError::TooLarge {
            name: n, limit: l, ..
        }) => {
            assert!(n.contains(name), "{n} vs {name}");
            assert_eq!(l, limit);
        }
        other => panic!("expected TooLarge {name}: {other:?}"),
    }
}

#[test]
fn obstacle_sizes() {
    too_large(
        Evolution::new(MAX_FISH + 1, 0.5, 1.0, 10),
        "fish",
        MAX_FISH as u64,
    );
    too_large(
        Evolution::new(10, 0.5, 1.0, MAX_TASKS + 1),
        "tasks",
        MAX_TASKS,
    );
    too_large(
        Trace::try_with_capacity(4095, 1_000_000_000),
        "tasks x fish",
        MAX_TRACE_VALUES,
    );
    let ev = Evolution::new(4095, 0.5, 1.0, 1_000_000).unwrap();
    too_large(ev.check_trace(), "tasks x fish", MAX_TRACE_VALUES);
    let ev = Evolution::new(10, 0.5, 4.0, 10).unwrap();
    let one = std::slice::from_ref(&ev);
    too_large(
        run_sweep(one, MAX_RUNS + 1, 0, Control::default()),
        "runs",
        MAX_RUNS,
    );
    too_large(
        check_sweep(one, 1, Some(MAX_THREADS + 1)),
        "threads",
        MAX_THREADS as u64,
    );
    assert!(matches!(
        check_sweep(one, 1, Some(0)),
        Err(GamesError::OutOfRange {
            name: "threads",
            ..
        })
    ));
    let big = Evolution::new(10, 0.5, 4.0, MAX_TASKS).unwrap();
    too_large(
        check_sweep(std::slice::from_ref(&big), 1001, None),
        "total tasks",
        MAX_TOTAL_TASKS,
    );
    too_large(
        grid(&[2; 2000], &[0.5; 1000], &[0.5; 1000], 10, 10.0),
        "sweep points",
        MAX_POINTS as u64,
    );
    too_large(
        ThresholdSchedule::from_fn(u64::MAX, |_| 1.0),
        "tasks",
        MAX_TASKS,
    );
    assert!(check_sweep(one, 4, Some(2)).is_ok());
}

#[test]
fn schedules_with_empty_entries_are_malformed() {
    for s in ["1:1,", "1:1,,5:2", ",1:1"] {
        assert!(
            matches!(
                ThresholdSchedule::parse(s),
                Err(GamesError::MalformedSchedule(_))
            ),
            "{s}"
        );
    }
    assert!(ThresholdSchedule::parse("1:1, 5:2").is_ok());
}

#[test]
fn fermi_sizes_and_work() {
    let mut p = FermiParams::thesis(1.0);
    p.population = MAX_POPULATION + 1;
    too_large(p.validate(), "population", MAX_POPULATION as u64);
    for (rl, name) in [
        (RunLength::Fixed { games: 0 }, "fixed_games"),
        (RunLength::UntilAbsorbed { max_games: 0 }, "max_games"),
    ] {
        let p = FermiParams {
            run_length: rl,
            ..FermiParams::thesis(1.0)
        };
        assert!(matches!(p.validate(), Err(GamesError::OutOfRange { name: n, .. }) if n == name));
    }
    let p = FermiParams {
        run_length: RunLength::Fixed { games: u64::MAX },
        ..FermiParams::thesis(1.0)
    };
    too_large(p.validate(), "fixed_games", MAX_GAMES);
    let g = StageGame::thesis();
    let p = FermiParams {
        run_length: RunLength::Fixed { games: MAX_GAMES },
        ..FermiParams::thesis(1.0)
    };
    too_large(
        fermi_sweep(&g, &p, &[1.0; 10], 1000, 0, None, None),
        "total stage games",
        MAX_TOTAL_GAMES,
    );
    too_large(
        fermi_sweep(
            &g,
            &FermiParams::thesis(1.0),
            &[1.0],
            MAX_FERMI_RUNS + 1,
            0,
            None,
            None,
        ),
        "runs",
        MAX_FERMI_RUNS,
    );
}

#[test]
fn messages_state_the_real_value() {
    let e = StageGame::new(&[ALLC, TFT, STFT], 1.0, 2.0, 5).unwrap_err();
    assert_eq!(
        e.to_string(),
        "the stage game needs b > c > 0 (got b = 1, c = 2)"
    );
    let e = StageGame::thesis().matrix(-0.7).unwrap_err();
    assert!(e.to_string().starts_with("k = -0.7 is invalid"), "{e}");
    let ev = Evolution::new(5, 0.5, 2.0, 10).unwrap();
    assert_eq!(
        ev.clone().with_beta(-1.0).unwrap_err().to_string(),
        "beta = -1 is invalid: must be >= 0"
    );
    assert!(
        ev.clone()
            .with_beta(f64::NAN)
            .unwrap_err()
            .to_string()
            .starts_with("beta = NaN")
    );
    assert!(
        ev.with_beta(f64::INFINITY)
            .unwrap_err()
            .to_string()
            .starts_with("beta = inf")
    );
    let t = shoal_games::obstacle::fit::table_6_1();
    let e = shoal_games::obstacle::fit::fit_threshold(&t[0], f64::NAN).unwrap_err();
    assert!(e.to_string().starts_with("beta = NaN is invalid"), "{e}");
    let e = shoal_games::obstacle::fit::min_acceptable_beta(&t, f64::NAN, 1.0, 50.0).unwrap_err();
    assert!(e.to_string().starts_with("rmse_max = NaN"), "{e}");
    let r = shoal_games::Replicator::new(StageGame::thesis().matrix(0.5).unwrap()).unwrap();
    assert!(matches!(
        r.integrate(&[0.3, 0.3, 0.4], 1.0, 0.01, 0),
        Err(GamesError::OutOfRange { name: "every", .. })
    ));
}

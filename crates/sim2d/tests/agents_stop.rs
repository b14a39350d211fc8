//! The sweeps' stop checks (`*_until`, used by the Python bindings for
//! Ctrl-C): a stop that never fires gives the plain function's result bit
//! for bit; one that fires ends the sweep with an error, after at most the
//! runs already started.

use std::sync::atomic::{AtomicU64, Ordering};

use shoal_sim2d::Scenario;
use shoal_sim2d::SimError;
use shoal_sim2d::agents::leadership::{self, LeadershipSettings};
use shoal_sim2d::agents::states::{self, Space, SweepSettings};
use shoal_sim2d::agents::tank::{self, ShoalScenario};

fn small_states() -> SweepSettings {
    let mut s = SweepSettings::couzin2002(Space::Two, 2, 7);
    s.n = 10;
    s.delta_ro = vec![0.0, 2.0, 12.0];
    s.settle_steps = 40;
    s.measure_steps = 20;
    s
}

#[test]
fn states_until_without_a_stop_is_the_sweep() {
    let s = small_states();
    let a = states::sweep(&s, &|_| {}).unwrap();
    let b = states::sweep_until(&s, &|_| {}, &|| false).unwrap();
    assert_eq!(a, b);
    let h = states::hysteresis(&s, &|_| {}).unwrap();
    let g = states::hysteresis_until(&s, &|_| {}, &|| false).unwrap();
    assert_eq!(h, g);
}

#[test]
fn a_stop_ends_every_sweep_with_an_error() {
    let s = small_states();
    let runs = AtomicU64::new(0);
    let count = |k: u64| {
        runs.fetch_add(k, Ordering::Relaxed);
    };
    let e = states::sweep_until(&s, &count, &|| true).unwrap_err();
    assert!(matches!(e, SimError::Parameter { .. }), "{e}");
    assert_eq!(runs.load(Ordering::Relaxed), 0);
    assert!(states::hysteresis_until(&s, &count, &|| true).is_err());
    // Stopped after the first run's progress.
    let started = AtomicU64::new(0);
    let e = states::sweep_until(
        &s,
        &|k| {
            started.fetch_add(k, Ordering::Relaxed);
        },
        &|| started.load(Ordering::Relaxed) >= 1,
    );
    assert!(e.is_err());
    let mut l = LeadershipSettings::couzin2005(2, 3);
    l.sizes = vec![10];
    l.fractions = vec![0.0, 0.2];
    l.steps = 60;
    l.window = 20;
    let a = leadership::sweep(&l, &|_| {}).unwrap();
    assert_eq!(a, leadership::sweep_until(&l, &|_| {}, &|| false).unwrap());
    assert!(leadership::sweep_until(&l, &|_| {}, &|| true).is_err());
}

#[test]
fn tank_leadership_until_stops() {
    let sh = ShoalScenario {
        fish: 5,
        ..ShoalScenario::default()
    };
    let base = Scenario::shoal(sh, 0.5, 2);
    let a = tank::tank_leadership(&base, &[0, 1], 1, &|_| {}).unwrap();
    let b = tank::tank_leadership_until(&base, &[0, 1], 1, &|_| {}, &|| false).unwrap();
    assert_eq!(a, b);
    assert!(tank::tank_leadership_until(&base, &[0, 1], 1, &|_| {}, &|| true).is_err());
}

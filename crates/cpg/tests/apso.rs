//! APSO (issue item 7) on standard functions with known optima.

use rand::RngExt;
use shoal_cpg::apso::{Apso, ApsoError, Goal, stream};

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| (v - 1.0) * (v - 1.0)).sum()
}

fn rastrigin(x: &[f64]) -> f64 {
    10.0 * x.len() as f64
        + x.iter()
            .map(|v| v * v - 10.0 * (std::f64::consts::TAU * v).cos())
            .sum::<f64>()
}

#[test]
fn thesis_settings_and_history() {
    let apso = Apso::new(vec![(-5.0, 5.0); 5]);
    assert_eq!((apso.particles, apso.iterations, apso.repeats), (10, 12, 5));
    assert_eq!((apso.c1, apso.c2), (1.8, 2.0));
    assert!((apso.inertia(1) - 0.825).abs() < 1e-15);
    assert!(apso.inertia(12).abs() < 1e-15);
    let mut calls = 0;
    let r = apso
        .run(|x| {
            calls += 1;
            Ok::<_, ()>(-sphere(x))
        })
        .unwrap();
    assert_eq!(r.evaluations, 10 * 13 * 5);
    assert_eq!(calls, 650);
    assert_eq!(r.history.len(), 13);
    for w in r.history.windows(2) {
        assert!(w[1].best >= w[0].best, "best fitness is monotone");
        assert!(w[1].mean <= w[1].best + 1e-12);
    }
    assert_eq!(r.best_fitness, r.history[12].best);
    // Thesis-size swarm on a 5-D sphere: well inside the start region.
    assert!(r.best_fitness > -2.0, "{}", r.best_fitness);
}

#[test]
fn sphere_minimum() {
    let mut apso = Apso::new(vec![(-5.0, 5.0); 3]);
    apso.goal = Goal::Minimize;
    apso.iterations = 100;
    apso.repeats = 1;
    apso.seed = 7;
    let r = apso.run(|x| Ok::<_, ()>(sphere(x))).unwrap();
    assert!(r.best_fitness < 1e-6, "{}", r.best_fitness);
    for v in &r.best_position {
        assert!((v - 1.0).abs() < 1e-3);
    }
}

#[test]
fn rastrigin_global_basin() {
    // 2-D Rastrigin: global minimum 0 at the origin, the nearest local minima
    // have f ~ 0.995. 20 particles x 150 iterations find the global basin for
    // most seeds.
    let mut hits = 0;
    for seed in 0..10 {
        let mut apso = Apso::new(vec![(-5.12, 5.12); 2]);
        apso.goal = Goal::Minimize;
        apso.particles = 20;
        apso.iterations = 150;
        apso.repeats = 1;
        apso.seed = seed;
        let r = apso.run(|x| Ok::<_, ()>(rastrigin(x))).unwrap();
        if r.best_fitness < 0.5 {
            hits += 1;
        }
    }
    assert!(hits >= 7, "global basin found in {hits}/10 runs");
}

#[test]
fn noisy_fitness_is_averaged() {
    // A "robot" measurement: speed peaks at (0.4, -0.7), plus uniform noise.
    let mut noise = stream(99, 0, 0);
    let mut apso = Apso::new(vec![(0.0, 1.0), (-2.0, 0.0)]);
    apso.iterations = 30;
    apso.seed = 3;
    let r = apso
        .run(|x| {
            let f = 38.2 - 50.0 * ((x[0] - 0.4).powi(2) + (x[1] + 0.7).powi(2));
            Ok::<_, ()>(f + noise.random_range(-1.0..1.0))
        })
        .unwrap();
    assert!(
        (r.best_position[0] - 0.4).abs() < 0.1,
        "{:?}",
        r.best_position
    );
    assert!(
        (r.best_position[1] + 0.7).abs() < 0.1,
        "{:?}",
        r.best_position
    );
}

#[test]
fn seeded_and_reproducible() {
    let run = |seed| {
        let mut a = Apso::new(vec![(-3.0, 3.0); 2]);
        a.seed = seed;
        a.run(|x| Ok::<_, ()>(-sphere(x))).unwrap()
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5).history, run(6).history);
}

#[test]
fn errors_propagate() {
    let apso = Apso::new(vec![(0.0, 1.0)]);
    let mut n = 0;
    let r = apso.run(|_| {
        n += 1;
        if n == 17 {
            Err("robot fell over")
        } else {
            Ok(1.0)
        }
    });
    assert!(matches!(r, Err(ApsoError::Fitness("robot fell over"))));
    let r = apso.run(|_| Ok::<_, ()>(f64::NAN));
    assert!(matches!(r, Err(ApsoError::NonFinite { .. })));
    let bad = Apso::new(vec![(1.0, 0.0)]);
    assert!(matches!(
        bad.run(|_| Ok::<_, ()>(0.0)),
        Err(ApsoError::Settings(_))
    ));
    let mut bad = Apso::new(vec![(0.0, 1.0)]);
    bad.particles = 0;
    assert!(bad.run(|_| Ok::<_, ()>(0.0)).is_err());
    assert!(Apso::new(vec![]).validate().is_err());
    // Sizes that would abort on allocation are settings errors instead,
    // reported before the fitness is ever called.
    for (particles, iterations) in [(usize::MAX, 12), (1 << 40, 12), (10, usize::MAX)] {
        let mut big = Apso::new(vec![(0.0, 1.0)]);
        big.particles = particles;
        big.iterations = iterations;
        let r = big.run(|_| -> Result<f64, ()> { unreachable!("fitness called") });
        match r {
            Err(ApsoError::Settings(e)) => {
                assert!(e.to_string().contains("exceeds the limit"), "{e}")
            }
            other => panic!("{other:?}"),
        }
    }
}

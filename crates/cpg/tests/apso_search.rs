//! `Apso::search` (ask/tell) against `Apso::run`, and both against the
//! results of the implementation before the state machine existed (a
//! polynomial fitness, so no libm is involved: the values are exact).

use shoal_cpg::apso::{Apso, ApsoError, Goal};

fn fitness(x: &[f64]) -> f64 {
    let (a, b, c) = (x[0], x[1], x[2]);
    -(a - 0.3) * (a - 0.3) - 2.0 * (b - 1.1) * (b - 1.1) * (b + 0.5) + a * b * c - 0.25 * c * c
}

fn settings(goal: Goal) -> Apso {
    let mut a = Apso::new(vec![(-2.0, 2.0), (-1.0, 3.0), (0.0, 1.0)]);
    a.particles = 7;
    a.iterations = 9;
    a.repeats = 2;
    a.goal = goal;
    a.seed = 42;
    a
}

fn hex(s: &str) -> f64 {
    // "[-]0x1.<13 hex digits>p<exp>", as Python's float.hex prints.
    let (neg, s) = s.strip_prefix('-').map_or((false, s), |r| (true, r));
    let s = s.strip_prefix("0x1.").expect("normal number");
    let (mant, exp) = s.split_once('p').expect("exponent");
    let m = u64::from_str_radix(mant, 16).expect("mantissa");
    let e: i64 = exp.parse().expect("exponent");
    let bits = (((e + 1023) as u64) << 52) | m;
    let v = f64::from_bits(bits);
    if neg { -v } else { v }
}

/// Printed by the previous `Apso::run` (commit b1af05f) through the Python
/// binding with the same fitness and settings.
#[test]
fn run_matches_the_previous_implementation_bit_for_bit() {
    let r = settings(Goal::Maximize)
        .run(|x| Ok::<_, ()>(fitness(x)))
        .unwrap();
    let pos = [
        "0x1.0381728596431p-4",
        "-0x1.0000000000000p+0",
        "0x1.ff1e5d0a5a00fp-2",
    ];
    assert_eq!(r.best_position, pos.map(hex).to_vec());
    assert_eq!(
        r.best_fitness.to_bits(),
        hex("0x1.10a5555bd1e71p+2").to_bits()
    );
    assert_eq!((r.best_iteration, r.evaluations), (9, 140));
    let best = [
        "0x1.efb6763d75fa4p+0",
        "0x1.f11bd7872ee72p+1",
        "0x1.0411ce5e496cep+2",
        "0x1.0a52c904fcaf5p+2",
        "0x1.0a52c904fcaf5p+2",
        "0x1.0c6e551d112c2p+2",
        "0x1.0dc3ae198d84cp+2",
        "0x1.0f9c3c5e916c2p+2",
        "0x1.1080990811010p+2",
        "0x1.10a5555bd1e71p+2",
    ];
    let mean = [
        "-0x1.cd946209c5c7fp+1",
        "0x1.b86ee6abeb035p-1",
        "0x1.58eb354d82056p+1",
        "0x1.3cb450848191bp+1",
        "0x1.43f6a13371f85p+1",
        "0x1.6d1f93cdb7d00p+1",
        "0x1.b6ff8b2399663p+1",
        "0x1.0d1c6ea7f9500p+2",
        "0x1.0f3d06785889fp+2",
        "0x1.0ffc0915e2c4fp+2",
    ];
    for (h, (b, m)) in r.history.iter().zip(best.iter().zip(mean.iter())) {
        assert_eq!(
            h.best.to_bits(),
            hex(b).to_bits(),
            "best at {}",
            h.iteration
        );
        assert_eq!(
            h.mean.to_bits(),
            hex(m).to_bits(),
            "mean at {}",
            h.iteration
        );
    }

    let r = settings(Goal::Minimize)
        .run(|x| Ok::<_, ()>(fitness(x)))
        .unwrap();
    let pos = [
        "-0x1.0000000000000p+1",
        "0x1.8000000000000p+1",
        "0x1.0000000000000p+0",
    ];
    assert_eq!(r.best_position, pos.map(hex).to_vec());
    assert_eq!(
        r.best_fitness.to_bits(),
        hex("-0x1.267ae147ae148p+5").to_bits()
    );
    assert_eq!((r.best_iteration, r.evaluations), (2, 140));
}

#[test]
fn search_measured_a_swarm_at_a_time_equals_run() {
    for goal in [Goal::Maximize, Goal::Minimize] {
        let a = settings(goal);
        let want = a.run(|x| Ok::<_, ()>(fitness(x))).unwrap();
        let mut s = a.search().unwrap();
        let mut iterations = 0;
        while let Some(x) = s.positions() {
            assert_eq!(s.iteration(), iterations);
            // Measured "in parallel": all particles, then laid out
            // particle-major with the repeats.
            let m: Vec<f64> = x
                .chunks_exact(3)
                .flat_map(|p| std::iter::repeat_n(fitness(p), 2))
                .collect();
            s.tell(&m).unwrap();
            iterations += 1;
        }
        assert_eq!(iterations, 10);
        assert_eq!(s.result().unwrap(), want);
    }
}

#[test]
fn tell_rejects_wrong_counts_non_finite_values_and_a_finished_search() {
    let a = settings(Goal::Maximize);
    let mut s = a.search().unwrap();
    assert!(s.result().is_none());
    assert!(matches!(s.tell(&[1.0; 13]), Err(ApsoError::Settings(_))));
    let mut m = vec![1.0; 14];
    m[5] = f64::NAN;
    match s.tell(&m) {
        Err(ApsoError::NonFinite { position, value }) => {
            assert!(value.is_nan());
            assert_eq!(position.as_slice(), &s.positions().unwrap()[6..9]);
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    // A rejected measurement leaves the search where it was.
    assert_eq!(s.iteration(), 0);
    for _ in 0..10 {
        s.tell(&[0.5; 14]).unwrap();
    }
    assert!(s.positions().is_none());
    assert!(matches!(s.tell(&[0.5; 14]), Err(ApsoError::Settings(_))));
    assert!(s.result().is_some());
}

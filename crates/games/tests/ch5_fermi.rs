//! Chapter 5, section 5.3: the Fermi process with co-evolving k.

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use shoal_games::GamesError;
use shoal_games::fermi::{
    FermiParams, RunLength, equal_counts, fermi_probability, fermi_sweep, k_update, run_once,
    thesis_etas,
};
use shoal_games::reactive::StageGame;

#[test]
fn per_agent_rules_eqs_5_15_to_5_17() {
    assert_eq!(fermi_probability(2.0, 3.0, 3.0), 0.5);
    let p = fermi_probability(2.0, 1.0, 1.5);
    assert!((p - 1.0 / (1.0 + (-1.0f64).exp())).abs() < 1e-15);
    assert!(fermi_probability(2.0, 0.0, 1000.0) == 1.0);
    assert!(shoal_games::fermi::imitates(2.0, 1.0, 1.5, 0.7));
    assert!(!shoal_games::fermi::imitates(2.0, 1.0, 1.5, 0.74));
    assert!(fermi_probability(2.0, 1000.0, 0.0) == 0.0);
    // k~ = k + 1 - eta n_cc / (2m), clamped.
    assert!((k_update(0.5, 10.0, 1.2, 5, 0.1, 1.5) - 0.3).abs() < 1e-15);
    assert_eq!(k_update(0.5, 10.0, 1.5, 5, 0.1, 1.5), 0.1);
    assert_eq!(k_update(0.5, 10.0, 3.0, 5, 0.1, 1.5), 0.1);
    assert_eq!(k_update(1.0, 0.0, 3.0, 5, 0.1, 1.5), 1.5);
    assert!((k_update(0.5, 4.0, 2.0, 5, 0.1, 1.5) - 0.7).abs() < 1e-15);
    assert_eq!(equal_counts(12, 3), vec![4, 4, 4]);
    assert_eq!(equal_counts(13, 3), vec![5, 4, 4]);
    let etas = thesis_etas();
    assert_eq!(etas.len(), 41);
    assert_eq!(etas[0], 1.0);
    assert_eq!(etas[40], 3.0);
    assert_eq!(etas[17], 1.85);
}

#[test]
fn invalid_parameters_are_typed_errors() {
    let g = StageGame::thesis();
    let mut p = FermiParams::thesis(2.0);
    p.population = 1;
    assert_eq!(p.validate(), Err(GamesError::PopulationTooSmall(1)));
    let mut p = FermiParams::thesis(2.0);
    p.k_min = 2.0;
    assert!(matches!(p.validate(), Err(GamesError::BadKBounds { .. })));
    let mut p = FermiParams::thesis(2.0);
    p.beta = f64::NAN;
    assert!(matches!(p.validate(), Err(GamesError::NonFinite(_))));
    let p = FermiParams::thesis(-1.0);
    assert!(p.validate().is_err());
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let p = FermiParams::thesis(2.0);
    assert!(run_once(&g, &p, &[4, 4], &mut rng).is_err());
    assert!(run_once(&g, &p, &[4, 4, 5], &mut rng).is_err());
    assert!(fermi_sweep(&g, &p, &[1.0], 0, 1, None, None).is_err());
}

#[test]
fn absorbed_populations_drive_k_to_its_bound() {
    let g = StageGame::thesis();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    // All ALLC: n_cc = 2m each game, k -> k_min for eta > 1, stays for eta = 1.
    let o = run_once(&g, &FermiParams::thesis(2.0), &[12, 0, 0], &mut rng).unwrap();
    assert!(o.absorbed && o.games == 0 && o.k == 0.1);
    let o = run_once(&g, &FermiParams::thesis(1.0), &[12, 0, 0], &mut rng).unwrap();
    assert_eq!(o.k, 0.5);
    // All STFT: n_cc = 0, k -> k_max.
    let o = run_once(&g, &FermiParams::thesis(3.0), &[0, 0, 12], &mut rng).unwrap();
    assert_eq!(o.k, 1.5);
    // The limit equals what a long fixed-length run reaches.
    let mut p = FermiParams::thesis(2.0);
    p.run_length = RunLength::Fixed { games: 100 };
    let o = run_once(&g, &p, &[12, 0, 0], &mut rng).unwrap();
    assert_eq!(o.k, 0.1);
    assert_eq!(o.games, 100);
}

/// With beta = 0 imitation is a fair coin, so each strategy's fixation
/// probability equals its initial share (a martingale): 1/3 each.
#[test]
fn neutral_drift_fixation_matches_initial_shares() {
    let g = StageGame::thesis();
    let mut p = FermiParams::thesis(2.0);
    p.beta = 0.0;
    let runs = 3000;
    let pts = fermi_sweep(&g, &p, &[2.0], runs, 42, None, None).unwrap();
    let sd = ((1.0 / 3.0) * (2.0 / 3.0) / runs as f64).sqrt();
    for s in &pts[0].shares {
        assert!((s - 1.0 / 3.0).abs() < 4.5 * sd, "{:?}", pts[0].shares);
    }
    assert_eq!(pts[0].absorbed, 1.0);
}

#[test]
fn sweep_is_bit_identical_for_any_thread_count() {
    let g = StageGame::thesis();
    let p = FermiParams::thesis(2.0);
    let etas = [1.0, 1.5, 2.6];
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| fermi_sweep(&g, &p, &etas, 300, 9, None, None).unwrap())
    };
    let one = run(1);
    let two = run(2);
    let three = run(3);
    assert_eq!(one, two);
    assert_eq!(one, three);
    // Shares sum to one; for eta > 1 every absorbed run ends at a bound and
    // the cooperative (ALLC + TFT) absorptions are exactly the k_min runs.
    for pt in &one {
        assert!((pt.shares.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(pt.eps_k + pt.frac_k_max <= 1.0 + 1e-12);
        if pt.eta > 1.0 {
            assert!((pt.eps_k + pt.frac_k_max - 1.0).abs() < 1e-12);
            assert!((pt.shares[0] + pt.shares[1] - pt.eps_k).abs() < 1e-12);
        }
    }
    // eta = 1: k can never decrease (n_cc <= 2m), so it never reaches k_min.
    assert_eq!(one[0].eps_k, 0.0);
    // Better learning gives more cooperation (Fig. 5.3).
    assert!(one[2].eps_k > one[1].eps_k);
    // A different seed gives different numbers.
    let other = fermi_sweep(&g, &p, &etas, 300, 10, None, None).unwrap();
    assert_ne!(one, other);
}

#[test]
fn progress_and_cancel() {
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
    let g = StageGame::thesis();
    let p = FermiParams::thesis(2.0);
    let done = AtomicU64::new(0);
    let cb = |n: u64| {
        done.fetch_add(n, Ordering::Relaxed);
    };
    fermi_sweep(&g, &p, &[1.5, 2.0], 50, 1, Some(&cb), None).unwrap();
    assert_eq!(done.load(Ordering::Relaxed), 100);
    let cancel = AtomicBool::new(true);
    assert_eq!(
        fermi_sweep(&g, &p, &[1.5], 50, 1, None, Some(&cancel)),
        Err(GamesError::Cancelled)
    );
}

/// The optimised run against a literal transcription of section 5.3.1
/// (same random stream, same draws): identical outcomes.
#[test]
fn run_matches_a_literal_reference_implementation() {
    use rand_xoshiro::rand_core::Rng;
    let g = StageGame::thesis();
    let a0 = g.base().clone();
    let ncc = g.ncc().clone();
    let below = |bits: u64, n: u64| ((bits & 0xFFFF_FFFF) * n) >> 32;
    for (seed, eta) in [(1u64, 1.3), (2, 1.85), (3, 2.6), (4, 1.0)] {
        let mut p = FermiParams::thesis(eta);
        p.run_length = RunLength::Fixed { games: 5000 };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let fast = run_once(&g, &p, &[4, 4, 4], &mut rng).unwrap();
        // Reference.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut strat: Vec<usize> = [0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2].to_vec();
        let mut k = p.k0;
        for _ in 0..5000 {
            let (r1, r2) = (rng.next_u64(), rng.next_u64());
            let a = below(r1, 12) as usize;
            let mut b = below(r1 >> 32, 11) as usize;
            if b >= a {
                b += 1;
            }
            let mut c = below(r2, 11) as usize;
            if c >= a {
                c += 1;
            }
            let mut d = below(r2 >> 32, 11) as usize;
            if d >= b {
                d += 1;
            }
            assert!(a != b && c != a && d != b);
            let (sa, sb, sc, sd) = (strat[a], strat[b], strat[c], strat[d]);
            let e_a = a0.get(sa, sc) - k * g.c() * ncc.get(sa, sc);
            let e_b = a0.get(sb, sd) - k * g.c() * ncc.get(sb, sd);
            let n_cc = ncc.get(sa, sc) + ncc.get(sb, sd);
            if sa != sb {
                let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                if u < fermi_probability(p.beta, e_a, e_b) {
                    strat[a] = sb;
                }
            }
            k = k_update(k, n_cc, p.eta, g.m(), p.k_min, p.k_max);
        }
        let counts: Vec<u32> = (0..3)
            .map(|s| strat.iter().filter(|&&x| x == s).count() as u32)
            .collect();
        assert_eq!(fast.counts, counts, "seed {seed}");
        assert!((fast.k - k).abs() < 1e-12, "seed {seed}: {} vs {k}", fast.k);
    }
}

/// Audit: the sweep's averages are exactly the averages of independent
/// `run_once` calls seeded by `stream_seed(seed, point, run)` (the blocked
/// reduction changes nothing and every run really uses its own stream).
#[test]
fn sweep_is_the_mean_of_seeded_runs() {
    use shoal_games::fermi::stream_seed;
    let g = StageGame::thesis();
    let p = FermiParams::thesis(1.0);
    let etas = [1.3, 2.2];
    let runs = 40u64;
    let pts = fermi_sweep(&g, &p, &etas, runs, 77, None, None).unwrap();
    let init = equal_counts(p.population, 3);
    for (i, &eta) in etas.iter().enumerate() {
        let pe = FermiParams { eta, ..p.clone() };
        let (mut shares, mut at_min, mut ksum, mut games) = ([0u64; 3], 0u64, 0.0, 0u64);
        for r in 0..runs {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(stream_seed(77, i as u64, r));
            let o = run_once(&g, &pe, &init, &mut rng).unwrap();
            for (s, c) in shares.iter_mut().zip(&o.counts) {
                *s += u64::from(*c);
            }
            at_min += u64::from(o.k == pe.k_min);
            ksum += o.k;
            games += o.games;
        }
        let pt = &pts[i];
        assert_eq!(pt.total_games, games);
        assert_eq!(pt.eps_k, at_min as f64 / runs as f64);
        assert_eq!(pt.mean_k, ksum / runs as f64);
        for (a, s) in pt.shares.iter().zip(shares) {
            assert_eq!(*a, s as f64 / (runs * p.population as u64) as f64);
        }
    }
}

//! Chapter 5 of the thesis: base game, stage matrices (eq. 5.7), Nash and
//! correlated equilibria, errors.

use shoal_games::GamesError;
use shoal_games::bimatrix::{Bimatrix, Matrix};
use shoal_games::correlated::{is_correlated_equilibrium, max_welfare, min_welfare};
use shoal_games::nash::{equilibria, is_nash};
use shoal_games::reactive::{ALLC, Reactive, STFT, StageGame, TFT, pairing, parse_strategies};
use shoal_games::snowdrift::Snowdrift;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Eq. (5.7) as exact functions of k.
fn eq57(k: f64) -> [[f64; 3]; 3] {
    [
        [-5.0 * k + 7.5, -5.0 * k + 7.5, -4.0 * k + 6.5],
        [-5.0 * k + 7.5, -5.0 * k + 7.5, 4.5],
        [-4.0 * k + 7.5, 5.5, 0.0],
    ]
}

#[test]
fn stage_matrix_reproduces_eq_5_7_at_several_k() {
    let g = StageGame::new(&[ALLC, TFT, STFT], 1.5, 1.0, 5).unwrap();
    for k in [0.05, 0.1, 0.3, 0.4, 0.45, 0.5, 0.77, 1.0, 1.625, 2.4] {
        let a = g.matrix(k).unwrap();
        let e = eq57(k);
        for (i, row) in e.iter().enumerate() {
            for (j, &want) in row.iter().enumerate() {
                assert!(
                    close(a.get(i, j), want, 1e-12),
                    "k={k} ({i},{j}): {} vs {want}",
                    a.get(i, j)
                );
            }
        }
    }
    // Expected mutual-cooperation rounds per pairing.
    let ncc = g.ncc().to_rows();
    assert_eq!(
        ncc,
        vec![
            vec![5.0, 5.0, 4.0],
            vec![5.0, 5.0, 0.0],
            vec![4.0, 0.0, 0.0]
        ]
    );
}

/// Monte Carlo of the repeated game against the exact Markov-chain
/// expectation, for stochastic reactive strategies.
#[test]
fn stochastic_stage_payoffs_match_sampling() {
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::{Rng, SeedableRng};
    let s1 = Reactive::new(0.5, 0.9, 0.2).unwrap();
    let s2 = Reactive::new(0.7, 0.3, 0.6).unwrap();
    let (b, c, k, m) = (2.0, 0.7, 0.4, 7);
    let exact = pairing(&s1, &s2, m);
    let e_pay = exact.payoff_first(b, c, k);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let mut unif = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let trials = 200_000;
    let (mut sum, mut sum2, mut ncc) = (0.0, 0.0, 0.0);
    for _ in 0..trials {
        let mut a1 = unif() < s1.u;
        let mut a2 = unif() < s2.u;
        let mut pay = 0.0;
        for r in 0..m {
            if r > 0 {
                let n1 = unif() < if a2 { s1.p } else { s1.q };
                let n2 = unif() < if a1 { s2.p } else { s2.q };
                a1 = n1;
                a2 = n2;
            }
            pay += match (a1, a2) {
                (true, true) => {
                    ncc += 1.0;
                    b - k * c
                }
                (true, false) => b - c,
                (false, true) => b,
                (false, false) => 0.0,
            };
        }
        sum += pay;
        sum2 += pay * pay;
    }
    let mean = sum / trials as f64;
    let sd = ((sum2 / trials as f64 - mean * mean) / trials as f64).sqrt();
    assert!(
        (mean - e_pay).abs() < 5.0 * sd,
        "{mean} vs {e_pay} (sd {sd})"
    );
    let ncc_mean = ncc / trials as f64;
    assert!(
        (ncc_mean - exact.n_cc()).abs() < 0.02,
        "{ncc_mean} vs {}",
        exact.n_cc()
    );
    // The stage matrix uses the same expectation.
    let g = StageGame::new(&[s1, s2], b, c, m).unwrap();
    assert!(close(g.matrix(k).unwrap().get(0, 1), e_pay, 1e-12));
}

#[test]
fn strategy_parsing() {
    assert_eq!(
        parse_strategies("ALLC,TFT,STFT").unwrap(),
        vec![ALLC, TFT, STFT]
    );
    let s = parse_strategies("1,1,1:0.5,0.9,0.2").unwrap();
    assert_eq!(s[0], ALLC);
    assert_eq!(s[1], Reactive::new(0.5, 0.9, 0.2).unwrap());
    assert_eq!(parse_strategies("tft:0,1,0").unwrap(), vec![TFT, STFT]);
    assert!(matches!(
        parse_strategies("ALLC,XYZ"),
        Err(GamesError::BadStrategy(_))
    ));
    assert!(matches!(
        parse_strategies("1,1.5,0"),
        Err(GamesError::BadProbability { .. })
    ));
    assert!(parse_strategies("").is_err());
}

#[test]
fn snowdrift_nash_matches_closed_forms_5_2_to_5_6() {
    for k in [0.1, 0.3, 0.5, 0.9, 1.5] {
        let g = Snowdrift::new(1.5, 1.0, k).unwrap();
        let game = Bimatrix::symmetric(g.matrix()).unwrap();
        let comps = equilibria(&game).unwrap();
        assert_eq!(comps.len(), 3, "k={k}");
        assert!(comps.iter().all(|c| c.is_isolated()));
        let closed = g.nash_closed_form();
        let welfare = g.welfare_closed_form();
        for (w1, w2) in closed {
            let found = comps.iter().any(|c| {
                let e = &c.extreme[0];
                close(e.x[0], w1, 1e-9) && close(e.y[0], w2, 1e-9)
            });
            assert!(found, "k={k}: NE ({w1},{w2}) not found");
        }
        // Welfare (5.5) at the equilibria equals (5.6).
        assert!(close(g.welfare(1.0, 0.0), welfare[0], 1e-12));
        assert!(close(g.welfare(0.0, 1.0), welfare[0], 1e-12));
        let w = closed[2].0;
        assert!(close(g.welfare(w, w), welfare[1], 1e-12));
        assert!(close(g.welfare(1.0, 1.0), welfare[2], 1e-12));
        // u1 + u2 equals S.
        for (a, b) in [(0.3, 0.6), (1.0, 0.2)] {
            assert!(close(
                g.payoff(a, b) + g.payoff(b, a),
                g.welfare(a, b),
                1e-12
            ));
        }
    }
}

#[test]
fn degenerate_games_yield_continua() {
    // All payoffs equal: every profile is an equilibrium, one component.
    let a = Matrix::from_rows(&[[1.0, 1.0], [1.0, 1.0]]).unwrap();
    let comps = equilibria(&Bimatrix::symmetric(a).unwrap()).unwrap();
    assert_eq!(comps.len(), 1);
    assert_eq!(comps[0].extreme.len(), 4);
    assert_eq!(comps[0].subsets.len(), 1);
    // The repeated game (5.7) at k = 0.2: ALLC and TFT are interchangeable
    // against each other, so (ALLC, TFT) mixtures against themselves form a
    // continuum: the symmetric profiles on [rho6, TFT] are equilibria.
    let g = StageGame::thesis();
    let game = Bimatrix::symmetric(g.matrix(0.2).unwrap()).unwrap();
    let comps = equilibria(&game).unwrap();
    let theta6 = 0.2 / (2.0 - 4.0 * 0.2);
    let rho6 = [1.0 - theta6, theta6, 0.0];
    let tft = [0.0, 1.0, 0.0];
    let comp = comps
        .iter()
        .find(|c| {
            c.extreme
                .iter()
                .any(|e| e.x.iter().zip(&tft).all(|(u, v)| close(*u, *v, 1e-9)))
        })
        .expect("component through (TFT, TFT)");
    assert!(!comp.is_isolated());
    // Every extreme equilibrium is a Nash equilibrium; the midpoint of
    // (rho6, rho6) and (TFT, TFT) is one too.
    for e in &comp.extreme {
        assert!(is_nash(&game, &e.x, &e.y, 1e-9));
    }
    let mid: Vec<f64> = rho6.iter().zip(&tft).map(|(a, b)| (a + b) / 2.0).collect();
    assert!(is_nash(&game, &mid, &mid, 1e-9));
    let has_rho6 = comp
        .extreme
        .iter()
        .any(|e| e.x.iter().zip(&rho6).all(|(u, v)| close(*u, *v, 1e-9)));
    assert!(has_rho6, "rho6 is an extreme equilibrium of the component");
    // And a point beyond rho6 towards ALLC is not an equilibrium.
    let beyond = [1.0 - theta6 / 2.0, theta6 / 2.0, 0.0];
    assert!(!is_nash(&game, &beyond, &beyond, 1e-9));
}

#[test]
fn nash_enumeration_finds_all_pure_equilibria_of_random_degenerate_games() {
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::{Rng, SeedableRng};
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    for _ in 0..200 {
        let mut v = || (rng.next_u64() % 3) as f64; // small integers: degenerate
        let a: Vec<Vec<f64>> = (0..3).map(|_| (0..3).map(|_| v()).collect()).collect();
        let b: Vec<Vec<f64>> = (0..3).map(|_| (0..3).map(|_| v()).collect()).collect();
        let game = Bimatrix::new(
            Matrix::from_rows(&a).unwrap(),
            Matrix::from_rows(&b).unwrap(),
        )
        .unwrap();
        let comps = equilibria(&game).unwrap();
        assert!(!comps.is_empty(), "every game has an equilibrium");
        for c in &comps {
            for e in &c.extreme {
                assert!(is_nash(&game, &e.x, &e.y, 1e-9));
            }
            // Every pair inside a maximal Nash subset is an equilibrium.
            for s in &c.subsets {
                let xm: Vec<f64> = (0..3)
                    .map(|i| s.xs.iter().map(|x| x[i]).sum::<f64>() / s.xs.len() as f64)
                    .collect();
                let ym: Vec<f64> = (0..3)
                    .map(|i| s.ys.iter().map(|y| y[i]).sum::<f64>() / s.ys.len() as f64)
                    .collect();
                assert!(is_nash(&game, &xm, &ym, 1e-9));
            }
        }
        for i in 0..3 {
            for j in 0..3 {
                let mut x = [0.0; 3];
                let mut y = [0.0; 3];
                x[i] = 1.0;
                y[j] = 1.0;
                if is_nash(&game, &x, &y, 1e-12) {
                    let found = comps.iter().any(|c| {
                        c.extreme
                            .iter()
                            .any(|e| close(e.x[i], 1.0, 1e-9) && close(e.y[j], 1.0, 1e-9))
                    });
                    assert!(found, "pure NE ({i},{j}) missing in {a:?} / {b:?}");
                }
            }
        }
    }
}

#[test]
fn correlated_equilibria_of_chicken_and_snowdrift() {
    // Aumann's chicken: welfare-maximising CE puts 1/2 on (C, C) and 1/4 on
    // each of (C, D), (D, C): welfare 10.5.
    let a = Matrix::from_rows(&[[6.0, 2.0], [7.0, 0.0]]).unwrap();
    let game = Bimatrix::symmetric(a).unwrap();
    let ce = max_welfare(&game).unwrap();
    assert!(close(ce.welfare, 10.5, 1e-6), "{}", ce.welfare);
    assert!(close(ce.p[0][0], 0.5, 1e-6));
    assert!(close(ce.p[0][1], 0.25, 1e-6) && close(ce.p[1][0], 0.25, 1e-6));
    assert!(is_correlated_equilibrium(&game, &ce.p, 1e-6).unwrap());
    // The welfare-minimising CE lies below the mixed NE (welfare 28/3): it
    // is p = (0, 0.4; 0.4, 0.2) with welfare 7.2 (checked by brute force
    // over a 1/120 grid of the 3-simplex of distributions).
    let worst = min_welfare(&game).unwrap();
    assert!(close(worst.welfare, 7.2, 1e-6), "{}", worst.welfare);
    assert!(close(worst.p[1][1], 0.2, 1e-6) && close(worst.p[0][1], 0.4, 1e-6));
    assert!(worst.welfare < 28.0 / 3.0);
    // (D, D) is not a CE.
    assert!(!is_correlated_equilibrium(&game, &[vec![0.0, 0.0], vec![0.0, 1.0]], 1e-9).unwrap());
    // Snowdrift (5.1): for k < 1/2 the best CE mixes (C,C) with (C,D),(D,C):
    // p_CC = (b-c)/(2kc+b-c), p_CD = p_DC = kc/(2kc+b-c); for k >= 1/2 it is
    // (C,D),(D,C) with 1/2 each, welfare 2b - c.
    let (b, c) = (1.5, 1.0);
    for k in [0.1, 0.2, 0.3, 0.45, 0.5, 0.8, 1.3] {
        let g = Snowdrift::new(b, c, k).unwrap();
        let game = Bimatrix::symmetric(g.matrix()).unwrap();
        let ce = max_welfare(&game).unwrap();
        let expect = if k < 0.5 {
            let den = 2.0 * k * c + b - c;
            2.0 * (b - k * c) * (b - c) / den + 2.0 * (2.0 * b - c) * k * c / den
        } else {
            2.0 * b - c
        };
        assert!(
            close(ce.welfare, expect, 1e-6),
            "k={k}: {} vs {expect}",
            ce.welfare
        );
        assert!(is_correlated_equilibrium(&game, &ce.p, 1e-6).unwrap());
        // Every Nash equilibrium (as a product distribution) is a CE, and
        // the best CE is at least as good as the best NE.
        for (w1, w2) in g.nash_closed_form() {
            let p = vec![
                vec![w1 * w2, w1 * (1.0 - w2)],
                vec![(1.0 - w1) * w2, (1.0 - w1) * (1.0 - w2)],
            ];
            assert!(is_correlated_equilibrium(&game, &p, 1e-9).unwrap());
            assert!(ce.welfare >= g.welfare(w1, w2) - 1e-6);
        }
    }
}

#[test]
fn typed_errors() {
    assert!(matches!(
        Matrix::square_from_rows(&[vec![1.0, 2.0]]),
        Err(GamesError::BadMatrixShape { .. })
    ));
    assert!(matches!(
        Matrix::from_rows(&[vec![1.0, 2.0], vec![1.0]]),
        Err(GamesError::BadMatrixShape { .. })
    ));
    assert!(matches!(
        Matrix::from_rows(&[[f64::NAN, 0.0]]),
        Err(GamesError::NonFinite(_))
    ));
    assert!(matches!(
        Snowdrift::new(1.0, 1.5, 0.5),
        Err(GamesError::BadSnowdrift { .. })
    ));
    assert!(matches!(
        Snowdrift::new(1.5, 1.0, 0.0),
        Err(GamesError::BadSnowdrift { .. })
    ));
    assert!(matches!(
        Snowdrift::new(f64::INFINITY, 1.0, 0.5),
        Err(GamesError::NonFinite(_))
    ));
    assert!(matches!(
        Reactive::new(-0.1, 0.5, 0.5),
        Err(GamesError::BadProbability { .. })
    ));
    assert!(StageGame::new(&[ALLC], 1.5, 1.0, 0).is_err());
    assert!(StageGame::new(&[], 1.5, 1.0, 5).is_err());
    assert!(StageGame::thesis().matrix(f64::NAN).is_err());
    let a = Matrix::from_rows(&[[1.0, 2.0, 3.0]]).unwrap();
    let b = Matrix::from_rows(&[[1.0], [2.0]]).unwrap();
    assert!(Bimatrix::new(a.clone(), b).is_err());
    assert!(Bimatrix::symmetric(a).is_err());
}

/// Regression (audit): the vertex-enumeration tolerance is relative to the
/// payoffs while the polytope vertices scale like 1 / payoff, so large
/// payoffs used to lose every equilibrium. Hawk-dove-like `[[0, s], [s, 0]]`
/// has exactly the pure equilibria (1,2), (2,1) and the mixed (1/2, 1/2),
/// for every scale s > 0.
#[test]
fn nash_enumeration_is_scale_invariant() {
    for s in [1e-3, 1.0, 1e9, 1e150, 1e300] {
        let a = Matrix::from_rows(&[[0.0, s], [s, 0.0]]).unwrap();
        let comps = equilibria(&Bimatrix::symmetric(a).unwrap()).unwrap();
        assert_eq!(comps.len(), 3, "s = {s}");
        let mixed = comps
            .iter()
            .flat_map(|c| &c.extreme)
            .find(|e| close(e.x[0], 0.5, 1e-12) && close(e.y[0], 0.5, 1e-12))
            .unwrap_or_else(|| panic!("mixed equilibrium missing at s = {s}"));
        assert!(close(mixed.payoffs.0 / s, 0.5, 1e-12), "s = {s}");
    }
}

/// Regression (audit): `m` beyond `MAX_ROUNDS` is a typed error instead of
/// an O(m) computation that never returns (`--m 4000000000`).
#[test]
fn stage_game_rounds_are_bounded() {
    use shoal_games::reactive::MAX_ROUNDS;
    let s = Reactive::new(0.5, 0.9, 0.2).unwrap();
    assert!(StageGame::new(&[s, ALLC], 1.5, 1.0, MAX_ROUNDS).is_ok());
    assert!(matches!(
        StageGame::new(&[s, ALLC], 1.5, 1.0, MAX_ROUNDS + 1),
        Err(GamesError::InvalidParameter { name: "m", .. })
    ));
}

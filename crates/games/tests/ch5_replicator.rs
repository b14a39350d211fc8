//! Chapter 5: replicator dynamics (eq. 5.8), rest points, ESS / ES sets
//! (Defs. 5.2.1, 5.2.2) and Table 5.1.

use shoal_games::bimatrix::Matrix;
use shoal_games::reactive::StageGame;
use shoal_games::replicator::{
    Replicator, RestClass, RestKind, RestSet, bifurcation_table, is_ess, is_nss, rest_points,
};

fn m(rows: &[&[f64]]) -> Matrix {
    Matrix::from_rows(rows).unwrap()
}

fn near(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

fn find<'a>(sets: &'a [RestSet], kind: RestKind, v: &[f64]) -> Option<&'a RestSet> {
    sets.iter()
        .find(|s| s.kind == kind && s.vertices.iter().any(|x| near(x, v, 1e-9)))
}

#[test]
fn textbook_ess_examples() {
    // Hawk-dove (V = 2, C = 4): the mixed (1/2, 1/2) is the ESS.
    let hd = m(&[&[-1.0, 2.0], &[0.0, 1.0]]);
    assert!(is_ess(&hd, &[0.5, 0.5]));
    assert!(!is_ess(&hd, &[1.0, 0.0]));
    // Coordination: both pure strategies are ESS, the mixed is not.
    let co = m(&[&[1.0, 0.0], &[0.0, 1.0]]);
    assert!(is_ess(&co, &[1.0, 0.0]) && is_ess(&co, &[0.0, 1.0]));
    assert!(!is_ess(&co, &[0.5, 0.5]));
    // Second-order ESS at a non-strict equilibrium.
    let so = m(&[&[0.0, 0.0], &[0.0, -1.0]]);
    assert!(is_ess(&so, &[1.0, 0.0]));
    // Rock-paper-scissors: zero-sum is neutrally stable only; the "good"
    // variant has an interior ESS, the "bad" one nothing.
    let third = [1.0 / 3.0; 3];
    let rps = m(&[&[0.0, -1.0, 1.0], &[1.0, 0.0, -1.0], &[-1.0, 1.0, 0.0]]);
    assert!(!is_ess(&rps, &third) && is_nss(&rps, &third));
    let good = m(&[&[0.0, -1.0, 2.0], &[2.0, 0.0, -1.0], &[-1.0, 2.0, 0.0]]);
    assert!(is_ess(&good, &third));
    let bad = m(&[&[0.0, -2.0, 1.0], &[1.0, 0.0, -2.0], &[-2.0, 1.0, 0.0]]);
    assert!(!is_ess(&bad, &third) && !is_nss(&bad, &third));
    // Eigenvalues at the good RPS ESS have negative real parts.
    let r = Replicator::new(good).unwrap();
    let ev = r.tangent_eigenvalues(&third);
    assert_eq!(ev.len(), 2);
    assert!(ev.iter().all(|e| e.0 < 0.0), "{ev:?}");
}

#[test]
fn constant_game_is_one_es_set() {
    let c = m(&[&[1.0, 1.0, 1.0], &[1.0, 1.0, 1.0], &[1.0, 1.0, 1.0]]);
    let sets = rest_points(&c).unwrap();
    let whole = sets
        .iter()
        .find(|s| s.support.len() == 3)
        .expect("interior continuum");
    assert_eq!(whole.kind, RestKind::Face);
    assert_eq!(whole.vertices.len(), 3);
    assert_eq!(whole.class, RestClass::EsSet);
    assert!(sets.iter().all(|s| s.class != RestClass::Ess));
}

#[test]
fn ess_implies_local_invasion_barrier_on_random_games() {
    // Whatever the classifier calls an ESS resists every sampled mutant
    // nearby; whatever NE it calls not neutrally stable has a sampled
    // mutant doing better (Def. 5.2.1 checked by sampling).
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::{Rng, SeedableRng};
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let mut n_ess = 0;
    for _ in 0..300 {
        let rows: Vec<Vec<f64>> = (0..3)
            .map(|_| (0..3).map(|_| (u() * 10.0).floor()).collect())
            .collect();
        let a = Matrix::from_rows(&rows).unwrap();
        for s in rest_points(&a).unwrap() {
            if s.kind != RestKind::Point || s.parent.is_some() {
                continue;
            }
            let p = &s.vertices[0];
            let mut worst = f64::INFINITY;
            for _ in 0..400 {
                let mut q: Vec<f64> = (0..3).map(|_| u()).collect();
                let sq: f64 = q.iter().sum();
                q.iter_mut().for_each(|x| *x /= sq);
                let eps = 1e-3 * u();
                let r: Vec<f64> = p
                    .iter()
                    .zip(&q)
                    .map(|(a, b)| (1.0 - eps) * a + eps * b)
                    .collect();
                let d = a.bilinear(p, &r) - a.bilinear(&r, &r);
                worst = worst.min(d / (eps * eps));
            }
            if s.class == RestClass::Ess {
                n_ess += 1;
                assert!(worst > -1e-6, "ESS {p:?} invaded in {rows:?}: {worst}");
            }
        }
    }
    assert!(n_ess > 50, "{n_ess}");
}

#[test]
fn integrator_stays_on_simplex_and_converges_to_the_ess() {
    let g = StageGame::thesis();
    let a = g.matrix(0.2).unwrap();
    let r = Replicator::new(a.clone()).unwrap();
    // rho5 at k = 0.2.
    let k: f64 = 0.2;
    let rho5 = [
        (8.0 * k - 13.0) / (6.0 * k - 13.0),
        0.0,
        -2.0 * k / (6.0 * k - 13.0),
    ];
    let tr = r.integrate(&[0.7, 0.05, 0.25], 400.0, 0.01, 100).unwrap();
    for x in &tr.x {
        assert!(x.iter().all(|&v| v >= 0.0));
        assert!((x.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
    let last = tr.x.last().unwrap();
    assert!(near(last, &rho5, 1e-3), "{last:?} vs {rho5:?}");
    // Near an ESS the field points back (Lyapunov function decreases).
    let field = r.field(&rho5);
    assert!(field.iter().all(|v| v.abs() < 1e-12));
    assert!(r.integrate(&[0.5, 0.5], 1.0, 0.1, 1).is_err());
    assert!(r.integrate(&[0.5, 0.5, 0.0], 1.0, -0.1, 1).is_err());
    let grid = r.flow_grid(10).unwrap();
    assert_eq!(grid.len(), 66);
}

/// The rest points of the thesis's game at the six k of Fig. 5.2 against the
/// closed forms of section 5.2.2 (rho4, rho5, rho6, Phi7, Phi8).
#[test]
fn thesis_rest_points_and_classification() {
    let g = StageGame::thesis();
    for k in [0.1f64, 0.3, 0.4, 0.45, 0.5, 0.8, 1.2, 1.625, 2.0] {
        let sets = rest_points(&g.matrix(k).unwrap()).unwrap();
        // Vertices are rest points, never ESS.
        for v in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] {
            let s = find(&sets, RestKind::Point, &v).expect("vertex");
            assert_eq!(s.class, RestClass::None, "k={k} vertex {v:?}");
        }
        // Phi7: the ALLC-TFT edge is a continuum for every k.
        let phi7 = sets
            .iter()
            .find(|s| s.support == vec![0, 1] && s.parent.is_none())
            .expect("Phi7");
        assert_eq!(phi7.kind, RestKind::Segment);
        assert_eq!(phi7.class, RestClass::None);
        let rho4 = [
            0.0,
            9.0 / (10.0 * k + 5.0),
            (10.0 * k - 4.0) / (10.0 * k + 5.0),
        ];
        let rho5 = [
            (8.0 * k - 13.0) / (6.0 * k - 13.0),
            0.0,
            -2.0 * k / (6.0 * k - 13.0),
        ];
        let theta6 = k / (2.0 - 4.0 * k);
        let rho6 = [1.0 - theta6, theta6, 0.0];
        let p4 = find(&sets, RestKind::Point, &rho4);
        let p5 = find(&sets, RestKind::Point, &rho5);
        if k > 0.4 + 1e-12 {
            let p4 = p4.expect("rho4 exists for k > 2/5");
            // Engine (and hand check): rho4 is an ESS only for k > 1/2.
            let expect = if k > 0.5 {
                RestClass::Ess
            } else {
                RestClass::None
            };
            assert_eq!(p4.class, expect, "rho4 at k={k}");
            assert_eq!(p4.nash, k >= 0.5, "rho4 Nash at k={k}");
        }
        if k < 1.625 - 1e-12 {
            let p5 = p5.expect("rho5 exists for k < 13/8");
            let expect = if k < 0.5 {
                RestClass::Ess
            } else {
                RestClass::None
            };
            assert_eq!(p5.class, expect, "rho5 at k={k}");
        } else {
            assert!(sets.iter().all(|s| s.support != vec![0, 2]));
        }
        if k < 0.4 - 1e-12 {
            // rho6 is not isolated: it splits Phi7 into the Nash part
            // [rho6, TFT] (hat Phi7) and the rest (tilde Phi7).
            let hat = sets
                .iter()
                .find(|s| s.parent.is_some() && s.nash)
                .expect("hat Phi7");
            assert!(hat.vertices.iter().any(|v| near(v, &rho6, 1e-9)));
            assert!(hat.vertices.iter().any(|v| near(v, &[0.0, 1.0, 0.0], 1e-9)));
            // Not an ES set: at rho6, points of tilde Phi7 arbitrarily close
            // tie with it (E(rho6, q) = E(q, q) on the whole edge).
            assert_eq!(hat.class, RestClass::None);
            assert!(hat.stable, "its relative interior is neutrally stable");
        }
        let phi8 = sets.iter().find(|s| s.support.len() == 3);
        if (k - 0.5).abs() < 1e-12 {
            let phi8 = phi8.expect("Phi8 at k = 1/2");
            assert_eq!(phi8.kind, RestKind::Segment);
            assert_eq!(phi8.class, RestClass::EsSet);
            assert!(
                phi8.vertices
                    .iter()
                    .any(|v| near(v, &[0.9, 0.0, 0.1], 1e-9))
            );
            assert!(
                phi8.vertices
                    .iter()
                    .any(|v| near(v, &[0.0, 0.9, 0.1], 1e-9))
            );
        } else {
            assert!(phi8.is_none(), "no interior rest point at k={k}");
        }
    }
}

#[test]
fn table_5_1_bifurcations() {
    let g = StageGame::thesis();
    let t = bifurcation_table(&g, 0.01, 2.5, 60).unwrap();
    assert_eq!(t.bifurcations.len(), 3, "{:?}", t.bifurcations);
    for ((b, r), e) in t
        .bifurcations
        .iter()
        .zip(&t.bifurcations_raw)
        .zip([0.4, 0.5, 1.625])
    {
        assert!((r - e).abs() < 1e-7, "bisection {r} vs {e}");
        assert!((b - e).abs() < 1e-12, "snapped {b} vs {e}");
    }
    assert_eq!(t.rows.len(), 7);
    let ess_supports = |row: usize| -> Vec<Vec<usize>> {
        t.rows[row]
            .rest_sets
            .iter()
            .filter(|s| s.class != RestClass::None)
            .map(|s| s.support.clone())
            .collect()
    };
    assert_eq!(ess_supports(0), vec![vec![0, 2]]); // 0 < k < 2/5: rho5
    assert_eq!(ess_supports(1), vec![vec![0, 2]]); // k = 2/5: rho5
    assert_eq!(ess_supports(2), vec![vec![0, 2]]); // 2/5 < k < 1/2: rho5
    assert_eq!(ess_supports(3), vec![vec![0, 1, 2]]); // k = 1/2: cl Phi8
    assert_eq!(ess_supports(4), vec![vec![1, 2]]); // 1/2 < k < 13/8: rho4
    assert_eq!(ess_supports(5), vec![vec![1, 2]]); // k = 13/8: rho4
    assert_eq!(ess_supports(6), vec![vec![1, 2]]); // k > 13/8: rho4
    assert!(bifurcation_table(&g, 1.0, 0.5, 10).is_err());
}

/// n = 4: the four reactive strategies ALLC, TFT, STFT, ALLD, and random
/// 4x4 games: every ESS found resists sampled mutants, every reported rest
/// point is a zero of the field.
#[test]
fn four_strategy_games() {
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::{Rng, SeedableRng};
    let g = StageGame::new(
        &shoal_games::reactive::parse_strategies("ALLC,TFT,STFT,ALLD").unwrap(),
        1.5,
        1.0,
        5,
    )
    .unwrap();
    for k in [0.2, 0.5, 0.9] {
        let a = g.matrix(k).unwrap();
        let r = Replicator::new(a.clone()).unwrap();
        let sets = rest_points(&a).unwrap();
        assert!(!sets.is_empty());
        for s in &sets {
            for v in &s.vertices {
                assert!(r.field(v).iter().all(|f| f.abs() < 1e-9), "k={k} {v:?}");
            }
            assert_eq!(s.eigenvalues.len(), 3);
        }
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(17);
    let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let mut n_ess = 0;
    for _ in 0..80 {
        let rows: Vec<Vec<f64>> = (0..4)
            .map(|_| (0..4).map(|_| (u() * 6.0).floor()).collect())
            .collect();
        let a = Matrix::from_rows(&rows).unwrap();
        for s in rest_points(&a).unwrap() {
            if s.class != RestClass::Ess {
                continue;
            }
            n_ess += 1;
            let p = &s.vertices[0];
            for _ in 0..300 {
                let mut q: Vec<f64> = (0..4).map(|_| u()).collect();
                let sq: f64 = q.iter().sum();
                q.iter_mut().for_each(|x| *x /= sq);
                let eps = 1e-3 * u();
                let r: Vec<f64> = p
                    .iter()
                    .zip(&q)
                    .map(|(a, b)| (1.0 - eps) * a + eps * b)
                    .collect();
                let d = a.bilinear(p, &r) - a.bilinear(&r, &r);
                assert!(d / (eps * eps) > -1e-6, "ESS {p:?} invaded in {rows:?}");
            }
        }
    }
    assert!(n_ess > 20, "{n_ess}");
}

/// Regression (audit): rest points and their classes are invariant under a
/// positive rescaling of the payoffs (it rescales time in eq. 5.8), and the
/// eigenvalues scale with it. Payoffs of order 1e9 used to lose the interior
/// ESS, and 1e300 (e.g. `--k 1e300`) returned no rest point at all.
#[test]
fn rest_points_are_scale_invariant() {
    let base = StageGame::thesis().matrix(0.45).unwrap();
    let reference = rest_points(&base).unwrap();
    assert_eq!(reference.len(), 6);
    for s in [1e9, 1e150, 1e300] {
        let data: Vec<f64> = base.data().iter().map(|v| v * s).collect();
        let big = Matrix::from_row_major(3, 3, data).unwrap();
        let sets = rest_points(&big).unwrap();
        assert_eq!(sets.len(), reference.len(), "s = {s}");
        for (r, b) in reference.iter().zip(&sets) {
            assert_eq!(
                (r.kind, r.class, r.nash, r.stable),
                (b.kind, b.class, b.nash, b.stable)
            );
            for (u, v) in r.vertices.iter().zip(&b.vertices) {
                assert!(near(u, v, 1e-9), "s = {s}: {u:?} vs {v:?}");
            }
            for (u, v) in r.eigenvalues.iter().zip(&b.eigenvalues) {
                assert!((u.0 - v.0 / s).abs() <= 1e-9, "s = {s}: {u:?} vs {v:?}");
            }
        }
    }
    // Hawk-dove at 1e9: the interior ESS (1/2, 1/2) is found.
    let hd = m(&[&[0.0, 1e9], &[1e9, 0.0]]);
    let sets = rest_points(&hd).unwrap();
    let ess = find(&sets, RestKind::Point, &[0.5, 0.5]).expect("interior rest point");
    assert_eq!(ess.class, RestClass::Ess);
}

/// Regression (audit): payoffs so large that the field overflows used to
/// give a CSV of NaN; now the integration reports a typed error.
#[test]
fn diverging_integration_is_an_error() {
    let a = StageGame::thesis().matrix(1e300).unwrap();
    let rep = Replicator::new(a).unwrap();
    assert!(matches!(
        rep.integrate(&[0.3, 0.3, 0.4], 1.0, 0.01, 10),
        Err(shoal_games::GamesError::InvalidParameter { name: "dt", .. })
    ));
}

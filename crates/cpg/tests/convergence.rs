//! Convergence from arbitrary initial states (section 3.1.2, issue item 4)
//! and the instability of eq. (3.7) taken literally (errata 1).

use rand::RngExt;
use shoal_cpg::apso::stream;
use shoal_cpg::{Command, Cpg, CpgState, IjspeertCpg, LinearCpg};
use std::f64::consts::TAU;

fn random_state<const N: usize>(rng: &mut impl rand::Rng) -> CpgState<f64, N> {
    let mut s = CpgState::zero();
    for i in 0..N {
        s.r[i] = rng.random_range(-1.0..1.0);
        s.dr[i] = rng.random_range(-5.0..5.0);
        s.x[i] = rng.random_range(-1.0..1.0);
        s.dx[i] = rng.random_range(-5.0..5.0);
        s.phi[i] = rng.random_range(-20.0..20.0);
        s.dphi[i] = rng.random_range(-30.0..30.0);
    }
    s
}

fn check_limit_cycle<const N: usize>(freq: f64, biases: &[f64], seed: u64) {
    let amplitudes: [f64; N] = core::array::from_fn(|i| 0.2 + 0.05 * i as f64);
    let offsets: [f64; N] = core::array::from_fn(|i| 0.1 - 0.07 * i as f64);
    let cmd = Command::<f64, N>::new(freq, amplitudes, offsets, biases).unwrap();
    for run in 0..20 {
        let mut rng = stream(seed, N as u64, run);
        let mut cpg = LinearCpg::new(cmd).unwrap();
        cpg.set_state(random_state(&mut rng)).unwrap();
        let dt = 1e-3;
        // The slowest mode decays like exp(-mu t) (N >= 3) or
        // exp(-(N-1) mu t) (N = 2): 12 / nu seconds give < 1e-12.
        let steps = (12.0 / freq / dt) as usize;
        for _ in 0..steps {
            cpg.step(dt).unwrap();
        }
        let s = cpg.state();
        for i in 0..N {
            assert!((s.r[i] - amplitudes[i]).abs() < 1e-9, "r {i} run {run}");
            assert!((s.x[i] - offsets[i]).abs() < 1e-9, "x {i} run {run}");
            assert!(
                (s.dphi[i] - TAU * freq).abs() < 1e-8,
                "dphi {i} run {run}: {}",
                s.dphi[i]
            );
            let lag = if i == 0 { 0.0 } else { biases[i - 1] };
            assert!(
                ((s.phi[i] - s.phi[0]) - lag).abs() < 1e-8,
                "lag {i} run {run}"
            );
        }
        // Eq. (3.10): theta_i(t) = X_i + R_i cos(2 pi nu t + phi_0 + varphi_1i),
        // with phi_0 read off joint 1 now and checked one second later.
        let t0 = cpg.time();
        let phi0 = s.phi[0] - TAU * freq * t0;
        for _ in 0..1000 {
            cpg.step(dt).unwrap();
        }
        let t = cpg.time();
        let theta = cpg.theta();
        for i in 0..N {
            let lag = if i == 0 { 0.0 } else { biases[i - 1] };
            let expect = offsets[i] + amplitudes[i] * (TAU * freq * t + phi0 + lag).cos();
            assert!(
                (theta[i] - expect).abs() < 1e-7,
                "eq. 3.10 joint {i} run {run}"
            );
        }
    }
}

#[test]
fn converges_n2() {
    check_limit_cycle::<2>(1.0, &[-0.9], 1);
}

#[test]
fn converges_n3_thesis_gaits() {
    check_limit_cycle::<3>(1.0, &[-0.7, -1.6], 2);
    check_limit_cycle::<3>(2.5, &[-0.70, -1.41], 3);
}

#[test]
fn converges_n6() {
    check_limit_cycle::<6>(0.75, &[-0.4, -0.8, -1.2, -1.6, -2.0], 4);
}

/// Eq. (3.7) read literally, phi_i'' = -mu^2 sum_j (phi_j - phi_i -
/// varphi_ji) - 2 (N-1) mu (phi_i' - 2 pi nu), has a positive eigenvalue on
/// the deviation modes: the phase differences diverge. Eq. (3.3) (what the
/// crate implements) converges from the same state.
#[test]
fn literal_eq_3_7_diverges_eq_3_3_converges() {
    let (mu, nu, n) = (5.84, 1.0, 3usize);
    let psi = [0.0, -0.7, -1.6];
    let mut phi = [0.3, -0.2, 0.5];
    let mut dphi = [TAU; 3];
    let dt = 1e-4;
    for _ in 0..20_000 {
        // semi-implicit Euler is enough to see exponential divergence
        let sum: f64 = (0..n).map(|j| phi[j] - psi[j]).sum();
        let mut acc = [0.0; 3];
        for i in 0..n {
            // varphi_ji = psi_i - psi_j; literal sign: -mu^2 sum (phi_j - phi_i - varphi_ji)
            let s: f64 = (0..n)
                .filter(|&j| j != i)
                .map(|j| phi[j] - phi[i] - (psi[i] - psi[j]))
                .sum();
            acc[i] = -mu * mu * s - 2.0 * (n as f64 - 1.0) * mu * (dphi[i] - TAU * nu);
        }
        let _ = sum;
        for i in 0..n {
            dphi[i] += dt * acc[i];
            phi[i] += dt * dphi[i];
        }
    }
    let spread = (phi[1] - phi[0] + 0.7).abs();
    assert!(
        spread > 1e3,
        "literal eq. 3.7 should diverge, spread {spread}"
    );

    let cmd = Command::<f64, 3>::new(nu, [0.5; 3], [0.0; 3], &[-0.7, -1.6]).unwrap();
    let mut cpg = LinearCpg::new(cmd).unwrap();
    let mut s = CpgState::zero();
    s.phi = [0.3, -0.2, 0.5];
    s.dphi = [TAU; 3];
    cpg.set_state(s).unwrap();
    for _ in 0..2000 {
        cpg.step(1e-3).unwrap();
    }
    let p = cpg.phases();
    assert!((p[1] - p[0] + 0.7).abs() < 1e-3);
}

/// Ijspeert's model (section 3.3.1) also locks to the biases and to
/// omega = 2 pi nu from the zero state, and its RK4 converges at 4th order.
#[test]
fn ijspeert_locks_and_rk4_order() {
    let cmd = Command::<f64, 3>::new(1.0, [0.5; 3], [0.0; 3], &[-0.7, -1.6]).unwrap();
    let mut a = IjspeertCpg::new(cmd).unwrap();
    for _ in 0..10_000 {
        a.step(1e-3).unwrap();
    }
    let s = a.state();
    assert!((s.phi[1] - s.phi[0] + 0.7).abs() < 1e-6);
    assert!((s.phi[2] - s.phi[0] + 1.6).abs() < 1e-6);
    for i in 0..3 {
        assert!((s.dphi[i] - TAU).abs() < 1e-6);
        assert!((s.r[i] - 0.5).abs() < 1e-9);
    }
    // Order check over 2 s: error(dt) / error(dt/2) ~ 16.
    let run = |dt: f64| {
        let mut c = IjspeertCpg::new(cmd).unwrap();
        let steps = (2.0 / dt).round() as usize;
        for _ in 0..steps {
            c.step(dt).unwrap();
        }
        c.state()
    };
    let reference = run(1.25e-4);
    let e1 = (run(0.02).phi[2] - reference.phi[2]).abs();
    let e2 = (run(0.01).phi[2] - reference.phi[2]).abs();
    let ratio = e1 / e2;
    assert!(
        ratio > 10.0 && ratio < 22.0,
        "order ratio {ratio} ({e1:e}, {e2:e})"
    );
}

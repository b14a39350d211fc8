//! Exact discretization vs RK4 (issue item 2), and the correction input.

use shoal_cpg::{Command, Cpg, CpgState, Integrator, LinearCpg};

fn nontrivial_state<const N: usize>() -> CpgState<f64, N> {
    let mut s = CpgState::zero();
    for i in 0..N {
        let f = i as f64;
        s.r[i] = 0.1 + 0.05 * f;
        s.dr[i] = -0.3 + 0.2 * f;
        s.x[i] = -0.2 + 0.1 * f;
        s.dx[i] = 0.4 - 0.1 * f;
        s.phi[i] = 1.0 - 0.9 * f * f;
        s.dphi[i] = 3.0 + 1.5 * f;
    }
    s
}

fn max_diff<const N: usize>(a: &CpgState<f64, N>, b: &CpgState<f64, N>) -> f64 {
    let mut m: f64 = 0.0;
    for i in 0..N {
        for (x, y) in [
            (a.r[i], b.r[i]),
            (a.dr[i], b.dr[i]),
            (a.x[i], b.x[i]),
            (a.dx[i], b.dx[i]),
            (a.phi[i], b.phi[i]),
            (a.dphi[i], b.dphi[i]),
        ] {
            m = m.max((x - y).abs());
        }
    }
    m
}

fn exact_vs_rk4<const N: usize>(freq: f64, biases: &[f64], corr: [f64; N]) -> f64 {
    let cmd = Command::<f64, N>::new(freq, [0.5; N], [0.1; N], biases).unwrap();
    let mut a = LinearCpg::new(cmd).unwrap();
    let mut b = LinearCpg::new(cmd)
        .unwrap()
        .with_integrator(Integrator::Rk4);
    a.set_state(nontrivial_state()).unwrap();
    b.set_state(nontrivial_state()).unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..20_000 {
        a.step_corrected(1e-4, &corr).unwrap();
        b.step_corrected(1e-4, &corr).unwrap();
        worst = worst.max(max_diff(&a.state(), &b.state()));
    }
    worst
}

#[test]
fn exact_agrees_with_rk4_n3() {
    let w = exact_vs_rk4::<3>(1.0, &[-0.7, -1.6], [0.0; 3]);
    assert!(w < 1e-9, "max difference {w:e}");
}

#[test]
fn exact_agrees_with_rk4_n2_underdamped() {
    let w = exact_vs_rk4::<2>(2.5, &[-0.7], [0.0; 2]);
    assert!(w < 1e-9, "max difference {w:e}");
}

#[test]
fn exact_agrees_with_rk4_n7_with_correction() {
    let w = exact_vs_rk4::<7>(
        0.75,
        &[-0.3, -0.6, -0.9, -1.2, -1.5, -1.8],
        [-0.8, 0.1, 0.0, 0.3, 0.0, 0.0, 0.2],
    );
    assert!(w < 1e-9, "max difference {w:e}");
}

/// Wrap-invariant observables: outputs, output rates, phase differences and
/// phase velocities.
fn observables<const N: usize>(c: &LinearCpg<f64, N>) -> Vec<f64> {
    let s = c.state();
    let mut v = Vec::new();
    v.extend(c.theta());
    v.extend(c.theta_dot());
    v.extend((1..N).map(|i| s.phi[i] - s.phi[0]));
    v.extend(s.dphi);
    v.extend(s.r);
    v.extend(s.x);
    v
}

fn obs_diff<const N: usize>(a: &LinearCpg<f64, N>, b: &LinearCpg<f64, N>) -> f64 {
    observables(a)
        .iter()
        .zip(observables(b))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Issue item 2: at the firmware's 20 ms the exact stepper has no error
/// growth. (a) During the transient it matches a 0.1 ms reference at every
/// 20 ms sample to rounding, where RK4 at 20 ms is off by ~1e-4. (b) Over
/// 100 s (5000 steps) it stays at rounding level against the closed form
/// taken in one 10 s step per block (phases wrapped, so the unbounded phase
/// adds no rounding).
#[test]
fn exact_has_no_error_growth_at_20ms() {
    let cmd = Command::<f64, 3>::new(2.5, [0.42, 0.31, 0.40], [0.0; 3], &[-0.70, -1.41]).unwrap();
    let mk = || {
        let mut c = LinearCpg::new(cmd).unwrap();
        c.set_state(nontrivial_state()).unwrap();
        c
    };
    let (mut fine, mut coarse, mut jump) = (mk(), mk(), mk());
    let mut rk4 = mk().with_integrator(Integrator::Rk4);
    let (mut worst_exact, mut worst_rk4) = (0.0f64, 0.0f64);
    for _ in 0..100 {
        coarse.step(0.02).unwrap();
        rk4.step(0.02).unwrap();
        for _ in 0..200 {
            fine.step(1e-4).unwrap();
        }
        worst_exact = worst_exact.max(obs_diff(&coarse, &fine));
        worst_rk4 = worst_rk4.max(obs_diff(&rk4, &fine));
    }
    eprintln!("transient max error at 20 ms: exact {worst_exact:e}, rk4 {worst_rk4:e}");
    assert!(
        worst_exact < 1e-9,
        "transient: exact at 20 ms vs 0.1 ms: {worst_exact:e}"
    );
    assert!(
        worst_rk4 > 1e-5,
        "transient: RK4 at 20 ms should be visibly off: {worst_rk4:e}"
    );

    let mut coarse = mk();
    let mut errs = Vec::new();
    for _ in 0..10 {
        jump.step(10.0).unwrap();
        jump.wrap_phases();
        for _ in 0..500 {
            coarse.step(0.02).unwrap();
            coarse.wrap_phases();
        }
        errs.push(obs_diff(&coarse, &jump));
    }
    let worst = errs.iter().cloned().fold(0.0, f64::max);
    eprintln!("100 s at 20 ms vs closed form, per 10 s: {errs:?}");
    assert!(worst < 1e-11, "100 s at 20 ms vs closed form: {errs:?}");
}

/// The correction is a zero-order hold on the desired phase velocity: a
/// constant correction delta on every joint is the same as nu + delta / 2 pi
/// (with the gains held fixed).
#[test]
fn uniform_correction_equals_frequency_shift() {
    use shoal_cpg::Gains;
    let gains = Gains::fixed(11.68, 11.68, 5.84);
    let delta = 0.37;
    let a_cmd = Command::<f64, 3>::new(1.0, [0.5; 3], [0.0; 3], &[-0.7, -1.6]).unwrap();
    let b_cmd = a_cmd
        .with_freq(1.0 + delta / std::f64::consts::TAU)
        .unwrap();
    let mut a = LinearCpg::with_gains(a_cmd, gains).unwrap();
    let mut b = LinearCpg::with_gains(b_cmd, gains).unwrap();
    for _ in 0..3000 {
        a.step_corrected(1e-3, &[delta; 3]).unwrap();
        b.step(1e-3).unwrap();
    }
    let d = max_diff(&a.state(), &b.state());
    assert!(d < 1e-10, "{d:e}");
}

/// Eq. (4.9) steady state: a constant correction delta on joint 1 only shifts
/// the locked phase lags by the deviation-mode equilibrium
/// b (delta_i - mean delta) / a, a = N mu^2, b = 2 (N-1) mu.
#[test]
fn first_joint_correction_steady_state() {
    let mu = 5.84;
    let cmd = Command::<f64, 3>::new(1.0, [0.5; 3], [0.0; 3], &[-0.7, -1.6]).unwrap();
    let mut cpg = LinearCpg::new(cmd).unwrap();
    let delta = -0.9;
    for _ in 0..20_000 {
        cpg.step_corrected(1e-3, &[delta, 0.0, 0.0]).unwrap();
    }
    let s = cpg.state();
    let (a, b) = (3.0 * mu * mu, 4.0 * mu);
    let d1 = b * (delta - delta / 3.0) / a;
    let d2 = b * (0.0 - delta / 3.0) / a;
    let lag = s.phi[1] - s.phi[0];
    assert!((lag - (-0.7 + d2 - d1)).abs() < 1e-9, "lag {lag}");
    // Common phase velocity: 2 pi nu + mean(delta).
    for v in s.dphi {
        assert!((v - (std::f64::consts::TAU + delta / 3.0)).abs() < 1e-9);
    }
}

/// f32 and f64 agree to f32 precision (generic over the float type).
#[test]
fn f32_tracks_f64() {
    let c64 = Command::<f64, 3>::new(1.0, [0.5; 3], [0.0; 3], &[-0.7, -1.6]).unwrap();
    let c32 = Command::<f32, 3>::new(1.0, [0.5; 3], [0.0; 3], &[-0.7, -1.6]).unwrap();
    let mut a = LinearCpg::new(c64).unwrap();
    let mut b = LinearCpg::new(c32).unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..500 {
        a.step(0.02).unwrap();
        b.step(0.02).unwrap();
        for (x, y) in a.theta().iter().zip(b.theta()) {
            worst = worst.max((x - f64::from(y)).abs());
        }
    }
    assert!(worst < 1e-4, "{worst:e}");
}

/// Wrapping phases changes neither the outputs nor the future.
#[test]
fn wrap_phases_is_transparent() {
    let cmd = Command::<f64, 3>::new(2.0, [0.5; 3], [0.1; 3], &[-0.7, -1.6]).unwrap();
    let mut a = LinearCpg::new(cmd).unwrap();
    for _ in 0..5000 {
        a.step(1e-3).unwrap();
    }
    let mut b = a.clone();
    b.wrap_phases();
    assert!(b.phases()[0] >= 0.0 && b.phases()[0] < std::f64::consts::TAU);
    for _ in 0..1000 {
        a.step(1e-3).unwrap();
        b.step(1e-3).unwrap();
    }
    for (x, y) in a.theta().iter().zip(b.theta()) {
        assert!((x - y).abs() < 1e-10);
    }
}

/// Both models behind one trait object (e.g. a simulator switching models).
#[test]
fn trait_objects() {
    use shoal_cpg::IjspeertCpg;
    let cmd = Command::<f64, 3>::new(1.0, [0.5; 3], [0.0; 3], &[-0.7, -1.6]).unwrap();
    let mut models: Vec<Box<dyn Cpg<f64, 3> + Send>> = vec![
        Box::new(LinearCpg::new(cmd).unwrap()),
        Box::new(IjspeertCpg::new(cmd).unwrap()),
    ];
    for m in models.iter_mut() {
        for _ in 0..5000 {
            m.step(1e-3).unwrap();
        }
        let p = m.phases();
        assert!((p[1] - p[0] + 0.7).abs() < 1e-3);
        assert!((m.time() - 5.0).abs() < 1e-9);
    }
}

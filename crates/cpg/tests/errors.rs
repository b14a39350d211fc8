//! Invalid input returns typed errors, never panics (issue item 9), and the
//! servo helper saturates (item 8).

use shoal_cpg::{
    Command, Cpg, CpgError, CpgState, Gains, IjspeertCpg, IjspeertParams, LinearCpg, ServoMap,
};

fn cmd() -> Command<f64, 3> {
    Command::new(1.0, [0.5; 3], [0.0; 3], &[-0.7, -1.6]).unwrap()
}

#[test]
fn command_validation() {
    // N < 2 is a compile error (doc tests of Command::new, LinearCpg,
    // IjspeertCpg); a run-time joint count is checked by the dynamic front.
    use shoal_cpg::dynamic::DynCommand;
    assert!(matches!(
        DynCommand::new(1.0, vec![0.5], vec![0.0], vec![]),
        Err(CpgError::TooFewJoints(1))
    ));
    assert!(matches!(
        DynCommand::new(1.0, vec![], vec![], vec![]),
        Err(CpgError::TooFewJoints(0))
    ));
    assert!(matches!(
        Command::<f64, 3>::new(f64::NAN, [0.5; 3], [0.0; 3], &[-0.7, -1.6]),
        Err(CpgError::NotFinite {
            what: "frequency",
            ..
        })
    ));
    assert!(matches!(
        Command::<f64, 3>::new(-1.0, [0.5; 3], [0.0; 3], &[-0.7, -1.6]),
        Err(CpgError::Negative {
            what: "frequency",
            ..
        })
    ));
    assert!(matches!(
        Command::<f64, 3>::new(1.0, [0.5, -0.1, 0.5], [0.0; 3], &[-0.7, -1.6]),
        Err(CpgError::Negative {
            what: "amplitude",
            ..
        })
    ));
    assert!(matches!(
        Command::<f64, 3>::new(1.0, [0.5; 3], [0.0, f64::INFINITY, 0.0], &[-0.7, -1.6]),
        Err(CpgError::NotFinite { what: "offset", .. })
    ));
    assert!(matches!(
        Command::<f64, 3>::new(1.0, [0.5; 3], [0.0; 3], &[-0.7]),
        Err(CpgError::Length {
            expected: 2,
            got: 1,
            ..
        })
    ));
    assert!(matches!(
        Command::<f32, 3>::new(1.0, [0.5; 3], [0.0; 3], &[-0.7, f32::NAN]),
        Err(CpgError::NotFinite { .. })
    ));
}

#[test]
fn stepping_validation() {
    let mut c = LinearCpg::new(cmd()).unwrap();
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(c.step(dt).is_err(), "dt = {dt}");
    }
    assert!(matches!(
        c.step(0.0),
        Err(CpgError::NotPositive {
            what: "time step dt",
            ..
        })
    ));
    assert!(c.step_corrected(1e-3, &[0.0, f64::NAN, 0.0]).is_err());
    let mut s = CpgState::zero();
    s.dr[2] = f64::NAN;
    assert!(c.set_state(s).is_err());
    let mut ij = IjspeertCpg::new(cmd()).unwrap();
    assert!(ij.step(-1.0).is_err());
    assert!(ij.set_state(s).is_err());
    // The state was left untouched by the failures.
    assert_eq!(c.state(), CpgState::zero());
    assert_eq!(c.time(), 0.0);
}

#[test]
fn gain_validation() {
    // Zero frequency with frequency-following gains: alpha = 0 is rejected.
    let z = Command::<f64, 3>::new(0.0, [0.5; 3], [0.0; 3], &[-0.7, -1.6]).unwrap();
    assert!(matches!(
        LinearCpg::new(z),
        Err(CpgError::NotPositive { .. })
    ));
    // ... but fixed gains allow holding a posture at nu = 0.
    let mut c = LinearCpg::with_gains(z, Gains::fixed(10.0, 10.0, 5.0)).unwrap();
    c.step(1e-3).unwrap();
    assert!(LinearCpg::with_gains(cmd(), Gains::fixed(10.0, -1.0, 5.0)).is_err());
    assert!(
        LinearCpg::with_gains(
            cmd(),
            Gains {
                alpha: None,
                beta: None,
                mu: Some(f64::NAN)
            }
        )
        .is_err()
    );
    let mut c = LinearCpg::new(cmd()).unwrap();
    assert!(c.set_command(z).is_err());
    for p in [
        IjspeertParams {
            a_r: 0.0,
            a_x: 20.0,
            w: 5.0,
        },
        IjspeertParams {
            a_r: 20.0,
            a_x: f64::NAN,
            w: 5.0,
        },
        IjspeertParams {
            a_r: 20.0,
            a_x: 20.0,
            w: -5.0,
        },
    ] {
        assert!(IjspeertCpg::with_params(cmd(), p).is_err());
    }
}

#[test]
fn structural_parameters_follow_frequency() {
    let c = LinearCpg::new(cmd().with_freq(4.69 / std::f64::consts::TAU).unwrap()).unwrap();
    let (a, b, m) = c.structure();
    // Chapter 4 quotes alpha = beta = 8.72/s and mu = 4.36/s at omega = 4.69 rad/s.
    assert!(
        (a - 8.72).abs() < 0.01 && (b - 8.72).abs() < 0.01 && (m - 4.36).abs() < 0.01,
        "{a} {b} {m}"
    );
}

#[test]
fn servo_saturates() {
    let s = ServoMap::<f64>::default();
    let p = s.pulse(0.0).unwrap();
    assert_eq!((p.width_us, p.saturated), (1500.0, false));
    let p = s.pulse(std::f64::consts::FRAC_PI_4).unwrap();
    assert!((p.width_us - 1950.0).abs() < 1e-9 && !p.saturated);
    let p = s.pulse(2.0).unwrap();
    assert_eq!((p.width_us, p.saturated), (2400.0, true));
    let p = s.pulse(-2.0).unwrap();
    assert_eq!((p.width_us, p.saturated), (600.0, true));
    assert!(s.pulse(f64::NAN).is_err());
    assert_eq!(s.pulse_us(0.1).unwrap(), (1557, false));
    assert!(ServoMap::new(1500.0, 500.0, 2000.0, 1000.0).is_err());
    assert!(ServoMap::new(1500.0, 0.0, 1000.0, 2000.0).is_err());
    let maps = [ServoMap::<f32>::default(); 3];
    let out = shoal_cpg::servo::pulses(&maps, &[0.0, 3.0, -0.1]).unwrap();
    assert!(!out[0].saturated && out[1].saturated && !out[2].saturated);
}

/// The fast sin/cos of the outputs against std (documented accuracy).
#[test]
fn fast_sin_cos_accuracy() {
    use rand::RngExt;
    use shoal_cpg::real::sin_cos_f64;
    let mut rng = shoal_cpg::apso::stream(11, 0, 0);
    let mut worst: f64 = 0.0;
    let mut check = |x: f64| {
        let (s, c) = sin_cos_f64(x);
        worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
    };
    for _ in 0..200_000 {
        check(rng.random_range(-10.0..10.0));
        check(rng.random_range(-1e6..1e6));
    }
    for k in -2000..2000 {
        // near multiples of pi/2 (cancellation in the reduction)
        let x = k as f64 * std::f64::consts::FRAC_PI_2;
        check(x);
        check(x + 1e-9);
    }
    // shoal_math::sincos's documented bound up to |x| = 1.5e6.
    assert!(worst <= 4e-16, "max abs error {worst:e}");
    let (s, c) = sin_cos_f64(f64::NAN);
    assert!(s.is_nan() && c.is_nan());
    // Beyond the polynomial path: libm's cos, within an ulp of std's.
    assert!((sin_cos_f64(2e6).1 - 2e6f64.cos()).abs() <= 1.2e-16);
    let (s32, c32) = shoal_cpg::Real::sin_cos_fast(1.3f32);
    assert!(
        (s32 - 1.3f32.sin()).abs() <= f32::EPSILON && (c32 - 1.3f32.cos()).abs() <= f32::EPSILON
    );
}

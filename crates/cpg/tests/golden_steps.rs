//! Golden steps (issue 16): the bits of everything a step produces, pinned
//! from the code before the step was optimised, so that any optimisation
//! keeps behaviour bit-identical.
//!
//! Each scenario runs 1000 steps of one CPG and, at steps 1, 10, 100, 500
//! and 1000, pins with `to_bits()` the outputs theta (eq. 3.4 / 3.19)
//! explicitly and an FNV-1a hash of the bits of the full state (r, r', x,
//! x', phi, phi'), theta, theta' and the time. Mid-way the scenarios change
//! the command (from the transition layer for N = 3), use a phase-velocity
//! correction (`step_corrected` and the infallible `advance`), change dt,
//! the gains and wrap the phases, so the coefficient caches are exercised.
//!
//! `GOLDEN_PRINT=1 cargo test -p shoal-cpg --test golden_steps -- --nocapture`
//! prints the tables instead of checking them.

use shoal_cpg::{
    Command, Cpg, Gains, IjspeertCpg, Integrator, LinearCpg, Real, TimeStep, TransitionLayer,
};

const CHECKPOINTS: [usize; 5] = [1, 10, 100, 500, 1000];

/// Bits of one float, widened to u64.
trait Bits: Real {
    fn bits(self) -> u64;
}
impl Bits for f64 {
    fn bits(self) -> u64 {
        self.to_bits()
    }
}
impl Bits for f32 {
    fn bits(self) -> u64 {
        u64::from(self.to_bits())
    }
}

/// FNV-1a over the bits of every value a step produces.
fn digest<T: Bits, const N: usize, C: Cpg<T, N>>(c: &C) -> u64 {
    let s = c.state();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |v: T| {
        for b in v.bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for arr in [
        s.r,
        s.dr,
        s.x,
        s.dx,
        s.phi,
        s.dphi,
        c.theta(),
        c.theta_dot(),
    ] {
        arr.into_iter().for_each(&mut eat);
    }
    for arr in [
        c.phases(),
        c.phase_velocities(),
        c.amplitudes(),
        c.offsets(),
    ] {
        arr.into_iter().for_each(&mut eat);
    }
    eat(c.time());
    h
}

/// (hash, theta bits) at each checkpoint.
type Trace = Vec<(u64, Vec<u64>)>;

fn command_n<T: Real, const N: usize>(freq: f64, amp: f64, off: f64) -> Command<T, N> {
    let biases: [T; N] = core::array::from_fn(|i| T::of(-0.5 * i as f64));
    let amps: [T; N] = core::array::from_fn(|i| T::of(amp + 0.01 * i as f64));
    Command::new(T::of(freq), amps, [T::of(off); N], &biases[1..]).expect("valid")
}

fn correction<T: Real, const N: usize>() -> [T; N] {
    core::array::from_fn(|i| T::of(if i == 0 { 0.3 } else { -0.1 * i as f64 }))
}

/// The second command: from the transition layer for N = 3, else direct.
fn second_command<T: Real, const N: usize>() -> Command<T, N> {
    if N == 3 {
        let c = TransitionLayer::<T>::default()
            .command(T::of(2.5), T::of(0.3))
            .expect("valid");
        Command::from_pattern(
            c.freq(),
            core::array::from_fn(|i| c.amplitudes()[i]),
            core::array::from_fn(|i| c.offsets()[i]),
            core::array::from_fn(|i| c.pattern()[i]),
        )
        .expect("valid")
    } else {
        command_n(2.5, 0.3, 0.2)
    }
}

/// The linear CPG: plain steps, a command change at 300, corrections from
/// 400, dt 20 ms from 500, fixed gains at 700, `advance` from 800, phase
/// wrapping from 900.
fn linear_trace<T: Bits, const N: usize>(integrator: Integrator) -> Trace {
    let mut c = LinearCpg::new(command_n::<T, N>(1.0, 0.5, 0.0))
        .expect("valid")
        .with_integrator(integrator);
    let corr = correction::<T, N>();
    let mut out = Vec::new();
    for k in 1..=1000usize {
        if k == 300 {
            c.set_command(second_command()).expect("valid");
        }
        if k == 700 {
            c.set_gains(Gains::fixed(T::of(8.72), T::of(8.72), T::of(4.36)))
                .expect("valid");
        }
        let dt = if k < 500 { T::of(1e-3) } else { T::of(0.02) };
        if k < 400 {
            c.step(dt).expect("valid");
        } else if k < 800 {
            c.step_corrected(dt, &corr).expect("valid");
        } else {
            c.advance(TimeStep::new(dt).expect("valid"), &corr);
        }
        if k >= 900 {
            c.wrap_phases();
        }
        if CHECKPOINTS.contains(&k) {
            out.push((digest(&c), c.theta().iter().map(|v| v.bits()).collect()));
        }
    }
    out
}

/// Ijspeert's CPG: plain steps, a command change at 300, corrections from
/// 400, dt 5 ms from 500.
fn ijspeert_trace<T: Bits, const N: usize>() -> Trace {
    let mut c = IjspeertCpg::new(command_n::<T, N>(1.0, 0.5, 0.0)).expect("valid");
    let corr = correction::<T, N>();
    let mut out = Vec::new();
    for k in 1..=1000usize {
        if k == 300 {
            c.set_command(second_command()).expect("valid");
        }
        let dt = if k < 500 { T::of(1e-3) } else { T::of(5e-3) };
        if k < 400 {
            c.step(dt).expect("valid");
        } else {
            c.step_corrected(dt, &corr).expect("valid");
        }
        if CHECKPOINTS.contains(&k) {
            out.push((digest(&c), c.theta().iter().map(|v| v.bits()).collect()));
        }
    }
    out
}

fn check(name: &str, got: Trace, want: &[(u64, &[u64])]) {
    if std::env::var_os("GOLDEN_PRINT").is_some() {
        println!("const {name}: &[(u64, &[u64])] = &[");
        for (h, th) in &got {
            let th: Vec<String> = th.iter().map(|b| format!("{b:#x}")).collect();
            println!("    ({h:#018x}, &[{}]),", th.join(", "));
        }
        println!("];");
        return;
    }
    assert_eq!(got.len(), want.len(), "{name}: checkpoints");
    for (i, ((h, th), (wh, wth))) in got.iter().zip(want).enumerate() {
        assert_eq!(
            th.as_slice(),
            *wth,
            "{name}: theta bits at step {}",
            CHECKPOINTS[i]
        );
        assert_eq!(h, wh, "{name}: state hash at step {}", CHECKPOINTS[i]);
    }
}

// Printed from the code of commit 6c9eba4 (before issue 16's CPG work).
const IJ_RK4_F32_10: &[(u64, &[u64])] = &[
    (
        0x712ac2918251a194,
        &[
            0x37d05178, 0x37d47c10, 0x37d8a6a6, 0x37dcd13d, 0x37e0fbd5, 0x37e5266c, 0x37e95103,
            0x37ed7b9b, 0x37f1a630, 0x37f5d0c7,
        ],
    ),
    (
        0xcc9b0095995fbaf5,
        &[
            0x3b190356, 0x3b1c12b1, 0x3b1f221b, 0x3b223196, 0x3b25411f, 0x3b2850b0, 0x3b2b6041,
            0x3b2e6fca, 0x3b317f41, 0x3b348ea6,
        ],
    ),
    (
        0xaeeaf51261baafdb,
        &[
            0x3dd253e0, 0x3dd308bc, 0x3dd6dbc4, 0x3dddeb60, 0x3de76a8f, 0x3df203c9, 0x3dfc45b2,
            0x3e027823, 0x3e058ba9, 0x3e07179b,
        ],
    ),
    (
        0x5a4f930c9ca6d801,
        &[
            0x3e8e2f77, 0x3ed940bb, 0x3efec9df, 0x3ef51c90, 0x3ebc318c, 0x3e4085b2, 0xbc8cedb4,
            0xbe496ac6, 0xbe9b55a2, 0xbe9d2ef1,
        ],
    ),
    (
        0x211a95b31bc6a47b,
        &[
            0x3e46a29d, 0x3eb2ee4e, 0x3ef10d52, 0x3f078c1c, 0x3f0195c1, 0x3ecdd459, 0x3e75128c,
            0x3d6a2654, 0xbdc90c7a, 0xbe3d4695,
        ],
    ),
];
const IJ_RK4_F32_3: &[(u64, &[u64])] = &[
    (0xaaae65fe37d1dce4, &[0x37d05178, 0x37d47c10, 0x37d8a6a6]),
    (0x0d84ae29c81d0702, &[0x3b190361, 0x3b1c12f1, 0x3b1f2282]),
    (0x64c08e1bb17e4a0f, &[0x3dd54d4c, 0x3ddf34da, 0x3de91620]),
    (0xb2d89ded3572ecca, &[0x3f0bdcca, 0x3ea48f19, 0xbdb892f6]),
    (0xc53242f14641888a, &[0x3eebbf9c, 0x3f15a5c4, 0x3ec26ba1]),
];
const IJ_RK4_F64_10: &[(u64, &[u64])] = &[
    (
        0x959e639c95952a7c,
        &[
            0x3efa0a2eef4ea3f5,
            0x3efa8f81cb0c671d,
            0x3efb14d4a6dc01a3,
            0x3efb9a2782bf64d7,
            0x3efc1f7a5eb39aca,
            0x3efca4cd3ab15587,
            0x3efd2a2016ae9cae,
            0x3efdaf72f2a13722,
            0x3efe34c5ce813b51,
            0x3efeba18aa4b219c,
        ],
    ),
    (
        0x2a1db1027e7caa0e,
        &[
            0x3f63206aa3fc0679,
            0x3f638255f5423e95,
            0x3f63e44331693294,
            0x3f6446328df2f9b8,
            0x3f64a823b8e8bd27,
            0x3f650a15e8c6e61b,
            0x3f656c080b5aa56c,
            0x3f65cdf9084ffd19,
            0x3f662fe807221892,
            0x3f6691d4a737d444,
        ],
    ),
    (
        0x26c12b542be1194b,
        &[
            0x3fba4a7c10ded436,
            0x3fba6117527f8eed,
            0x3fbadb7903a96845,
            0x3fbbbd6ba775b8f6,
            0x3fbced51db46e502,
            0x3fbe4078f7b54e1a,
            0x3fbf88b6a3795b64,
            0x3fc04f042e651933,
            0x3fc0b174f9bbd048,
            0x3fc0e2f366178335,
        ],
    ),
    (
        0x136d015d4f257ef3,
        &[
            0x3fd1c5eeba8dd7f8,
            0x3fdb2816e821e4da,
            0x3fdfd93be936cc37,
            0x3fdea3924f0b951f,
            0x3fd78631695ea585,
            0x3fc810b47d783141,
            0xbf919da41ea1a58c,
            0xbfc92d594eb5c9ca,
            0xbfd36ab4bcfdcf78,
            0xbfd3a5df0e145298,
        ],
    ),
    (
        0xb3a79d635fb5abe2,
        &[
            0x3fc8d704b48eca5f,
            0x3fd65f01991f23a1,
            0x3fde226e3ff968cb,
            0x3fe0f18ddc8c3350,
            0x3fe03262bcaf2b18,
            0x3fd9b941d71fcba9,
            0x3fce9f1a20d5f61a,
            0x3fad38860e09fd04,
            0xbfb925bc4b6b4e44,
            0xbfc7a960966d98f2,
        ],
    ),
];
const IJ_RK4_F64_3: &[(u64, &[u64])] = &[
    (
        0x4b59bd176268405c,
        &[0x3efa0a2eef5b01ee, 0x3efa8f81cb56b71f, 0x3efb14d4a75421e3],
    ),
    (
        0x4322d0e84606655a,
        &[0x3f63206bf85e24cd, 0x3f63825df0bda4fd, 0x3f63e450172544e3],
    ),
    (
        0x8a8d3c1bf798a89f,
        &[0x3fbaa9a9ac97ef69, 0x3fbbe69afc04bbb2, 0x3fbd22c479ace2e1],
    ),
    (
        0xbaa383458c0286c8,
        &[0x3fe17b985c436e44, 0x3fd491e0fb781b5d, 0xbfb71269c452976e],
    ),
    (
        0x38efe2392c724de5,
        &[0x3fdd7747a281ab00, 0x3fe2b49d7a7dd9b6, 0x3fd84d970d037420],
    ),
];
const LIN_EXACT_F32_10: &[(u64, &[u64])] = &[
    (
        0x44c896a69d428608,
        &[
            0x380ddffe, 0x3810bffe, 0x38137fff, 0x38167fff, 0x38193fff, 0x381bffff, 0x381f0000,
            0x3821c000, 0x38248000, 0x38278000,
        ],
    ),
    (
        0x73375b32338841cf,
        &[
            0x3b4e8f3b, 0x3b52c002, 0x3b56f253, 0x3b5b2210, 0x3b5f4d1a, 0x3b637a51, 0x3b67a497,
            0x3b6bc8cd, 0x3b6fefd4, 0x3b74118d,
        ],
    ),
    (
        0x6a0fca528bb6042f,
        &[
            0x3d86e922, 0x3db0d904, 0x3dd9455f, 0x3dff5dde, 0x3e112b49, 0x3e20b5df, 0x3e2df30d,
            0x3e388f22, 0x3e4040c9, 0x3e44ca60,
        ],
    ),
    (
        0x0c74a4128d8ebf3d,
        &[
            0x3eaed026, 0x3eeb37fc, 0x3f049280, 0x3f017562, 0x3ed7bb44, 0x3e8f6bd1, 0x3de470db,
            0xbd3f6610, 0xbe21247a, 0xbe44bf1c,
        ],
    ),
    (
        0xa190a52f833448ff,
        &[
            0xbd9d837c, 0xbdca3cf8, 0xbca62e68, 0x3e03b850, 0x3e9db45a, 0x3eeebd59, 0x3f0e1c00,
            0x3f0b4a6b, 0x3edca232, 0x3e79627b,
        ],
    ),
];
const LIN_EXACT_F32_3: &[(u64, &[u64])] = &[
    (0x6796e9e3c17c18ff, &[0x380de000, 0x3810c000, 0x38138000]),
    (0xa78131b0dc75c980, &[0x3b4ed3c6, 0x3b52f6c0, 0x3b571c75]),
    (0x8fcc68769c8dfb33, &[0x3e118871, 0x3e1da7e1, 0x3e27a089]),
    (0x917888ceef697dd7, &[0x3f1fee5c, 0x3eb59d44, 0xbe480c39]),
    (0xca6e7e02a935ab62, &[0x3f267782, 0x3eb37ff4, 0xbe5f53fb]),
];
const LIN_EXACT_F64_10: &[(u64, &[u64])] = &[
    (
        0xa44ffb796463201c,
        &[
            0x3f01be162e138bc1,
            0x3f0218edba170b65,
            0x3f0273c544a3b642,
            0x3f02ce9ccd9aaa7d,
            0x3f03297454dce636,
            0x3f03844bda4b6790,
            0x3f03df235dc72caf,
            0x3f0439fadf3133b3,
            0x3f0494d25e6a7ac1,
            0x3f04efa9db53fffc,
        ],
    ),
    (
        0xf54df321f2a79edb,
        &[
            0x3f69d2548bb0a56c,
            0x3f6a588f8e082b58,
            0x3f6ade9bea043fa3,
            0x3f6b6475bdff2c08,
            0x3f6bea1928a82254,
            0x3f6c6f8249135e28,
            0x3f6cf4ad3eca4a1b,
            0x3f6d799629db80fd,
            0x3f6dfe392aeb0105,
            0x3f6e829263421eb6,
        ],
    ),
    (
        0x213fa7f59cfdf237,
        &[
            0x3fb0dd3fb944075e,
            0x3fb61b3df35405fa,
            0x3fbb28cc33724e2e,
            0x3fbfebe06d0ef8a3,
            0x3fc2257c0363a910,
            0x3fc416cdc2fb4c49,
            0x3fc5be70426cd073,
            0x3fc711f3ac2da583,
            0x3fc80828e9710003,
            0x3fc899585366e65e,
        ],
    ),
    (
        0x0effda74a7767c18,
        &[
            0x3fd5da19c06395e6,
            0x3fdd6711ed618610,
            0x3fe0925245160f04,
            0x3fe02ea8dddf12c2,
            0x3fdaf74f64db5b24,
            0x3fd1ed4ced09d0ef,
            0x3fbc8d98b72c871d,
            0xbfa7ed7a467e57d4,
            0xbfc424b1d304b9e4,
            0xbfc897dc7d4394fc,
        ],
    ),
    (
        0xfb51f7feed7e12cc,
        &[
            0xbfb3aac845e9b7de,
            0xbfb94ba8feddecee,
            0xbf94f32cd52de900,
            0x3fc06f28e2db3fcd,
            0x3fd3b298f945622c,
            0x3fddd4e4390687b8,
            0x3fe1c3234f45665e,
            0x3fe16a2146f6ecf3,
            0x3fdb97f613b679fd,
            0x3fcf35c793945ca5,
        ],
    ),
];
const LIN_EXACT_F64_3: &[(u64, &[u64])] = &[
    (
        0x501c1d612360102d,
        &[0x3f01be167368b269, 0x3f0218edf141aaec, 0x3f0273c56eee1351],
    ),
    (
        0x6a1e897b1f81ca2e,
        &[0x3f69dae5fe791922, 0x3f6a5f676ce6f325, 0x3f6ae3e041e8bbbc],
    ),
    (
        0x7bad5b5b872578ba,
        &[0x3fc23115361d1ecb, 0x3fc3b50552b7d5bb, 0x3fc4f41c136adf6d],
    ),
    (
        0x6da76fe4a7b3b034,
        &[0x3fe3fdceac85701e, 0x3fd6b3a8acf14f0a, 0xbfc901a5cdbaef0e],
    ),
    (
        0xdde4e953d684aac6,
        &[0x3fe4d035b72f0696, 0x3fd673597801ab9e, 0xbfcbe32338118340],
    ),
];
const LIN_RK4_F32_10: &[(u64, &[u64])] = &[
    (
        0x03370eb5465497da,
        &[
            0x380df0b4, 0x3810c76f, 0x38139e2d, 0x381674e9, 0x38194ba6, 0x381c2261, 0x381ef91e,
            0x3821cfdb, 0x3824a695, 0x38277d51,
        ],
    ),
    (
        0x888030b35dc441fb,
        &[
            0x3b4e92a7, 0x3b52c480, 0x3b56f4e2, 0x3b5b23b0, 0x3b5f50ce, 0x3b637c16, 0x3b67a56d,
            0x3b6bccb5, 0x3b6ff1cb, 0x3b741497,
        ],
    ),
    (
        0x2047bb505a2b6c9c,
        &[
            0x3d86e9fc, 0x3db0d9f2, 0x3dd94662, 0x3dff5f02, 0x3e112be0, 0x3e20b66e, 0x3e2df386,
            0x3e388f9f, 0x3e404144, 0x3e44cac5,
        ],
    ),
    (
        0xac487bfe327f4b0f,
        &[
            0x3eaed0b7, 0x3eeb387e, 0x3f049290, 0x3f017545, 0x3ed7ba7f, 0x3e8f6a58, 0x3de46cba,
            0xbd3f6c7c, 0xbe2125c1, 0xbe44bf21,
        ],
    ),
    (
        0x92a265fa08d40009,
        &[
            0x7fc00000, 0x7fc00000, 0x7fc00000, 0x7fc00000, 0x7fc00000, 0x7fc00000, 0x7fc00000,
            0x7fc00000, 0x7fc00000, 0x7fc00000,
        ],
    ),
];
const LIN_RK4_F64_3: &[(u64, &[u64])] = &[
    (
        0x40ae960d77d1f1c0,
        &[0x3f01be1693330126, 0x3f0218ee11aea394, 0x3f0273c58ffdd5e0],
    ),
    (
        0xa5f5344ab6dd83a5,
        &[0x3f69dae602d3853e, 0x3f6a5f677157bc8f, 0x3f6ae3e0466fe39a],
    ),
    (
        0xa55ab6e98bee67ae,
        &[0x3fc23115363a9e8c, 0x3fc3b50552dc8e16, 0x3fc4f41c13953caa],
    ),
    (
        0x594e81605d2d1f8c,
        &[0x3fe3fdcd0a938358, 0x3fd6b3a52b567c18, 0xbfc901a65b52c883],
    ),
    (
        0x29b62b1f642392e6,
        &[0x3fe4d035b72f19ba, 0x3fd673597801de27, 0xbfcbe32338111463],
    ),
];

#[test]
fn linear_exact_f64_n3() {
    check(
        "LIN_EXACT_F64_3",
        linear_trace::<f64, 3>(Integrator::Exact),
        LIN_EXACT_F64_3,
    );
}

#[test]
fn linear_exact_f64_n10() {
    check(
        "LIN_EXACT_F64_10",
        linear_trace::<f64, 10>(Integrator::Exact),
        LIN_EXACT_F64_10,
    );
}

#[test]
fn linear_exact_f32_n3() {
    check(
        "LIN_EXACT_F32_3",
        linear_trace::<f32, 3>(Integrator::Exact),
        LIN_EXACT_F32_3,
    );
}

#[test]
fn linear_exact_f32_n10() {
    check(
        "LIN_EXACT_F32_10",
        linear_trace::<f32, 10>(Integrator::Exact),
        LIN_EXACT_F32_10,
    );
}

#[test]
fn linear_rk4_f64_n3() {
    check(
        "LIN_RK4_F64_3",
        linear_trace::<f64, 3>(Integrator::Rk4),
        LIN_RK4_F64_3,
    );
}

#[test]
fn linear_rk4_f32_n10() {
    check(
        "LIN_RK4_F32_10",
        linear_trace::<f32, 10>(Integrator::Rk4),
        LIN_RK4_F32_10,
    );
}

#[test]
fn ijspeert_rk4_f64_n3() {
    check("IJ_RK4_F64_3", ijspeert_trace::<f64, 3>(), IJ_RK4_F64_3);
}

#[test]
fn ijspeert_rk4_f64_n10() {
    check("IJ_RK4_F64_10", ijspeert_trace::<f64, 10>(), IJ_RK4_F64_10);
}

#[test]
fn ijspeert_rk4_f32_n3() {
    check("IJ_RK4_F32_3", ijspeert_trace::<f32, 3>(), IJ_RK4_F32_3);
}

#[test]
fn ijspeert_rk4_f32_n10() {
    check("IJ_RK4_F32_10", ijspeert_trace::<f32, 10>(), IJ_RK4_F32_10);
}

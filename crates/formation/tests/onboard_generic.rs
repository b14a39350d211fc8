//! The generic on-board law (`onboard::{LawFloat, PhaseLaw, FishPhase,
//! velocity_from_sums}`, eqs. 4.2-4.4 and 4.9): the f64 law is bit for bit
//! the f64-only law it replaced, the f32 law agrees with it within the
//! stated tolerance, and two f32 fish reach antiphase.

use shoal_formation::math::{antiphase_error, sincos, sincos_f32};
use shoal_formation::onboard::{FishPhase, LawFloat, PhaseLaw, velocity_from_sums};

/// A deterministic 64-bit LCG, uniform in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The inputs of the golden values: (omega, gamma, own phase, neighbours),
/// phases up to 2e6 rad (beyond `math::FAST_LIMIT`, the libm fallback).
fn golden_cases() -> Vec<(f64, f64, f64, Vec<f64>)> {
    let mut u = Lcg(0x243F_6A88_85A3_08D3);
    let mut v = Vec::new();
    for i in 0..24 {
        let scale = [3.0, 7.0, 100.0, 5e3, 2e6][i % 5];
        let omega = 10.0 * u.next() - 2.0;
        let gamma = 0.1 + 3.0 * u.next();
        let own = scale * (2.0 * u.next() - 1.0);
        let n = i % 5;
        let nb = (0..n).map(|_| scale * (2.0 * u.next() - 1.0)).collect();
        v.push((omega, gamma, own, nb));
    }
    v
}

/// Bits of the f64 law for `golden_cases`, first printed by the f64-only
/// law (onboard.rs before the generic `LawFloat`, commit c40e4d1) and
/// reprinted on 2026-12-24 when shoal-math's one `f64` sine/cosine (plain
/// multiplies and adds) replaced the crate's fused multiply-add kernel: 4
/// of the 168 values moved, each by at most 2 ulp. Fields: phase_velocity,
/// coupling, velocity_from_sums(omega, gamma, [0.3 gamma - 0.1, omega / 11],
/// gamma / 4, -omega / 2), then `step(dt = 0.01, rate = omega)`'s k1 and
/// theta, and `step(dt = 0.003, rate = 0)`'s k1 and theta.
const GOLDEN: [(u64, u64, u64, u64, u64, u64, u64); 24] = [
    (
        0x4012175727a491f5,
        0x0000000000000000,
        0x400de7330ea4a89b,
        0x4012175727a491f5,
        0xbfef3be485d2dc6a,
        0x4012175727a491f5,
        0xbff01f9fb5af9310,
    ),
    (
        0xbfde35784447d157,
        0x3fb4dde0007e16d4,
        0x3fd12e522dd45478,
        0xbfde35784447d157,
        0xc0024fdc286459ce,
        0xbfde35784447d157,
        0xc002490dedd93f40,
    ),
    (
        0xc00419f3d47a46ad,
        0xbff414b46cc5d03c,
        0xbfe4e671e8318706,
        0xc00419f3d47a46ad,
        0xc04f373d89d0ddd2,
        0xc00419f3d47a46ad,
        0xc04f34faa1ef50ee,
    ),
    (
        0x3ff0c8556924463c,
        0x4001ddfa87a61a34,
        0xbfd3794140865b54,
        0x3ff0c8556924463c,
        0x405e557d95f259b4,
        0x3ff0c8556924463c,
        0x405e5506e221b886,
    ),
    (
        0xbff8630f3d6cd2ae,
        0xbfd89bfb34926958,
        0xbff245dfb05fb67b,
        0xbff8630f3d6cd2ae,
        0x4118f67620f187bd,
        0xbff8630f3d6cd2ae,
        0x4118f6762bdf40cc,
    ),
    (
        0x4002854b2465856c,
        0x0000000000000000,
        0x400282b82de09762,
        0x4002854b2465856c,
        0xbffa39bebc9628f5,
        0x4002854b2465856c,
        0xbffa7c1f885c3075,
    ),
    (
        0xbff2bef34b396a22,
        0x3fb59298c5025e20,
        0xbff408513b1be9b1,
        0xbff2bef34b396a22,
        0x401bcb3a1c687eb1,
        0xbff2bef34b396a22,
        0x401bd39f3792c29c,
    ),
    (
        0x4018189452693d54,
        0x3f9cc3676d0fb100,
        0x40166cc490504518,
        0x4018189452693d54,
        0xc04e52710bafa61e,
        0x4018189452693d54,
        0xc04e57d6d031c258,
    ),
    (
        0x3ff7869babfbfc4e,
        0xbfd06f15f88f17b8,
        0x3ffbac3d59d81189,
        0x3ff7869babfbfc4e,
        0xc0ab235b8f252e53,
        0x3ff7869babfbfc4e,
        0xc0ab2360d3e9398d,
    ),
    (
        0xbff4da1cac2b1ffa,
        0xbfd580b5b4fb3704,
        0xbfef09acc2ac2972,
        0xbff4da1cac2b1ffa,
        0xc12f0840fe6fdc7a,
        0xbff4da1cac2b1ffa,
        0xc12f0840f9c485f1,
    ),
    (
        0x4009d0fb58afb2ac,
        0x0000000000000000,
        0xbfe0bf177c665ca0,
        0x4009d0fb58afb2ac,
        0x3ff8f82b157d9442,
        0x4009d0fb58afb2ac,
        0x3ff89ba47e3ba1a1,
    ),
    (
        0x4010fa9bae61f447,
        0xc00151da7915fba6,
        0x3ff2dbf2ea02b378,
        0x4010fa9bae61f447,
        0x401bd5788a2abad9,
        0x4010fa9bae61f447,
        0x401bb72738c911fa,
    ),
    (
        0xc0004086eaea56ea,
        0xbffd65a53daf1abe,
        0xbfbd684eff5c1bc1,
        0xc0004086eaea56ea,
        0x4057a8e997f7da3f,
        0xc0004086eaea56ea,
        0x4057a9d31af603bf,
    ),
    (
        0xbfea7aa9394d203e,
        0x3fd428c09fc944d0,
        0xbfd585d64b0ebc56,
        0xbfea7aa9394d203e,
        0x4096f6bd371642e2,
        0xbfea7aa9394d203e,
        0x4096f6c3209578b8,
    ),
    (
        0x401a22a0a909b09a,
        0x4000fc39dc3d6d5a,
        0x40104b4798744f81,
        0x401a22a0a909b09a,
        0x411f7226149f41f9,
        0x401a22a0a909b09a,
        0x411f7225e5b37a23,
    ),
    (
        0x40186960149290a4,
        0x0000000000000000,
        0xbff6d98c6b1cf4cc,
        0x40186960149290a4,
        0x3ff4af30ce4c437d,
        0x40186960149290a4,
        0x3ff40035489a146e,
    ),
    (
        0xc007a5cefdd6b4bb,
        0xc00018ff2272f15d,
        0xbfd83c0b4c5681b2,
        0xc007a5cefdd6b4bb,
        0xbfee4ab4efd06885,
        0xc007a5cefdd6b4bb,
        0xbfeda13468e27559,
    ),
    (
        0x401afe141f1a2b65,
        0xbff23b24f0d11894,
        0x40191a5c272d2714,
        0x401afe141f1a2b65,
        0x40500e089502f33c,
        0x401afe141f1a2b65,
        0x40500b009a03f335,
    ),
    (
        0x4009822d01773938,
        0xbfe69c6f3a5e1300,
        0x400f1ff8e6d3576a,
        0x4009822d01773938,
        0x405826ce3df46b56,
        0x4009822d01773938,
        0x405825602a16b43b,
    ),
    (
        0x4013f2eee3a7068c,
        0x4009acca825be41c,
        0x3ff4cc1c4b1bfb67,
        0x4013f2eee3a7068c,
        0xc10d393ebfafcd9c,
        0x4013f2eee3a7068c,
        0xc10d393f0825e232,
    ),
    (
        0x3fdf0687371841c0,
        0x0000000000000000,
        0x3fd7843f90c812f1,
        0x3fdf0687371841c0,
        0x3fe4a43237300133,
        0x3fdf0687371841c0,
        0x3fe48865b5d7ba50,
    ),
    (
        0xbfee0b33c3621a12,
        0xbfff16136d3722f9,
        0x3fd032d314f48e56,
        0xbfee0b33c3621a12,
        0x400f519910ee2c00,
        0xbfee0b33c3621a12,
        0x400f5ed8e929c438,
    ),
    (
        0x401507fd279f4fe5,
        0xbfe353ceb6c59ce8,
        0x40154342a1362417,
        0x401507fd279f4fe5,
        0x40546dab9d2d54ec,
        0x401507fd279f4fe5,
        0x40546b505b5bd754,
    ),
    (
        0x401f5a3d2141f08e,
        0x4003aa82ed34d342,
        0x401194daa1c1180a,
        0x401f5a3d2141f08e,
        0xc0b0ee54c66b61c8,
        0x401f5a3d2141f08e,
        0xc0b0ee62cbdd32ed,
    ),
];

#[test]
fn f64_law_is_bit_identical_to_the_f64_only_law() {
    for (k, ((omega, gamma, own, nb), g)) in golden_cases().into_iter().zip(GOLDEN).enumerate() {
        let law = PhaseLaw::new(omega, gamma).unwrap();
        let pv = law.phase_velocity(own, &nb).unwrap();
        let cu = law.coupling(own, &nb).unwrap();
        let vs = velocity_from_sums(
            omega,
            gamma,
            [0.3 * gamma - 0.1, omega / 11.0],
            0.25 * gamma,
            -0.5 * omega,
        );
        let mut f = FishPhase::new(own).unwrap();
        let k1 = f.step(&law, 0.01, &nb, omega).unwrap();
        let mut h = FishPhase::new(own).unwrap();
        let h1 = h.step(&law, 0.003, &nb, 0.0).unwrap();
        let got = (
            pv.to_bits(),
            cu.to_bits(),
            vs.to_bits(),
            k1.to_bits(),
            f.theta.to_bits(),
            h1.to_bits(),
            h.theta.to_bits(),
        );
        assert_eq!(got, g, "case {k}");
        // The default type parameter is f64, and LawFloat's f64 sincos is
        // math::sincos.
        let same: PhaseLaw = PhaseLaw::<f64>::new(omega, gamma).unwrap();
        assert_eq!(same, law);
        assert_eq!(LawFloat::sincos(own), sincos(own));
    }
}

/// The f32 law against the f64 law on the same (exactly widened) inputs:
/// phases uniform in [-50, 50] rad, 0-4 neighbours, omega in [-2, 10],
/// gamma in [0.1, 3.1]. Each sine/cosine is within 6e-8 (1 ulp) and every
/// product or sum rounds once at 2^-24 relative, so the error is bounded by
/// a few ulp of the magnitudes involved:
/// |v32 - v64| <= 4 eps_f32 (|omega| + gamma (n + 1) (|S_i| + |C_i| + 2)).
#[test]
fn f32_and_f64_laws_agree() {
    let mut u = Lcg(7);
    let eps = f64::from(f32::EPSILON);
    let (mut worst_v, mut worst_u, mut worst_ratio) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..200_000 {
        let n = i % 5;
        let omega = (12.0 * u.next() - 2.0) as f32;
        let gamma = (0.1 + 3.0 * u.next()) as f32;
        let own = (100.0 * u.next() - 50.0) as f32;
        let nb32: Vec<f32> = (0..n).map(|_| (100.0 * u.next() - 50.0) as f32).collect();
        let nb64: Vec<f64> = nb32.iter().map(|&p| f64::from(p)).collect();
        let l32 = PhaseLaw::<f32>::new(omega, gamma).unwrap();
        let l64 = PhaseLaw::new(f64::from(omega), f64::from(gamma)).unwrap();
        let v32 = f64::from(l32.phase_velocity(own, &nb32).unwrap());
        let v64 = l64.phase_velocity(f64::from(own), &nb64).unwrap();
        let u32_ = f64::from(l32.coupling_of(own, &nb32));
        let u64_ = l64.coupling_of(f64::from(own), &nb64);
        let (ss, sc) = nb64
            .iter()
            .fold((0.0, 0.0), |(s, c), &p| (s + sincos(p).0, c + sincos(p).1));
        let scale = f64::from(omega).abs()
            + f64::from(gamma) * (n as f64 + 1.0) * (ss.abs() + sc.abs() + 2.0);
        let tol = 4.0 * eps * scale;
        assert!(
            (v32 - v64).abs() <= tol,
            "case {i}: {v32} vs {v64} (tol {tol})"
        );
        assert!(
            (u32_ - u64_).abs() <= tol,
            "case {i}: {u32_} vs {u64_} (tol {tol})"
        );
        worst_v = worst_v.max((v32 - v64).abs());
        worst_u = worst_u.max((u32_ - u64_).abs());
        worst_ratio = worst_ratio.max((v32 - v64).abs() / (eps * scale));
    }
    // Absolute agreement (rad/s) over these ranges.
    assert!(worst_v < 2e-6 && worst_u < 2e-6, "{worst_v} {worst_u}");
    println!(
        "max |v32 - v64| = {worst_v:e}, max |u32 - u64| = {worst_u:e}, max ratio {worst_ratio}"
    );
}

/// One RK4 step in f32 and f64 from the same state: the f32 step is the
/// f64 step to f32 rounding of theta plus the velocity error times dt.
#[test]
fn f32_and_f64_steps_agree() {
    let mut u = Lcg(99);
    for i in 0..50_000 {
        let n = 1 + i % 4;
        let own = (20.0 * u.next() - 10.0) as f32;
        let nb32: Vec<f32> = (0..n).map(|_| (20.0 * u.next() - 10.0) as f32).collect();
        let nb64: Vec<f64> = nb32.iter().map(|&p| f64::from(p)).collect();
        let rate = if i % 2 == 0 { 4.69f32 } else { 0.0 };
        let l32 = PhaseLaw::<f32>::new(4.69, 1.5).unwrap();
        let l64 = PhaseLaw::new(f64::from(4.69f32), 1.5).unwrap();
        let (mut a, mut b) = (
            FishPhase::new(own).unwrap(),
            FishPhase::new(f64::from(own)).unwrap(),
        );
        let ka = a.step(&l32, 0.01, &nb32, rate).unwrap();
        let kb = b.step(&l64, 0.01, &nb64, f64::from(rate)).unwrap();
        assert!((f64::from(ka) - kb).abs() < 3e-6, "case {i}: {ka} {kb}");
        assert!(
            (f64::from(a.theta) - b.theta).abs() < 3e-6,
            "case {i}: {} {}",
            a.theta,
            b.theta
        );
    }
}

#[test]
fn coupling_from_sums_equals_coupling() {
    let mut u = Lcg(3);
    for i in 0..100_000 {
        let n = i % 5;
        let omega = 12.0 * u.next() - 2.0;
        let gamma = 0.1 + 3.0 * u.next();
        let own = 40.0 * u.next() - 20.0;
        let nb: Vec<f64> = (0..n).map(|_| 40.0 * u.next() - 20.0).collect();
        let law = PhaseLaw::new(omega, gamma).unwrap();
        let (s, c) = sincos(own);
        let (ss, sc) = nb
            .iter()
            .fold((0.0, 0.0), |(a, b), &p| (a + sincos(p).0, b + sincos(p).1));
        let from_sums = law.coupling_from_sums([s, c], ss, sc);
        let coupling = law.coupling(own, &nb).unwrap();
        // omega + u_i - omega: one rounding at the magnitude of omega + u_i.
        let ulp = f64::EPSILON * (omega.abs() + from_sums.abs());
        assert!((coupling - from_sums).abs() <= ulp, "case {i}");
        // omega + coupling_from_sums is velocity_from_sums, bit for bit.
        assert_eq!(
            (omega + from_sums).to_bits(),
            velocity_from_sums(omega, gamma, [s, c], ss, sc).to_bits()
        );
        assert_eq!(law.coupling_of(own, &nb).to_bits(), from_sums.to_bits());
        // Without omega the two are the same number.
        let law0 = PhaseLaw::new(0.0, gamma).unwrap();
        assert_eq!(
            law0.coupling(own, &nb).unwrap(),
            law0.coupling_from_sums([s, c], ss, sc)
        );
        // The same in f32.
        let l32 = PhaseLaw::<f32>::new(omega as f32, gamma as f32).unwrap();
        let (own32, nb32): (f32, Vec<f32>) = (own as f32, nb.iter().map(|&p| p as f32).collect());
        let (s, c) = sincos_f32(own32);
        let (ss, sc) = nb32.iter().fold((0.0f32, 0.0f32), |(a, b), &p| {
            (a + sincos_f32(p).0, b + sincos_f32(p).1)
        });
        let from_sums = l32.coupling_from_sums([s, c], ss, sc);
        let coupling = l32.coupling(own32, &nb32).unwrap();
        let ulp = f32::EPSILON * (l32.omega().abs() + from_sums.abs());
        assert!((coupling - from_sums).abs() <= ulp, "f32 case {i}");
        assert_eq!(l32.coupling_of(own32, &nb32).to_bits(), from_sums.to_bits());
    }
}

/// The two-fish run of section 4.3 (the f64 test of onboard.rs) on two
/// f32 robots: antiphase to f32 precision. The unwrapped phases reach ~97
/// rad, where one f32 ulp is 7.6e-6 rad: the locked error is 1.4e-5 (the
/// f64 fish: < 1e-9). Keeping the phases wrapped (as the firmware should)
/// brings it to 2.8e-6, the rounding floor of phases below 2 pi (ulp
/// 4.8e-7, one rounding per step against a restoring 2 gamma dt = 0.03).
#[test]
fn two_f32_fish_on_board_reach_antiphase() {
    let law = PhaseLaw::<f32>::new(4.69, 1.5).unwrap();
    let dt = 0.01f32;
    let run = |wrap: bool| {
        let (mut a, mut b) = (
            FishPhase::new(2.79f32).unwrap(),
            FishPhase::new(2.88f32).unwrap(),
        );
        let mut errors = Vec::new();
        for _ in 0..2000 {
            let (pa, pb) = (a.theta, b.theta);
            a.step(&law, dt, &[pb], law.omega()).unwrap();
            b.step(&law, dt, &[pa], law.omega()).unwrap();
            if wrap {
                for f in [&mut a, &mut b] {
                    if f.theta >= core::f32::consts::TAU {
                        f.theta -= core::f32::consts::TAU;
                    }
                }
            }
            errors.push(antiphase_error(f64::from(a.theta) - f64::from(b.theta)));
        }
        (a, b, errors)
    };
    let (a, b, e) = run(false);
    assert!(a.theta > 95.0 && b.theta > 95.0);
    // After 10 s the pair is locked; the last 10 s stay within a few ulp of ~97 rad.
    let late = e[1000..].iter().cloned().fold(0.0, f64::max);
    println!("two f32 fish: late antiphase error {late:e} (unwrapped)");
    assert!(late < 3e-5, "{late}");
    // Same convergence as the f64 fish: error below 1e-3 by 3 s in both.
    let law64 = PhaseLaw::new(4.69, 1.5).unwrap();
    let (mut a, mut b) = (FishPhase::new(2.79).unwrap(), FishPhase::new(2.88).unwrap());
    let mut e64 = Vec::new();
    for _ in 0..2000 {
        let (pa, pb) = (a.theta, b.theta);
        a.step(&law64, 0.01, &[pb], law64.omega()).unwrap();
        b.step(&law64, 0.01, &[pa], law64.omega()).unwrap();
        e64.push(antiphase_error(a.theta - b.theta));
    }
    let first = |e: &[f64]| e.iter().position(|&x| x < 1e-3).unwrap();
    assert_eq!(first(&e), first(&e64));
    for k in [100, 200, 300] {
        assert!(
            (e[k] - e64[k]).abs() < 1e-4 * e64[k].max(1.0),
            "{k}: {} {}",
            e[k],
            e64[k]
        );
    }
    // Wrapped phases: the floor of phases below 2 pi.
    let (a, b, e) = run(true);
    assert!(a.theta < 7.0 && b.theta < 7.0);
    let late = e[1000..].iter().cloned().fold(0.0, f64::max);
    println!("two f32 fish: late antiphase error {late:e} (wrapped)");
    assert!(late < 5e-6, "{late}");
    println!("two f32 fish: late antiphase error {late:e} (wrapped)");
}

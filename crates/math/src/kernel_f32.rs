//! The `f32` sine/cosine of the on-board programs (firmware with a
//! single-precision FPU): `f32` (and integer) arithmetic only, no FMA, every
//! finite `f32` within 0.84 ulp.

/// Largest |x| that takes the Cody-Waite path of [`sincos_f32`]:
/// k = round(2x/pi) <= 4075 < 2^12 keeps k times each 12-bit piece of pi/2
/// exact. Larger finite arguments are reduced exactly in integers.
pub const FAST_LIMIT_F32: f32 = 6400.0;

/// 2/pi rounded to f32 (0.636_619_75).
const F32_FRAC_2_PI: f32 = f32::from_bits(0x3f22_f983);
/// 1.5 * 2^23: adding it rounds an f32 to an integer (ties to even).
const F32_MAGIC: f32 = 12_582_912.0;
// pi/2 = P1 + P2 + P3 + P4 + P5 - 9.5e-23: four pieces of at most 12
// significant bits, ending at bits 2^-11, 2^-23, 2^-35 and 2^-47 (3216 *
// 2^-11 = 1.570_312_5, 4058 * 2^-23, 2594 * 2^-35, 360 * 2^-47), and P5 =
// 5.390_303e-15 rounded to f32.
const F32_PIO2_1: f32 = f32::from_bits(0x3fc9_0000);
const F32_PIO2_2: f32 = f32::from_bits(0x39fd_a000);
const F32_PIO2_3: f32 = f32::from_bits(0x33a2_2000);
const F32_PIO2_4: f32 = f32::from_bits(0x2c34_0000);
const F32_PIO2_5: f32 = f32::from_bits(0x27c2_34c5);
// Minimax polynomials on |r| <= 0.786 (a little beyond pi/4: near a half
// quadrant k may be off by one), fitted for this crate by the Remez
// algorithm (50-digit mpmath) and rounded to f32:
// sin r = r + r^3 (S1 + z S2 + z^2 S3), relative error 5.9e-9;
// cos r = 1 - z/2 + z^2 (C1 + z C2 + z^2 C3), absolute error 4.8e-10 (z = r^2).
const F32_S1: f32 = f32::from_bits(0xbe2a_aaa3); // -0.166_666_55
const F32_S2: f32 = f32::from_bits(0x3c08_83ac); // 0.008_332_174
const F32_S3: f32 = f32::from_bits(0xb94c_a607); // -1.951_680_6e-4
const F32_C1: f32 = f32::from_bits(0x3d2a_aaa5); // 0.041_666_646
const F32_C2: f32 = f32::from_bits(0xbab6_0642); // -0.001_388_736_3
const F32_C3: f32 = f32::from_bits(0x37cc_fffd); // 2.443_79e-5
/// The bits b_1 ... b_256 of 2/pi = 0.b_1 b_2 ... (binary): the table of
/// fdlibm's `__rem_pio2_large` regrouped in 32-bit words.
const TWO_OVER_PI: [u32; 8] = [
    0xA2F9_836E,
    0x4E44_1529,
    0xFC27_57D1,
    0xF534_DDC0,
    0xDB62_9599,
    0x3C43_9041,
    0xFE51_63AB,
    0xDEBB_C561,
];
/// round(pi/2 * 2^62).
const PIO2_FIXED_62: u64 = 0x6487_ED51_10B4_611A;

/// `(a + b, error)`: Knuth's two-sum, exact in round-to-nearest.
#[inline(always)]
fn two_sum_f32(a: f32, b: f32) -> (f32, f32) {
    let s = a + b;
    let bv = s - a;
    (s, (a - (s - bv)) + (b - bv))
}

/// sin and cos of `r + lo` for |r| <= 0.786 and |lo| <= ulp(r): the tail
/// enters to first order (sin(r + lo) ~ sin r + lo (1 - r^2/2), cos(r + lo)
/// ~ cos r - r lo), with fdlibm's compensated 1 - z/2.
#[inline(always)]
fn sincos_kernel_f32(r: f32, lo: f32) -> (f32, f32) {
    let z = r * r;
    let hz = 0.5 * z;
    let ps = F32_S1 + z * (F32_S2 + z * F32_S3);
    let s = r + ((r * z) * ps + lo * (1.0 - hz));
    let pc = F32_C1 + z * (F32_C2 + z * F32_C3);
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + ((z * z) * pc - r * lo));
    (s, c)
}

/// `(sin, cos)` of `q pi/2 + r` from `(sin r, cos r)`.
#[inline(always)]
fn quadrant_f32(q: u32, (s, c): (f32, f32)) -> (f32, f32) {
    match q & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Cody-Waite path (|x| <= [`FAST_LIMIT_F32`]): x - k pi/2 as r + lo to
/// ~2^-60 absolute. `x - k P1` is exact (Sterbenz), `- k P2` too (both
/// multiples of 2^-24 below 1); the next pieces go through exact two-sums.
#[inline(always)]
fn sincos_f32_fast(x: f32) -> (f32, f32) {
    let t = x * F32_FRAC_2_PI + F32_MAGIC;
    let q = t.to_bits();
    let k = t - F32_MAGIC;
    let r2 = (x - k * F32_PIO2_1) - k * F32_PIO2_2;
    let (a, e1) = two_sum_f32(r2, -(k * F32_PIO2_3));
    let (b, e2) = two_sum_f32(a, -(k * F32_PIO2_4));
    let (r, lo) = two_sum_f32(b, (e1 + e2) - k * F32_PIO2_5);
    quadrant_f32(q, sincos_kernel_f32(r, lo))
}

/// 2^e as an f32 for e in -126..=127; 0 below (only ever the negligible
/// tail of a reduced argument).
#[inline(always)]
fn pow2_f32(e: i32) -> f32 {
    if e < -126 {
        0.0
    } else {
        f32::from_bits(((e.min(127) + 127) as u32) << 23)
    }
}

/// The bits b_{j+1} ... b_{j+64} of 2/pi (b_i = 0 for i <= 0; the table
/// covers j <= 192).
#[inline(always)]
fn two_over_pi_bits(j: i32) -> u64 {
    let word = |i: usize| u128::from(TWO_OVER_PI.get(i).copied().unwrap_or(0));
    let window = |j: u32| {
        let (w, sh) = ((j / 32) as usize, j % 32);
        let v = (word(w) << 64) | (word(w + 1) << 32) | word(w + 2);
        ((v << sh) >> 32) as u64
    };
    if j >= 0 {
        window(j.unsigned_abs())
    } else {
        window(0).checked_shr(j.unsigned_abs()).unwrap_or(0)
    }
}

/// Payne-Hanek reduction in integers for finite |x| > [`FAST_LIMIT_F32`].
/// With |x| = m 2^s (m < 2^24), the bits of 2/pi down to b_{s-2} only add
/// multiples of 4 to |x| 2/pi, so m times the next 96 bits gives the
/// quadrant and a 94-bit fraction (error < m 2^-94 < 2^-70 of a quadrant);
/// its leading 64 bits times pi/2 (fixed point) become r + lo.
fn sincos_f32_large(x: f32) -> (f32, f32) {
    if !x.is_finite() {
        return (f32::NAN, f32::NAN);
    }
    let bits = x.to_bits();
    let e = ((bits >> 23) & 0xff) as i32 - 127;
    let m = u128::from((bits & 0x007f_ffff) | 0x0080_0000);
    let j = e - 25;
    let w = (u128::from(two_over_pi_bits(j)) << 32) | u128::from(two_over_pi_bits(j + 64) >> 32);
    // |x| 2/pi = 4 n + (p mod 2^96) / 2^94 + (< 2^-70).
    let p = m * w;
    let mut q = ((p >> 94) & 3) as u32;
    let f = p & ((1 << 94) - 1);
    let (a, negative) = if f >= 1 << 93 {
        q += 1;
        ((1 << 94) - f, true)
    } else {
        (f, false)
    };
    let (mut hi, mut lo) = (0.0f32, 0.0f32);
    if a != 0 {
        // a = a64 2^(64 - la) (+ dropped bits), r = a pi/2 / 2^94
        // = mm 2^(64 - la - 62 - 94) = n 2^(-92 - la - lz).
        let la = a.leading_zeros() as i32;
        let a64 = ((a << la) >> 64) as u64;
        let mm = u128::from(a64) * u128::from(PIO2_FIXED_62);
        let lz = mm.leading_zeros() as i32;
        let n = mm << lz;
        hi = ((n >> 104) as u32) as f32 * pow2_f32(104 - 92 - la - lz);
        lo = ((n >> 40) as u64) as f32 * pow2_f32(40 - 92 - la - lz);
    }
    if negative {
        (hi, lo) = (-hi, -lo);
    }
    let (s, c) = quadrant_f32(q, sincos_kernel_f32(hi, lo));
    if bits >> 31 != 0 { (-s, c) } else { (s, c) }
}

/// `(sin x, cos x)` computed in f32 arithmetic only (and integers for
/// |x| > [`FAST_LIMIT_F32`]): the sine/cosine of the f32 on-board law.
///
/// libm's `sinf`/`cosf`/`sincosf` (musl/FreeBSD) evaluate their reduction
/// and polynomials in f64, which a single-precision FPU emulates in
/// software; this one is a Cody-Waite reduction with 12-bit pieces of pi/2
/// for |x| <= [`FAST_LIMIT_F32`], an exact integer (Payne-Hanek) reduction
/// beyond, and f32 minimax polynomials. No fused multiply-add, so every
/// IEEE f32 implementation (hardware FPU or soft float) gives the same bits.
///
/// Accuracy against f64 (`libm::sin`/`cos` of the same f32 value), checked
/// for every finite f32 (test `sincos_f32_exhaustive`, `--ignored`; a dense
/// grid in `sincos_f32_dense_grid_against_f64`): absolute error <= 5.0e-8
/// and <= 0.84 ulp of the true value (faithfully rounded), the largest at
/// x = 1219.7227 (Cody-Waite path) and 9.749717e20 (integer path). NaN and
/// infinities give NaN.
#[inline]
pub fn sincos_f32(x: f32) -> (f32, f32) {
    let ax = x.abs();
    if ax < F32_SMALL {
        // |x| < 2^-12: sin x = x and cos x = 1 to f32 precision (keeps -0).
        (x, 1.0)
    } else if ax <= FAST_LIMIT_F32 {
        sincos_f32_fast(x)
    } else {
        sincos_f32_large(x)
    }
}

/// 2^-12: below it [`sincos_f32`] returns (x, 1) without reduction.
const F32_SMALL: f32 = f32::from_bits(0x3980_0000);

/// True when [`sincos_f32`] takes its Cody-Waite path for `x`
/// (2^-12 <= |x| <= [`FAST_LIMIT_F32`]; false for NaN).
#[inline(always)]
fn fast_path_f32(x: f32) -> bool {
    (F32_SMALL..=FAST_LIMIT_F32).contains(&x.abs())
}

/// cos x by the operations of [`sincos_f32`]'s Cody-Waite path (the same
/// reduction and [`sincos_kernel_f32`], so the same bits wherever that
/// path is taken), with the quadrant chosen by bit selects instead of a
/// `match`, so that a loop of them vectorizes.
#[inline(always)]
fn cos_fast_lane_f32(x: f32) -> f32 {
    let t = x * F32_FRAC_2_PI + F32_MAGIC;
    let q = t.to_bits();
    let k = t - F32_MAGIC;
    let r2 = (x - k * F32_PIO2_1) - k * F32_PIO2_2;
    let (a, e1) = two_sum_f32(r2, -(k * F32_PIO2_3));
    let (b, e2) = two_sum_f32(a, -(k * F32_PIO2_4));
    let (r, lo) = two_sum_f32(b, (e1 + e2) - k * F32_PIO2_5);
    let (s, c) = sincos_kernel_f32(r, lo);
    // Quadrant q: cos = c, -s, -c, s (a negation is a flip of the sign bit).
    let swap = (q & 1).wrapping_neg();
    let bits = ((c.to_bits() & !swap) | (s.to_bits() & swap)) ^ (((q + 1) & 2) << 30);
    f32::from_bits(bits)
}

/// The Cody-Waite path of [`sincos_f32`] on four lanes at once, written
/// with explicit SSE2 vectors (`pulp`'s safe `V1` token, the x86-64
/// baseline), so that the lanes stay one vector at any optimization level
/// and however many of them hold data: each lane computes the operations
/// of the scalar Cody-Waite lane (`cos_fast_lane_f32`, the one
/// [`cos_block_f32`] uses) in the same order (IEEE multiplies, adds and
/// bit operations, no FMA), so the same bits.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
pub mod x4 {
    use super::*;
    use pulp::{f32x4, m32x4, u32x4, x86::V1};

    /// The SSE2 token, when the CPU has SSE2 (always on x86-64; `None`
    /// on an x86 without it, where the callers use the scalar code).
    #[inline(always)]
    pub fn token() -> Option<V1> {
        V1::try_new()
    }

    /// `[x; 4]`.
    #[inline(always)]
    fn splat(simd: V1, x: f32) -> f32x4 {
        simd.splat_f32x4(x)
    }

    /// `-x` in every lane (a flip of the sign bit, as the scalar `-`).
    #[inline(always)]
    fn neg(simd: V1, x: f32x4) -> f32x4 {
        simd.xor_f32x4(x, pulp::cast(simd.splat_u32x4(0x8000_0000)))
    }

    /// [`two_sum_f32`] lane by lane.
    #[inline(always)]
    fn two_sum(simd: V1, a: f32x4, b: f32x4) -> (f32x4, f32x4) {
        let s = simd.add_f32x4(a, b);
        let bv = simd.sub_f32x4(s, a);
        let e = simd.add_f32x4(
            simd.sub_f32x4(a, simd.sub_f32x4(s, bv)),
            simd.sub_f32x4(b, bv),
        );
        (s, e)
    }

    /// cos x in each lane by the operations of the scalar lane
    /// (valid where [`sincos_f32`] takes its Cody-Waite path), and the mask
    /// of the lanes where it does (2^-12 <= |x| <= [`FAST_LIMIT_F32`],
    /// false for NaN).
    #[inline(always)]
    pub fn cos_fast(simd: V1, x: f32x4) -> (f32x4, m32x4) {
        let (add, sub, mul) = (
            |a, b| simd.add_f32x4(a, b),
            |a, b| simd.sub_f32x4(a, b),
            |a, b| simd.mul_f32x4(a, b),
        );
        let t = add(mul(x, splat(simd, F32_FRAC_2_PI)), splat(simd, F32_MAGIC));
        let q: u32x4 = pulp::cast(t);
        let k = sub(t, splat(simd, F32_MAGIC));
        let r2 = sub(
            sub(x, mul(k, splat(simd, F32_PIO2_1))),
            mul(k, splat(simd, F32_PIO2_2)),
        );
        let (a, e1) = two_sum(simd, r2, neg(simd, mul(k, splat(simd, F32_PIO2_3))));
        let (b, e2) = two_sum(simd, a, neg(simd, mul(k, splat(simd, F32_PIO2_4))));
        let (r, lo) = two_sum(simd, b, sub(add(e1, e2), mul(k, splat(simd, F32_PIO2_5))));
        // sincos_kernel_f32(r, lo).
        let one = splat(simd, 1.0);
        let z = mul(r, r);
        let hz = mul(splat(simd, 0.5), z);
        let ps = add(
            splat(simd, F32_S1),
            mul(z, add(splat(simd, F32_S2), mul(z, splat(simd, F32_S3)))),
        );
        let s = add(r, add(mul(mul(r, z), ps), mul(lo, sub(one, hz))));
        let pc = add(
            splat(simd, F32_C1),
            mul(z, add(splat(simd, F32_C2), mul(z, splat(simd, F32_C3)))),
        );
        let w = sub(one, hz);
        let c = add(
            w,
            add(sub(sub(one, w), hz), sub(mul(mul(z, z), pc), mul(r, lo))),
        );
        // Quadrant q: cos = c, -s, -c, s (bit selects, as the scalar lane).
        let swap =
            simd.wrapping_sub_u32x4(simd.splat_u32x4(0), simd.and_u32x4(q, simd.splat_u32x4(1)));
        let sel = simd.or_u32x4(
            simd.andnot_u32x4(swap, pulp::cast(c)),
            simd.and_u32x4(pulp::cast(s), swap),
        );
        let sign = simd.shl_const_u32x4::<30>(simd.and_u32x4(
            simd.wrapping_add_u32x4(q, simd.splat_u32x4(1)),
            simd.splat_u32x4(2),
        ));
        let cos: f32x4 = pulp::cast(simd.xor_u32x4(sel, sign));
        let ax = simd.abs_f32x4(x);
        let fast = simd.and_m32x4(
            simd.cmp_ge_f32x4(ax, splat(simd, F32_SMALL)),
            simd.cmp_le_f32x4(ax, splat(simd, FAST_LIMIT_F32)),
        );
        (cos, fast)
    }

    /// cos of the first `N <= 4` elements of `x` in one vector, and
    /// whether any of them is off the Cody-Waite path. The spare lanes
    /// repeat the last element (computed and dropped), so the vector is
    /// built from exactly the N loads: with 1.0 there LLVM widened them
    /// into one 16-byte load and a blend (8 instructions more per f32 CPG
    /// step at N = 3 in `cpg_steps`, and about 1 ns slower).
    #[inline(always)]
    pub(super) fn cos_padded<const N: usize>(simd: V1, x: &[f32; N]) -> ([f32; N], bool) {
        let lane: [f32; 4] = core::array::from_fn(|i| x[i.min(N - 1)]);
        let (c, fast) = cos_fast(simd, pulp::cast(lane));
        let c: [f32; 4] = pulp::cast(c);
        let fast: [u32; 4] = pulp::cast(fast);
        let mut out = [0.0f32; N];
        out.copy_from_slice(&c[..N]);
        (out, fast[..N].contains(&0))
    }
}

/// [`x4::cos_padded`] where SSE2 is there (0 < N < 4): the cosines of the
/// Cody-Waite path and whether an element is off it.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[inline(always)]
fn cos_small_simd<const N: usize>(x: &[f32; N]) -> Option<([f32; N], bool)> {
    if N == 0 || N >= 4 {
        return None;
    }
    x4::token().map(|simd| x4::cos_padded(simd, x))
}

/// No vector unit assumed: the caller goes element by element.
#[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
#[inline(always)]
fn cos_small_simd<const N: usize>(_x: &[f32; N]) -> Option<([f32; N], bool)> {
    None
}

/// cos x_i of every element, bit-identical to `sincos_f32(x_i).1`: the
/// Cody-Waite path without branches, in blocks of 4 lanes for N >= 4 (a
/// shape the compiler vectorizes); below 4 elements one explicit SSE2
/// vector on x86 ([`x4`], at any optimization level) and
/// element by element elsewhere (no wasted lane where there is no vector
/// unit, e.g. the fish's 3 joints on a microcontroller); then
/// [`sincos_f32`] itself for the rare elements outside that path
/// (|x| < 2^-12, |x| > [`FAST_LIMIT_F32`], NaN, infinities). `f32`
/// arithmetic only. Used by shoal-cpg for the outputs
/// theta_i = x_i + r_i cos phi_i (eq. 3.4) of an f32 CPG.
#[inline(always)]
pub fn cos_block_f32<const N: usize>(x: &[f32; N]) -> [f32; N] {
    let mut out = [0.0f32; N];
    let mut slow = 0u32;
    if N < 4 {
        if let Some((c, s)) = cos_small_simd(x) {
            out = c;
            slow = u32::from(s);
        } else {
            // Fewer than one vector: element by element (no padded lane).
            for (o, &v) in out.iter_mut().zip(x) {
                *o = cos_fast_lane_f32(v);
                slow |= u32::from(!fast_path_f32(v));
            }
        }
    } else {
        // Blocks of 4 lanes (one SSE/NEON vector), the last one padded
        // with 1.0: a shape LLVM vectorizes at any N.
        let mut i = 0;
        while i < N {
            let mut lane = [1.0f32; 4];
            let m = (N - i).min(4);
            lane[..m].copy_from_slice(&x[i..i + m]);
            let mut c = [0.0f32; 4];
            for (o, &v) in c.iter_mut().zip(&lane) {
                *o = cos_fast_lane_f32(v);
                slow |= u32::from(!fast_path_f32(v));
            }
            out[i..i + m].copy_from_slice(&c[..m]);
            i += 4;
        }
    }
    if slow != 0 {
        for (o, &v) in out.iter_mut().zip(x) {
            if !fast_path_f32(v) {
                *o = sincos_f32(v).1;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Arguments for the bitwise block tests: a stride through every bit
    /// pattern (all exponents, both signs, NaNs), the neighbourhoods of the
    /// multiples of pi/4 (quadrant changes), both path switches (2^-12,
    /// 6400) and the special values.
    fn block_arguments() -> std::vec::Vec<f32> {
        let mut xs = std::vec::Vec::new();
        let mut b: u32 = 0;
        while let Some(next) = b.checked_add(4099) {
            xs.push(f32::from_bits(b));
            b = next;
        }
        for k in 0..8300 {
            let c = k as f32 * core::f32::consts::FRAC_PI_4;
            for d in 0..4u32 {
                xs.push(f32::from_bits(c.to_bits() + d));
                xs.push(-f32::from_bits(c.to_bits().saturating_sub(d)));
            }
        }
        for t in [F32_SMALL, FAST_LIMIT_F32] {
            for d in 0..64u32 {
                xs.push(f32::from_bits(t.to_bits() - 32 + d));
                xs.push(-f32::from_bits(t.to_bits() - 32 + d));
            }
        }
        xs.extend([
            0.0,
            -0.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            f32::MIN,
        ]);
        xs
    }

    /// `cos_block_f32` of every length 1 to 5 (the SSE2 vector below 4
    /// elements on x86, the blocks from 4) gives the bits of
    /// `sincos_f32(x).1` in every position, slow elements included.
    #[test]
    fn cos_block_f32_equals_sincos_f32_bitwise() {
        fn check<const N: usize>(xs: &[f32]) {
            for chunk in xs.chunks_exact(N) {
                let a: [f32; N] = chunk.try_into().unwrap();
                for (g, &v) in cos_block_f32(&a).iter().zip(&a) {
                    assert_eq!(g.to_bits(), sincos_f32(v).1.to_bits(), "N = {N}, x = {v:e}");
                }
            }
        }
        let xs = block_arguments();
        assert_eq!(cos_block_f32::<0>(&[]), [0.0f32; 0]);
        check::<1>(&xs);
        check::<2>(&xs);
        check::<3>(&xs);
        check::<4>(&xs);
        check::<5>(&xs);
    }

    /// The four lanes of `x4::cos_fast` are `cos_fast_lane_f32`'s bits on
    /// the Cody-Waite path, and its mask is `fast_path_f32`.
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    #[test]
    fn x4_cos_fast_equals_scalar_lane_bitwise() {
        let simd = x4::token().expect("SSE2 on x86-64");
        for chunk in block_arguments().chunks_exact(4) {
            let a: [f32; 4] = chunk.try_into().unwrap();
            let (c, fast) = x4::cos_fast(simd, pulp::cast(a));
            let c: [f32; 4] = pulp::cast(c);
            let fast: [u32; 4] = pulp::cast(fast);
            for i in 0..4 {
                assert_eq!(fast[i] != 0, fast_path_f32(a[i]), "x = {:e}", a[i]);
                if fast_path_f32(a[i]) {
                    assert_eq!(
                        c[i].to_bits(),
                        cos_fast_lane_f32(a[i]).to_bits(),
                        "x = {:e}",
                        a[i]
                    );
                    assert_eq!(
                        c[i].to_bits(),
                        sincos_f32(a[i]).1.to_bits(),
                        "x = {:e}",
                        a[i]
                    );
                }
            }
        }
    }

    /// The f32 ulp of a true value `y` (f64): 2^(e - 23), e = floor(log2 |y|),
    /// at least 2^-149.
    fn ulp_f32(y: f64) -> f64 {
        let e = ((y.abs().to_bits() >> 52) as i32 - 1023).max(-126);
        libm::ldexp(1.0, e - 23)
    }

    /// Worst absolute error and worst error in ulps (of the true value) of
    /// [`sincos_f32`] against f64 `libm::sin`/`cos` of the same (exactly
    /// converted) value, with the arguments where they occur.
    fn f32_errors(xs: impl Iterator<Item = f32>) -> (f64, f32, f64, f32) {
        let (mut abs, mut abs_at, mut ulps, mut ulps_at) = (0.0f64, 0.0f32, 0.0f64, 0.0f32);
        for x in xs {
            let (s, c) = sincos_f32(x);
            let (ts, tc) = (libm::sin(f64::from(x)), libm::cos(f64::from(x)));
            let (es, ec) = ((f64::from(s) - ts).abs(), (f64::from(c) - tc).abs());
            let u = (es / ulp_f32(ts)).max(ec / ulp_f32(tc));
            if es.max(ec) > abs {
                (abs, abs_at) = (es.max(ec), x);
            }
            if u > ulps {
                (ulps, ulps_at) = (u, x);
            }
        }
        (abs, abs_at, ulps, ulps_at)
    }

    #[test]
    fn sincos_f32_dense_grid_against_f64() {
        // 2^22 evenly spaced points on [-8 pi, 8 pi] (both Cody-Waite pieces).
        let n = 1u32 << 22;
        let step = 16.0 * core::f64::consts::PI / f64::from(n);
        let grid = (0..=n).map(|i| (-8.0 * core::f64::consts::PI + step * f64::from(i)) as f32);
        let (abs, at, ulps, uat) = f32_errors(grid);
        assert!(
            abs <= 5.0e-8 && ulps <= 0.84,
            "{abs} at {at}, {ulps} ulp at {uat}"
        );
        // Every f32 in [pi/4 - 2^-8, pi/4 + 2^-8] (the switch between quadrants).
        let lo = (core::f32::consts::FRAC_PI_4 - 1.0 / 256.0).to_bits();
        let hi = (core::f32::consts::FRAC_PI_4 + 1.0 / 256.0).to_bits();
        let (abs, at, ulps, uat) = f32_errors((lo..=hi).map(f32::from_bits));
        assert!(
            abs <= 5.0e-8 && ulps <= 0.84,
            "{abs} at {at}, {ulps} ulp at {uat}"
        );
        // Every f32 around the fast path's limit, and random bit patterns of
        // every exponent (the integer reduction up to f32::MAX).
        let l = FAST_LIMIT_F32.to_bits();
        let (abs, at, ulps, uat) = f32_errors((l - 100_000..l + 100_000).map(f32::from_bits));
        assert!(
            abs <= 5.0e-8 && ulps <= 0.84,
            "{abs} at {at}, {ulps} ulp at {uat}"
        );
        let mut st = 0x0123_4567_89ab_cdefu64;
        let random = core::iter::from_fn(|| {
            st = st
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            Some(f32::from_bits((st >> 32) as u32))
        })
        .filter(|x| x.is_finite())
        .take(1 << 21);
        let (abs, at, ulps, uat) = f32_errors(random);
        assert!(
            abs <= 5.0e-8 && ulps <= 0.84,
            "{abs} at {at}, {ulps} ulp at {uat}"
        );
    }

    #[test]
    fn sincos_f32_special_values() {
        assert_eq!(sincos_f32(0.0), (0.0, 1.0));
        let (s, c) = sincos_f32(-0.0);
        assert!(s == 0.0 && s.is_sign_negative() && c == 1.0);
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let (s, c) = sincos_f32(x);
            assert!(s.is_nan() && c.is_nan());
        }
        assert_eq!(sincos_f32(f32::MIN_POSITIVE), (f32::MIN_POSITIVE, 1.0));
        let (s, c) = sincos_f32(f32::MAX);
        assert!(s.abs() <= 1.0 && c.abs() <= 1.0);
        // Odd sine, even cosine, bit for bit.
        for x in [0.3f32, 1.0, 2.5, 100.0, 6399.9, 6400.1, 1e7, 3.0e38] {
            let (s, c) = sincos_f32(x);
            let (sn, cn) = sincos_f32(-x);
            assert_eq!(((-s).to_bits(), c.to_bits()), (sn.to_bits(), cn.to_bits()));
        }
        for w in TWO_OVER_PI.windows(2) {
            assert_ne!(w[0], w[1]);
        }
        assert_eq!(two_over_pi_bits(0) >> 32, u64::from(TWO_OVER_PI[0]));
        assert_eq!(two_over_pi_bits(-4), two_over_pi_bits(0) >> 4);
        assert_eq!(two_over_pi_bits(40) >> 40, 0x44_1529);
        assert_eq!(two_over_pi_bits(224) >> 32, 0xDEBB_C561);
        assert_eq!(two_over_pi_bits(256), 0);
    }

    /// Every finite f32 (2^32 - 2^24 values: 10-20 minutes in release).
    /// `cargo test --release -p shoal-formation --lib -- --ignored
    /// sincos_f32_exhaustive --nocapture`
    #[test]
    #[ignore = "exhaustive over every finite f32 (10-20 min in release); the dense grid test runs by default"]
    fn sincos_f32_exhaustive() {
        let all = (0..=u32::MAX).map(f32::from_bits).filter(|x| x.is_finite());
        let small = all.clone().filter(|x| x.abs() <= FAST_LIMIT_F32);
        let (abs, at, ulps, uat) = f32_errors(small);
        std::println!("|x| <= {FAST_LIMIT_F32}: {abs:e} at {at:e}, {ulps} ulp at {uat:e}");
        let (abs2, at2, ulps2, uat2) = f32_errors(all.filter(|x| x.abs() > FAST_LIMIT_F32));
        std::println!("|x| > {FAST_LIMIT_F32}: {abs2:e} at {at2:e}, {ulps2} ulp at {uat2:e}");
        assert!(abs <= 5.0e-8 && ulps <= 0.84);
        assert!(abs2 <= 6.0e-8 && ulps2 <= 1.0);
    }
}

//! The opt-in fast RK4 of eq. (4.4): sines and cosines by angle addition
//! instead of a full sine/cosine per stage ([`Arithmetic::AngleAddition`]).
//!
//! The workspace carries (sin y_i, cos y_i) of every phase next to the
//! phases y. An RK4 stage state is y + delta with delta = c h k_i
//! (c = 1/2, 1/2, 1), so its sine and cosine are
//! `sin(y + delta) = S cos delta + C sin delta`,
//! `cos(y + delta) = C cos delta - S sin delta` with S, C the carried
//! values and `sin delta`, `cos delta` short Taylor polynomials, valid for
//! |delta| <= [`DELTA_MAX`]; the step's new (S, C) come the same way from
//! the step increment. A block of [`FAST_BLOCK`] nodes with a larger |delta|
//! (or a NaN) takes the full sine/cosine of [`crate::math::sincos`]
//! instead. Every `resync_steps` steps the carried values are recomputed
//! from the phases with the full sine/cosine, which bounds their drift.
//! The phases are accumulated in f64 in both precisions; in
//! [`Precision::F32`] the carried values, the neighbour sums, the
//! coupling part of the velocity and the RK4 accumulator are f32 (8 AVX2 /
//! 16 AVX-512 lanes) and the `omega h` part of the increment is added in
//! f64, so the f32 rounding of omega does not drift all phases.
//!
//! The nodes are walked in the model's masked regions
//! (`super::masked`): one vector loop over nearly all of a diamond, the
//! terms a node lacks masked to +0.0, with the row-by-row loop's bits.
//!
//! Every node's arithmetic is the same in a serial and a rayon run and on
//! every instruction set (multiplies, adds and fused multiply-adds, which
//! round once everywhere: [`Real::fma`]; blocks aligned to the fixed
//! chunks), so the results are bit-identical across thread counts and
//! dispatch targets.

use alloc::vec;
use alloc::vec::Vec;
use core::ops::{Add, Mul, Neg, Sub};

#[cfg(feature = "std")]
use super::PARALLEL_MIN;
use super::kernel::{Isa, Kernel, check_isa, run};
use super::masked::{MAX_OFFSETS, MaskedPlan};
use super::{CHUNK, Parallelism, PhaseModel};
use crate::error::{FormationError, Result, positive};
use crate::math::sincos;

/// The arithmetic of the RK4 stage sines and cosines (see
/// [`super::simulate_with`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Arithmetic {
    /// The exact kernel ([`super::Rk4`]): a full, bit-fixed sine/cosine of
    /// every stage state. The default.
    #[default]
    Exact,
    /// Angle addition from carried (sin, cos) of the phases
    /// ([`AngleAdditionRk4`]), re-synchronised with the full sine/cosine
    /// every `resync_steps` steps.
    AngleAddition {
        /// Steps between two full re-synchronisations (>= 1; 1 = every
        /// step).
        resync_steps: u32,
        /// The float type of the carried values and the velocity.
        precision: Precision,
    },
}

/// Float type of the angle-addition arithmetic (the phases stay f64).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Precision {
    /// f64: agrees with the exact kernel to ~1e-12 rad (docs/formation.md).
    #[default]
    F64,
    /// f32: twice the SIMD lanes; agrees to ~1e-5 rad over 10^3 steps.
    F32,
}

/// Nodes per block of the fast kernel: a block in which any |delta|
/// exceeds [`DELTA_MAX`] takes the full sine/cosine. It divides the
/// parallel chunk, so the blocks are the same in serial and rayon runs.
/// (2048 rather than the exact kernel's 256: a block boundary splits a
/// region into two loops, each with its own set-up and scalar remainder;
/// 2048 cut the instructions per oscillator-step on the benchmark's
/// diamond from 101.3 to 92.2 in f64, 73.1 to 61.6 in f32.)
pub const FAST_BLOCK: usize = 2048;
const _: () = assert!(CHUNK.is_multiple_of(FAST_BLOCK));

/// Largest |delta| of the Taylor polynomials of the angle addition
/// (beyond it a block's stage falls back to the full sine/cosine).
pub const DELTA_MAX: f64 = 0.125;

/// The float type of the carried (sin, cos): f64 or f32.
pub(super) trait Real:
    Copy
    + Send
    + Sync
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Neg<Output = Self>
    + core::fmt::Debug
    + 'static
{
    const ZERO: Self;
    /// Every bit set: `x.and(ALL) == x` bit for bit.
    const ALL: Self;
    fn of(x: f64) -> Self;
    /// Bitwise and: `x.and(ALL)` is x, `x.and(ZERO)` is +0.0 (also for a
    /// NaN or an infinite x).
    fn and(self, w: Self) -> Self;
    fn to_f64(self) -> f64;
    /// `self * b + c` rounded once (an FMA instruction on x86-64-v3 and
    /// v4, libm's correctly rounded `fma` elsewhere: the same bits).
    fn fma(self, b: Self, c: Self) -> Self;
    /// (sin d, cos d) for |d| <= [`DELTA_MAX`] by Taylor polynomials (in
    /// z = d^2, Horner with fused multiply-adds), truncated where the
    /// next term is below half an ulp: f64 to d^9 / d^10 (the next terms
    /// at d = 1/8: 2.2e-18 relative to sin d, 2.6e-20), f32 to d^5 / d^4
    /// (7.5e-10 and 5.3e-9, against the f32 half ulp 6e-8).
    fn sincos_small(d: Self) -> (Self, Self);
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ALL: Self = f64::from_bits(u64::MAX);
    #[inline(always)]
    fn of(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn and(self, w: Self) -> Self {
        f64::from_bits(self.to_bits() & w.to_bits())
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn fma(self, b: Self, c: Self) -> Self {
        #[cfg(feature = "std")]
        {
            self.mul_add(b, c)
        }
        #[cfg(not(feature = "std"))]
        {
            libm::fma(self, b, c)
        }
    }
    #[inline(always)]
    fn sincos_small(d: f64) -> (f64, f64) {
        const S3: f64 = -1.0 / 6.0;
        const S5: f64 = 1.0 / 120.0;
        const S7: f64 = -1.0 / 5040.0;
        const S9: f64 = 1.0 / 362_880.0;
        const C2: f64 = -0.5;
        const C4: f64 = 1.0 / 24.0;
        const C6: f64 = -1.0 / 720.0;
        const C8: f64 = 1.0 / 40_320.0;
        const C10: f64 = -1.0 / 3_628_800.0;
        let z = d * d;
        let ps = z.fma(z.fma(z.fma(S9, S7), S5), S3);
        let pc = z.fma(z.fma(z.fma(z.fma(C10, C8), C6), C4), C2);
        ((d * z).fma(ps, d), z.fma(pc, 1.0))
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ALL: Self = f32::from_bits(u32::MAX);
    #[inline(always)]
    fn of(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn and(self, w: Self) -> Self {
        f32::from_bits(self.to_bits() & w.to_bits())
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn fma(self, b: Self, c: Self) -> Self {
        #[cfg(feature = "std")]
        {
            self.mul_add(b, c)
        }
        #[cfg(not(feature = "std"))]
        {
            libm::fmaf(self, b, c)
        }
    }
    #[inline(always)]
    fn sincos_small(d: f32) -> (f32, f32) {
        const S3: f32 = -1.0 / 6.0;
        const S5: f32 = 1.0 / 120.0;
        const C2: f32 = -0.5;
        const C4: f32 = 1.0 / 24.0;
        let z = d * d;
        ((d * z).fma(z.fma(S5, S3), d), z.fma(z.fma(C4, C2), 1.0))
    }
}

/// (sin, cos) of every node in the float type T.
#[derive(Debug, Clone)]
pub(super) struct Tabs<T> {
    sin: Vec<T>,
    cos: Vec<T>,
}

impl<T: Real> Tabs<T> {
    fn new(n: usize) -> Self {
        Self {
            sin: vec![T::ZERO; n],
            cos: vec![T::ZERO; n],
        }
    }
}

/// The per-precision workspace.
#[derive(Debug, Clone)]
pub(super) struct Work<T> {
    /// The carried (sin y, cos y) (= the stage-1 tables).
    base: Tabs<T>,
    a: Tabs<T>,
    b: Tabs<T>,
    /// k1 + 2 k2 + 2 k3 of the coupling parts of the velocities.
    acc: Vec<T>,
    /// The masked regions' term masks as lane masks: `wts[k][i]` is
    /// [`Real::ALL`] if node i has its region's k-th neighbour, else +0.0
    /// (filled for the nodes of masked regions only; empty if none).
    wts: [Vec<T>; MAX_OFFSETS],
}

impl<T: Real> Work<T> {
    fn new(n: usize, plan: &MaskedPlan) -> Self {
        Self {
            base: Tabs::new(n),
            a: Tabs::new(n),
            b: Tabs::new(n),
            acc: vec![T::ZERO; n],
            wts: lane_masks(plan),
        }
    }
}

/// [`Work::wts`] of a masked plan.
fn lane_masks<T: Real>(plan: &MaskedPlan) -> [Vec<T>; MAX_OFFSETS] {
    super::masked::lane_masks(plan, T::ZERO, T::ALL)
}

#[derive(Debug, Clone)]
enum Workspace {
    F64(Work<f64>),
    F32(Work<f32>),
}

/// RK4 of eq. (4.4) with the angle-addition arithmetic
/// ([`Arithmetic::AngleAddition`]). It owns the phases, because its carried
/// sines and cosines belong to them.
#[derive(Debug, Clone)]
pub struct AngleAdditionRk4 {
    theta: Vec<f64>,
    work: Workspace,
    /// The model's masked plan the lane masks of `work` were built from.
    plan: MaskedPlan,
    resync_steps: u32,
    /// Steps since the last re-synchronisation (0: resync before the next).
    since: u32,
    par: Parallelism,
    isa: Isa,
}

impl AngleAdditionRk4 {
    /// A workspace for `model`'s graph from the phases `theta0` (length n,
    /// finite); `resync_steps >= 1`.
    pub fn new(
        model: &PhaseModel,
        theta0: &[f64],
        resync_steps: u32,
        precision: Precision,
        par: Parallelism,
    ) -> Result<Self> {
        model.check_phases(theta0)?;
        check_resync(resync_steps)?;
        let n = theta0.len();
        Ok(Self {
            theta: theta0.to_vec(),
            work: match precision {
                Precision::F64 => Workspace::F64(Work::new(n, &model.masked)),
                Precision::F32 => Workspace::F32(Work::new(n, &model.masked)),
            },
            plan: model.masked.clone(),
            resync_steps,
            since: 0,
            par,
            isa: Isa::Best,
        })
    }

    /// The phases (unwrapped, f64).
    pub fn phases(&self) -> &[f64] {
        &self.theta
    }

    /// The float type of the carried values.
    pub fn precision(&self) -> Precision {
        match self.work {
            Workspace::F64(_) => Precision::F64,
            Workspace::F32(_) => Precision::F32,
        }
    }

    /// Chooses the instruction set (for measurements: [`Isa::X86V3`] runs
    /// the AVX2 path on an AVX-512 CPU). A [`FormationError::Parameter`]
    /// when the CPU (or the build: no `std`, not x86-64) lacks it.
    pub fn set_isa(&mut self, isa: Isa) -> Result<()> {
        check_isa(isa)?;
        self.isa = isa;
        Ok(())
    }

    /// One RK4 step of length `dt > 0` on `model` (whose n must be that of
    /// the phases).
    pub fn step(&mut self, model: &PhaseModel, dt: f64) -> Result<()> {
        positive("dt", dt)?;
        if model.len() != self.theta.len() {
            return Err(FormationError::SizeMismatch {
                expected: self.theta.len(),
                got: model.len(),
            });
        }
        self.step_unchecked(model, dt);
        Ok(())
    }

    pub(super) fn step_unchecked(&mut self, model: &PhaseModel, h: f64) {
        // Another model of the same size (a byte comparison, ~n / 32
        // cycles): rebuild the lane masks for its graph.
        if model.masked != self.plan {
            self.plan = model.masked.clone();
            match &mut self.work {
                Workspace::F64(w) => w.wts = lane_masks(&self.plan),
                Workspace::F32(w) => w.wts = lane_masks(&self.plan),
            }
        }
        let resync = self.since == 0;
        self.since = (self.since + 1) % self.resync_steps;
        let (par, isa) = (self.par, self.isa);
        match &mut self.work {
            Workspace::F64(w) => step_work(model, &mut self.theta, w, h, resync, par, isa),
            Workspace::F32(w) => step_work(model, &mut self.theta, w, h, resync, par, isa),
        }
    }
}

/// `resync_steps >= 1`, else a [`FormationError::Parameter`].
pub(super) fn check_resync(resync_steps: u32) -> Result<()> {
    if resync_steps == 0 {
        return Err(FormationError::Parameter {
            name: "resync_steps",
            reason: "must be >= 1",
        });
    }
    Ok(())
}

/// `base = (sin y, cos y)` with the full sine/cosine.
struct ResyncChunk<'a, T> {
    y: &'a [f64],
    sin: &'a mut [T],
    cos: &'a mut [T],
}

impl<T: Real> Kernel for ResyncChunk<'_, T> {
    #[inline(always)]
    fn run(self) {
        for ((&y, s), c) in self
            .y
            .iter()
            .zip(self.sin.iter_mut())
            .zip(self.cos.iter_mut())
        {
            let (a, b) = sincos(y);
            *s = T::of(a);
            *c = T::of(b);
        }
    }
}

fn step_work<T: Real>(
    model: &PhaseModel,
    theta: &mut [f64],
    w: &mut Work<T>,
    h: f64,
    resync: bool,
    par: Parallelism,
    isa: Isa,
) {
    let n = theta.len();
    let _ = n; // only the parallel (std) path looks at n
    if resync {
        let y: &[f64] = theta;
        let (sin, cos) = (&mut w.base.sin[..], &mut w.base.cos[..]);
        for_chunks!(par, n, (sin, cos), |c, (sin, cos)| {
            let y = &y[c * CHUNK..c * CHUNK + sin.len()];
            run(isa, ResyncChunk { y, sin, cos });
        });
    }
    let (offsets, nbrs) = model.graph.csr();
    let g = Graph2 {
        offsets,
        nbrs,
        regions: &model.masked.regions,
        omega: model.law.omega(),
        gamma: model.law.gamma(),
    };
    let acc = &mut w.acc;
    macro_rules! stage {
        ($s:literal, $read:expr, $write:expr) => {{
            let read = (&$read.sin[..], &$read.cos[..]);
            let base = (&w.base.sin[..], &w.base.cos[..]);
            let wts = &w.wts;
            let (sin, cos) = (&mut $write.sin[..], &mut $write.cos[..]);
            for_chunks!(par, n, (theta, acc, sin, cos), |c, (y, acc, sin, cos)| {
                run(
                    isa,
                    FastChunk::<T, $s> {
                        g,
                        read,
                        base,
                        wts,
                        h,
                        base_i: c * CHUNK,
                        y,
                        acc,
                        sin,
                        cos,
                    },
                );
            });
        }};
    }
    stage!(1, w.base, w.a);
    stage!(2, w.a, w.b);
    stage!(3, w.b, w.a);
    // Stage 4 writes the new carried values into b, which becomes the base.
    stage!(4, w.a, w.b);
    core::mem::swap(&mut w.base, &mut w.b);
}

/// The graph and law of the fast kernel.
#[derive(Clone, Copy)]
struct Graph2<'a> {
    offsets: &'a [u32],
    nbrs: &'a [u32],
    regions: &'a [super::masked::MaskedRegion],
    omega: f64,
    gamma: f64,
}

/// One stage over a chunk starting at node `base_i`. Stages 1-3 write the
/// (sin, cos) of the next stage state into `sin`, `cos`; stage 4 advances
/// the phases and writes the new carried values there.
struct FastChunk<'a, T, const S: usize> {
    g: Graph2<'a>,
    /// The (sin, cos) of this stage's state, all nodes.
    read: (&'a [T], &'a [T]),
    /// The carried (sin y, cos y), all nodes.
    base: (&'a [T], &'a [T]),
    /// The lane masks of the masked regions ([`Work::wts`]), all nodes.
    wts: &'a [Vec<T>; MAX_OFFSETS],
    h: f64,
    base_i: usize,
    y: &'a mut [f64],
    acc: &'a mut [T],
    sin: &'a mut [T],
    cos: &'a mut [T],
}

/// The constants of one stage.
#[derive(Clone, Copy)]
struct Consts<T> {
    gamma: T,
    /// c h omega and c h (stages 1-3).
    cho: T,
    ch: T,
    /// h omega (f64) and h / 6 (stage 4).
    ho: f64,
    h6: T,
    lim: T,
    neg_lim: T,
}

impl<T: Real, const S: usize> Kernel for FastChunk<'_, T, S> {
    #[inline(always)]
    fn run(self) {
        self.run_blocks();
    }
}

impl<T: Real, const S: usize> FastChunk<'_, T, S> {
    #[inline(always)]
    fn consts(&self) -> Consts<T> {
        let c = if S == 3 { 1.0 } else { 0.5 };
        Consts {
            gamma: T::of(self.g.gamma),
            cho: T::of(c * self.h * self.g.omega),
            ch: T::of(c * self.h),
            ho: self.h * self.g.omega,
            h6: T::of(self.h / 6.0),
            lim: T::of(DELTA_MAX),
            neg_lim: T::of(-DELTA_MAX),
        }
    }

    /// One node: `ss`, `cc` its neighbour sums, `own` this stage's
    /// (sin, cos) of it, `bs`, `bc` its carried values; writes the next
    /// (sin, cos) into `os`, `oc`, the coupling velocity into `u_out`;
    /// returns whether |delta| exceeded [`DELTA_MAX`] (or is NaN).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn node(
        k: &Consts<T>,
        ss: T,
        cc: T,
        own: (T, T),
        (bs, bc): (T, T),
        y: &mut f64,
        a: &mut T,
        (os, oc): (&mut T, &mut T),
    ) -> bool {
        let u = k.gamma * own.0.fma(cc, -(own.1 * ss));
        let d = if S < 4 {
            *a = if S == 1 { u } else { *a + (u + u) };
            k.ch.fma(u, k.cho)
        } else {
            let y0 = *y;
            let y1 = y0 + (k.ho + (k.h6 * (*a + u)).to_f64());
            *y = y1;
            // Exact in f64 (Fast2Sum): the carried angle follows the
            // stored phase, not the unrounded sum.
            T::of(y1 - y0)
        };
        let (sd, cd) = T::sincos_small(d);
        *os = bs.fma(cd, bc * sd);
        *oc = bc.fma(cd, -(bs * sd));
        !((d <= k.lim) & (d >= k.neg_lim))
    }

    #[inline(always)]
    fn run_blocks(self) {
        let len = self.y.len();
        let mut start = 0;
        let k = self.consts();
        let mut s = self;
        while start < len {
            let end = (start + FAST_BLOCK).min(len);
            let mut big = false;
            if s.g.regions.is_empty() {
                big |= s.rows(&k, start, end);
            } else {
                let (lo, hi) = (s.base_i + start, s.base_i + end);
                let from = s.g.regions.partition_point(|r| r.end as usize <= lo);
                for r in &s.g.regions[from..] {
                    let a = (r.start as usize).max(lo);
                    let b = (r.end as usize).min(hi);
                    if a >= b {
                        break;
                    }
                    let (a, b) = (a - s.base_i, b - s.base_i);
                    big |= match (r.m, r.full) {
                        (0, _) => s.fused::<0, false>(&k, &r.d, a, b),
                        (1, true) => s.fused::<1, false>(&k, &r.d, a, b),
                        (1, false) => s.fused::<1, true>(&k, &r.d, a, b),
                        (2, true) => s.fused::<2, false>(&k, &r.d, a, b),
                        (2, false) => s.fused::<2, true>(&k, &r.d, a, b),
                        (3, true) => s.fused::<3, false>(&k, &r.d, a, b),
                        (3, false) => s.fused::<3, true>(&k, &r.d, a, b),
                        (4, true) => s.fused::<4, false>(&k, &r.d, a, b),
                        (4, false) => s.fused::<4, true>(&k, &r.d, a, b),
                        _ => s.rows(&k, a, b),
                    };
                }
            }
            if big {
                s.fallback(start, end);
            }
            start = end;
        }
    }

    /// The block `from..to` with the full sine/cosine: the stage state
    /// y + c h k rebuilt from y and the accumulator (stages 1-3 keep the
    /// velocity's coupling part only in `acc`, so it is recomputed from the
    /// neighbour sums), or the new phases (stage 4).
    #[inline(never)]
    fn fallback(&mut self, from: usize, to: usize) {
        let c = if S == 3 { 1.0 } else { 0.5 };
        let (omega, gamma) = (self.g.omega, self.g.gamma);
        for l in from..to {
            let x = if S < 4 {
                let i = self.base_i + l;
                let u = self.coupling(i, gamma);
                self.y[l] + c * self.h * (omega + u.to_f64())
            } else {
                self.y[l]
            };
            let (a, b) = sincos(x);
            self.sin[l] = T::of(a);
            self.cos[l] = T::of(b);
        }
    }

    /// The coupling velocity of node `i` from the CSR rows (the same
    /// operations as [`Self::node`]: sums from +0.0 in row order).
    #[inline(always)]
    fn coupling(&self, i: usize, gamma: f64) -> T {
        let (sin, cos) = self.read;
        let (a, b) = (self.g.offsets[i] as usize, self.g.offsets[i + 1] as usize);
        let (mut ss, mut cc) = (T::ZERO, T::ZERO);
        for &j in &self.g.nbrs[a..b] {
            ss = ss + sin[j as usize];
            cc = cc + cos[j as usize];
        }
        T::of(gamma) * (sin[i] * cc - cos[i] * ss)
    }

    /// Nodes `from..to` (chunk-local) from their CSR rows.
    #[inline(always)]
    fn rows(&mut self, k: &Consts<T>, from: usize, to: usize) -> bool {
        let (sin, cos) = self.read;
        let (bs, bc) = self.base;
        let mut big = false;
        for l in from..to {
            let i = self.base_i + l;
            let (a, b) = (self.g.offsets[i] as usize, self.g.offsets[i + 1] as usize);
            let (mut ss, mut cc) = (T::ZERO, T::ZERO);
            for &j in &self.g.nbrs[a..b] {
                ss = ss + sin[j as usize];
                cc = cc + cos[j as usize];
            }
            big |= Self::node(
                k,
                ss,
                cc,
                (sin[i], cos[i]),
                (bs[i], bc[i]),
                &mut self.y[l],
                &mut self.acc[l],
                (&mut self.sin[l], &mut self.cos[l]),
            );
        }
        big
    }

    /// Nodes `from..to` (chunk-local) of a masked region with the `K`
    /// offsets `d[..K]`, their sines and cosines read contiguously; with
    /// `MASKED` a node's k-th term counts only if bit k of its mask is set
    /// (else every node has all `K`).
    #[inline(always)]
    fn fused<const K: usize, const MASKED: bool>(
        &mut self,
        k: &Consts<T>,
        d: &[i32; 4],
        from: usize,
        to: usize,
    ) -> bool {
        let (sin, cos) = self.read;
        let (bsin, bcos) = self.base;
        let m = to - from;
        let i0 = self.base_i + from;
        let own_s = &sin[i0..i0 + m];
        let own_c = &cos[i0..i0 + m];
        let bs = &bsin[i0..i0 + m];
        let bc = &bcos[i0..i0 + m];
        // In range: every read i + d[k] of a masked region is a node.
        let at = |k: usize| (i0 as i64 + i64::from(d[k])) as usize;
        let ns: [&[T]; K] = core::array::from_fn(|k| &sin[at(k)..at(k) + m]);
        let nc: [&[T]; K] = core::array::from_fn(|k| &cos[at(k)..at(k) + m]);
        let yb = &mut self.y[from..to];
        let ab = &mut self.acc[from..to];
        let ob = &mut self.sin[from..to];
        let oc = &mut self.cos[from..to];
        let wk: [&[T]; K] = core::array::from_fn(|k| {
            if MASKED {
                &self.wts[k][i0..i0 + m]
            } else {
                &[]
            }
        });
        let mut big = false;
        for l in 0..m {
            let (mut ss, mut cc) = (T::ZERO, T::ZERO);
            for kk in 0..K {
                if MASKED {
                    // A masked term is +0.0, and adding +0.0 to a sum that
                    // started at +0.0 changes no bit: the row's sum without
                    // that neighbour (row order is ascending d).
                    ss = ss + ns[kk][l].and(wk[kk][l]);
                    cc = cc + nc[kk][l].and(wk[kk][l]);
                } else {
                    ss = ss + ns[kk][l];
                    cc = cc + nc[kk][l];
                }
            }
            big |= Self::node(
                k,
                ss,
                cc,
                (own_s[l], own_c[l]),
                (bs[l], bc[l]),
                &mut yb[l],
                &mut ab[l],
                (&mut ob[l], &mut oc[l]),
            );
        }
        big
    }
}

#[cfg(test)]
mod tests {
    use super::super::masked::MaskedPlan;
    use super::*;
    use crate::analysis::max_antiphase_error;
    use crate::dynamics::{Integrator, Rk4, SimOptions, simulate, simulate_with};
    use crate::formation::Formation;
    use crate::graph::Graph;
    use crate::rng;

    /// A diamond of `cols` columns alternating `width` and `width + 1` fish
    /// (`(100, 99)` is the benchmark's, n = 9950).
    fn diamond(cols: usize, width: usize) -> Graph {
        let lengths: Vec<usize> = (0..cols).map(|c| width + (c % 2)).collect();
        Formation::diamond(&lengths).unwrap().graph()
    }

    /// Irregular graph of rk4_steps: node i hears (i * 7 + 3) % n, i + 1
    /// and i + 2 on runs of varying length, nothing for i % 97 == 0 (fused
    /// regions, CSR rows and nodes without neighbours).
    fn irregular(n: usize) -> Graph {
        let lists: Vec<Vec<usize>> = (0..n)
            .map(|i| {
                let mut l = Vec::new();
                if i % 97 != 0 {
                    l.push((i * 7 + 3) % n);
                    if (i / 13) % 3 != 0 {
                        l.push((i + 1) % n);
                    }
                    if (i / 5) % 2 == 0 {
                        l.push((i + 2) % n);
                    }
                }
                l.sort_unstable();
                l.dedup();
                l.retain(|&j| j != i);
                l
            })
            .collect();
        Graph::from_neighbour_lists(&lists).unwrap()
    }

    fn exact(m: &PhaseModel, th: &[f64], steps: usize, dt: f64) -> Vec<f64> {
        let mut th = th.to_vec();
        let mut rk = Rk4::new(m.len(), Parallelism::Serial);
        for _ in 0..steps {
            rk.step(m, &mut th, dt).unwrap();
        }
        th
    }

    fn fast(
        m: &PhaseModel,
        th: &[f64],
        steps: usize,
        dt: f64,
        resync: u32,
        p: Precision,
        par: Parallelism,
    ) -> Vec<f64> {
        let mut f = AngleAdditionRk4::new(m, th, resync, p, par).unwrap();
        for _ in 0..steps {
            f.step(m, dt).unwrap();
        }
        f.phases().to_vec()
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    /// Against the exact kernel on the benchmark's diamond and the irregular
    /// graph, dt 0.01 (|delta| <= 0.09: the polynomials), with resync every
    /// step, every 64 and never within the run. Bounds (docs/formation.md):
    /// f64 1e-11 rad, f32 2e-4 rad.
    #[test]
    fn angle_addition_agrees_with_the_exact_kernel() {
        let cases = [
            (diamond(100, 99), 200usize),
            (irregular(1500), 1000),
            (diamond(3, 4), 1000),
        ];
        for (g, steps) in cases {
            let m = PhaseModel::new(g, 4.69, 1.0).unwrap();
            let n = m.len();
            let th0 = rng::initial_phases(1, 0, n);
            let reference = exact(&m, &th0, steps, 0.01);
            for resync in [1, 16, 64, u32::MAX] {
                let d64 = max_diff(
                    &fast(
                        &m,
                        &th0,
                        steps,
                        0.01,
                        resync,
                        Precision::F64,
                        Parallelism::Serial,
                    ),
                    &reference,
                );
                let d32 = max_diff(
                    &fast(
                        &m,
                        &th0,
                        steps,
                        0.01,
                        resync,
                        Precision::F32,
                        Parallelism::Serial,
                    ),
                    &reference,
                );
                std::println!("n {n} steps {steps} resync {resync}: f64 {d64:.2e}, f32 {d32:.2e}");
                assert!(d64 < 1e-11, "f64: {d64} (n {n}, resync {resync})");
                // f32: the carried angle drifts by up to ~resync f32 ulps
                // between two resyncs (see docs/formation.md).
                let bound32 = if resync <= 16 { 2e-4 } else { 2e-3 };
                assert!(d32 < bound32, "f32: {d32} (n {n}, resync {resync})");
            }
        }
    }

    /// Steps so long that |delta| > DELTA_MAX (the full sine/cosine
    /// fallback, every block of stage 3 at least) still follow the exact
    /// kernel.
    #[test]
    fn long_steps_fall_back_to_the_full_sine_cosine() {
        let m = PhaseModel::new(irregular(1500), 4.69, 1.0).unwrap();
        let th0 = rng::initial_phases(3, 0, m.len());
        const { assert!(0.05 * 4.69 > DELTA_MAX) };
        let reference = exact(&m, &th0, 100, 0.05);
        let d64 = max_diff(
            &fast(&m, &th0, 100, 0.05, 16, Precision::F64, Parallelism::Serial),
            &reference,
        );
        let d32 = max_diff(
            &fast(&m, &th0, 100, 0.05, 16, Precision::F32, Parallelism::Serial),
            &reference,
        );
        assert!(d64 < 1e-11, "f64 {d64}");
        assert!(d32 < 2e-4, "f32 {d32}");
    }

    /// The Fig. 4.3 diamond converges to the antiphase state (eq. 4.8) with
    /// every arithmetic, to the same relative phases.
    #[test]
    fn the_same_antiphase_state_is_reached() {
        let g = Formation::diamond(&[2, 3, 4, 3, 2]).unwrap().graph();
        let m = PhaseModel::new(g.clone(), 4.69, 1.0).unwrap();
        let th0 = rng::initial_phases(7, 0, m.len());
        let o = SimOptions {
            t_end: 40.0,
            sample_interval: 40.0,
            integrator: Integrator::Rk4 { dt: 0.01 },
            parallelism: Parallelism::Serial,
        };
        let reference = simulate(&m, &th0, &o).unwrap().last().to_vec();
        assert!(max_antiphase_error(&g, &reference).unwrap() < 1e-6);
        for (precision, tol) in [(Precision::F64, 1e-10), (Precision::F32, 2e-4)] {
            let a = Arithmetic::AngleAddition {
                resync_steps: 64,
                precision,
            };
            let t = simulate_with(&m, &th0, &o, a).unwrap();
            let last = t.last();
            assert!(max_antiphase_error(&g, last).unwrap() < 1e-4);
            // The same state: the same phases relative to fish 0, mod 2 pi.
            for i in 0..m.len() {
                let r = (last[i] - last[0]) - (reference[i] - reference[0]);
                let r = libm::remainder(r, core::f64::consts::TAU).abs();
                assert!(r < tol, "{precision:?}: fish {i} off by {r}");
            }
            assert!(max_diff(last, &reference) < tol);
        }
    }

    /// Serial and rayon (n = 70 140 > PARALLEL_MIN: several chunks), AVX2
    /// and the dispatched instruction set: the same bits.
    #[test]
    fn serial_rayon_and_avx2_give_the_same_bits() {
        let m = PhaseModel::new(diamond(280, 250), 4.69, 1.0).unwrap();
        let n = m.len();
        assert!(n > super::super::PARALLEL_MIN);
        let th0 = rng::initial_phases(2, 0, n);
        for p in [Precision::F64, Precision::F32] {
            let s = fast(&m, &th0, 3, 0.01, 2, p, Parallelism::Serial);
            let r = fast(&m, &th0, 3, 0.01, 2, p, Parallelism::Rayon);
            assert!(s.iter().zip(&r).all(|(a, b)| a.to_bits() == b.to_bits()));
            let mut f = AngleAdditionRk4::new(&m, &th0, 2, p, Parallelism::Serial).unwrap();
            if f.set_isa(Isa::X86V3).is_ok() {
                for _ in 0..3 {
                    f.step(&m, 0.01).unwrap();
                }
                assert!(
                    s.iter()
                        .zip(f.phases())
                        .all(|(a, b)| a.to_bits() == b.to_bits())
                );
            }
        }
    }

    /// The masked regions (one loop over nearly the whole diamond, the
    /// column ends' missing terms masked) give the bits of the row-by-row
    /// path (the same model without a masked plan), f64 and f32, at dt
    /// 0.01 and at a dt where every block falls back.
    #[test]
    fn masked_regions_equal_the_rows_bitwise() {
        for g in [diamond(100, 99), diamond(7, 30), irregular(1500)] {
            let m = PhaseModel::new(g, 4.69, 1.0).unwrap();
            assert!(!m.masked.regions.is_empty());
            let mut rows = m.clone();
            rows.masked = MaskedPlan::default();
            let th0 = rng::initial_phases(5, 0, m.len());
            for p in [Precision::F64, Precision::F32] {
                for dt in [0.01, 0.05] {
                    let a = fast(&m, &th0, 30, dt, 16, p, Parallelism::Serial);
                    let b = fast(&rows, &th0, 30, dt, 16, p, Parallelism::Serial);
                    assert!(
                        a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                        "{p:?} dt {dt} n {}",
                        m.len()
                    );
                }
            }
        }
    }

    /// A kernel built for one model and stepped on another of the same
    /// size rebuilds its masks: the result is that of a kernel built for
    /// the second model.
    #[test]
    fn another_model_of_the_same_size_is_followed() {
        let a = PhaseModel::new(diamond(10, 30), 4.69, 1.0).unwrap();
        let lists: Vec<Vec<usize>> = (0..a.len())
            .map(|i| {
                if i % 3 == 0 {
                    vec![]
                } else {
                    vec![(i + 7) % a.len()]
                }
            })
            .collect();
        let b = PhaseModel::new(Graph::from_neighbour_lists(&lists).unwrap(), 4.69, 1.0).unwrap();
        assert_eq!(a.len(), b.len());
        assert_ne!(a.masked, b.masked);
        let th0 = rng::initial_phases(6, 0, a.len());
        for p in [Precision::F64, Precision::F32] {
            let mut f = AngleAdditionRk4::new(&a, &th0, 8, p, Parallelism::Serial).unwrap();
            for _ in 0..20 {
                f.step(&b, 0.01).unwrap();
            }
            let reference = fast(&b, &th0, 20, 0.01, 8, p, Parallelism::Serial);
            assert!(
                f.phases()
                    .iter()
                    .zip(&reference)
                    .all(|(x, y)| x.to_bits() == y.to_bits())
            );
        }
    }

    #[test]
    fn bad_parameters_are_typed_errors() {
        let m = PhaseModel::new(diamond(3, 4), 4.69, 1.0).unwrap();
        let n = m.len();
        let th0 = rng::initial_phases(1, 0, n);
        let p = Parallelism::Serial;
        assert!(matches!(
            AngleAdditionRk4::new(&m, &th0, 0, Precision::F64, p),
            Err(FormationError::Parameter {
                name: "resync_steps",
                ..
            })
        ));
        let mut bad = th0.clone();
        bad[2] = f64::NAN;
        assert!(matches!(
            AngleAdditionRk4::new(&m, &bad, 4, Precision::F32, p),
            Err(FormationError::NonFinitePhase { index: 2 })
        ));
        assert!(AngleAdditionRk4::new(&m, &th0[1..], 4, Precision::F32, p).is_err());
        let mut f = AngleAdditionRk4::new(&m, &th0, 4, Precision::F32, p).unwrap();
        assert_eq!(f.precision(), Precision::F32);
        for dt in [f64::NAN, 0.0, -1.0, f64::INFINITY] {
            assert!(matches!(
                f.step(&m, dt),
                Err(FormationError::Parameter { name: "dt", .. })
            ));
        }
        let other = PhaseModel::new(diamond(3, 5), 4.69, 1.0).unwrap();
        assert!(matches!(
            f.step(&other, 0.01),
            Err(FormationError::SizeMismatch { .. })
        ));
        let a = Arithmetic::AngleAddition {
            resync_steps: 0,
            precision: Precision::F64,
        };
        assert!(simulate_with(&m, &th0, &SimOptions::default(), a).is_err());
        let a = Arithmetic::AngleAddition {
            resync_steps: 8,
            precision: Precision::F64,
        };
        let dp = SimOptions {
            integrator: Integrator::DormandPrince(Default::default()),
            ..SimOptions::default()
        };
        assert!(matches!(
            simulate_with(&m, &th0, &dp, a),
            Err(FormationError::Parameter {
                name: "arithmetic",
                ..
            })
        ));
        // Exact through simulate_with is simulate, bit for bit.
        let o = SimOptions::default();
        assert_eq!(
            simulate_with(&m, &th0, &o, Arithmetic::Exact).unwrap(),
            simulate(&m, &th0, &o).unwrap()
        );
    }
}

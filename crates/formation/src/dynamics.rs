//! Simulation of the phase dynamics (4.2)-(4.5) on any neighbour graph.
//!
//! `theta_i' = omega + gamma * sum_{j in N_i} sin(theta_i - theta_j)`.
//!
//! The right-hand side uses sin(a - b) = sin a cos b - cos a sin b: one
//! sine/cosine pair per node and stage ([`crate::math::sincos_block`],
//! vectorized), then a CSR gather of the neighbours' `[sin, cos]` pairs,
//! so a stage costs O(n + |E|) with no per-edge transcendental.
//!
//! * [`Rk4`]: classical RK4 with a preallocated workspace; a step makes no
//!   allocation. Per step: one pure sine/cosine pass, three fused passes
//!   (derivative + accumulator + next stage's sine/cosine) and a final pass.
//! * [`DormandPrince`]: the adaptive Dormand-Prince 5(4) pair with error
//!   control (Hairer-Norsett-Wanner step-size rule, FSAL).
//! * [`Parallelism::Rayon`] splits every pass into fixed chunks of
//!   [`CHUNK`] nodes; each node's arithmetic is the same as in the serial
//!   run and no reduction depends on the thread count, so the results are
//!   bit-identical to [`Parallelism::Serial`].

use alloc::vec;
use alloc::vec::Vec;

use crate::error::{FormationError, Result, positive};
use crate::graph::Graph;
use crate::math::{BLOCK, sincos_block};
use crate::onboard::{PhaseLaw, velocity_from_sums};

/// Nodes per parallel work item (a multiple of [`BLOCK`]).
pub const CHUNK: usize = 8 * 1024;

/// Serial or rayon-parallel passes (identical results either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Parallelism {
    /// One thread.
    #[default]
    Serial,
    /// rayon, in fixed chunks of [`CHUNK`] nodes; graphs with n <= CHUNK
    /// run serially. Without the `std` feature this is the same as `Serial`.
    Rayon,
}

/// The phase model: a neighbour graph G and the law (omega, gamma).
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseModel {
    graph: Graph,
    law: PhaseLaw,
}

impl PhaseModel {
    /// The model of eq. (4.4) with gain: frequency `omega` (finite), gain
    /// `gamma > 0`.
    pub fn new(graph: Graph, omega: f64, gamma: f64) -> Result<Self> {
        Ok(Self {
            graph,
            law: PhaseLaw::new(omega, gamma)?,
        })
    }

    /// The neighbour graph.
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// The law (omega, gamma).
    pub fn law(&self) -> &PhaseLaw {
        &self.law
    }

    /// Number of oscillators.
    pub fn len(&self) -> usize {
        self.graph.len()
    }

    /// Always false.
    pub fn is_empty(&self) -> bool {
        self.graph.is_empty()
    }

    /// Checks a phase vector: length n and every entry finite.
    pub fn check_phases(&self, theta: &[f64]) -> Result<()> {
        if theta.len() != self.len() {
            return Err(FormationError::SizeMismatch {
                expected: self.len(),
                got: theta.len(),
            });
        }
        match theta.iter().position(|x| !x.is_finite()) {
            Some(index) => Err(FormationError::NonFinitePhase { index }),
            None => Ok(()),
        }
    }

    /// The right-hand side of eq. (4.4): `out_i = theta_i'` (allocates a
    /// scratch buffer; the integrators do not).
    pub fn derivative(&self, theta: &[f64], out: &mut [f64]) -> Result<()> {
        self.check_phases(theta)?;
        if out.len() != self.len() {
            return Err(FormationError::SizeMismatch {
                expected: self.len(),
                got: out.len(),
            });
        }
        let mut sc = vec![[0.0; 2]; self.len() + 1];
        sincos_pass(theta, &mut sc[..self.len()], Parallelism::Serial);
        derivative_pass(self, &sc, out, Parallelism::Serial);
        Ok(())
    }
}

/// Runs `f(chunk_index, chunks...)` over fixed chunks, serially or with rayon.
macro_rules! for_chunks {
    ($par:expr, $n:expr, ($($buf:expr),+), |$c:ident, ($($v:ident),+)| $body:block) => {{
        #[cfg(feature = "std")]
        {
            if $par == Parallelism::Rayon && $n > CHUNK {
                use rayon::prelude::*;
                for_chunks!(@par ($($buf),+), |$c, ($($v),+)| $body);
            } else {
                for_chunks!(@ser ($($buf),+), |$c, ($($v),+)| $body);
            }
        }
        #[cfg(not(feature = "std"))]
        {
            let _ = $par;
            for_chunks!(@ser ($($buf),+), |$c, ($($v),+)| $body);
        }
    }};
    (@par ($a:expr), |$c:ident, ($va:ident)| $body:block) => {
        $a.par_chunks_mut(CHUNK).enumerate().for_each(|($c, $va)| $body)
    };
    (@par ($a:expr, $b:expr), |$c:ident, ($va:ident, $vb:ident)| $body:block) => {
        $a.par_chunks_mut(CHUNK).zip($b.par_chunks_mut(CHUNK)).enumerate().for_each(|($c, ($va, $vb))| $body)
    };
    (@par ($a:expr, $b:expr, $d:expr), |$c:ident, ($va:ident, $vb:ident, $vd:ident)| $body:block) => {
        $a.par_chunks_mut(CHUNK)
            .zip($b.par_chunks_mut(CHUNK))
            .zip($d.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|($c, (($va, $vb), $vd))| $body)
    };
    (@ser ($a:expr), |$c:ident, ($va:ident)| $body:block) => {
        $a.chunks_mut(CHUNK).enumerate().for_each(|($c, $va)| $body)
    };
    (@ser ($a:expr, $b:expr), |$c:ident, ($va:ident, $vb:ident)| $body:block) => {
        $a.chunks_mut(CHUNK).zip($b.chunks_mut(CHUNK)).enumerate().for_each(|($c, ($va, $vb))| $body)
    };
    (@ser ($a:expr, $b:expr, $d:expr), |$c:ident, ($va:ident, $vb:ident, $vd:ident)| $body:block) => {
        $a.chunks_mut(CHUNK)
            .zip($b.chunks_mut(CHUNK))
            .zip($d.chunks_mut(CHUNK))
            .enumerate()
            .for_each(|($c, (($va, $vb), $vd))| $body)
    };
}

/// A pass over one chunk of nodes. `run` is always inlined, so that under
/// `std` it is compiled inside pulp's AVX2 / AVX-512 dispatch targets and
/// auto-vectorized for them. Rust never contracts `a * b + c` into an FMA,
/// so every instruction set gives the same bits as the SSE2 baseline.
trait Kernel {
    fn run(self);
}

#[cfg(feature = "std")]
struct Dispatch<K>(K);

#[cfg(feature = "std")]
impl<K: Kernel> pulp::WithSimd for Dispatch<K> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.0.run();
    }
}

/// Runs a kernel with the best instruction set of the CPU (std) or the
/// baseline (no_std).
#[inline(always)]
fn dispatch<K: Kernel>(k: K) {
    #[cfg(feature = "std")]
    pulp::Arch::new().dispatch(Dispatch(k));
    #[cfg(not(feature = "std"))]
    k.run();
}

struct SincosChunk<'a> {
    x: &'a [f64],
    out: &'a mut [[f64; 2]],
}

impl Kernel for SincosChunk<'_> {
    #[inline(always)]
    fn run(self) {
        for (xb, ob) in self.x.chunks(BLOCK).zip(self.out.chunks_mut(BLOCK)) {
            sincos_block(xb, ob);
        }
    }
}

/// `sc_i = [sin x_i, cos x_i]` for all i.
fn sincos_pass(x: &[f64], sc: &mut [[f64; 2]], par: Parallelism) {
    let n = x.len();
    let _ = n;
    for_chunks!(par, n, (sc), |c, (out)| {
        let xs = &x[c * CHUNK..c * CHUNK + out.len()];
        dispatch(SincosChunk { x: xs, out });
    });
}

/// Phase velocity of node `i` from the `[sin, cos]` table.
#[inline(always)]
fn node_velocity(
    offsets: &[u32],
    nbrs: &[u32],
    sc: &[[f64; 2]],
    omega: f64,
    gamma: f64,
    i: usize,
) -> f64 {
    let (a, b) = (offsets[i] as usize, offsets[i + 1] as usize);
    let (mut ss, mut cc) = (0.0, 0.0);
    for &j in &nbrs[a..b] {
        let p = sc[j as usize];
        ss += p[0];
        cc += p[1];
    }
    velocity_from_sums(omega, gamma, sc[i], ss, cc)
}

/// Phase velocity of node `i` from the padded rows of width `K`: a fixed
/// trip count (no branch), the sentinel index n reads `[0, 0]`. Sums start
/// at +0.0 and add the same terms in the same order as the CSR form, so
/// the result is bit-identical to [`node_velocity`].
#[inline(always)]
fn node_velocity_ell<const K: usize>(
    row: &[u32],
    sc: &[[f64; 2]],
    omega: f64,
    gamma: f64,
    i: usize,
) -> f64 {
    let n = sc.len() - 1;
    let (mut ss, mut cc) = (0.0, 0.0);
    for &j in &row[..K] {
        let p = sc[(j as usize).min(n)];
        ss += p[0];
        cc += p[1];
    }
    velocity_from_sums(omega, gamma, sc[i.min(n)], ss, cc)
}

/// The graph and law as plain slices and numbers (shared by the kernels).
#[derive(Clone, Copy)]
struct Rhs<'a> {
    offsets: &'a [u32],
    nbrs: &'a [u32],
    ell: Option<(usize, &'a [u32])>,
    omega: f64,
    gamma: f64,
}

impl<'a> Rhs<'a> {
    fn of(model: &'a PhaseModel) -> Self {
        let (offsets, nbrs) = model.graph.csr();
        Self {
            offsets,
            nbrs,
            ell: model.graph.ell(),
            omega: model.law.omega(),
            gamma: model.law.gamma(),
        }
    }

    /// Velocities of nodes `base..base + out.len()` into `out`, with the
    /// padded rows when available (sc has the sentinel entry at n).
    #[inline(always)]
    fn velocities(&self, sc: &[[f64; 2]], base: usize, out: &mut [f64]) {
        let len = out.len();
        macro_rules! ell {
            ($k:literal, $rows:expr) => {{
                let rows = &$rows[base * $k..(base + len) * $k];
                for (l, (row, o)) in rows.chunks_exact($k).zip(out.iter_mut()).enumerate() {
                    *o = node_velocity_ell::<$k>(row, sc, self.omega, self.gamma, base + l);
                }
            }};
        }
        match self.ell {
            Some((1, rows)) => ell!(1, rows),
            Some((2, rows)) => ell!(2, rows),
            Some((3, rows)) => ell!(3, rows),
            Some((4, rows)) => ell!(4, rows),
            _ => {
                for (l, o) in out.iter_mut().enumerate() {
                    *o = node_velocity(
                        self.offsets,
                        self.nbrs,
                        sc,
                        self.omega,
                        self.gamma,
                        base + l,
                    );
                }
            }
        }
    }
}

struct DerivChunk<'a> {
    rhs: Rhs<'a>,
    sc: &'a [[f64; 2]],
    base: usize,
    k: &'a mut [f64],
}

impl Kernel for DerivChunk<'_> {
    #[inline(always)]
    fn run(self) {
        self.rhs.velocities(self.sc, self.base, self.k);
    }
}

/// `k_i = theta_i'` from the `[sin, cos]` table.
fn derivative_pass(model: &PhaseModel, sc: &[[f64; 2]], k: &mut [f64], par: Parallelism) {
    let rhs = Rhs::of(model);
    let n = k.len();
    let _ = n;
    for_chunks!(par, n, (k), |c, (kc)| {
        dispatch(DerivChunk {
            rhs,
            sc,
            base: c * CHUNK,
            k: kc,
        });
    });
}

/// One fused RK4 stage over a chunk starting at node `base`.
/// S = 1..3: accumulate and write the sine/cosine of the next stage state;
/// S = 4: finish the step.
struct Rk4Chunk<'a, const S: usize> {
    rhs: Rhs<'a>,
    sc: &'a [[f64; 2]],
    h: f64,
    base: usize,
    y: &'a mut [f64],
    acc: &'a mut [f64],
    out: &'a mut [[f64; 2]],
}

impl<const S: usize> Kernel for Rk4Chunk<'_, S> {
    #[inline(always)]
    fn run(self) {
        let Rk4Chunk {
            rhs,
            sc,
            h,
            base,
            y,
            acc,
            out,
        } = self;
        let mut xb = [0.0f64; BLOCK];
        let mut kb = [0.0f64; BLOCK];
        let len = y.len();
        let mut start = 0;
        while start < len {
            let m = BLOCK.min(len - start);
            let yb = &mut y[start..start + m];
            let ab = &mut acc[start..start + m];
            let kb = &mut kb[..m];
            let xb = &mut xb[..m];
            rhs.velocities(sc, base + start, kb);
            // Element-wise RK4 bookkeeping: a plain loop the compiler vectorizes.
            match S {
                1 => {
                    for (((a, x), &k), &yv) in ab
                        .iter_mut()
                        .zip(xb.iter_mut())
                        .zip(kb.iter())
                        .zip(yb.iter())
                    {
                        *a = k;
                        *x = yv + 0.5 * h * k;
                    }
                }
                2 => {
                    for (((a, x), &k), &yv) in ab
                        .iter_mut()
                        .zip(xb.iter_mut())
                        .zip(kb.iter())
                        .zip(yb.iter())
                    {
                        *a += 2.0 * k;
                        *x = yv + 0.5 * h * k;
                    }
                }
                3 => {
                    for (((a, x), &k), &yv) in ab
                        .iter_mut()
                        .zip(xb.iter_mut())
                        .zip(kb.iter())
                        .zip(yb.iter())
                    {
                        *a += 2.0 * k;
                        *x = yv + h * k;
                    }
                }
                _ => {
                    for ((yv, &a), &k) in yb.iter_mut().zip(ab.iter()).zip(kb.iter()) {
                        *yv += h / 6.0 * (a + k);
                    }
                }
            }
            if S < 4 {
                sincos_block(xb, &mut out[start..start + m]);
            }
            start += m;
        }
    }
}

/// Classical RK4 for eq. (4.4) with a preallocated workspace (3 n values
/// of 16 bytes): [`Rk4::step`] allocates nothing.
#[derive(Debug, Clone)]
pub struct Rk4 {
    sc_a: Vec<[f64; 2]>,
    sc_b: Vec<[f64; 2]>,
    acc: Vec<f64>,
    par: Parallelism,
}

impl Rk4 {
    /// A workspace for `n` oscillators.
    pub fn new(n: usize, par: Parallelism) -> Self {
        Self {
            sc_a: vec![[0.0; 2]; n + 1],
            sc_b: vec![[0.0; 2]; n + 1],
            acc: vec![0.0; n],
            par,
        }
    }

    /// The parallelism of the passes.
    pub fn parallelism(&self) -> Parallelism {
        self.par
    }

    /// One RK4 step of length `dt > 0`, in place. Checks only sizes and
    /// `dt` (O(1)); phases are checked once by [`simulate`] and the
    /// constructors, a NaN produced later propagates as NaN.
    pub fn step(&mut self, model: &PhaseModel, theta: &mut [f64], dt: f64) -> Result<()> {
        positive("dt", dt)?;
        let n = model.len();
        if theta.len() != n || self.acc.len() != n {
            return Err(FormationError::SizeMismatch {
                expected: n,
                got: if theta.len() != n {
                    theta.len()
                } else {
                    self.acc.len()
                },
            });
        }
        self.step_unchecked(model, theta, dt);
        Ok(())
    }

    fn step_unchecked(&mut self, model: &PhaseModel, theta: &mut [f64], h: f64) {
        let par = self.par;
        let n = theta.len();
        let _ = n;
        let rhs = Rhs::of(model);
        sincos_pass(theta, &mut self.sc_a[..n], par);
        let acc = &mut self.acc;
        macro_rules! stage {
            ($s:literal, $read:expr, $write:expr) => {{
                let sc: &[[f64; 2]] = $read;
                for_chunks!(par, n, (theta, acc, $write), |c, (y, acc, out)| {
                    dispatch(Rk4Chunk::<$s> {
                        rhs,
                        sc,
                        h,
                        base: c * CHUNK,
                        y,
                        acc,
                        out,
                    });
                });
            }};
        }
        stage!(1, &self.sc_a, &mut self.sc_b[..n]);
        stage!(2, &self.sc_b, &mut self.sc_a[..n]);
        stage!(3, &self.sc_a, &mut self.sc_b[..n]);
        // Stage 4 writes no sine/cosine; sc_a is passed as an unused buffer.
        stage!(4, &self.sc_b, &mut self.sc_a[..n]);
    }
}

/// Options of the adaptive Dormand-Prince integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DopriOptions {
    /// Relative tolerance (> 0).
    pub rtol: f64,
    /// Absolute tolerance (> 0).
    pub atol: f64,
    /// First trial step (> 0).
    pub h_init: f64,
    /// Largest step (> 0).
    pub h_max: f64,
    /// Give up below this step (> 0).
    pub h_min: f64,
}

impl Default for DopriOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-9,
            atol: 1e-9,
            h_init: 1e-2,
            h_max: 1.0,
            h_min: 1e-12,
        }
    }
}

impl DopriOptions {
    fn check(&self) -> Result<()> {
        positive("rtol", self.rtol)?;
        positive("atol", self.atol)?;
        positive("h_init", self.h_init)?;
        positive("h_max", self.h_max)?;
        positive("h_min", self.h_min)?;
        Ok(())
    }
}

/// Counters of an adaptive run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DopriStats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
}

// Dormand-Prince 5(4) tableau.
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

/// Adaptive Dormand-Prince 5(4) with error control for eq. (4.4). The
/// error norm is the RMS of `err_i / (atol + rtol max(|y_i|, |y_new_i|))`;
/// steps are accepted when it is <= 1. Workspace preallocated (9 n values).
#[derive(Debug, Clone)]
pub struct DormandPrince {
    k: [Vec<f64>; 7],
    x: Vec<f64>,
    sc: Vec<[f64; 2]>,
    opts: DopriOptions,
    h: f64,
    fsal: bool,
    par: Parallelism,
    stats: DopriStats,
}

impl DormandPrince {
    /// A workspace for `n` oscillators.
    pub fn new(n: usize, opts: DopriOptions, par: Parallelism) -> Result<Self> {
        opts.check()?;
        Ok(Self {
            k: core::array::from_fn(|_| vec![0.0; n]),
            x: vec![0.0; n],
            sc: vec![[0.0; 2]; n + 1],
            opts,
            h: opts.h_init.min(opts.h_max),
            fsal: false,
            par,
            stats: DopriStats::default(),
        })
    }

    /// Counters so far.
    pub fn stats(&self) -> DopriStats {
        self.stats
    }

    /// The next trial step size.
    pub fn step_size(&self) -> f64 {
        self.h
    }

    fn eval(&mut self, model: &PhaseModel, which: usize) {
        let n = self.x.len();
        sincos_pass(&self.x, &mut self.sc[..n], self.par);
        derivative_pass(model, &self.sc, &mut self.k[which], self.par);
    }

    /// Integrates `theta` from `*t` to `t_end` (> `*t`), updating both.
    /// Reuses the last step size and the FSAL derivative when called
    /// repeatedly on the same trajectory (call [`DormandPrince::reset`]
    /// after changing `theta` by other means).
    pub fn advance(
        &mut self,
        model: &PhaseModel,
        theta: &mut [f64],
        t: &mut f64,
        t_end: f64,
    ) -> Result<()> {
        let n = model.len();
        if theta.len() != n || self.x.len() != n {
            return Err(FormationError::SizeMismatch {
                expected: n,
                got: theta.len(),
            });
        }
        if !t_end.is_finite() || !t.is_finite() {
            return Err(FormationError::Parameter {
                name: "t_end",
                reason: "must be finite",
            });
        }
        if !self.fsal {
            self.x.copy_from_slice(theta);
            self.eval(model, 0);
            self.fsal = true;
        }
        while *t < t_end {
            let last = t_end - *t <= self.h * (1.0 + 1e-12);
            let h = if last { t_end - *t } else { self.h };
            let err = self.try_step(model, theta, h);
            if !err.is_finite() {
                return Err(FormationError::NonFinitePhase { index: 0 });
            }
            if err <= 1.0 {
                self.stats.accepted += 1;
                *t = if last { t_end } else { *t + h };
                theta.copy_from_slice(&self.x);
                self.k.swap(0, 6);
                let fac = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * libm::pow(err, -0.2)).clamp(0.2, 5.0)
                };
                if !last || fac < 1.0 {
                    self.h = (h * fac).min(self.opts.h_max);
                }
            } else {
                self.stats.rejected += 1;
                self.h = h * (0.9 * libm::pow(err, -0.2)).clamp(0.2, 1.0);
                if self.h < self.opts.h_min {
                    return Err(FormationError::StepSizeUnderflow { t: *t });
                }
            }
        }
        Ok(())
    }

    /// Forgets the FSAL derivative (after `theta` was changed externally).
    pub fn reset(&mut self) {
        self.fsal = false;
    }

    /// One trial step from `theta` with the FSAL k1; leaves the 5th-order
    /// solution in `x`, its derivative in k7, and returns the error norm.
    fn try_step(&mut self, model: &PhaseModel, y: &[f64], h: f64) -> f64 {
        let n = y.len();
        macro_rules! combo {
            ($($c:expr => $k:expr),+) => {{
                for i in 0..n {
                    self.x[i] = y[i] + h * (0.0 $(+ $c * self.k[$k][i])+);
                }
            }};
        }
        combo!(A21 => 0);
        self.eval(model, 1);
        combo!(A31 => 0, A32 => 1);
        self.eval(model, 2);
        combo!(A41 => 0, A42 => 1, A43 => 2);
        self.eval(model, 3);
        combo!(A51 => 0, A52 => 1, A53 => 2, A54 => 3);
        self.eval(model, 4);
        combo!(A61 => 0, A62 => 1, A63 => 2, A64 => 3, A65 => 4);
        self.eval(model, 5);
        combo!(B1 => 0, B3 => 2, B4 => 3, B5 => 4, B6 => 5);
        self.eval(model, 6);
        let (rtol, atol) = (self.opts.rtol, self.opts.atol);
        let mut sum = 0.0;
        for (i, (&yi, &xi)) in y.iter().zip(&self.x).enumerate() {
            let k = &self.k;
            let e = h
                * (E1 * k[0][i]
                    + E3 * k[2][i]
                    + E4 * k[3][i]
                    + E5 * k[4][i]
                    + E6 * k[5][i]
                    + E7 * k[6][i]);
            let sc = atol + rtol * yi.abs().max(xi.abs());
            sum += (e / sc) * (e / sc);
        }
        libm::sqrt(sum / n as f64)
    }
}

/// The integrator of [`simulate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Classical RK4 with fixed step `dt`.
    Rk4 {
        /// Step (> 0).
        dt: f64,
    },
    /// Adaptive Dormand-Prince 5(4).
    DormandPrince(DopriOptions),
}

/// Options of [`simulate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// End time (> 0); the run starts at t = 0.
    pub t_end: f64,
    /// Recording interval (> 0). With RK4 it is rounded to a whole number
    /// (>= 1) of steps, and `t_end` to a whole number of steps.
    pub sample_interval: f64,
    /// The integrator.
    pub integrator: Integrator,
    /// Serial or parallel passes.
    pub parallelism: Parallelism,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            t_end: 10.0,
            sample_interval: 0.1,
            integrator: Integrator::Rk4 { dt: 0.01 },
            parallelism: Parallelism::Serial,
        }
    }
}

/// Recorded phases: `phases[k * n + i]` is theta_i at `times[k]` (unwrapped).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Number of oscillators.
    pub n: usize,
    /// Sample times.
    pub times: Vec<f64>,
    /// Row-major phases, one row of n per sample.
    pub phases: Vec<f64>,
}

impl Trajectory {
    /// The phases at sample `k`.
    pub fn sample(&self, k: usize) -> &[f64] {
        &self.phases[k * self.n..(k + 1) * self.n]
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// The last recorded phases.
    pub fn last(&self) -> &[f64] {
        self.sample(self.len() - 1)
    }
}

/// Simulates eq. (4.4) from `theta0` at t = 0 to `opts.t_end`, recording
/// every `opts.sample_interval` (and at both ends).
pub fn simulate(model: &PhaseModel, theta0: &[f64], opts: &SimOptions) -> Result<Trajectory> {
    model.check_phases(theta0)?;
    positive("t_end", opts.t_end)?;
    positive("sample_interval", opts.sample_interval)?;
    let n = model.len();
    let mut theta = theta0.to_vec();
    let mut traj = Trajectory {
        n,
        times: vec![0.0],
        phases: theta.clone(),
    };
    match opts.integrator {
        Integrator::Rk4 { dt } => {
            positive("dt", dt)?;
            let steps = libm::round(opts.t_end / dt).max(1.0);
            let stride = libm::round(opts.sample_interval / dt).max(1.0);
            if steps > 1e12 {
                return Err(FormationError::Parameter {
                    name: "t_end",
                    reason: "more than 1e12 steps",
                });
            }
            let (steps, stride) = (steps as u64, stride as u64);
            traj.times.reserve((steps / stride + 2) as usize);
            let mut rk = Rk4::new(n, opts.parallelism);
            for s in 1..=steps {
                rk.step_unchecked(model, &mut theta, dt);
                if s % stride == 0 || s == steps {
                    traj.times.push(s as f64 * dt);
                    traj.phases.extend_from_slice(&theta);
                }
            }
        }
        Integrator::DormandPrince(o) => {
            let mut dp = DormandPrince::new(n, o, opts.parallelism)?;
            let mut t = 0.0;
            let mut k = 1u64;
            while t < opts.t_end {
                let target = (k as f64 * opts.sample_interval).min(opts.t_end);
                dp.advance(model, &mut theta, &mut t, target)?;
                traj.times.push(t);
                traj.phases.extend_from_slice(&theta);
                k += 1;
            }
        }
    }
    Ok(traj)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formation::Formation;

    fn model() -> PhaseModel {
        PhaseModel::new(
            Formation::diamond(&[2, 3, 4, 3, 2]).unwrap().graph(),
            0.7,
            1.0,
        )
        .unwrap()
    }

    fn start(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| (i as f64 * 2.399_963).rem_euclid(core::f64::consts::TAU))
            .collect()
    }

    #[test]
    fn derivative_matches_direct_sum() {
        let m = model();
        let th = start(m.len());
        let mut k = vec![0.0; m.len()];
        m.derivative(&th, &mut k).unwrap();
        for i in 0..m.len() {
            let direct: f64 = 0.7
                + m.graph()
                    .neighbours(i)
                    .map(|j| libm::sin(th[i] - th[j]))
                    .sum::<f64>();
            assert!((k[i] - direct).abs() < 1e-14);
        }
        assert!(m.derivative(&th[1..], &mut k).is_err());
        let mut bad = th.clone();
        bad[3] = f64::NAN;
        assert!(matches!(
            m.derivative(&bad, &mut k),
            Err(FormationError::NonFinitePhase { index: 3 })
        ));
    }

    #[test]
    fn rk4_is_fourth_order_and_agrees_with_dopri() {
        let m = model();
        let th0 = start(m.len());
        let run = |dt: f64| {
            let o = SimOptions {
                t_end: 2.0,
                sample_interval: 2.0,
                integrator: Integrator::Rk4 { dt },
                parallelism: Parallelism::Serial,
            };
            simulate(&m, &th0, &o).unwrap().last().to_vec()
        };
        let o = SimOptions {
            t_end: 2.0,
            sample_interval: 2.0,
            integrator: Integrator::DormandPrince(DopriOptions {
                rtol: 1e-12,
                atol: 1e-12,
                ..DopriOptions::default()
            }),
            parallelism: Parallelism::Serial,
        };
        let reference = simulate(&m, &th0, &o).unwrap().last().to_vec();
        let err = |a: &[f64]| {
            a.iter()
                .zip(&reference)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        };
        let (e1, e2) = (err(&run(0.02)), err(&run(0.01)));
        let order = libm::log2(e1 / e2);
        assert!((3.7..4.3).contains(&order), "order {order} ({e1}, {e2})");
        assert!(e2 < 1e-8);
    }

    #[test]
    fn dopri_rejects_bad_options() {
        let o = DopriOptions {
            rtol: 0.0,
            ..DopriOptions::default()
        };
        assert!(DormandPrince::new(3, o, Parallelism::Serial).is_err());
        let m = model();
        let o = SimOptions {
            t_end: f64::NAN,
            ..SimOptions::default()
        };
        assert!(simulate(&m, &start(14), &o).is_err());
        let o = SimOptions {
            integrator: Integrator::Rk4 { dt: -1.0 },
            ..SimOptions::default()
        };
        assert!(simulate(&m, &start(14), &o).is_err());
        assert!(simulate(&m, &start(13), &SimOptions::default()).is_err());
    }
}

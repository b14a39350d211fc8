//! Simulation of the phase dynamics (4.2)-(4.5) on any neighbour graph.
//!
//! `theta_i' = omega + gamma * sum_{j in N_i} sin(theta_i - theta_j)`.
//!
//! The right-hand side uses sin(a - b) = sin a cos b - cos a sin b: one
//! sine/cosine pair per node and stage ([`crate::math::sincos_block`],
//! vectorized, into two arrays), then a gather of the neighbours' sines
//! and cosines, so a stage costs O(n + |E|) with no per-edge
//! transcendental. Graphs of in-degree <= 4 use padded rows with a gather
//! plan: groups of 8 nodes whose k-th neighbours sit at one common offset
//! (most of a diamond lattice) read them with contiguous vector loads,
//! the others with (AVX-512/AVX2) gathers.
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
use crate::limits::{check_recorded, check_steps};
use crate::math::{BLOCK, sincos_block};
use crate::onboard::{PhaseLaw, velocity_from_sums};

/// Nodes per parallel work item (a multiple of [`BLOCK`]).
pub const CHUNK: usize = 8 * 1024;

/// Smallest n for which [`Parallelism::Rayon`] splits the passes. An RK4
/// step is five passes, each a rayon fork-join; on the 2-core VM of
/// docs/performance.md a fork-join costs ~30 us, more than a pass over
/// 10^4 nodes (~28 us), so smaller graphs run serially.
pub const PARALLEL_MIN: usize = 64 * 1024;

/// Serial or rayon-parallel passes (identical results either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Parallelism {
    /// One thread.
    #[default]
    Serial,
    /// rayon, in fixed chunks of [`CHUNK`] nodes; graphs with
    /// n < [`PARALLEL_MIN`] run serially. Without the `std` feature this is the same as `Serial`.
    Rayon,
}

/// The phase model: a neighbour graph G and the law (omega, gamma).
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseModel {
    graph: Graph,
    law: PhaseLaw,
    /// The neighbour gather plan of the padded rows (empty without them).
    plan: GatherPlan,
}

impl PhaseModel {
    /// The model of eq. (4.4) with gain: frequency `omega` (finite), gain
    /// `gamma > 0`.
    pub fn new(graph: Graph, omega: f64, gamma: f64) -> Result<Self> {
        let law = PhaseLaw::new(omega, gamma)?;
        let plan = match graph.ell() {
            Some((width, rows)) if graph.len() >= PLAN_MIN => gather_plan(width, rows, graph.len()),
            _ => GatherPlan::default(),
        };
        Ok(Self { graph, law, plan })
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
        let mut tables = Tables::new(self.len());
        sincos_pass(theta, &mut tables, Parallelism::Serial);
        derivative_pass(self, &tables, out, Parallelism::Serial);
        Ok(())
    }
}

/// Runs `f(chunk_index, chunks...)` over fixed chunks, serially or with rayon.
macro_rules! for_chunks {
    ($par:expr, $n:expr, ($($buf:expr),+), |$c:ident, ($($v:ident),+)| $body:block) => {{
        #[cfg(feature = "std")]
        {
            if $par == Parallelism::Rayon && $n >= PARALLEL_MIN {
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
    (@par ($a:expr, $b:expr, $d:expr, $e:expr), |$c:ident, ($va:ident, $vb:ident, $vd:ident, $ve:ident)| $body:block) => {
        $a.par_chunks_mut(CHUNK)
            .zip($b.par_chunks_mut(CHUNK))
            .zip($d.par_chunks_mut(CHUNK))
            .zip($e.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|($c, ((($va, $vb), $vd), $ve))| $body)
    };
    (@ser ($a:expr), |$c:ident, ($va:ident)| $body:block) => {
        $a.chunks_mut(CHUNK).enumerate().for_each(|($c, $va)| $body)
    };
    (@ser ($a:expr, $b:expr), |$c:ident, ($va:ident, $vb:ident)| $body:block) => {
        $a.chunks_mut(CHUNK).zip($b.chunks_mut(CHUNK)).enumerate().for_each(|($c, ($va, $vb))| $body)
    };
    (@ser ($a:expr, $b:expr, $d:expr, $e:expr), |$c:ident, ($va:ident, $vb:ident, $vd:ident, $ve:ident)| $body:block) => {
        $a.chunks_mut(CHUNK)
            .zip($b.chunks_mut(CHUNK))
            .zip($d.chunks_mut(CHUNK))
            .zip($e.chunks_mut(CHUNK))
            .enumerate()
            .for_each(|($c, ((($va, $vb), $vd), $ve))| $body)
    };
}

/// A pass over one chunk of nodes. `run` is always inlined, so that under
/// `std` it is compiled inside pulp's AVX2 / AVX-512 dispatch targets and
/// auto-vectorized for them. Rust never contracts `a * b + c` into an FMA
/// on its own and the explicit fused multiply-adds of [`crate::math`] are
/// correctly rounded, so every instruction set gives the same bits.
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

/// The sine and cosine of every phase, as two arrays (structure of arrays,
/// so that both the contiguous and the gathered neighbour reads are plain
/// vector loads). Their length is the smallest power of two above n, and
/// the entries from n on stay zero: every gathered index is masked with
/// `len - 1`, which leaves valid indices alone, sends the padding sentinel
/// n to a zero, and lets the compiler drop the bounds check in the gather.
#[derive(Debug, Clone)]
struct Tables {
    sin: Vec<f64>,
    cos: Vec<f64>,
}

impl Tables {
    fn new(n: usize) -> Self {
        let len = (n + 1).next_power_of_two();
        Self {
            sin: vec![0.0; len],
            cos: vec![0.0; len],
        }
    }
}

struct SincosChunk<'a> {
    x: &'a [f64],
    sin: &'a mut [f64],
    cos: &'a mut [f64],
}

impl Kernel for SincosChunk<'_> {
    #[inline(always)]
    fn run(self) {
        for ((xb, sb), cb) in self
            .x
            .chunks(BLOCK)
            .zip(self.sin.chunks_mut(BLOCK))
            .zip(self.cos.chunks_mut(BLOCK))
        {
            sincos_block(xb, sb, cb);
        }
    }
}

/// `tables = (sin x, cos x)` for the first `x.len()` entries.
fn sincos_pass(x: &[f64], tables: &mut Tables, par: Parallelism) {
    let n = x.len();
    let (sin, cos) = (&mut tables.sin[..n], &mut tables.cos[..n]);
    for_chunks!(par, n, (sin, cos), |c, (sin, cos)| {
        let xs = &x[c * CHUNK..c * CHUNK + sin.len()];
        dispatch(SincosChunk { x: xs, sin, cos });
    });
}

/// How a [`Segment`] reads the k-th neighbour of each of its nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Read {
    /// Node i's neighbour is i + offset for every node of the segment: one
    /// contiguous, vectorized read.
    Offset(i64),
    /// Arbitrary neighbours, gathered one by one.
    Gather,
    /// Padding (the nodes have fewer than k + 1 neighbours): nothing is
    /// read, as in the CSR form.
    Skip,
}

/// Smallest graph that gets a [`GatherPlan`]; smaller ones (where walking
/// the plan costs more than it saves) use the CSR rows.
const PLAN_MIN: usize = 2 * BLOCK;

/// Shortest run of a common offset that [`gather_plan`] reads contiguously.
const MIN_RUN: usize = 8;

/// A run of nodes `start..end` whose k-th padded-row entries are read the
/// same way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Segment {
    start: u32,
    end: u32,
    read: Read,
}

/// The gather plan of padded rows: for each column k, the segments
/// covering 0..n in order. On a diamond lattice the same-column neighbours
/// i - 1, i + 1 and the front-left neighbour are common offsets over whole
/// columns, so almost every read is contiguous.
#[derive(Debug, Clone, PartialEq, Default)]
struct GatherPlan {
    segments: Vec<Segment>,
    /// Column k's segments are `segments[first[k]..first[k + 1]]`.
    first: Vec<usize>,
}

/// Builds the [`GatherPlan`] of padded rows of width `width` over n nodes
/// (n < 2^31, as the graph guarantees with its u32 indices).
fn gather_plan(width: usize, rows: &[u32], n: usize) -> GatherPlan {
    let mut plan = GatherPlan {
        segments: Vec::new(),
        first: vec![0],
    };
    for k in 0..width {
        // How node i's k-th entry would be read on its own.
        let kind = |i: usize| {
            let j = rows[i * width + k] as usize;
            if j >= n {
                Read::Skip
            } else {
                Read::Offset(j as i64 - i as i64)
            }
        };
        let column_start = plan.segments.len();
        let segments = &mut plan.segments;
        let mut i = 0;
        while i < n {
            let d = kind(i);
            let mut e = i + 1;
            while e < n && kind(e) == d {
                e += 1;
            }
            // Short runs of a common offset are gathered.
            let read = match d {
                Read::Offset(_) if e - i < MIN_RUN => Read::Gather,
                d => d,
            };
            let merge = read == Read::Gather
                && segments.len() > column_start
                && segments.last().is_some_and(|l| l.read == Read::Gather);
            match segments.last_mut() {
                Some(last) if merge => last.end = e as u32,
                _ => segments.push(Segment {
                    start: i as u32,
                    end: e as u32,
                    read,
                }),
            }
            i = e;
        }
        plan.first.push(plan.segments.len());
    }
    plan
}

/// Block size of the passes over small graphs, whose scratch arrays are
/// cheaper to set up than [`BLOCK`]-sized ones.
const SMALL: usize = 32;

/// Scratch of one block of up to `M` nodes: stage state, derivative and
/// the neighbour sums. Every entry is written before it is read.
struct Scratch<const M: usize> {
    x: [f64; M],
    k: [f64; M],
    ss: [f64; M],
    cc: [f64; M],
}

impl<const M: usize> Scratch<M> {
    fn new() -> Self {
        Self {
            x: [0.0; M],
            k: [0.0; M],
            ss: [0.0; M],
            cc: [0.0; M],
        }
    }
}

/// Phase velocity of node `i` from the CSR rows and the tables.
#[inline(always)]
fn node_velocity(rhs: &Rhs<'_>, sin: &[f64], cos: &[f64], i: usize) -> f64 {
    let (a, b) = (rhs.offsets[i] as usize, rhs.offsets[i + 1] as usize);
    let (mut ss, mut cc) = (0.0, 0.0);
    for &j in &rhs.nbrs[a..b] {
        ss += sin[j as usize];
        cc += cos[j as usize];
    }
    velocity_from_sums(rhs.omega, rhs.gamma, [sin[i], cos[i]], ss, cc)
}

/// The graph and law as plain slices and numbers (shared by the kernels).
#[derive(Clone, Copy)]
struct Rhs<'a> {
    offsets: &'a [u32],
    nbrs: &'a [u32],
    ell: Option<(usize, &'a [u32])>,
    plan: &'a GatherPlan,
    omega: f64,
    gamma: f64,
}

impl<'a> Rhs<'a> {
    fn of(model: &'a PhaseModel) -> Self {
        let (offsets, nbrs) = model.graph.csr();
        Self {
            offsets,
            nbrs,
            // The padded rows are used along a plan; without one, CSR.
            ell: model.graph.ell().filter(|_| !model.plan.first.is_empty()),
            plan: &model.plan,
            omega: model.law.omega(),
            gamma: model.law.gamma(),
        }
    }

    /// Velocities of nodes `base..base + out.len()` into `out`
    /// (`out.len() <= BLOCK`), along the gather plan when there is one.
    #[inline(always)]
    fn velocities(
        &self,
        tables: (&[f64], &[f64]),
        base: usize,
        out: &mut [f64],
        sums: (&mut [f64], &mut [f64]),
    ) {
        match self.ell {
            Some((1, rows)) => self.velocities_ell::<1>(rows, tables, base, out, sums),
            Some((2, rows)) => self.velocities_ell::<2>(rows, tables, base, out, sums),
            Some((3, rows)) => self.velocities_ell::<3>(rows, tables, base, out, sums),
            Some((4, rows)) => self.velocities_ell::<4>(rows, tables, base, out, sums),
            _ => {
                let (sin, cos) = tables;
                for (l, o) in out.iter_mut().enumerate() {
                    *o = node_velocity(self, sin, cos, base + l);
                }
            }
        }
    }

    /// [`Rhs::velocities`] on padded rows of width `K`, column by column
    /// along the [`GatherPlan`]. Each node's sums start at +0.0 (column 0
    /// stores `0.0 + x`) and add its neighbours in row order, skipping the
    /// padding: exactly the operations of the CSR form and of the on-board
    /// law, so all paths give the same bits.
    #[inline(always)]
    fn velocities_ell<const K: usize>(
        &self,
        rows: &[u32],
        (sin, cos): (&[f64], &[f64]),
        base: usize,
        out: &mut [f64],
        (ss, cc): (&mut [f64], &mut [f64]),
    ) {
        debug_assert!(sin.len().is_power_of_two() && sin.len() == cos.len());
        let len = out.len();
        debug_assert!(len <= BLOCK && base + len < sin.len());
        let mask = sin.len() - 1;
        let (sin, cos) = (&sin[..mask + 1], &cos[..mask + 1]);
        let (ss, cc) = (&mut ss[..len], &mut cc[..len]);
        let end = base + len;
        for k in 0..K {
            let segs = &self.plan.segments[self.plan.first[k]..self.plan.first[k + 1]];
            let from = segs.partition_point(|s| s.end as usize <= base);
            for seg in &segs[from..] {
                let a = (seg.start as usize).max(base);
                let b = (seg.end as usize).min(end);
                if a >= b {
                    break;
                }
                let (sa, ca) = (&mut ss[a - base..b - base], &mut cc[a - base..b - base]);
                // `$op` is `=` with `0.0 +` for column 0, `+=` after it.
                macro_rules! read {
                    ($s:ident, $c:ident, $x:expr, $y:expr) => {
                        if k == 0 {
                            *$s = 0.0 + $x;
                            *$c = 0.0 + $y;
                        } else {
                            *$s += $x;
                            *$c += $y;
                        }
                    };
                }
                match seg.read {
                    Read::Skip => {
                        if k == 0 {
                            sa.fill(0.0);
                            ca.fill(0.0);
                        }
                    }
                    Read::Gather => {
                        let r = &rows[a * K..b * K];
                        for ((s, c), row) in sa.iter_mut().zip(ca.iter_mut()).zip(r.chunks_exact(K))
                        {
                            let j = row[k] as usize & mask;
                            read!(s, c, sin[j], cos[j]);
                        }
                    }
                    Read::Offset(d) => {
                        let ja = (a as i64 + d) as usize;
                        let jb = ja + (b - a);
                        for ((s, c), (&x, &y)) in sa
                            .iter_mut()
                            .zip(ca.iter_mut())
                            .zip(sin[ja..jb].iter().zip(&cos[ja..jb]))
                        {
                            read!(s, c, x, y);
                        }
                    }
                }
            }
        }
        let (os, oc) = (&sin[base..end], &cos[base..end]);
        let (omega, gamma) = (self.omega, self.gamma);
        for ((o, (&s, &c)), (&a, &b)) in out
            .iter_mut()
            .zip(ss.iter().zip(cc.iter()))
            .zip(os.iter().zip(oc.iter()))
        {
            *o = velocity_from_sums(omega, gamma, [a, b], s, c);
        }
    }
}

struct DerivChunk<'a> {
    rhs: Rhs<'a>,
    tables: (&'a [f64], &'a [f64]),
    base: usize,
    k: &'a mut [f64],
}

impl Kernel for DerivChunk<'_> {
    #[inline(always)]
    fn run(self) {
        if self.k.len() <= SMALL {
            self.run_with::<SMALL>();
        } else {
            self.run_with::<BLOCK>();
        }
    }
}

impl DerivChunk<'_> {
    #[inline(always)]
    fn run_with<const M: usize>(self) {
        let mut w = Scratch::<M>::new();
        for (b, kb) in self.k.chunks_mut(M).enumerate() {
            let sums = (&mut w.ss[..], &mut w.cc[..]);
            self.rhs
                .velocities(self.tables, self.base + b * M, kb, sums);
        }
    }
}

/// `k_i = theta_i'` from the tables.
fn derivative_pass(model: &PhaseModel, tables: &Tables, k: &mut [f64], par: Parallelism) {
    let rhs = Rhs::of(model);
    let n = k.len();
    let _ = n; // only the parallel (std) path looks at n
    let tables = (&tables.sin[..], &tables.cos[..]);
    for_chunks!(par, n, (k), |c, (kc)| {
        dispatch(DerivChunk {
            rhs,
            tables,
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
    tables: (&'a [f64], &'a [f64]),
    h: f64,
    base: usize,
    y: &'a mut [f64],
    acc: &'a mut [f64],
    sin: &'a mut [f64],
    cos: &'a mut [f64],
}

impl<const S: usize> Kernel for Rk4Chunk<'_, S> {
    #[inline(always)]
    fn run(self) {
        if self.y.len() <= SMALL {
            self.run_with::<SMALL>();
        } else {
            self.run_with::<BLOCK>();
        }
    }
}

impl<const S: usize> Rk4Chunk<'_, S> {
    /// The stage in blocks of `M` nodes.
    #[inline(always)]
    fn run_with<const M: usize>(self) {
        let Rk4Chunk {
            rhs,
            tables,
            h,
            base,
            y,
            acc,
            sin,
            cos,
        } = self;
        let mut w = Scratch::<M>::new();
        let len = y.len();
        let mut start = 0;
        while start < len {
            let m = M.min(len - start);
            let yb = &mut y[start..start + m];
            let ab = &mut acc[start..start + m];
            let kb = &mut w.k[..m];
            let xb = &mut w.x[..m];
            rhs.velocities(tables, base + start, kb, (&mut w.ss[..], &mut w.cc[..]));
            // Element-wise RK4 bookkeeping: a plain loop the compiler
            // vectorizes. Stages 1-3 accumulate k1 + 2 k2 + 2 k3 and form the
            // next stage state y + c h k (c = 1/2, 1/2, 1); stage 4 finishes.
            if S < 4 {
                let c = if S == 3 { 1.0 } else { 0.5 };
                for (((a, x), &k), &yv) in ab
                    .iter_mut()
                    .zip(xb.iter_mut())
                    .zip(kb.iter())
                    .zip(yb.iter())
                {
                    *a = if S == 1 { k } else { *a + 2.0 * k };
                    *x = yv + c * h * k;
                }
            } else {
                for ((yv, &a), &k) in yb.iter_mut().zip(ab.iter()).zip(kb.iter()) {
                    *yv += h / 6.0 * (a + k);
                }
            }
            if S < 4 {
                sincos_block(xb, &mut sin[start..start + m], &mut cos[start..start + m]);
            }
            start += m;
        }
    }
}

/// Classical RK4 for eq. (4.4) with a preallocated workspace (two
/// sine/cosine tables and the stage accumulator, about 5 n values):
/// [`Rk4::step`] allocates nothing.
#[derive(Debug, Clone)]
pub struct Rk4 {
    tab_a: Tables,
    tab_b: Tables,
    acc: Vec<f64>,
    par: Parallelism,
}

impl Rk4 {
    /// A workspace for `n` oscillators.
    pub fn new(n: usize, par: Parallelism) -> Self {
        Self {
            tab_a: Tables::new(n),
            tab_b: Tables::new(n),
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
        let rhs = Rhs::of(model);
        sincos_pass(theta, &mut self.tab_a, par);
        let acc = &mut self.acc;
        macro_rules! stage {
            ($s:literal, $read:expr, $write:expr) => {{
                let read: &Tables = $read;
                let tables = (&read.sin[..], &read.cos[..]);
                let write: &mut Tables = $write;
                let (sin, cos) = (&mut write.sin[..n], &mut write.cos[..n]);
                for_chunks!(par, n, (theta, acc, sin, cos), |c, (y, acc, sin, cos)| {
                    dispatch(Rk4Chunk::<$s> {
                        rhs,
                        tables,
                        h,
                        base: c * CHUNK,
                        y,
                        acc,
                        sin,
                        cos,
                    });
                });
            }};
        }
        stage!(1, &self.tab_a, &mut self.tab_b);
        stage!(2, &self.tab_b, &mut self.tab_a);
        stage!(3, &self.tab_a, &mut self.tab_b);
        // Stage 4 writes no sine/cosine; tab_a is passed as an unused buffer.
        stage!(4, &self.tab_b, &mut self.tab_a);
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
    tables: Tables,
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
            tables: Tables::new(n),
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
        sincos_pass(&self.x, &mut self.tables, self.par);
        derivative_pass(model, &self.tables, &mut self.k[which], self.par);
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
            check_steps("t_end", steps)?;
            check_recorded(
                "recorded phases (samples x n; raise the recording interval)",
                libm::floor(steps / stride) + 2.0,
                n,
            )?;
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
            check_recorded(
                "recorded phases (samples x n; raise the recording interval)",
                libm::ceil(opts.t_end / opts.sample_interval) + 1.0,
                n,
            )?;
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

    /// A diamond of `cols` columns alternating `width` and `width + 1` fish.
    fn big_diamond(cols: usize, width: usize) -> Formation {
        let lengths: Vec<usize> = (0..cols).map(|c| width + (c % 2)).collect();
        Formation::diamond(&lengths).unwrap()
    }

    #[test]
    fn gather_plan_covers_every_row_and_is_mostly_contiguous() {
        let f = big_diamond(100, 99);
        let g = f.graph();
        let n = g.len();
        let (width, rows) = g.ell().unwrap();
        let plan = gather_plan(width, rows, n);
        let mut contiguous = 0;
        for k in 0..width {
            let segs = &plan.segments[plan.first[k]..plan.first[k + 1]];
            // The segments tile 0..n in order.
            assert_eq!(segs[0].start, 0);
            assert_eq!(segs.last().unwrap().end as usize, n);
            for w in segs.windows(2) {
                assert_eq!(w[0].end, w[1].start);
            }
            for s in segs.iter().filter(|s| s.read == Read::Skip) {
                for i in s.start as usize..s.end as usize {
                    assert_eq!(rows[i * width + k] as usize, n);
                }
            }
            for (s, d) in segs.iter().filter_map(|s| match s.read {
                Read::Offset(d) => Some((s, d)),
                _ => None,
            }) {
                assert!((s.end - s.start) as usize >= MIN_RUN);
                for i in s.start as usize..s.end as usize {
                    assert_eq!(rows[i * width + k] as i64, i as i64 + d);
                }
                contiguous += (s.end - s.start) as usize;
            }
        }
        let real = rows.iter().filter(|&&j| (j as usize) < n).count();
        let frac = contiguous as f64 / real as f64;
        assert!(frac > 0.9, "only {frac} of the reads are contiguous");
    }

    /// The plan path (contiguous, gathered and skipped segments) against
    /// the CSR form, bit for bit, on a lattice and on an irregular graph.
    #[test]
    fn plan_and_csr_give_the_same_bits() {
        // Irregular: node i hears (i * 7 + 3) % n always, i + 1 and i + 2 on
        // runs of varying length, nothing at all for i % 97 == 0.
        let n = 1500;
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
        let graphs = [
            big_diamond(20, 30).graph(),
            Graph::from_neighbour_lists(&lists).unwrap(),
        ];
        for g in graphs {
            let m = PhaseModel::new(g, 4.69, 1.3).unwrap();
            let n = m.len();
            assert!(n >= PLAN_MIN && !m.plan.first.is_empty());
            let kinds = |r: Read| m.plan.segments.iter().filter(|s| s.read == r).count();
            let mut th = start(n);
            th[5] = -0.0;
            let mut plan = vec![0.0; n];
            m.derivative(&th, &mut plan).unwrap();
            let mut tables = Tables::new(n);
            sincos_pass(&th, &mut tables, Parallelism::Serial);
            let rhs = Rhs::of(&m);
            for (i, &v) in plan.iter().enumerate() {
                let csr = node_velocity(&rhs, &tables.sin, &tables.cos, i);
                assert_eq!(csr.to_bits(), v.to_bits(), "node {i}");
            }
            assert!(m.plan.segments.len() > kinds(Read::Gather) + kinds(Read::Skip));
            if n == 1500 {
                assert!(kinds(Read::Gather) > 0 && kinds(Read::Skip) > 0);
            }
        }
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

//! The passes over the nodes: sine/cosine tables, the neighbour gather
//! plan, the right-hand side of eq. (4.4) and the fused RK4 stage, each
//! dispatched to pulp's SIMD targets and split in chunks (serial or
//! rayon).

use alloc::vec;
use alloc::vec::Vec;

#[cfg(feature = "std")]
use super::PARALLEL_MIN;
use super::{CHUNK, Parallelism, PhaseModel};
use crate::math::{BLOCK, sincos_block};
use crate::onboard::velocity_from_sums;

/// A pass over one chunk of nodes. `run` is always inlined, so that under
/// `std` it is compiled inside pulp's AVX2 / AVX-512 dispatch targets and
/// auto-vectorized for them. Rust never contracts `a * b + c` into an FMA
/// on its own and [`crate::math`]'s kernels use plain multiplies and adds,
/// so every instruction set gives the same bits.
pub(super) trait Kernel {
    fn run(self);
}

#[cfg(feature = "std")]
pub(super) struct Dispatch<K>(pub(super) K);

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
pub(super) fn dispatch<K: Kernel>(k: K) {
    #[cfg(feature = "std")]
    pulp::Arch::new().dispatch(Dispatch(k));
    #[cfg(not(feature = "std"))]
    k.run();
}

/// Instruction set of the RK4 kernels ([`super::Rk4::set_isa`],
/// [`super::AngleAdditionRk4::set_isa`]), for measurements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Isa {
    /// The best of the CPU (pulp's runtime dispatch). The default.
    #[default]
    Best,
    /// x86-64-v3 (AVX2, FMA) even on an AVX-512 CPU: measures the AVX2
    /// path on an AVX-512 machine. Same bits as [`Isa::Best`].
    X86V3,
}

/// `Ok` if the CPU and the build have `isa`, else a
/// [`crate::error::FormationError::Parameter`].
pub(super) fn check_isa(isa: Isa) -> crate::error::Result<()> {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    let v3 = pulp::x86::V3::try_new().is_some();
    #[cfg(not(all(feature = "std", target_arch = "x86_64")))]
    let v3 = false;
    if isa == Isa::X86V3 && !v3 {
        return Err(crate::error::FormationError::Parameter {
            name: "isa",
            reason: "x86-64-v3 (AVX2, FMA) is not available on this CPU or build",
        });
    }
    Ok(())
}

/// Runs a kernel on the chosen instruction set ([`Isa::Best`]: [`dispatch`]).
#[inline(always)]
pub(super) fn run<K: Kernel>(isa: Isa, k: K) {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if isa == Isa::X86V3
        && let Some(v3) = pulp::x86::V3::try_new()
    {
        pulp::Simd::vectorize(v3, Dispatch(k));
        return;
    }
    let _ = isa;
    dispatch(k);
}

use super::masked::{MAX_OFFSETS, MaskedRegion};

/// The sine and cosine of every phase, as two arrays (structure of arrays,
/// so that both the contiguous and the gathered neighbour reads are plain
/// vector loads). Their length is the smallest power of two above n, and
/// the entries from n on stay zero: every gathered index is masked with
/// `len - 1`, which leaves valid indices alone, sends the padding sentinel
/// n to a zero, and lets the compiler drop the bounds check in the gather.
#[derive(Debug, Clone)]
pub(super) struct Tables {
    pub(super) sin: Vec<f64>,
    pub(super) cos: Vec<f64>,
}

impl Tables {
    pub(super) fn new(n: usize) -> Self {
        let len = (n + 1).next_power_of_two();
        Self {
            sin: vec![0.0; len],
            cos: vec![0.0; len],
        }
    }
}

pub(super) struct SincosChunk<'a> {
    pub(super) x: &'a [f64],
    pub(super) sin: &'a mut [f64],
    pub(super) cos: &'a mut [f64],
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
pub(super) fn sincos_pass(x: &[f64], tables: &mut Tables, par: Parallelism) {
    sincos_pass_on(Isa::Best, x, tables, par);
}

/// [`sincos_pass`] on the instruction set `isa`.
pub(super) fn sincos_pass_on(isa: Isa, x: &[f64], tables: &mut Tables, par: Parallelism) {
    let n = x.len();
    let (sin, cos) = (&mut tables.sin[..n], &mut tables.cos[..n]);
    for_chunks!(par, n, (sin, cos), |c, (sin, cos)| {
        let xs = &x[c * CHUNK..c * CHUNK + sin.len()];
        run(isa, SincosChunk { x: xs, sin, cos });
    });
}

/// How a [`Segment`] reads the k-th neighbour of each of its nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Read {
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
pub(super) const PLAN_MIN: usize = 2 * BLOCK;

/// Shortest run of a common offset that [`gather_plan`] reads contiguously.
pub(super) const MIN_RUN: usize = 8;

/// A run of nodes `start..end` whose k-th padded-row entries are read the
/// same way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Segment {
    pub(super) start: u32,
    pub(super) end: u32,
    pub(super) read: Read,
}

/// The gather plan of padded rows: for each column k, the segments
/// covering 0..n in order. On a diamond lattice the same-column neighbours
/// i - 1, i + 1 and the front-left neighbour are common offsets over whole
/// columns, so almost every read is contiguous.
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct GatherPlan {
    pub(super) segments: Vec<Segment>,
    /// Column k's segments are `segments[first[k]..first[k + 1]]`.
    pub(super) first: Vec<usize>,
}

/// Builds the [`GatherPlan`] of padded rows of width `width` over n nodes
/// (n < 2^31, as the graph guarantees with its u32 indices).
pub(super) fn gather_plan(width: usize, rows: &[u32], n: usize) -> GatherPlan {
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
pub(super) const SMALL: usize = 32;

/// Scratch of one block of up to `M` nodes: stage state, derivative and
/// the neighbour sums. Every entry is written before it is read.
pub(super) struct Scratch<const M: usize> {
    pub(super) x: [f64; M],
    pub(super) k: [f64; M],
    pub(super) ss: [f64; M],
    pub(super) cc: [f64; M],
}

impl<const M: usize> Scratch<M> {
    pub(super) fn new() -> Self {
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
pub(super) fn node_velocity(rhs: &Rhs<'_>, sin: &[f64], cos: &[f64], i: usize) -> f64 {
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
pub(super) struct Rhs<'a> {
    pub(super) offsets: &'a [u32],
    pub(super) nbrs: &'a [u32],
    pub(super) ell: Option<(usize, &'a [u32])>,
    pub(super) plan: &'a GatherPlan,
    /// The model's masked regions ([`super::masked`]), for the RK4 stage.
    pub(super) masked: &'a [MaskedRegion],
    pub(super) omega: f64,
    pub(super) gamma: f64,
}

impl<'a> Rhs<'a> {
    pub(super) fn of(model: &'a PhaseModel) -> Self {
        let (offsets, nbrs) = model.graph.csr();
        Self {
            offsets,
            nbrs,
            // The padded rows are used along a plan; without one, CSR.
            ell: model.graph.ell().filter(|_| !model.plan.first.is_empty()),
            plan: &model.plan,
            masked: &model.masked.regions,
            omega: model.law.omega(),
            gamma: model.law.gamma(),
        }
    }

    /// Velocities of nodes `base..base + out.len()` into `out`
    /// (`out.len() <= BLOCK`), along the gather plan when there is one.
    #[inline(always)]
    pub(super) fn velocities(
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
    pub(super) fn velocities_ell<const K: usize>(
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

pub(super) struct DerivChunk<'a> {
    pub(super) rhs: Rhs<'a>,
    pub(super) tables: (&'a [f64], &'a [f64]),
    pub(super) base: usize,
    pub(super) k: &'a mut [f64],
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
    pub(super) fn run_with<const M: usize>(self) {
        let mut w = Scratch::<M>::new();
        for (b, kb) in self.k.chunks_mut(M).enumerate() {
            let sums = (&mut w.ss[..], &mut w.cc[..]);
            self.rhs
                .velocities(self.tables, self.base + b * M, kb, sums);
        }
    }
}

/// `k_i = theta_i'` from the tables.
pub(super) fn derivative_pass(
    model: &PhaseModel,
    tables: &Tables,
    k: &mut [f64],
    par: Parallelism,
) {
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
pub(super) struct Rk4Chunk<'a, const S: usize> {
    pub(super) rhs: Rhs<'a>,
    pub(super) tables: (&'a [f64], &'a [f64]),
    /// The lane masks of the masked regions (all nodes; see
    /// [`super::masked::lane_masks`]).
    pub(super) wts: &'a [Vec<f64>; MAX_OFFSETS],
    pub(super) h: f64,
    pub(super) base: usize,
    pub(super) y: &'a mut [f64],
    pub(super) acc: &'a mut [f64],
    pub(super) sin: &'a mut [f64],
    pub(super) cos: &'a mut [f64],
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
    /// The stage in blocks of `M` nodes. With the model's masked regions
    /// ([`super::masked`]), each block's velocities and RK4 bookkeeping go
    /// region by region (one fused loop per region, the missing terms
    /// masked), then one sine/cosine pass over the block; without them
    /// (rows wider than 4), column by column.
    #[inline(always)]
    pub(super) fn run_with<const M: usize>(mut self) {
        let mut w = Scratch::<M>::new();
        let len = self.y.len();
        let masked = self.rhs.masked;
        let mut start = 0;
        while start < len {
            let end = (start + M).min(len);
            let (lo, hi) = (self.base + start, self.base + end);
            if !masked.is_empty() {
                let from = masked.partition_point(|r| r.end as usize <= lo);
                for r in &masked[from..] {
                    let a = (r.start as usize).max(lo);
                    let b = (r.end as usize).min(hi);
                    if a >= b {
                        break;
                    }
                    let (a, b) = (a - self.base, b - self.base);
                    match (r.m, r.full) {
                        (0, _) => self.fused::<0, M, false>(&mut w, &r.d, start, a, b),
                        (1, true) => self.fused::<1, M, false>(&mut w, &r.d, start, a, b),
                        (1, false) => self.fused::<1, M, true>(&mut w, &r.d, start, a, b),
                        (2, true) => self.fused::<2, M, false>(&mut w, &r.d, start, a, b),
                        (2, false) => self.fused::<2, M, true>(&mut w, &r.d, start, a, b),
                        (3, true) => self.fused::<3, M, false>(&mut w, &r.d, start, a, b),
                        (3, false) => self.fused::<3, M, true>(&mut w, &r.d, start, a, b),
                        (4, true) => self.fused::<4, M, false>(&mut w, &r.d, start, a, b),
                        (4, false) => self.fused::<4, M, true>(&mut w, &r.d, start, a, b),
                        _ => self.rows(&mut w, start, a, b),
                    }
                }
            } else {
                self.columns(&mut w, start, start, end);
            }
            if S < 4 {
                sincos_block(
                    &w.x[..end - start],
                    &mut self.sin[start..end],
                    &mut self.cos[start..end],
                );
            }
            start = end;
        }
    }

    /// RK4 bookkeeping of node `l` (chunk-local) of the block starting at
    /// `block`, from its velocity `k`. Stages 1-3 accumulate
    /// k1 + 2 k2 + 2 k3 and form the next stage state y + c h k
    /// (c = 1/2, 1/2, 1) in `x`; stage 4 finishes the step.
    #[inline(always)]
    fn book(h: f64, a: &mut f64, x: &mut f64, y: &mut f64, k: f64) {
        if S < 4 {
            let c = if S == 3 { 1.0 } else { 0.5 };
            *a = if S == 1 { k } else { *a + 2.0 * k };
            *x = *y + c * h * k;
        } else {
            *y += h / 6.0 * (*a + k);
        }
    }

    /// Nodes `from..to` (chunk-local, inside the block starting at
    /// `block`): the velocities column by column ([`Rhs::velocities`]),
    /// then the bookkeeping.
    #[inline(always)]
    fn columns<const M: usize>(
        &mut self,
        w: &mut Scratch<M>,
        block: usize,
        from: usize,
        to: usize,
    ) {
        let kb = &mut w.k[from - block..to - block];
        self.rhs.velocities(
            self.tables,
            self.base + from,
            kb,
            (&mut w.ss[..], &mut w.cc[..]),
        );
        let h = self.h;
        for (((a, x), y), &k) in self.acc[from..to]
            .iter_mut()
            .zip(w.x[from - block..to - block].iter_mut())
            .zip(self.y[from..to].iter_mut())
            .zip(w.k[from - block..to - block].iter())
        {
            Self::book(h, a, x, y, k);
        }
    }

    /// Nodes `from..to` one by one from their CSR rows (the same sums as
    /// the padded rows: from +0.0, in row order).
    #[inline(always)]
    fn rows<const M: usize>(&mut self, w: &mut Scratch<M>, block: usize, from: usize, to: usize) {
        let (sin, cos) = self.tables;
        for l in from..to {
            let k = node_velocity(&self.rhs, sin, cos, self.base + l);
            Self::book(
                self.h,
                &mut self.acc[l],
                &mut w.x[l - block],
                &mut self.y[l],
                k,
            );
        }
    }

    /// Nodes `from..to` (chunk-local, inside the block starting at
    /// `block`), all with `K` real neighbours at the offsets `d[..K]`:
    /// neighbour sums, velocity and bookkeeping in one loop, the
    /// neighbours' sines and cosines read contiguously. The same
    /// operations in the same order as the column path (sums from +0.0 in
    /// row order, [`velocity_from_sums`]), so the same bits. With
    /// `MASKED` (a masked region, [`super::masked`]) node i's k-th term is
    /// and-ed with its lane mask: a missing term is +0.0, which leaves a
    /// sum that started at +0.0 unchanged, bit for bit.
    #[inline(always)]
    fn fused<const K: usize, const M: usize, const MASKED: bool>(
        &mut self,
        w: &mut Scratch<M>,
        d: &[i32; 4],
        block: usize,
        from: usize,
        to: usize,
    ) {
        let (sin, cos) = self.tables;
        let (omega, gamma, h) = (self.rhs.omega, self.rhs.gamma, self.h);
        let m = to - from;
        let i0 = self.base + from;
        let own_s = &sin[i0..i0 + m];
        let own_c = &cos[i0..i0 + m];
        // In range: every read i + d[k] of a masked region is a node.
        let at = |k: usize| (i0 as i64 + i64::from(d[k])) as usize;
        let ns: [&[f64]; K] = core::array::from_fn(|k| &sin[at(k)..at(k) + m]);
        let nc: [&[f64]; K] = core::array::from_fn(|k| &cos[at(k)..at(k) + m]);
        let yb = &mut self.y[from..to];
        let ab = &mut self.acc[from..to];
        let xb = &mut w.x[from - block..to - block];
        let wk: [&[f64]; K] = core::array::from_fn(|k| {
            if MASKED {
                &self.wts[k][i0..i0 + m]
            } else {
                &[]
            }
        });
        let term = |t: &[&[f64]; K], k: usize, l: usize| -> f64 {
            if MASKED {
                f64::from_bits(t[k][l].to_bits() & wk[k][l].to_bits())
            } else {
                t[k][l]
            }
        };
        for l in 0..m {
            let (mut ss, mut cc) = (0.0, 0.0);
            if K > 0 {
                ss = 0.0 + term(&ns, 0, l);
                cc = 0.0 + term(&nc, 0, l);
            }
            for k in 1..K {
                ss += term(&ns, k, l);
                cc += term(&nc, k, l);
            }
            let kv = velocity_from_sums(omega, gamma, [own_s[l], own_c[l]], ss, cc);
            Self::book(h, &mut ab[l], &mut xb[l], &mut yb[l], kv);
        }
    }
}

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
use core::sync::atomic::{AtomicBool, Ordering};

use crate::error::{FormationError, Result, positive};
use crate::graph::Graph;
use crate::limits::{check_recorded, check_steps};
use crate::onboard::PhaseLaw;

/// Nodes per parallel work item (a multiple of [`crate::math::BLOCK`]).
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
    /// The RK4 kernels' masked regions (empty for rows wider than 4).
    masked: MaskedPlan,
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
        let (offsets, nbrs) = graph.csr();
        let masked = masked_plan(offsets, nbrs);
        Ok(Self {
            graph,
            law,
            plan,
            masked,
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

mod dopri;
mod fast;
mod kernel;
mod masked;
mod rk4;

pub use dopri::{DopriOptions, DopriStats, DormandPrince};
pub use fast::{AngleAdditionRk4, Arithmetic, DELTA_MAX, FAST_BLOCK, Precision};
pub use kernel::Isa;
use kernel::{GatherPlan, PLAN_MIN, Tables, derivative_pass, gather_plan, sincos_pass};
use masked::{MaskedPlan, masked_plan};
pub use rk4::Rk4;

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
#[derive(Debug, Clone, PartialEq, Default)]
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
    let never = AtomicBool::new(false);
    // Never cancelled: always `Some`.
    Ok(simulate_cancellable(model, theta0, opts, &never)?.unwrap_or_default())
}

/// RK4 steps between two looks at the cancellation flag.
const CANCEL_STRIDE: u64 = 64;

/// [`simulate`] with a cancellation hook: `Ok(None)` as soon as `cancel`
/// is set (checked every 64 RK4 steps, every accepted or
/// rejected Dormand-Prince step). The results are those of [`simulate`].
pub fn simulate_cancellable(
    model: &PhaseModel,
    theta0: &[f64],
    opts: &SimOptions,
    cancel: &AtomicBool,
) -> Result<Option<Trajectory>> {
    simulate_cancellable_with(model, theta0, opts, Arithmetic::Exact, cancel)
}

/// [`simulate`] with the RK4 arithmetic chosen: [`Arithmetic::Exact`] is
/// [`simulate`]; [`Arithmetic::AngleAddition`] runs [`AngleAdditionRk4`]
/// (RK4 only: with Dormand-Prince it is a [`FormationError::Parameter`]).
pub fn simulate_with(
    model: &PhaseModel,
    theta0: &[f64],
    opts: &SimOptions,
    arithmetic: Arithmetic,
) -> Result<Trajectory> {
    let never = AtomicBool::new(false);
    // Never cancelled: always `Some`.
    Ok(simulate_cancellable_with(model, theta0, opts, arithmetic, &never)?.unwrap_or_default())
}

/// [`simulate_with`] with the cancellation hook of [`simulate_cancellable`].
pub fn simulate_cancellable_with(
    model: &PhaseModel,
    theta0: &[f64],
    opts: &SimOptions,
    arithmetic: Arithmetic,
    cancel: &AtomicBool,
) -> Result<Option<Trajectory>> {
    model.check_phases(theta0)?;
    if let Arithmetic::AngleAddition { resync_steps, .. } = arithmetic {
        fast::check_resync(resync_steps)?;
        if !matches!(opts.integrator, Integrator::Rk4 { .. }) {
            return Err(FormationError::Parameter {
                name: "arithmetic",
                reason: "angle addition is an RK4 kernel; Dormand-Prince takes Exact",
            });
        }
    }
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
            let mut fast = match arithmetic {
                Arithmetic::Exact => None,
                Arithmetic::AngleAddition {
                    resync_steps,
                    precision,
                } => Some(AngleAdditionRk4::new(
                    model,
                    &theta,
                    resync_steps,
                    precision,
                    opts.parallelism,
                )?),
            };
            for s in 1..=steps {
                if s % CANCEL_STRIDE == 0 && cancel.load(Ordering::Relaxed) {
                    return Ok(None);
                }
                let now: &[f64] = match &mut fast {
                    None => {
                        rk.step_unchecked(model, &mut theta, dt);
                        &theta
                    }
                    Some(f) => {
                        f.step_unchecked(model, dt);
                        f.phases()
                    }
                };
                if s % stride == 0 || s == steps {
                    traj.times.push(s as f64 * dt);
                    traj.phases.extend_from_slice(now);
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
                if !dp.advance_cancellable(model, &mut theta, &mut t, target, cancel)? {
                    return Ok(None);
                }
                traj.times.push(t);
                traj.phases.extend_from_slice(&theta);
                k += 1;
            }
        }
    }
    Ok(Some(traj))
}

#[cfg(test)]
mod tests {
    use super::kernel::*;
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

    /// One RK4 step the plain way: every stage's sine/cosine by
    /// [`crate::math::sincos`], every velocity from the CSR rows, the same
    /// bookkeeping expressions as the kernels.
    fn reference_rk4_step(m: &PhaseModel, y: &mut [f64], h: f64) {
        let n = y.len();
        let rhs = Rhs::of(m);
        let mut tables = Tables::new(n);
        let mut acc = vec![0.0; n];
        let mut x = y.to_vec();
        for s in 1..=4 {
            for (i, &xi) in x.iter().enumerate() {
                (tables.sin[i], tables.cos[i]) = crate::math::sincos(xi);
            }
            for i in 0..n {
                let k = node_velocity(&rhs, &tables.sin, &tables.cos, i);
                let c = if s == 3 { 1.0 } else { 0.5 };
                match s {
                    1 => acc[i] = k,
                    2 | 3 => acc[i] += 2.0 * k,
                    _ => y[i] += h / 6.0 * (acc[i] + k),
                }
                if s < 4 {
                    x[i] = y[i] + c * h * k;
                }
            }
        }
    }

    /// The fused RK4 stages (masked regions: full and masked runs, nodes
    /// without neighbours, a -0.0 phase) against the plain step,
    /// bit for bit, also with steps so long that the sine/cosine falls
    /// back to libm.
    #[test]
    fn fused_rk4_equals_the_plain_step_bitwise() {
        let n = 1500;
        let lists: Vec<Vec<usize>> = (0..n)
            .map(|i| {
                let mut l = Vec::new();
                if i % 97 != 0 && !(600..700).contains(&i) {
                    l.push((i * 7 + 3) % n);
                    if (i / 13) % 3 != 0 || (300..500).contains(&i) {
                        l.push((i + 1) % n);
                    }
                    if (i / 5) % 2 == 0 {
                        l.push((i + 2) % n);
                    }
                }
                if (800..1100).contains(&i) {
                    l = vec![i - 1, i + 1, i - 100, i + 50];
                }
                l.sort_unstable();
                l.dedup();
                l.retain(|&j| j != i);
                l
            })
            .collect();
        let ragged = Formation::diamond(&[5, 40, 3, 78, 1, 64, 9, 12, 51, 200, 11, 60]).unwrap();
        let graphs = [
            big_diamond(20, 30).graph(),
            ragged.graph(),
            Graph::from_neighbour_lists(&lists).unwrap(),
        ];
        for g in graphs {
            let m = PhaseModel::new(g, 4.69, 1.3).unwrap();
            let n = m.len();
            assert!(!m.masked.regions.is_empty());
            for h in [0.01, 1e6] {
                let mut a = start(n);
                a[7] = -0.0;
                let mut b = a.clone();
                let mut rk = Rk4::new(n, Parallelism::Serial);
                for _ in 0..3 {
                    rk.step(&m, &mut a, h).unwrap();
                    reference_rk4_step(&m, &mut b, h);
                }
                for (i, (x, y)) in a.iter().zip(&b).enumerate() {
                    assert_eq!(x.to_bits(), y.to_bits(), "n {n}, h {h}, node {i}");
                }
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

//! Classical RK4 on the phase model (eq. 4.4) with a preallocated
//! workspace.

use alloc::vec;
use alloc::vec::Vec;

#[cfg(feature = "std")]
use super::PARALLEL_MIN;
use super::kernel::*;
use super::masked::{MAX_OFFSETS, MaskedPlan, lane_masks};
use super::{CHUNK, Parallelism, PhaseModel};
use crate::error::{FormationError, Result, positive};

/// Classical RK4 for eq. (4.4) with a preallocated workspace (two
/// sine/cosine tables and the stage accumulator, about 5 n values, and
/// the lane masks of the model's masked regions, up to 4 n more, built at
/// the first step of a model): [`Rk4::step`] allocates nothing after the
/// first step on a model.
#[derive(Debug, Clone)]
pub struct Rk4 {
    tab_a: Tables,
    tab_b: Tables,
    acc: Vec<f64>,
    par: Parallelism,
    isa: Isa,
    /// The masked plan of the model last stepped, and its lane masks
    /// (rebuilt when a step gets another model: a byte comparison).
    plan: MaskedPlan,
    wts: [Vec<f64>; MAX_OFFSETS],
}

impl Rk4 {
    /// A workspace for `n` oscillators.
    pub fn new(n: usize, par: Parallelism) -> Self {
        Self {
            tab_a: Tables::new(n),
            tab_b: Tables::new(n),
            acc: vec![0.0; n],
            par,
            isa: Isa::Best,
            plan: MaskedPlan::default(),
            wts: Default::default(),
        }
    }

    /// Chooses the instruction set (for measurements: [`Isa::X86V3`] runs
    /// the AVX2 path on an AVX-512 CPU; the same bits on every set). A
    /// [`FormationError::Parameter`] when the CPU (or the build: no `std`,
    /// not x86-64) lacks it.
    pub fn set_isa(&mut self, isa: Isa) -> Result<()> {
        check_isa(isa)?;
        self.isa = isa;
        Ok(())
    }

    /// The parallelism of the passes.
    pub fn parallelism(&self) -> Parallelism {
        self.par
    }

    /// One RK4 step of length `dt > 0`, in place. Checks only sizes and
    /// `dt` (O(1)); phases are checked once by [`super::simulate`] and the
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

    pub(super) fn step_unchecked(&mut self, model: &PhaseModel, theta: &mut [f64], h: f64) {
        if model.masked != self.plan {
            self.plan = model.masked.clone();
            self.wts = lane_masks(&self.plan, 0.0, f64::from_bits(u64::MAX));
        }
        let (par, isa) = (self.par, self.isa);
        let n = theta.len();
        let rhs = Rhs::of(model);
        let wts = &self.wts;
        sincos_pass_on(isa, theta, &mut self.tab_a, par);
        let acc = &mut self.acc;
        macro_rules! stage {
            ($s:literal, $read:expr, $write:expr) => {{
                let read: &Tables = $read;
                let tables = (&read.sin[..], &read.cos[..]);
                let write: &mut Tables = $write;
                let (sin, cos) = (&mut write.sin[..n], &mut write.cos[..n]);
                for_chunks!(par, n, (theta, acc, sin, cos), |c, (y, acc, sin, cos)| {
                    run(
                        isa,
                        Rk4Chunk::<$s> {
                            rhs,
                            tables,
                            wts,
                            h,
                            base: c * CHUNK,
                            y,
                            acc,
                            sin,
                            cos,
                        },
                    );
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formation::Formation;
    use crate::rng;

    /// The exact kernel forced to AVX2 gives the dispatched kernel's bits
    /// (on a CPU with AVX2; elsewhere `set_isa` is a typed error).
    #[test]
    fn forced_avx2_gives_the_same_bits() {
        let lengths: Vec<usize> = (0..30).map(|c| 40 + (c % 2)).collect();
        let g = Formation::diamond(&lengths).unwrap().graph();
        let m = PhaseModel::new(g, 4.69, 1.0).unwrap();
        let th0 = rng::initial_phases(4, 0, m.len());
        let run = |isa: Isa| -> Option<Vec<f64>> {
            let mut rk = Rk4::new(m.len(), Parallelism::Serial);
            if rk.set_isa(isa).is_err() {
                assert_eq!(isa, Isa::X86V3);
                return None;
            }
            let mut th = th0.clone();
            for _ in 0..20 {
                rk.step(&m, &mut th, 0.01).unwrap();
            }
            Some(th)
        };
        let best = run(Isa::Best).unwrap();
        if let Some(v3) = run(Isa::X86V3) {
            assert!(
                best.iter()
                    .zip(&v3)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
        }
    }
}

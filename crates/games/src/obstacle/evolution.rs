//! One evolution of the obstacle game (section 6.2.1): a group of N fish
//! does a sequence of tasks; in each, one initiator emerges, the others
//! follow or free-ride, the obstacle is removed with probability f(n_C, T)
//! (eq. 6.2) and the initiator learns by eq. (6.4).
//!
//! # Sampling (exactly the thesis's law, integer compares only)
//!
//! * **Initiator.** The thesis draws independent decision times
//!   t_i ~ Exp(rate s_i) and the first one initiates. The index of the
//!   minimum of independent exponentials is i with probability s_i / sum s,
//!   so one 53-bit uniform u is enough: fish i initiates iff
//!   `W_{i-1} <= floor(u * W) < W_i`, where `W_i` are prefix sums of the
//!   integer weights `round(s_i 2^52)` and `W` their total (kept exactly,
//!   updated by the one changed weight per task). When `W < 2^40` (every
//!   fish extremely shy, sum s < 2^-12) the same draw is resolved in f64 on
//!   the personalities themselves, so the relative error of the initiation
//!   probabilities is below `N 2^-40` in every case.
//! * **Follow or free-ride.** Each other fish follows iff a 32-bit uniform is
//!   below `round((1 - s_j) 2^32)`: probability 1 - s_j up to 2^-33. The two
//!   halves of one xoshiro256++ output serve two fish (all 64 output bits of
//!   the ++ scrambler are of full quality).
//! * **Success.** A 53-bit uniform below `round(f(n_C, T) 2^53)`, with f
//!   tabulated for n_C = 0..N once per threshold segment.
//!
//! [`Evolution::run_literal`] is the thesis read literally (N exponential
//! decision times, f64 uniforms); the tests check that both engines have the
//! same distribution.
//!
//! # What is recorded, and when
//!
//! Per task k (1-based): the initiator I_k, n_C, success, the threshold T(k)
//! and, *after* the initiator's update, the personalities, n_B and mean s.
//! So the state a task leaves is what is reported; the initial state (all
//! s = 0.5, n_B = 0) is not part of the averages.

use alloc::string::ToString;
use alloc::vec;
use alloc::vec::Vec;

use rand_xoshiro::rand_core::Rng;

use super::agent::{ObstacleFish, Role, UpdateRate};
use super::task::{
    THESIS_BETA, check_beta, check_group_size, check_threshold, success_probability,
};
use crate::GamesError;

/// The largest group the integer sampler supports (weights sum below 2^64).
pub use crate::limits::MAX_FISH;

/// Below this total weight the initiator draw is resolved in f64.
const INT_WEIGHT_FLOOR: u64 = 1 << 40;

/// The threshold T as a function of the task index: piecewise constant
/// segments `(first task, T)`, the first starting at task 1. One segment per
/// task expresses any schedule T(k) (section 6.4.3).
#[derive(Clone, Debug, PartialEq)]
pub struct ThresholdSchedule {
    segments: Vec<(u64, f64)>,
}

impl ThresholdSchedule {
    /// A fixed task: T for every task (sections 6.3.3, 6.4.1).
    pub fn constant(threshold: f64) -> Self {
        Self {
            segments: vec![(1, threshold)],
        }
    }

    /// Segments `(first task, T)`: the first must start at task 1, the starts
    /// must increase strictly and every T must be finite.
    pub fn new(segments: Vec<(u64, f64)>) -> Result<Self, GamesError> {
        let Some(&(first, _)) = segments.first() else {
            return Err(GamesError::MalformedSchedule("no segment".to_string()));
        };
        if first != 1 {
            return Err(GamesError::MalformedSchedule(
                "the first segment must start at task 1".to_string(),
            ));
        }
        for w in segments.windows(2) {
            if w[1].0 <= w[0].0 {
                return Err(GamesError::MalformedSchedule(
                    "segment starts must increase strictly".to_string(),
                ));
            }
        }
        if segments.iter().any(|&(_, t)| !t.is_finite()) {
            return Err(GamesError::MalformedSchedule(
                "non-finite threshold".to_string(),
            ));
        }
        Ok(Self { segments })
    }

    /// Any schedule T(k) for tasks 1..=tasks (at most
    /// [`crate::limits::MAX_TASKS`]), compressed into segments.
    pub fn from_fn(tasks: u64, mut f: impl FnMut(u64) -> f64) -> Result<Self, GamesError> {
        crate::limits::check("tasks", tasks, crate::limits::MAX_TASKS)?;
        let mut segments: Vec<(u64, f64)> = Vec::new();
        for k in 1..=tasks.max(1) {
            let t = f(k);
            match segments.last() {
                Some(&(_, last)) if last.to_bits() == t.to_bits() => {}
                _ => segments.push((k, t)),
            }
        }
        Self::new(segments)
    }

    /// Parses `"1:1.0,2001:9.0,4001:1.0"` (first task : T, comma-separated).
    pub fn parse(text: &str) -> Result<Self, GamesError> {
        let mut segments = Vec::new();
        for part in text.split(',').map(str::trim) {
            if part.is_empty() {
                return Err(GamesError::MalformedSchedule(alloc::format!(
                    "`{text}` has an empty entry (entries are `task:T`, separated by single commas)"
                )));
            }
            let (k, t) = part.split_once(':').ok_or_else(|| {
                GamesError::MalformedSchedule(alloc::format!("`{part}` is not `task:T`"))
            })?;
            let k: u64 = k.trim().parse().map_err(|_| {
                GamesError::MalformedSchedule(alloc::format!("`{k}` is not a task number"))
            })?;
            let t: f64 = t.trim().parse().map_err(|_| {
                GamesError::MalformedSchedule(alloc::format!("`{t}` is not a number"))
            })?;
            segments.push((k, t));
        }
        Self::new(segments)
    }

    /// The changed-task schedule of section 6.4.3 (errata 3): T = 0.1N for
    /// tasks 1-2000, 0.9N for 2001-4000, 0.1N from 4001 on.
    pub fn thesis_changed(n: usize) -> Self {
        let n = n as f64;
        Self {
            segments: vec![(1, 0.1 * n), (2001, 0.9 * n), (4001, 0.1 * n)],
        }
    }

    /// The segments `(first task, T)`.
    pub fn segments(&self) -> &[(u64, f64)] {
        &self.segments
    }

    /// T of task k (1-based).
    pub fn threshold_at(&self, task: u64) -> f64 {
        let idx = self.segments.partition_point(|&(start, _)| start <= task);
        self.segments[idx.saturating_sub(1)].1
    }

    /// Checks every T against (0, N].
    pub fn validate(&self, n: usize) -> Result<(), GamesError> {
        for &(_, t) in &self.segments {
            check_threshold(t, n)?;
        }
        Ok(())
    }
}

/// What one task produced (section 6.2.2's quantities), handed to an
/// [`Observer`] after the initiator's update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskOutcome {
    /// Task index k, 1-based.
    pub task: u64,
    /// The threshold T(k) of this task.
    pub threshold: f64,
    /// Label I_k of the initiator (0-based fish index).
    pub initiator: usize,
    /// Number of C-players n_C (initiator + followers).
    pub n_c: u32,
    /// Whether the obstacle was removed.
    pub success: bool,
    /// Number of bold fish n_B (s > 0.7) after the update.
    pub n_b: u32,
    /// Sum of the initiation weights after the update: sum s = this / 2^52
    /// (up to N 2^-52).
    pub weight_sum: u64,
}

/// Receives every task of an evolution. Set `ROLES = true` to get each
/// fish's role per task (costs one store per fish).
pub trait Observer {
    /// Whether the engine fills the per-fish roles.
    const ROLES: bool = false;
    /// Called once per task, after the update of eq. (6.4).
    fn task(&mut self, outcome: &TaskOutcome, fish: &[ObstacleFish], roles: &[Role]);
}

/// Means over the tasks of one run (the streaming summary, no traces).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// Number of tasks.
    pub tasks: u64,
    /// Mean number of C-players n_C.
    pub n_c: f64,
    /// Mean number of bold fish n_B.
    pub n_b: f64,
    /// Fraction of successful tasks.
    pub success_rate: f64,
    /// Mean personality over fish and tasks.
    pub mean_s: f64,
}

/// Observer accumulating a [`RunSummary`] exactly in integers.
#[derive(Clone, Debug, Default)]
pub struct SummaryObserver {
    tasks: u64,
    n_c: u64,
    n_b: u64,
    successes: u64,
    weight: u128,
    n: usize,
}

impl SummaryObserver {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// The means so far.
    pub fn summary(&self) -> RunSummary {
        if self.tasks == 0 {
            return RunSummary::default();
        }
        let t = self.tasks as f64;
        RunSummary {
            tasks: self.tasks,
            n_c: self.n_c as f64 / t,
            n_b: self.n_b as f64 / t,
            success_rate: self.successes as f64 / t,
            mean_s: self.weight as f64 / t / (super::agent::WEIGHT_ONE as f64) / self.n as f64,
        }
    }
}

impl Observer for SummaryObserver {
    #[inline]
    fn task(&mut self, o: &TaskOutcome, fish: &[ObstacleFish], _roles: &[Role]) {
        self.n = fish.len();
        self.tasks += 1;
        self.n_c += u64::from(o.n_c);
        self.n_b += u64::from(o.n_b);
        self.successes += u64::from(o.success);
        self.weight += u128::from(o.weight_sum);
    }
}

/// Full per-task records of one evolution (Figs. 6.5-6.18, 6.35-6.37):
/// every s_i, I_k, n_C, n_B, success, T(k) and each fish's role, plus the
/// per-fish role counts (the histograms of Figs. 6.13-6.18).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Group size N.
    pub n: usize,
    /// Personalities after each task, row-major `tasks x N`.
    pub personalities: Vec<f64>,
    /// Initiator label per task (0-based).
    pub initiator: Vec<u32>,
    /// n_C per task.
    pub n_c: Vec<u32>,
    /// n_B per task (after the update).
    pub n_b: Vec<u32>,
    /// Success per task.
    pub success: Vec<bool>,
    /// T(k) per task.
    pub threshold: Vec<f64>,
    /// Roles, row-major `tasks x N`, as `Role as u8` (0 initiator,
    /// 1 follower, 2 free-rider).
    pub roles: Vec<u8>,
    /// Per fish: how many tasks it was initiator, follower, free-rider.
    pub role_counts: Vec<[u64; 3]>,
}

impl Trace {
    /// An empty trace for N fish with room for `tasks` tasks, or
    /// [`GamesError::TooLarge`] above [`crate::limits::MAX_TRACE_VALUES`]
    /// values (checked before anything is allocated).
    pub fn try_with_capacity(n: usize, tasks: u64) -> Result<Self, GamesError> {
        crate::limits::check_fish(n)?;
        crate::limits::check_trace(n, tasks)?;
        Ok(Self::with_capacity(n, tasks as usize))
    }

    /// An empty trace for N fish with room for `tasks` tasks. The room is
    /// capped at [`crate::limits::MAX_TRACE_VALUES`] values (it grows past
    /// it as tasks are recorded); user input goes through
    /// [`Trace::try_with_capacity`].
    pub fn with_capacity(n: usize, tasks: usize) -> Self {
        let cap = crate::limits::MAX_TRACE_VALUES as usize;
        let tasks = tasks.min(cap / n.max(1));
        Self {
            n,
            personalities: Vec::with_capacity(n * tasks),
            initiator: Vec::with_capacity(tasks),
            n_c: Vec::with_capacity(tasks),
            n_b: Vec::with_capacity(tasks),
            success: Vec::with_capacity(tasks),
            threshold: Vec::with_capacity(tasks),
            roles: Vec::with_capacity(n * tasks),
            role_counts: vec![[0; 3]; n],
        }
    }

    /// Number of recorded tasks.
    pub fn tasks(&self) -> usize {
        self.n_c.len()
    }

    /// Per-fish role percentages over the evolution: `[initiator, follower,
    /// free-rider]` in percent (the histograms of Figs. 6.13-6.18).
    pub fn role_percentages(&self) -> Vec<[f64; 3]> {
        let t = self.tasks().max(1) as f64;
        self.role_counts
            .iter()
            .map(|c| {
                [
                    c[0] as f64 * 100.0 / t,
                    c[1] as f64 * 100.0 / t,
                    c[2] as f64 * 100.0 / t,
                ]
            })
            .collect()
    }

    /// The means of the recorded tasks in `range` (0-based, half-open).
    pub fn window_summary(&self, range: core::ops::Range<usize>) -> RunSummary {
        let range = range.start.min(self.tasks())..range.end.min(self.tasks());
        let len = range.len();
        if len == 0 {
            return RunSummary::default();
        }
        let t = len as f64;
        let sum_u32 = |v: &[u32]| v[range.clone()].iter().map(|&x| f64::from(x)).sum::<f64>();
        let succ = self.success[range.clone()].iter().filter(|&&s| s).count();
        let s_sum: f64 = self.personalities[range.start * self.n..range.end * self.n]
            .iter()
            .sum();
        RunSummary {
            tasks: len as u64,
            n_c: sum_u32(&self.n_c) / t,
            n_b: sum_u32(&self.n_b) / t,
            success_rate: succ as f64 / t,
            mean_s: s_sum / t / self.n as f64,
        }
    }
}

impl Observer for Trace {
    const ROLES: bool = true;
    fn task(&mut self, o: &TaskOutcome, fish: &[ObstacleFish], roles: &[Role]) {
        self.personalities
            .extend(fish.iter().map(ObstacleFish::personality));
        self.initiator.push(o.initiator as u32);
        self.n_c.push(o.n_c);
        self.n_b.push(o.n_b);
        self.success.push(o.success);
        self.threshold.push(o.threshold);
        for (j, &r) in roles.iter().enumerate() {
            self.roles.push(r as u8);
            self.role_counts[j][r as usize] += 1;
        }
    }
}

/// Per-fish role counts only (the histograms of Figs. 6.13-6.18 without
/// storing a trace: memory O(N) for any number of tasks).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RoleCounts {
    /// Per fish: tasks as initiator, follower, free-rider.
    pub counts: Vec<[u64; 3]>,
    /// Number of tasks seen.
    pub tasks: u64,
}

impl RoleCounts {
    /// Zero counts for N fish.
    pub fn new(n: usize) -> Self {
        Self {
            counts: vec![[0; 3]; n],
            tasks: 0,
        }
    }

    /// Per-fish `[initiator, follower, free-rider]` percentages.
    pub fn percentages(&self) -> Vec<[f64; 3]> {
        let t = self.tasks.max(1) as f64;
        self.counts
            .iter()
            .map(|c| {
                [
                    c[0] as f64 * 100.0 / t,
                    c[1] as f64 * 100.0 / t,
                    c[2] as f64 * 100.0 / t,
                ]
            })
            .collect()
    }
}

impl Observer for RoleCounts {
    const ROLES: bool = true;
    fn task(&mut self, _o: &TaskOutcome, _fish: &[ObstacleFish], roles: &[Role]) {
        self.tasks += 1;
        for (c, &r) in self.counts.iter_mut().zip(roles) {
            c[r as usize] += 1;
        }
    }
}

/// Observer that forwards to two observers.
impl<A: Observer, B: Observer> Observer for (A, B) {
    const ROLES: bool = A::ROLES || B::ROLES;
    fn task(&mut self, o: &TaskOutcome, fish: &[ObstacleFish], roles: &[Role]) {
        self.0.task(o, fish, roles);
        self.1.task(o, fish, roles);
    }
}

/// The parameters of one evolution (sections 6.2.2, 6.4): N fish starting
/// at given personalities, update rate lambda, steepness beta, threshold
/// schedule T(k) and number of tasks.
#[derive(Clone, Debug, PartialEq)]
pub struct Evolution {
    rate: UpdateRate,
    beta: f64,
    schedule: ThresholdSchedule,
    tasks: u64,
    initial: Vec<ObstacleFish>,
}

impl Evolution {
    /// N fish at s = 0.5 (section 6.2.2), fixed threshold T, rate lambda,
    /// `tasks` tasks, beta = 10.
    pub fn new(n: usize, lambda: f64, threshold: f64, tasks: u64) -> Result<Self, GamesError> {
        check_group_size(n)?;
        crate::limits::check_fish(n)?;
        crate::limits::check_positive("tasks", tasks)?;
        crate::limits::check("tasks", tasks, crate::limits::MAX_TASKS)?;
        let schedule = ThresholdSchedule::constant(threshold);
        schedule.validate(n)?;
        Ok(Self {
            rate: UpdateRate::new(lambda)?,
            beta: THESIS_BETA,
            schedule,
            tasks,
            initial: vec![ObstacleFish::new(0.5)?; n],
        })
    }

    /// Replaces the steepness beta of eq. (6.2): finite and >= 0 (the step
    /// limit +inf of [`super::task::success_probability`] is not an
    /// evolution parameter: it is not representable in the JSON outputs;
    /// a large finite beta such as 1e6 is the step up to n_C = T exactly).
    pub fn with_beta(mut self, beta: f64) -> Result<Self, GamesError> {
        check_beta(beta)?;
        if beta.is_infinite() {
            return Err(GamesError::OutOfRange {
                name: "beta",
                value: beta,
                rule: "must be finite and >= 0 (use a large finite beta, e.g. 1e6, for the step limit)",
            });
        }
        self.beta = beta;
        Ok(self)
    }

    /// Replaces the threshold schedule (section 6.4.3); every T in (0, N].
    pub fn with_schedule(mut self, schedule: ThresholdSchedule) -> Result<Self, GamesError> {
        schedule.validate(self.n())?;
        self.schedule = schedule;
        Ok(self)
    }

    /// Replaces the initial personalities (one per fish, each in (0, 1]).
    pub fn with_initial(mut self, initial: Vec<f64>) -> Result<Self, GamesError> {
        if initial.len() != self.n() {
            return Err(GamesError::InvalidParameter {
                name: "initial",
                reason: "needs one personality per fish",
            });
        }
        self.initial = initial
            .iter()
            .map(|&s| ObstacleFish::new(s))
            .collect::<Result<_, _>>()?;
        Ok(self)
    }

    /// Group size N.
    pub fn n(&self) -> usize {
        self.initial.len()
    }

    /// Update rate lambda.
    pub fn lambda(&self) -> f64 {
        self.rate.get()
    }

    /// Steepness beta.
    pub fn beta(&self) -> f64 {
        self.beta
    }

    /// Number of tasks.
    pub fn tasks(&self) -> u64 {
        self.tasks
    }

    /// The threshold schedule.
    pub fn schedule(&self) -> &ThresholdSchedule {
        &self.schedule
    }

    /// The initial personalities.
    pub fn initial(&self) -> Vec<f64> {
        self.initial.iter().map(ObstacleFish::personality).collect()
    }

    /// The fish at their initial personalities.
    pub fn initial_fish(&self) -> Vec<ObstacleFish> {
        self.initial.clone()
    }

    /// Runs the evolution with the fast sampler (module docs), feeding every
    /// task to `obs`; returns the final fish.
    pub fn run<R: Rng, O: Observer>(&self, rng: &mut R, obs: &mut O) -> Vec<ObstacleFish> {
        let mut fish = self.initial_fish();
        let mut roles = vec![Role::FreeRider; if O::ROLES { fish.len() } else { 0 }];
        self.run_on(rng, &mut fish, &mut roles, obs);
        fish
    }

    /// Convenience: the [`RunSummary`] of one run.
    pub fn summary<R: Rng>(&self, rng: &mut R) -> RunSummary {
        let mut obs = SummaryObserver::new();
        self.run(rng, &mut obs);
        obs.summary()
    }

    /// Convenience: the full [`Trace`] of one run.
    pub fn trace<R: Rng>(&self, rng: &mut R) -> Trace {
        let mut obs = Trace::with_capacity(self.n(), self.tasks as usize);
        self.run(rng, &mut obs);
        obs
    }

    /// [`Evolution::trace`], or [`GamesError::TooLarge`] (before any work)
    /// when the record exceeds [`crate::limits::MAX_TRACE_VALUES`].
    pub fn try_trace<R: Rng>(&self, rng: &mut R) -> Result<Trace, GamesError> {
        self.check_trace()?;
        Ok(self.trace(rng))
    }

    /// Whether the full record of one run is within
    /// [`crate::limits::MAX_TRACE_VALUES`].
    pub fn check_trace(&self) -> Result<(), GamesError> {
        crate::limits::check_trace(self.n(), self.tasks)
    }

    /// The engine proper, on caller-owned fish (len N) and a role buffer
    /// (len N if `O::ROLES`, may be empty otherwise). No allocation per task.
    pub fn run_on<R: Rng, O: Observer>(
        &self,
        rng: &mut R,
        fish: &mut [ObstacleFish],
        roles: &mut [Role],
        obs: &mut O,
    ) {
        let n = fish.len();
        let mut succ = vec![0u64; n + 1];
        let mut wsum: u64 = fish.iter().map(ObstacleFish::weight).sum();
        let mut n_b: u32 = fish.iter().map(|f| u32::from(f.is_bold())).sum();
        let segs = self.schedule.segments();
        for (idx, &(start, t)) in segs.iter().enumerate() {
            if start > self.tasks {
                break;
            }
            let end = segs
                .get(idx + 1)
                .map_or(self.tasks, |&(next, _)| (next - 1).min(self.tasks));
            for (c, slot) in succ.iter_mut().enumerate() {
                let f = success_probability(c as f64, t, self.beta);
                *slot = (f * (1u64 << 53) as f64 + 0.5) as u64;
            }
            for task in start..=end {
                // Initiator: one 53-bit uniform against the weights.
                let u = rng.next_u64() >> 11;
                let i = if wsum >= INT_WEIGHT_FLOOR {
                    let target = ((u128::from(u) * u128::from(wsum)) >> 53) as u64;
                    let mut cum = 0u64;
                    let mut idx = 0usize;
                    for f in fish.iter() {
                        cum += f.weight();
                        idx += usize::from(cum <= target);
                    }
                    idx
                } else {
                    initiator_f64(fish, u)
                };
                // Followers: two fish per 64-bit draw. The initiator's
                // follow threshold is zeroed for this task (its draw is
                // spent, never counted); eq. (6.4) below recomputes it.
                fish[i].mark_initiator();
                let mut n_c = 1u32;
                let mut pairs = fish.chunks_exact(2);
                let mut j = 0usize;
                for pair in &mut pairs {
                    let x = rng.next_u64();
                    let a = pair[0].follows_draw(x as u32);
                    let b = pair[1].follows_draw((x >> 32) as u32);
                    n_c += u32::from(a) + u32::from(b);
                    if O::ROLES {
                        roles[j] = role_of(j == i, a);
                        roles[j + 1] = role_of(j + 1 == i, b);
                    }
                    j += 2;
                }
                if let [last] = pairs.remainder() {
                    let x = (rng.next_u64() >> 32) as u32;
                    let a = last.follows_draw(x);
                    n_c += u32::from(a);
                    if O::ROLES {
                        roles[j] = role_of(j == i, a);
                    }
                }
                // Success with probability f(n_C, T).
                let success = (rng.next_u64() >> 11) < succ[n_c as usize];
                // Eq. (6.4) for the initiator (the mark changed only its
                // follow threshold; its weight and s are intact in `old`).
                let old = fish[i];
                fish[i].reinforce(success, self.rate);
                let new = fish[i];
                wsum = wsum - old.weight() + new.weight();
                n_b = n_b - u32::from(old.is_bold()) + u32::from(new.is_bold());
                obs.task(
                    &TaskOutcome {
                        task,
                        threshold: t,
                        initiator: i,
                        n_c,
                        success,
                        n_b,
                        weight_sum: wsum,
                    },
                    fish,
                    roles,
                );
            }
        }
    }

    /// The thesis read literally (section 6.2.1): every fish draws an
    /// exponential decision time of mean 1/s_i, the first initiates, every
    /// other follows iff an f64 uniform is below 1 - s_j, success iff an f64
    /// uniform is below f(n_C, T). Slower; same distribution as
    /// [`Evolution::run`] (different random stream use).
    pub fn run_literal<R: Rng, O: Observer>(&self, rng: &mut R, obs: &mut O) -> Vec<ObstacleFish> {
        let mut fish = self.initial_fish();
        let n = fish.len();
        let mut roles = vec![Role::FreeRider; n];
        let unif = |rng: &mut R| (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        for task in 1..=self.tasks {
            let t = self.schedule.threshold_at(task);
            let mut best = f64::INFINITY;
            let mut i = 0;
            for (j, f) in fish.iter().enumerate() {
                let td = f.decision_time(rng);
                if td < best {
                    best = td;
                    i = j;
                }
            }
            let mut n_c = 1u32;
            for (j, f) in fish.iter().enumerate() {
                if j == i {
                    roles[j] = Role::Initiator;
                } else if unif(rng) < f.follow_probability() {
                    roles[j] = Role::Follower;
                    n_c += 1;
                } else {
                    roles[j] = Role::FreeRider;
                }
            }
            let success = unif(rng) < success_probability(f64::from(n_c), t, self.beta);
            fish[i].reinforce(success, self.rate);
            let n_b = fish.iter().filter(|f| f.is_bold()).count() as u32;
            let weight_sum = fish.iter().map(ObstacleFish::weight).sum();
            obs.task(
                &TaskOutcome {
                    task,
                    threshold: t,
                    initiator: i,
                    n_c,
                    success,
                    n_b,
                    weight_sum,
                },
                &fish,
                &roles,
            );
        }
        fish
    }
}

#[inline]
fn role_of(initiator: bool, follows: bool) -> Role {
    if initiator {
        Role::Initiator
    } else if follows {
        Role::Follower
    } else {
        Role::FreeRider
    }
}

/// The initiator draw on f64 personalities (cold path, total weight < 2^40).
#[cold]
fn initiator_f64(fish: &[ObstacleFish], u53: u64) -> usize {
    let total: f64 = fish.iter().map(ObstacleFish::personality).sum();
    let target = u53 as f64 * (1.0 / (1u64 << 53) as f64) * total;
    let mut cum = 0.0;
    for (j, f) in fish.iter().enumerate() {
        cum += f.personality();
        if target < cum {
            return j;
        }
    }
    fish.len() - 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::SeedableRng;

    #[test]
    fn schedules() {
        let s = ThresholdSchedule::parse("1:1, 2001:9,4001:1").unwrap();
        assert_eq!(s, ThresholdSchedule::thesis_changed(10));
        assert_eq!(s.threshold_at(1), 1.0);
        assert_eq!(s.threshold_at(2000), 1.0);
        assert_eq!(s.threshold_at(2001), 9.0);
        assert_eq!(s.threshold_at(1_000_000), 1.0);
        let f = ThresholdSchedule::from_fn(10, |k| if k % 3 == 0 { 2.0 } else { 1.0 }).unwrap();
        assert_eq!(f.segments().len(), 7);
        assert_eq!(f.threshold_at(6), 2.0);
        for bad in [
            "",
            "2:1",
            "1:1,1:2",
            "1:1,x:2",
            "1:a",
            "1;2",
            "1:1,3:2,2:1",
            "1:nan",
        ] {
            assert!(
                matches!(
                    ThresholdSchedule::parse(bad),
                    Err(GamesError::MalformedSchedule(_))
                ),
                "{bad}"
            );
        }
        let e = Evolution::new(10, 0.5, 1.0, 10).unwrap();
        assert!(
            e.clone()
                .with_schedule(ThresholdSchedule::parse("1:1,5:11").unwrap())
                .is_err()
        );
        assert!(e.clone().with_initial(vec![0.5; 9]).is_err());
        assert!(e.clone().with_initial(vec![0.0; 10]).is_err());
        assert!(e.with_beta(f64::NAN).is_err());
        assert!(Evolution::new(1, 0.5, 1.0, 10).is_err());
        assert!(Evolution::new(10, 1.0, 1.0, 10).is_err());
        assert!(Evolution::new(10, 0.5, 10.5, 10).is_err());
        assert!(Evolution::new(10, 0.5, 5.0, 0).is_err());
    }

    #[test]
    fn trace_and_summary_agree_and_are_consistent() {
        let ev = Evolution::new(7, 0.6, 3.5, 3000).unwrap();
        let tr = ev.trace(&mut Xoshiro256PlusPlus::seed_from_u64(9));
        let sm = ev.summary(&mut Xoshiro256PlusPlus::seed_from_u64(9));
        let w = tr.window_summary(0..3000);
        assert_eq!(w.n_c, sm.n_c);
        assert_eq!(w.n_b, sm.n_b);
        assert_eq!(w.success_rate, sm.success_rate);
        assert!((w.mean_s - sm.mean_s).abs() < 1e-12);
        for k in 0..tr.tasks() {
            let roles = &tr.roles[k * 7..(k + 1) * 7];
            let s = &tr.personalities[k * 7..(k + 1) * 7];
            assert_eq!(roles.iter().filter(|&&r| r == 0).count(), 1);
            assert_eq!(roles[tr.initiator[k] as usize], 0);
            assert_eq!(roles.iter().filter(|&&r| r < 2).count() as u32, tr.n_c[k]);
            assert_eq!(s.iter().filter(|&&x| x > 0.7).count() as u32, tr.n_b[k]);
            // Only the initiator's personality changes, by eq. (6.4).
            if k > 0 {
                let prev = &tr.personalities[(k - 1) * 7..k * 7];
                for j in 0..7 {
                    if j != tr.initiator[k] as usize {
                        assert_eq!(prev[j], s[j]);
                    } else {
                        let r = if tr.success[k] { 0.6 } else { 0.0 };
                        assert!((s[j] - (r + prev[j] * 0.4)).abs() < 1e-15);
                    }
                }
            }
        }
        let mut rc = RoleCounts::new(7);
        ev.run(&mut Xoshiro256PlusPlus::seed_from_u64(9), &mut rc);
        assert_eq!(rc.counts, tr.role_counts);
        let pct = tr.role_percentages();
        assert_eq!(pct, rc.percentages());
        for p in pct {
            assert!((p.iter().sum::<f64>() - 100.0).abs() < 1e-9);
        }
    }

    /// The fast sampler and the literal reading of section 6.2.1 have the
    /// same law: compare the first task's initiator and n_C distributions
    /// with heterogeneous personalities (chi-square), and the exact
    /// probabilities s_i / sum s.
    #[test]
    fn fast_sampler_has_the_thesis_law() {
        let s0 = vec![0.1, 0.2, 0.4, 0.8, 1.0];
        let total: f64 = s0.iter().sum();
        let ev = Evolution::new(5, 0.5, 2.5, 1)
            .unwrap()
            .with_initial(s0.clone())
            .unwrap();
        let runs = 40_000;
        let mut fast_i = [0u64; 5];
        let mut lit_i = [0u64; 5];
        let mut fast_c = [0u64; 6];
        let mut lit_c = [0u64; 6];
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        for _ in 0..runs {
            let mut tr = Trace::with_capacity(5, 1);
            ev.run(&mut rng, &mut tr);
            fast_i[tr.initiator[0] as usize] += 1;
            fast_c[tr.n_c[0] as usize] += 1;
            let mut tr = Trace::with_capacity(5, 1);
            ev.run_literal(&mut rng, &mut tr);
            lit_i[tr.initiator[0] as usize] += 1;
            lit_c[tr.n_c[0] as usize] += 1;
        }
        // Goodness of fit of the initiator against s_i / sum s (4 dof:
        // chi2 < 23.5 at p = 1e-4), for both engines.
        for counts in [&fast_i, &lit_i] {
            let chi2: f64 = counts
                .iter()
                .zip(&s0)
                .map(|(&c, &s)| {
                    let e = runs as f64 * s / total;
                    (c as f64 - e).powi(2) / e
                })
                .sum();
            assert!(chi2 < 23.5, "initiator chi2 {chi2}: {counts:?}");
        }
        // Exact n_C law: mixture over the initiator of Poisson-binomials.
        let mut p_c = [0.0f64; 6];
        for i in 0..5 {
            let mut dist = vec![1.0f64];
            for (j, &s) in s0.iter().enumerate() {
                if j == i {
                    continue;
                }
                let mut next = vec![0.0; dist.len() + 1];
                for (k, &p) in dist.iter().enumerate() {
                    next[k] += p * s;
                    next[k + 1] += p * (1.0 - s);
                }
                dist = next;
            }
            for (k, p) in dist.iter().enumerate() {
                p_c[k + 1] += s0[i] / total * p;
            }
        }
        for counts in [&fast_c, &lit_c] {
            let chi2: f64 = counts
                .iter()
                .zip(&p_c)
                .skip(1)
                .map(|(&c, &p)| {
                    let e = runs as f64 * p;
                    (c as f64 - e).powi(2) / e
                })
                .sum();
            assert!(chi2 < 23.5, "n_C chi2 {chi2}: {counts:?} vs {p_c:?}");
        }
    }

    #[test]
    fn fast_and_literal_engines_agree_over_an_evolution() {
        let ev = Evolution::new(6, 0.4, 2.4, 300).unwrap();
        let runs = 300;
        let mut fast = [0.0; 3];
        let mut lit = [0.0; 3];
        let mut fast2 = [0.0; 3];
        let mut lit2 = [0.0; 3];
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(12);
        for _ in 0..runs {
            let a = ev.summary(&mut rng);
            let mut o = SummaryObserver::new();
            ev.run_literal(&mut rng, &mut o);
            let b = o.summary();
            for (k, (x, y)) in [
                (a.n_c, b.n_c),
                (a.success_rate, b.success_rate),
                (a.mean_s, b.mean_s),
            ]
            .into_iter()
            .enumerate()
            {
                fast[k] += x;
                fast2[k] += x * x;
                lit[k] += y;
                lit2[k] += y * y;
            }
        }
        let r = runs as f64;
        for k in 0..3 {
            let (m1, m2) = (fast[k] / r, lit[k] / r);
            let v1 = fast2[k] / r - m1 * m1;
            let v2 = lit2[k] / r - m2 * m2;
            let z = (m1 - m2) / ((v1 + v2) / r).sqrt();
            assert!(z.abs() < 4.5, "quantity {k}: fast {m1} literal {m2} z {z}");
        }
    }

    #[test]
    fn fallback_for_extremely_shy_groups() {
        // All weights below the integer floor: the f64 path must still give
        // s_i / sum s.
        let s0 = vec![1e-9, 3e-9];
        let ev = Evolution::new(2, 0.5, 2.0, 1)
            .unwrap()
            .with_initial(s0)
            .unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let runs = 20_000;
        let mut second = 0;
        for _ in 0..runs {
            let mut tr = Trace::with_capacity(2, 1);
            ev.run(&mut rng, &mut tr);
            second += tr.initiator[0] as usize;
        }
        let p = second as f64 / runs as f64;
        assert!((p - 0.75).abs() < 0.015, "{p}");
    }
}

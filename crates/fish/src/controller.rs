//! [`FishController`]: the complete on-board program of one robotic fish
//! (section 2.1), one call per control tick.

use shoal_cpg::feedback::HeadingFeedback;
use shoal_cpg::{Command, Cpg, CpgState, LinearCpg, SpeedTable, TimeStep, TransitionLayer};
use shoal_formation::PhaseLaw;
use shoal_link::{
    AckResult, Angle, BROADCAST, Decoder, DecoderStats, Feedback, Freq, FreqCoarse, Message, Mode,
    Packet, Phase, Phase16, SetCpg, SetGait, SetHeading, Voltage,
};

use crate::config::{Estimator, FishConfig, SafeAction};
use crate::error::{FishError, Result, config};
use crate::link::{FishLink, Incoming, LinkStats};
use crate::neighbours::Neighbours;
use crate::{FishFloat, k, zero};

/// The most CPG steps one [`FishController::tick`] takes to catch up with a
/// late call; beyond it the step clock skips ahead (counted in
/// [`Status::overruns`]).
pub const MAX_STEPS_PER_TICK: u32 = 16;

/// The largest heading-hold gain the fish accepts (rad of offset per rad of
/// heading error). A sanity bound, not the stability bound: the loop is
/// stable for k kappa < 2 beta (Routh-Hurwitz, [`shoal_cpg::feedback::HeadingLoop`]),
/// and the turn rate per offset kappa is the plant's, which only the host
/// (or a measurement on the robot) knows. At k = 50 a heading error of
/// 0.02 rad (1 degree) already saturates a 1 rad offset.
pub const MAX_HEADING_GAIN: f64 = 50.0;

/// The heading hold in force (section 7.2, issue 18): the target heading
/// and the feedback law u = [1, 1, 0] sat(-k wrap(psi_ref - psi)) on the
/// offsets, as the transition layer spreads X.
#[derive(Clone, Copy, Debug, PartialEq)]
struct HeadingHold<T> {
    target: T,
    law: HeadingFeedback<T, 3>,
}

/// `x` reduced to [-pi, pi) (NaN stays NaN).
fn wrap_pi<T: FishFloat>(x: T) -> T {
    let pi = <T as num_traits::FloatConst>::PI();
    let tau = pi + pi;
    let w = x - tau * num_traits::Float::floor((x + pi) / tau);
    // Rounding can land exactly on +pi for x just below an odd multiple.
    if w >= pi { w - tau } else { w }
}

/// What one control tick produces.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Tick<T> {
    /// Joint angles theta_1..3 (rad, eq. 3.4) for the servos.
    pub angles: [T; 3],
    /// Bytes written to the transmit buffer.
    pub tx_len: usize,
}

/// The formation coupling in force (eq. 4.9): the law's gain, the
/// neighbours' addresses and how their phases are estimated.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Coupling<T> {
    law: PhaseLaw<T>,
    estimator: Estimator,
}

/// A snapshot of the controller, for logs, tests and the host wrappers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Status<T> {
    /// Time of the last CPG step (µs).
    pub t_us: u64,
    /// Mode (idle, swim, safe).
    pub mode: Mode,
    /// Commanded frequency nu in force (Hz).
    pub cmd_nu: T,
    /// Commanded direction offset X in force (rad).
    pub cmd_x: T,
    /// Measured frequency phi_1' / 2 pi (Hz).
    pub nu: T,
    /// First-joint phase phi_1 (rad; wrapped, see [`FishController`]).
    pub phase: T,
    /// Joint angles theta_i (rad).
    pub theta: [T; 3],
    /// Amplitude states r_i (rad).
    pub r: [T; 3],
    /// Whether the host is heard.
    pub host_link_up: bool,
    /// The fish's time of the last frame from the host (µs), if any.
    pub host_last_heard_us: Option<u64>,
    /// The formation coupling's current correction of joint 1's phase
    /// velocity (rad/s; 0 without coupling).
    pub coupling: T,
    /// Neighbours whose phase entered the last coupling term.
    pub neighbours_heard: u8,
    /// Control ticks that were too late to catch up.
    pub overruns: u32,
    /// Whether the heading hold is set (SET_HEADING or
    /// [`FishController::set_heading_hold`]); it steers only while the
    /// mode is swim.
    pub heading_hold: bool,
    /// The last heading sensor reading psi (rad, reduced to [-pi, pi); 0
    /// before the first).
    pub heading: T,
    /// The hold's target heading psi_ref (rad, in [-pi, pi); 0 without a
    /// hold).
    pub heading_target: T,
    /// The heading error psi_ref - psi wrapped to [-pi, pi) (rad; 0 without
    /// a hold).
    pub heading_error: T,
    /// The steering offset the hold applied in the last tick, X = u_1 (rad;
    /// 0 when it did not steer).
    pub steer_x: T,
    /// Link counters.
    pub link: LinkStats,
    /// Decoder counters (frames, drops by reason).
    pub decoder: DecoderStats,
}

/// The on-board program of one fish: link frames in, servo angles out.
///
/// `T` is the float type (`f32` on firmware, `f64` in the simulator), `ROWS`
/// the speed table's capacity and `NB` the most neighbours of the formation
/// coupling. The state is a fixed-size struct (no heap; its size is printed
/// by a test and given in `docs/fish.md`).
///
/// Each [`tick`](Self::tick) (1) advances the CPG (eqs. 3.5-3.8, exact
/// stepper) by whole control periods up to `now_us`, with joint 1's phase
/// velocity corrected by the formation law (eq. 4.9) when coupling is on;
/// (2) decodes the received bytes (shoal-link's streaming decoder) and
/// applies commands from the host: SET_GAIT through the transition layer
/// (section 3.1.4), SET_CPG directly, STOP, each acknowledged; PHASE frames
/// of neighbours; TIMESYNC; (3) sends heartbeats, FEEDBACK and PHASE when
/// due and goes to the safe state when the host has been silent for the
/// link time-out; (4) writes queued frames into `tx`. Commands received in
/// a tick act from that tick on.
///
/// Phases are wrapped by multiples of 2 pi whenever phi_1 leaves
/// [0, L): L = 2 pi for a float with less than 40 bits of mantissa (`f32`),
/// L = 1e5 rad for `f64` (~88 min at 3 Hz), so that an `f64` controller is
/// bit-identical to an unwrapped CPG over any normal experiment while an
/// `f32` one never loses phase resolution.
#[derive(Clone, Debug)]
pub struct FishController<T: FishFloat, const ROWS: usize = 16, const NB: usize = 6> {
    cfg: FishConfig<T>,
    layer: TransitionLayer<T, ROWS>,
    cpg: LinearCpg<T, 3>,
    dt: TimeStep<T>,
    wrap_at: T,
    decoder: Decoder,
    link: FishLink,
    mode: Mode,
    cmd_nu: T,
    cmd_x: T,
    battery: Voltage,
    steps: u64,
    now_us: u64,
    next_feedback_us: u64,
    next_phase_us: u64,
    coupling: Option<Coupling<T>>,
    neighbours: Neighbours<T, NB>,
    last_correction: T,
    neighbours_heard: u8,
    overruns: u32,
    heading: Option<HeadingHold<T>>,
    yaw: T,
    steer_x: T,
}

/// Quantizes `v` to the nearest integer step of `steps` per unit, clamped to
/// [lo, hi] (no float formatting, no panic; NaN gives 0).
fn steps_of<T: FishFloat>(v: T, steps: f64, lo: i32, hi: i32) -> i32 {
    let q = num_traits::Float::round(v * k::<T>(steps));
    let q = num_traits::ToPrimitive::to_i32(&q).unwrap_or(0);
    q.clamp(lo, hi)
}

/// The raw 16-bit phase of `phi` (turns modulo 1, rounded to 1/65536).
fn phase16<T: FishFloat>(phi: T) -> u16 {
    let turns = phi / <T as num_traits::FloatConst>::TAU();
    let frac = turns - num_traits::Float::floor(turns);
    let q = num_traits::Float::round(frac * k::<T>(65536.0));
    (num_traits::ToPrimitive::to_u32(&q).unwrap_or(0) & 0xFFFF) as u16
}

/// Rounds a raw 16-bit phase to `bits` bits of a turn (nearest, wrapping).
fn quantize16(raw: u16, bits: u8) -> u16 {
    if bits >= 16 {
        return raw;
    }
    let shift = 16 - u32::from(bits);
    let half = 1u32 << (shift - 1);
    (((u32::from(raw) + half) >> shift) << shift) as u16
}

fn from_raw<T: FishFloat>(raw: i32, steps: f64) -> T {
    <T as num_traits::NumCast>::from(raw).unwrap_or(zero()) / k::<T>(steps)
}

impl<T: FishFloat, const ROWS: usize, const NB: usize> FishController<T, ROWS, NB> {
    /// A fish at rest (idle, zero amplitudes) at time 0 under `table`.
    /// Errors: an invalid configuration, or a safe gait outside the table.
    pub fn new(cfg: FishConfig<T>, table: SpeedTable<T, ROWS>) -> Result<Self> {
        cfg.validate()?;
        let layer = TransitionLayer::new(table);
        if let SafeAction::Gait { nu, x } = cfg.safe {
            layer.command(nu, x)?;
        }
        let dt = TimeStep::new(
            <T as num_traits::NumCast>::from(cfg.control_period_us).unwrap_or(zero())
                * k::<T>(1e-6),
        )?;
        let cpg = LinearCpg::new(idle_command(&layer)?)?;
        let battery = Voltage(steps_of(cfg.battery_v, Voltage::STEPS, 0, 255) as u8);
        let wrap_at = if <T as num_traits::Float>::epsilon() > k::<T>(1e-12) {
            <T as num_traits::FloatConst>::TAU()
        } else {
            k::<T>(1e5)
        };
        Ok(Self {
            link: FishLink::new(
                cfg.id,
                cfg.host,
                cfg.epoch,
                cfg.heartbeat_ms,
                cfg.link_timeout_ms,
            ),
            cmd_nu: layer.table().range().0,
            cmd_x: zero(),
            cfg,
            layer,
            cpg,
            dt,
            wrap_at,
            decoder: Decoder::new(),
            mode: Mode::Idle,
            battery,
            steps: 0,
            now_us: 0,
            next_feedback_us: 0,
            next_phase_us: u64::from(cfg.phase_offset_us),
            coupling: None,
            neighbours: Neighbours::empty(),
            last_correction: zero(),
            neighbours_heard: 0,
            overruns: 0,
            heading: None,
            yaw: zero(),
            steer_x: zero(),
        })
    }

    /// Back to the state right after [`new`](Self::new) with the same
    /// configuration and table, under a new session `epoch` (a reboot):
    /// idle CPG at rest, fresh link session, no coupling. Done in place (no
    /// second controller on the stack).
    pub fn reset(&mut self, epoch: u8) {
        self.cfg.epoch = epoch;
        // The idle command was accepted by `new` for this very table, so it
        // cannot fail; keep the current CPG if it ever did.
        if let Ok(cpg) = idle_command(&self.layer).and_then(|c| Ok(LinearCpg::new(c)?)) {
            self.cpg = cpg;
        }
        let c = &self.cfg;
        self.link = FishLink::new(c.id, c.host, epoch, c.heartbeat_ms, c.link_timeout_ms);
        self.decoder = Decoder::new();
        self.mode = Mode::Idle;
        self.cmd_nu = self.layer.table().range().0;
        self.cmd_x = zero();
        self.steps = 0;
        self.now_us = 0;
        self.next_feedback_us = 0;
        self.next_phase_us = u64::from(self.cfg.phase_offset_us);
        self.coupling = None;
        self.neighbours = Neighbours::empty();
        self.last_correction = zero();
        self.neighbours_heard = 0;
        self.overruns = 0;
        self.heading = None;
        self.yaw = zero();
        self.steer_x = zero();
    }

    /// The configuration.
    pub fn config(&self) -> &FishConfig<T> {
        &self.cfg
    }

    /// The transition layer (and its speed table).
    pub fn layer(&self) -> &TransitionLayer<T, ROWS> {
        &self.layer
    }

    /// The CPG.
    pub fn cpg(&self) -> &LinearCpg<T, 3> {
        &self.cpg
    }

    /// Current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Switches the formation coupling of eq. (4.9) on with gain `gamma`
    /// (1/s, > 0), the neighbours' link addresses (at most `NB`, none equal
    /// to the fish's own, its host's or 255, none twice) and the phase estimator. Phases already
    /// received from neighbours that stay in the list are kept.
    pub fn set_coupling(
        &mut self,
        gamma: T,
        neighbours: &[u8],
        estimator: Estimator,
    ) -> Result<()> {
        self.couple(gamma, neighbours, &[], estimator)
    }

    /// Switches on the formation coupling with a desired phase lag per
    /// neighbour: u_i = gamma sum_j sin(phi_j1 - phi_i1 - chi_ij) on joint
    /// 1's desired phase velocity, which locks phi_j1 - phi_i1 at chi_ij
    /// (`lags[k]` for `neighbours[k]`, rad, finite). chi_ij = pi for every
    /// neighbour is the antiphase law of eq. (4.9), bit for bit
    /// ([`set_coupling`](Self::set_coupling)). A formation whose lags come
    /// from one phase pattern (chi_ij = psi_j - psi_i) is consistent around
    /// every cycle of its graph and locks at that pattern; this is how a
    /// host sets the energy-saving phase lags of a formation (issue 18).
    /// Errors as [`set_coupling`](Self::set_coupling), plus a lag count
    /// other than the neighbour count or a non-finite lag.
    pub fn set_lagged_coupling(
        &mut self,
        gamma: T,
        neighbours: &[u8],
        lags: &[T],
        estimator: Estimator,
    ) -> Result<()> {
        if lags.len() != neighbours.len() {
            return Err(config("lags", "needs one lag per neighbour"));
        }
        if lags.iter().any(|l| !num_traits::Float::is_finite(*l)) {
            return Err(config("lags", "must be finite"));
        }
        let pi = <T as num_traits::FloatConst>::PI();
        let mut shifts = [zero::<T>(); NB];
        for (s, &l) in shifts.iter_mut().zip(lags) {
            *s = pi - l;
        }
        self.couple(gamma, neighbours, &shifts[..lags.len().min(NB)], estimator)
    }

    /// The desired lags chi_ij of the neighbours, in the order of
    /// [`neighbours`](Self::neighbours) (pi each after
    /// [`set_coupling`](Self::set_coupling)); returns how many are in `out`.
    pub fn lags(&self, out: &mut [T; NB]) -> usize {
        self.neighbours.lags(out)
    }

    fn couple(
        &mut self,
        gamma: T,
        neighbours: &[u8],
        shifts: &[T],
        estimator: Estimator,
    ) -> Result<()> {
        if neighbours.len() > NB {
            return Err(FishError::TooManyNeighbours {
                max: NB,
                got: neighbours.len(),
            });
        }
        if neighbours
            .iter()
            .any(|&a| a == self.cfg.id || a == self.cfg.host || a == BROADCAST)
        {
            return Err(config(
                "neighbours",
                "an address equals the fish's own, its host's or 255",
            ));
        }
        for (i, a) in neighbours.iter().enumerate() {
            if neighbours[..i].contains(a) {
                return Err(config("neighbours", "an address is listed twice"));
            }
        }
        let omega = <T as num_traits::FloatConst>::TAU() * self.cmd_nu;
        let law = PhaseLaw::new(omega, gamma)?;
        self.neighbours.set(neighbours, shifts);
        self.coupling = Some(Coupling { law, estimator });
        Ok(())
    }

    /// Switches the formation coupling off (the neighbour list is kept).
    pub fn clear_coupling(&mut self) {
        self.coupling = None;
        self.last_correction = zero();
        self.neighbours_heard = 0;
    }

    /// The neighbours' addresses; returns how many are in `out`.
    pub fn neighbours(&self, out: &mut [u8; NB]) -> usize {
        self.neighbours.addrs(out)
    }

    /// Sets the battery voltage reported in heartbeats (V, 0 ..= 12.75).
    pub fn set_battery(&mut self, volts: T) -> Result<()> {
        let max = k::<T>(Voltage::MAX);
        if !(num_traits::Float::is_finite(volts) && volts >= zero() && volts <= max) {
            return Err(config("battery_v", "must be in [0, 12.75] V"));
        }
        self.cfg.battery_v = volts;
        self.battery = Voltage(steps_of(volts, Voltage::STEPS, 0, 255) as u8);
        Ok(())
    }

    /// The heading sensor input (an IMU or compass yaw, or the camera's
    /// heading), rad, counter-clockwise positive, any finite value (reduced
    /// to [-pi, pi) here): firmware passes it before each
    /// [`tick`](Self::tick), which uses the last reading given. A
    /// non-finite reading is refused (error, the previous reading stays).
    pub fn set_heading(&mut self, yaw: T) -> Result<()> {
        if !num_traits::Float::is_finite(yaw) {
            return Err(config("heading", "must be finite"));
        }
        self.yaw = wrap_pi(yaw);
        Ok(())
    }

    /// Switches the heading hold on (as a SET_HEADING with hold would):
    /// while the mode is swim the offset is X = sat(-k wrap(psi_ref - psi))
    /// from the heading sensor ([`set_heading`](Self::set_heading)), applied
    /// inside the CPG ([`LinearCpg::advance_steered`], the shifted offset
    /// target of eq. 3.6), instead of the last SET_GAIT's X; the gait's
    /// frequency stays. `target` (rad) is any finite heading (reduced to
    /// [-pi, pi)); `gain` k in (0, [`MAX_HEADING_GAIN`]]; `limit` (rad, the
    /// saturation of |X|) in (0, the transition layer's largest |X|]. The
    /// closed loop is stable for 0 < k kappa < 2 beta
    /// ([`shoal_cpg::feedback::HeadingLoop`]); checking k against the robot's kappa
    /// is the host's part. Errors: the values outside those ranges; the
    /// hold in force is then unchanged.
    pub fn set_heading_hold(&mut self, target: T, gain: T, limit: T) -> Result<()> {
        if !num_traits::Float::is_finite(target) {
            return Err(config("heading.target", "must be finite"));
        }
        if !(gain > zero() && gain <= k::<T>(MAX_HEADING_GAIN)) {
            return Err(config("heading.gain", "must be in (0, 50]"));
        }
        if !(limit > zero() && limit <= self.layer.max_direction()) {
            return Err(config(
                "heading.limit",
                "must be in (0, the transition layer's largest |X|]",
            ));
        }
        let one = k::<T>(1.0);
        let law = HeadingFeedback::new(gain, limit, [one, one, zero()])?;
        let was = self.heading;
        self.heading = Some(HeadingHold {
            target: wrap_pi(target),
            law,
        });
        if self.mode == Mode::Swim && self.regait() != AckResult::Accepted {
            self.heading = was;
            return Err(config(
                "heading",
                "the gait in force could not be re-commanded",
            ));
        }
        Ok(())
    }

    /// Switches the heading hold off: the last SET_GAIT's X is in force
    /// again (when swimming).
    pub fn clear_heading_hold(&mut self) {
        if self.heading.take().is_some() && self.mode == Mode::Swim {
            // The gait in force was accepted with this X, so this cannot fail.
            let _ = self.regait();
        }
        self.steer_x = zero();
    }

    /// Re-commands the gait in force (cmd_nu, cmd_x) through the transition
    /// layer, with the base offset 0 when the hold steers.
    fn regait(&mut self) -> AckResult {
        self.apply_gait(self.cmd_nu, self.cmd_x, self.heading.is_some())
    }

    /// Shifts every CPG phase by `delta` (rad, finite): initial conditions
    /// of an experiment (e.g. the formation's random start phases).
    pub fn shift_phases(&mut self, delta: T) -> Result<()> {
        let mut s: CpgState<T, 3> = self.cpg.state();
        for p in s.phi.iter_mut() {
            *p = *p + delta;
        }
        self.cpg.set_state(s)?;
        Ok(())
    }

    /// A snapshot of the controller.
    pub fn status(&self) -> Status<T> {
        let s = self.cpg.state();
        Status {
            t_us: self.steps * u64::from(self.cfg.control_period_us),
            mode: self.mode,
            cmd_nu: self.cmd_nu,
            cmd_x: self.cmd_x,
            nu: s.dphi[0] / <T as num_traits::FloatConst>::TAU(),
            phase: s.phi[0],
            theta: s.theta(),
            r: s.r,
            host_link_up: self.link.host_up,
            host_last_heard_us: self.link.host_heard.then_some(self.link.host_last_heard_us),
            coupling: self.last_correction,
            neighbours_heard: self.neighbours_heard,
            overruns: self.overruns,
            heading_hold: self.heading.is_some(),
            heading: self.yaw,
            heading_target: self.heading.map(|h| h.target).unwrap_or(zero()),
            heading_error: self
                .heading
                .map(|h| wrap_pi(h.target - self.yaw))
                .unwrap_or(zero()),
            steer_x: self.steer_x,
            link: self.link.stats,
            decoder: *self.decoder.stats(),
        }
    }

    /// Packets waiting for room in a transmit buffer.
    pub fn queued_packets(&self) -> usize {
        self.link.queued()
    }

    /// One control tick at the fish's clock `now_us` (monotone; an earlier
    /// value is taken as the last one): steps the CPG up to `now_us`,
    /// processes `rx` (received bytes, any chunking), runs the link's timers
    /// and writes whole frames into `tx` (frames that do not fit stay
    /// queued; [`shoal_link::MAX_WIRE`] bytes always hold one). Returns the
    /// joint angles and the bytes written. Never fails, never allocates.
    pub fn tick(&mut self, now_us: u64, rx: &[u8], tx: &mut [u8]) -> Tick<T> {
        let now = now_us.max(self.now_us);
        self.now_us = now;
        self.advance_to(now);
        for &b in rx {
            if let Some(Ok(p)) = self.decoder.push(b) {
                self.on_packet(p, now);
            }
        }
        self.schedule(now);
        let rx_errors = self.decoder.stats().errors();
        if self.link.poll(now, self.mode, self.battery, rx_errors) {
            self.enter_safe();
        }
        let tx_len = self.link.drain(tx);
        Tick {
            angles: self.cpg.theta(),
            tx_len,
        }
    }

    fn advance_to(&mut self, now: u64) {
        // Validated >= 100 µs; NonZero division has no panic path.
        let period = core::num::NonZeroU64::new(u64::from(self.cfg.control_period_us))
            .unwrap_or(core::num::NonZeroU64::MIN);
        let due = (now / period).saturating_sub(self.steps);
        let n = due.min(u64::from(MAX_STEPS_PER_TICK));
        // The heading hold steers while swimming, from the last sensor
        // reading (held over the tick's steps).
        let steer = match self.heading {
            Some(h) if self.mode == Mode::Swim => Some(h.law.shift(h.target - self.yaw)),
            _ => None,
        };
        self.steer_x = steer.map(|u| u[0]).unwrap_or(zero());
        for _ in 0..n {
            // The correction is held over the step (zero-order hold, as
            // shoal-cpg's step_corrected): own phase and neighbour
            // estimates both at the step's start.
            let t = self.steps * period.get();
            self.steps += 1;
            let correction = self.correction(t);
            match &steer {
                None => self.cpg.advance(self.dt, &[correction, zero(), zero()]),
                Some(u) => self
                    .cpg
                    .advance_steered(self.dt, &[correction, zero(), zero()], u),
            }
            // The getters read the CPG's own layout (`state()` would
            // convert all of it: ~100 instructions a call on the fish).
            let phi0 = self.cpg.phases()[0];
            if phi0 >= self.wrap_at || phi0 < zero() {
                self.cpg.wrap_phases();
            }
        }
        if due > n {
            self.overruns = self.overruns.wrapping_add(1);
            self.steps = now / period;
        }
    }

    /// Joint 1's phase-velocity correction for the step starting at `t_us`
    /// (eq. 4.9: u_i = gamma sum_j sin(phi_i1 - phi_j1) over the neighbours
    /// heard so far).
    fn correction(&mut self, t_us: u64) -> T {
        let Some(c) = self.coupling else {
            return zero();
        };
        let (ss, sc, m) = self.neighbours.sums(t_us, c.estimator);
        self.neighbours_heard = m as u8;
        let own = <T as shoal_formation::LawFloat>::sincos(self.cpg.phases()[0]);
        let u = c.law.coupling_from_sums([own.0, own.1], ss, sc);
        self.last_correction = u;
        u
    }

    fn schedule(&mut self, now: u64) {
        let fb = u64::from(self.cfg.feedback_period_us);
        if fb > 0 && now >= self.next_feedback_us {
            self.next_feedback_us = self
                .next_feedback_us
                .saturating_add(fb)
                .max(now.saturating_add(1));
            let host = self.cfg.host;
            let m = Message::Feedback(self.feedback(now));
            self.link.send(host, m, 0);
        }
        let ph = u64::from(self.cfg.phase_period_us);
        if ph > 0 && now >= self.next_phase_us {
            self.next_phase_us = self.next_phase_us.saturating_add(ph);
            if self.next_phase_us <= now {
                // Late: the next slot after now, keeping the TDMA offset.
                let off = u64::from(self.cfg.phase_offset_us);
                self.next_phase_us = (now.saturating_sub(off) / ph * ph)
                    .saturating_add(ph)
                    .saturating_add(off);
            }
            let raw = quantize16(phase16(self.cpg.phases()[0]), self.cfg.phase_bits);
            let nu = steps_of(self.cmd_nu, FreqCoarse::STEPS, 0, 255) as u8;
            let m = Message::Phase(Phase {
                phase: Phase16(raw),
                nu: FreqCoarse(nu),
            });
            self.link.send(BROADCAST, m, 0);
        }
    }

    fn feedback(&self, now: u64) -> Feedback {
        let th = self.cpg.theta();
        let angle =
            |v: T| Angle(steps_of(v, Angle::STEPS, i16::MIN.into(), i16::MAX.into()) as i16);
        let nu = self.cpg.phase_velocities()[0] / <T as num_traits::FloatConst>::TAU();
        Feedback {
            t_ms: (now / 1000) as u32,
            phase: Phase16(phase16(self.cpg.phases()[0])),
            nu: Freq(steps_of(nu, Freq::STEPS, 0, u16::MAX.into()) as u16),
            x: angle(self.cpg.offsets()[0]),
            theta: [angle(th[0]), angle(th[1]), angle(th[2])],
            mode: self.mode,
        }
    }

    fn on_packet(&mut self, p: Packet, now: u64) {
        match self.link.receive(p, now) {
            Incoming::Command(p) => {
                let result = self.apply(&p.message);
                self.link.ack(&p, result);
            }
            Incoming::Phase(p) => {
                if let Message::Phase(ph) = p.message {
                    let phase = from_raw::<T>(i32::from(ph.phase.0), 65536.0)
                        * <T as num_traits::FloatConst>::TAU();
                    let nu = from_raw::<T>(i32::from(ph.nu.0), FreqCoarse::STEPS);
                    let h = p.header;
                    if self
                        .neighbours
                        .receive(h.src, h.epoch, h.seq, phase, nu, now)
                    {
                        self.link.stats.phases = self.link.stats.phases.wrapping_add(1);
                    }
                }
            }
            Incoming::Done => {}
        }
    }

    /// Applies a command message; returns the ACK result.
    fn apply(&mut self, m: &Message) -> AckResult {
        match *m {
            Message::SetGait(g) => self.apply_gait_msg(g),
            Message::SetCpg(c) => self.apply_cpg_msg(&c),
            Message::SetHeading(h) => self.apply_heading_msg(h),
            Message::Stop => {
                self.heading = None;
                let r = self.apply_stop();
                self.mode = Mode::Idle;
                r
            }
            _ => AckResult::Unsupported,
        }
    }

    fn apply_gait_msg(&mut self, g: SetGait) -> AckResult {
        let nu = from_raw::<T>(i32::from(g.nu.0), Freq::STEPS);
        let x = from_raw::<T>(i32::from(g.x.0), Angle::STEPS);
        let r = self.apply_gait(nu, x, self.heading.is_some());
        if r == AckResult::Accepted {
            self.mode = Mode::Swim;
        }
        r
    }

    fn apply_heading_msg(&mut self, h: SetHeading) -> AckResult {
        if !h.hold {
            self.clear_heading_hold();
            return AckResult::Accepted;
        }
        let target = from_raw::<T>(i32::from(h.target.0), Angle::STEPS);
        let gain = from_raw::<T>(i32::from(h.gain.0), shoal_link::Gain::STEPS);
        let limit = from_raw::<T>(i32::from(h.limit.0), shoal_link::Amplitude::STEPS);
        match self.set_heading_hold(target, gain, limit) {
            Ok(()) => AckResult::Accepted,
            Err(_) => AckResult::Rejected,
        }
    }

    fn apply_cpg_msg(&mut self, c: &SetCpg) -> AckResult {
        let a = |v: u16| from_raw::<T>(i32::from(v), shoal_link::Amplitude::STEPS);
        let g = |v: Angle| from_raw::<T>(i32::from(v.0), Angle::STEPS);
        let nu = from_raw::<T>(i32::from(c.nu.0), Freq::STEPS);
        let cmd = Command::new(
            nu,
            [a(c.r[0].0), a(c.r[1].0), a(c.r[2].0)],
            [g(c.x[0]), g(c.x[1]), g(c.x[2])],
            &[g(c.bias[0]), g(c.bias[1])],
        );
        match cmd.map(|cmd| self.cpg.set_command(cmd)) {
            Ok(Ok(())) => {
                // SET_CPG sets every offset itself: it ends the hold.
                self.heading = None;
                self.steer_x = zero();
                self.cmd_nu = nu;
                self.cmd_x = g(c.x[0]);
                self.update_law_omega();
                self.mode = Mode::Swim;
                AckResult::Accepted
            }
            _ => AckResult::Rejected,
        }
    }

    /// Commands speed `nu` (Hz) and direction `x` (rad) through the
    /// transition layer (section 3.1.4) without the link, as a SET_GAIT
    /// would: for a pilot on the board itself or a test. `Rejected` when the
    /// layer refuses the values (outside the table or |X| too large); the
    /// mode becomes `Swim` when accepted.
    pub fn command_gait(&mut self, nu: T, x: T) -> AckResult {
        let r = self.apply_gait(nu, x, self.heading.is_some());
        if r == AckResult::Accepted {
            self.mode = Mode::Swim;
        }
        r
    }

    /// Stops undulating (as a STOP frame would) and goes idle; a STOP also
    /// ends the heading hold.
    pub fn command_stop(&mut self) -> AckResult {
        self.heading = None;
        let r = self.apply_stop();
        self.mode = Mode::Idle;
        r
    }

    /// Commands (nu, x) through the transition layer; `steered` (the
    /// heading hold set, and the gait is the host's, not the safe one): the
    /// CPG gets offset 0 and the hold steers on top, x is kept as the X in
    /// force when the hold goes off.
    fn apply_gait(&mut self, nu: T, x: T, steered: bool) -> AckResult {
        let cmd = self.layer.command(nu, x).and_then(|c| {
            if steered {
                self.layer.command(nu, zero())
            } else {
                Ok(c)
            }
        });
        match cmd.map(|c| self.cpg.set_command(c)) {
            Ok(Ok(())) => {
                self.cmd_nu = nu;
                self.cmd_x = x;
                self.update_law_omega();
                AckResult::Accepted
            }
            _ => AckResult::Rejected,
        }
    }

    fn apply_stop(&mut self) -> AckResult {
        self.steer_x = zero();
        match idle_command(&self.layer).map(|c| self.cpg.set_command(c)) {
            Ok(Ok(())) => {
                self.cmd_nu = self.layer.table().range().0;
                self.cmd_x = zero();
                AckResult::Accepted
            }
            _ => AckResult::Rejected,
        }
    }

    /// Keeps the law's omega at the commanded frequency (the coupling term
    /// itself does not depend on omega; it is kept for the record).
    fn update_law_omega(&mut self) {
        if let Some(c) = self.coupling.as_mut() {
            let omega = <T as num_traits::FloatConst>::TAU() * self.cmd_nu;
            if let Ok(l) = PhaseLaw::new(omega, c.law.gamma()) {
                c.law = l;
            }
        }
    }

    fn enter_safe(&mut self) {
        // The safe state holds the configured safe gait with its own X (or
        // stops): the hold, kept, steers again after the host's next
        // accepted SET_GAIT.
        let ok = match self.cfg.safe {
            SafeAction::Stop => false,
            SafeAction::Gait { nu, x } => self.apply_gait(nu, x, false) == AckResult::Accepted,
        };
        if !ok {
            self.apply_stop();
        }
        self.mode = Mode::Safe;
    }
}

/// The idle command: the table's lowest frequency, its biases, zero
/// amplitudes and offsets (amplitudes decay at the CPG's own rate, eq. 3.5,
/// instead of jumping).
fn idle_command<T: FishFloat, const ROWS: usize>(
    layer: &TransitionLayer<T, ROWS>,
) -> Result<Command<T, 3>> {
    let lo = layer.table().range().0;
    Ok(layer.command(lo, zero())?.with_amplitudes([zero(); 3])?)
}

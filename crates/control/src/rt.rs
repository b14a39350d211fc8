//! The fixed-rate real-time loop: camera frames in, controller, commands
//! out over the radio, with deadlines, timing statistics, a pose time-out
//! and an orderly stop (`docs/control.md`, "Real-time loop, pose feed and
//! radio").
//!
//! Cycles come every `period` (default 40 ms, the camera's 25 Hz). Until
//! the scheduled start `s_k` the loop receives frames (time-stamping their
//! arrival); at `s_k` it starts the cycle (jitter = actual start − `s_k`),
//! and if no new frame is held it waits for one until the frame deadline
//! `s_k + frame_deadline` (default 32 ms). The schedule ([`Schedule`]) is
//! either fixed, `s_k = s_0 + k * period`, or (the default) locked to the
//! camera: each cycle's frame arrival `a_k` moves the next start by
//! `gain * ((a_k - s_k) - lead)`, so the frames come `lead` after the
//! cycle's start, while the loop already waits for them, instead of
//! waiting in the queue for up to a period when the camera's phase is just
//! before the loop's. With the newest frame
//! it services the radio, calls [`Controller::step`] and hands the
//! commands to the radio (latency = commands handed over − frame arrival).
//! Then it services the radio again and logs. A cycle that ends after
//! `s_k + period` is an overrun; the next cycle then starts at once, and
//! slots that have passed entirely are skipped (counted as missed), never
//! caught up in a burst.
//!
//! No frame for `pose_timeout` (default 0.5 s) sends STOP to every fish
//! (and keeps asking every cycle, deduplicated, until frames come back).
//! On the stop flag, [`Progress::Done`] or the end of a replay the loop
//! calls [`Radio::stop_all`] (acknowledged, retried) and closes the log.
//!
//! Time comes from a [`Clock`]: [`RealClock`] on hardware, [`ManualClock`]
//! in simulated time, where waiting advances the clock; the loop body,
//! [`RtLoop::cycle`], is the same for both.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use schemars::JsonSchema;
use serde::Serialize;

use crate::log::ControlLog;
use crate::poses::{PoseSource, PoseStats};
use crate::radio::{FishLinkState, Radio, StopReport};
use crate::stats::{DEFAULT_CAPACITY, Samples, StatSummary};
use crate::types::{Addressed, Command, Controller, Frame, Progress};

/// Errors of the real-time I/O layer: pose sources, radios, the log and
/// the loop's settings.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ControlIoError {
    /// A setting is invalid.
    #[error("invalid {field}: {message}")]
    Config {
        /// The setting.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The pose feed's address could not be bound.
    #[error("cannot bind the pose feed to {addr}: {source}")]
    Bind {
        /// The address given.
        addr: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A device (a radio port) could not be opened.
    #[error("cannot open {what} {path}: {message}")]
    Open {
        /// What it is.
        what: &'static str,
        /// Its path.
        path: String,
        /// Why.
        message: String,
    },
    /// An I/O error of a pose source.
    #[error("{what}: {source}")]
    Io {
        /// What failed.
        what: &'static str,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A replay file could not be read.
    #[error("cannot replay {path}: {message}")]
    Replay {
        /// The file.
        path: String,
        /// Why.
        message: String,
    },
    /// The radio link failed (a transport error, a session setting).
    #[error("radio: {0}")]
    Link(#[from] shoal_link::Error),
    /// Writing the MCAP log failed.
    #[error("log: {0}")]
    Log(String),
}

impl ControlIoError {
    pub(crate) fn config(field: &'static str, message: String) -> Self {
        ControlIoError::Config { field, message }
    }
}

/// `Instant::now() + timeout`, saturating at a year for absurd time-outs
/// (adding to an `Instant` past its range would panic).
pub(crate) fn deadline_after(timeout: Duration) -> Instant {
    let now = Instant::now();
    now.checked_add(timeout.min(Duration::from_secs(365 * 86_400)))
        .unwrap_or(now)
}

/// The loop's time: a monotonic clock since an origin, and a way to wait.
pub trait Clock: Send + Sync {
    /// Time since the clock's origin.
    fn now(&self) -> Duration;
    /// Returns once [`Clock::now`] is at least `t` (a manual clock jumps).
    fn sleep_until(&self, t: Duration);
}

impl<C: Clock + ?Sized> Clock for Arc<C> {
    fn now(&self) -> Duration {
        (**self).now()
    }
    fn sleep_until(&self, t: Duration) {
        (**self).sleep_until(t)
    }
}

impl<C: Clock + ?Sized> Clock for &C {
    fn now(&self) -> Duration {
        (**self).now()
    }
    fn sleep_until(&self, t: Duration) {
        (**self).sleep_until(t)
    }
}

/// Wall-clock time ([`Instant`]) since the clock was made.
#[derive(Debug, Clone, Copy)]
pub struct RealClock {
    origin: Instant,
}

impl RealClock {
    /// A clock whose origin is now.
    pub fn new() -> Self {
        RealClock {
            origin: Instant::now(),
        }
    }
}

impl Default for RealClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for RealClock {
    fn now(&self) -> Duration {
        self.origin.elapsed()
    }
    fn sleep_until(&self, t: Duration) {
        let now = self.now();
        if t > now {
            std::thread::sleep(t - now);
        }
    }
}

/// Simulated time, shared by its clones: whoever waits advances it (a
/// simulator, a replay, a test's scripted pose source); it never moves on
/// its own. Nanosecond resolution.
#[derive(Debug, Clone, Default)]
pub struct ManualClock {
    ns: Arc<AtomicU64>,
}

impl ManualClock {
    /// A clock at time zero.
    pub fn new() -> Self {
        Self::default()
    }

    /// Moves the clock forward by `d`.
    pub fn advance(&self, d: Duration) {
        let d = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        // Saturating: a clock never wraps around.
        let _ = self
            .ns
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |v| {
                Some(v.saturating_add(d))
            });
    }

    /// Moves the clock to `t` if that is later than now (never backwards).
    pub fn advance_to(&self, t: Duration) {
        let t = u64::try_from(t.as_nanos()).unwrap_or(u64::MAX);
        self.ns.fetch_max(t, Ordering::SeqCst);
    }
}

impl Clock for ManualClock {
    fn now(&self) -> Duration {
        Duration::from_nanos(self.ns.load(Ordering::SeqCst))
    }
    fn sleep_until(&self, t: Duration) {
        self.advance_to(t);
    }
}

/// How the loop places its cycles in time (module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Schedule {
    /// `s_k = s_0 + k * period`, whatever the camera's phase.
    Fixed,
    /// The next start follows the camera: after a cycle whose frame arrived
    /// at `a` (scheduled start `s`), the next start is
    /// `s + period + gain * ((a - s) - lead)`, the correction clamped to
    /// half a period. Cycles without a frame, and overruns, keep the plain
    /// period.
    FrameLocked {
        /// Where in the cycle the frames should arrive, after its start,
        /// `< frame_deadline` (default a quarter of the period: 10 ms at 25
        /// Hz, room for a camera that is early by that much).
        lead: Duration,
        /// Fraction of the phase error corrected per cycle, (0, 1] (default
        /// 0.5: an error halves every cycle, and a single late frame moves
        /// the schedule by half its lateness only).
        gain: f64,
    },
}

impl Schedule {
    /// The default lock for cycles of `period`.
    pub fn frame_locked(period: Duration) -> Self {
        Schedule::FrameLocked {
            lead: period / 4,
            gain: 0.5,
        }
    }
}

/// Settings of the loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopConfig {
    /// Cycle period (default 40 ms: 25 Hz).
    pub period: Duration,
    /// Fixed, or locked to the camera's frames (default: locked, lead a
    /// quarter of the period, gain 0.5).
    pub schedule: Schedule,
    /// How long after its start a cycle waits for a new frame, < period
    /// (default 80 % of the period: 32 ms, leaving 8 ms for the controller
    /// and the radio).
    pub frame_deadline: Duration,
    /// No frame for this long stops every fish (default 0.5 s).
    pub pose_timeout: Duration,
    /// How long [`Radio::stop_all`] may wait for the acknowledgements at the
    /// end (default 2 s: the session's 4 tries take 1.2 s).
    pub stop_timeout: Duration,
    /// Per-fish link state is logged this often (default 1 s).
    pub link_state_every: Duration,
    /// End after this many cycles (`None`: no limit).
    pub max_cycles: Option<u64>,
    /// End after this much loop time (`None`: no limit).
    pub max_duration: Option<Duration>,
    /// Samples kept per timing statistic (default 15 000).
    pub stats_capacity: usize,
}

impl Default for LoopConfig {
    fn default() -> Self {
        LoopConfig {
            period: Duration::from_millis(40),
            schedule: Schedule::frame_locked(Duration::from_millis(40)),
            frame_deadline: Duration::from_millis(32),
            pose_timeout: Duration::from_millis(500),
            stop_timeout: Duration::from_secs(2),
            link_state_every: Duration::from_secs(1),
            max_cycles: None,
            max_duration: None,
            stats_capacity: DEFAULT_CAPACITY,
        }
    }
}

impl LoopConfig {
    /// Defaults at `hz` cycles per second (frame deadline at 80 % of the
    /// period).
    pub fn at_rate(hz: f64) -> Result<Self, ControlIoError> {
        if !(hz.is_finite() && (0.1..=1000.0).contains(&hz)) {
            return Err(ControlIoError::config(
                "rate",
                format!("must be in [0.1, 1000] Hz, not {hz}"),
            ));
        }
        let period = Duration::from_secs_f64(1.0 / hz);
        Ok(LoopConfig {
            period,
            schedule: Schedule::frame_locked(period),
            frame_deadline: period.mul_f64(0.8),
            ..Default::default()
        })
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), ControlIoError> {
        if self.period < Duration::from_millis(1) || self.period > Duration::from_secs(10) {
            return Err(ControlIoError::config(
                "period",
                format!("must be in [1 ms, 10 s], not {:?}", self.period),
            ));
        }
        if self.frame_deadline >= self.period {
            return Err(ControlIoError::config(
                "frame_deadline",
                format!(
                    "{:?} must be shorter than the period {:?}",
                    self.frame_deadline, self.period
                ),
            ));
        }
        if self.pose_timeout < self.period {
            return Err(ControlIoError::config(
                "pose_timeout",
                format!(
                    "{:?} must be at least the period {:?}",
                    self.pose_timeout, self.period
                ),
            ));
        }
        if let Schedule::FrameLocked { lead, gain } = self.schedule {
            if lead >= self.frame_deadline {
                return Err(ControlIoError::config(
                    "schedule.lead",
                    format!(
                        "{lead:?} must be shorter than the frame deadline {:?}",
                        self.frame_deadline
                    ),
                ));
            }
            if !(gain.is_finite() && gain > 0.0 && gain <= 1.0) {
                return Err(ControlIoError::config(
                    "schedule.gain",
                    format!("must be in (0, 1], not {gain}"),
                ));
            }
        }
        if self.stats_capacity == 0 {
            return Err(ControlIoError::config(
                "stats_capacity",
                "must be > 0".into(),
            ));
        }
        Ok(())
    }
}

/// The timing of one cycle (logged on `/control/timing`). Times are µs on
/// the loop's clock.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, JsonSchema)]
pub struct CycleTiming {
    /// Cycle number from 0.
    pub cycle: u64,
    /// Scheduled start.
    pub scheduled_us: u64,
    /// Actual start (at least the scheduled one).
    pub start_us: u64,
    /// Actual − scheduled start.
    pub jitter_us: u64,
    /// Scheduled start to the end of the cycle's work.
    pub cycle_us: u64,
    /// Frame arrival to commands handed to the radio, if a frame was
    /// processed.
    pub latency_us: Option<u64>,
    /// The controller's step, if it ran.
    pub controller_us: Option<u64>,
    /// Capture time of the processed frame.
    pub frame_t_us: Option<u64>,
    /// Frames received during the cycle (the newest is processed).
    pub frames: u32,
    /// Whether the cycle ended after the next scheduled start.
    pub overrun: bool,
    /// Scheduled starts skipped after this cycle.
    pub missed: u64,
    /// How far a frame-locked schedule moved the next start, µs (negative:
    /// earlier), if it did.
    pub phase_shift_us: Option<i64>,
}

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The stop flag was set (Ctrl-C, SIGTERM).
    Stopped,
    /// The controller returned [`Progress::Done`].
    Done,
    /// The pose source has no more frames (end of a replay).
    PosesEnded,
    /// [`LoopConfig::max_cycles`] reached.
    MaxCycles,
    /// [`LoopConfig::max_duration`] reached.
    MaxDuration,
    /// The pose source or the radio failed ([`run_with_clock`] returns the
    /// error; the log's report says this).
    Error,
}

/// What a run of the loop did.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct LoopReport {
    /// The controller's name.
    pub controller_name: &'static str,
    /// Why it ended.
    pub end: EndReason,
    /// Cycles run.
    pub cycles: u64,
    /// Frames processed (one per cycle at most).
    pub frames: u64,
    /// Frames received but replaced by a newer one before processing.
    pub frames_superseded: u64,
    /// Cycles without a new frame.
    pub cycles_without_frame: u64,
    /// Cycles that ended after the next scheduled start.
    pub overruns: u64,
    /// Scheduled starts skipped after overruns.
    pub missed_cycles: u64,
    /// Times the pose feed fell silent for the pose time-out.
    pub pose_timeouts: u64,
    /// Frame arrival to commands handed over (µs).
    pub latency: StatSummary,
    /// Cycle start lateness (µs).
    pub jitter: StatSummary,
    /// Scheduled start to the end of the cycle's work (µs).
    pub cycle_time: StatSummary,
    /// The controller's own cost per step (µs).
    pub controller_cost: StatSummary,
    /// Commands the controller emitted.
    pub commands: u64,
    /// Controller events.
    pub controller_events: u64,
    /// The final STOP of every fish.
    pub stop: Option<StopReport>,
    /// Why the final STOP failed, if it did.
    pub stop_error: Option<String>,
    /// The first log error, if logging failed (the loop goes on without it).
    pub log_error: Option<String>,
    /// The pose source's counters.
    pub poses: PoseStats,
    /// Per-fish link state at the end.
    pub link: Vec<FishLinkState>,
    /// Loop time from the first cycle to the end (s).
    pub duration_s: f64,
    /// The controller's summary.
    pub controller: serde_json::Value,
}

/// The loop's state between cycles; [`run`] drives it, and so can a
/// simulator that interleaves its own stepping with [`RtLoop::cycle`].
pub struct RtLoop {
    cfg: LoopConfig,
    origin: Duration,
    next_start: Duration,
    cycle: u64,
    fresh: Option<(Frame, Duration)>,
    frames_in_cycle: u32,
    last_arrival: Duration,
    pose_lost: bool,
    last_link_log: Option<Duration>,
    out: Vec<Addressed>,
    latency: Samples,
    jitter: Samples,
    cycle_time: Samples,
    controller_cost: Samples,
    frames: u64,
    frames_superseded: u64,
    cycles_without_frame: u64,
    overruns: u64,
    missed: u64,
    pose_timeouts: u64,
    commands: u64,
    controller_events: u64,
    log_error: Option<String>,
    last_timing: Option<CycleTiming>,
}

fn us(d: Duration) -> u64 {
    u64::try_from(d.as_micros()).unwrap_or(u64::MAX)
}

impl RtLoop {
    /// A loop whose first cycle starts at `clock.now()`.
    pub fn new<K: Clock + ?Sized>(cfg: LoopConfig, clock: &K) -> Result<Self, ControlIoError> {
        cfg.validate()?;
        let now = clock.now();
        let cap = cfg.stats_capacity;
        Ok(RtLoop {
            cfg,
            origin: now,
            next_start: now,
            cycle: 0,
            fresh: None,
            frames_in_cycle: 0,
            last_arrival: now,
            pose_lost: false,
            last_link_log: None,
            out: Vec::new(),
            latency: Samples::new(cap),
            jitter: Samples::new(cap),
            cycle_time: Samples::new(cap),
            controller_cost: Samples::new(cap),
            frames: 0,
            frames_superseded: 0,
            cycles_without_frame: 0,
            overruns: 0,
            missed: 0,
            pose_timeouts: 0,
            commands: 0,
            controller_events: 0,
            log_error: None,
            last_timing: None,
        })
    }

    /// The settings.
    pub fn config(&self) -> &LoopConfig {
        &self.cfg
    }

    /// The timing of the last cycle.
    pub fn last_timing(&self) -> Option<&CycleTiming> {
        self.last_timing.as_ref()
    }

    /// Whether the pose feed is currently timed out (fish told to stop).
    pub fn pose_lost(&self) -> bool {
        self.pose_lost
    }

    /// The scheduled start of the next cycle (loop clock).
    pub fn next_start(&self) -> Duration {
        self.next_start
    }

    fn logged(&mut self, r: Result<(), ControlIoError>) {
        if let Err(e) = r
            && self.log_error.is_none()
        {
            self.log_error = Some(e.to_string());
        }
    }

    fn take_frame(&mut self, f: Frame, at: Duration) {
        self.frames_in_cycle += 1;
        if self.fresh.replace((f, at)).is_some() {
            self.frames_superseded += 1;
        }
    }

    /// Takes what the source already holds (bounded: a flooding sender
    /// cannot hold the cycle), keeping the newest.
    fn drain<P: PoseSource + ?Sized, K: Clock + ?Sized>(
        &mut self,
        poses: &mut P,
        clock: &K,
    ) -> Result<(), ControlIoError> {
        for _ in 0..256 {
            match poses.next(Duration::ZERO)? {
                Some(f) => self.take_frame(f, clock.now()),
                None => break,
            }
        }
        Ok(())
    }

    /// Receives frames until `until`; with `first_only`, returns after the
    /// first one (and whatever else is already queued).
    fn receive_until<P: PoseSource + ?Sized, K: Clock + ?Sized>(
        &mut self,
        poses: &mut P,
        clock: &K,
        until: Duration,
        first_only: bool,
    ) -> Result<(), ControlIoError> {
        loop {
            let now = clock.now();
            match poses.next(until.saturating_sub(now))? {
                Some(f) => {
                    self.take_frame(f, clock.now());
                    if first_only {
                        return self.drain(poses, clock);
                    }
                    if clock.now() >= until {
                        return Ok(());
                    }
                }
                None => {
                    let now = clock.now();
                    if now >= until || poses.is_finished() {
                        return Ok(());
                    }
                    // A source that returned early: wait a little, never spin.
                    clock.sleep_until(until.min(now + Duration::from_millis(1)));
                }
            }
        }
    }

    /// Runs one cycle (see the module documentation). Returns why the loop
    /// should end, if it should; the caller then calls [`RtLoop::finish`].
    pub fn cycle<C, P, R, K>(
        &mut self,
        controller: &mut C,
        poses: &mut P,
        radio: &mut R,
        clock: &K,
        mut log: Option<&mut ControlLog>,
    ) -> Result<Option<EndReason>, ControlIoError>
    where
        C: Controller + ?Sized,
        P: PoseSource + ?Sized,
        R: Radio + ?Sized,
        K: Clock + ?Sized,
    {
        // After a log error the run goes on without the log (a full disk
        // must not stop the fish from being controlled); `finish` still
        // tries to close it.
        if self.log_error.is_some() {
            log = None;
        }
        let s = self.next_start;
        self.frames_in_cycle = 0;
        // Until the start: receive (and time-stamp) what arrives, then take
        // whatever is already queued (after an overrun, several frames).
        self.receive_until(poses, clock, s, false)?;
        self.drain(poses, clock)?;
        let start = clock.now().max(s);
        let jitter = start - s;
        // No new frame yet: wait for one until the frame deadline.
        if self.fresh.is_none() {
            self.receive_until(poses, clock, s + self.cfg.frame_deadline, true)?;
        }
        let mut end = None;
        let mut phase_error: Option<f64> = None;
        let mut timing = CycleTiming {
            cycle: self.cycle,
            scheduled_us: us(s.saturating_sub(self.origin)),
            start_us: us(start.saturating_sub(self.origin)),
            jitter_us: us(jitter),
            frames: self.frames_in_cycle,
            ..Default::default()
        };
        if let Some((frame, arrival)) = self.fresh.take() {
            self.last_arrival = arrival;
            if let Schedule::FrameLocked { lead, .. } = self.cfg.schedule {
                // Arrival relative to where it should be, s (negative:
                // the frame came before the cycle wanted it).
                phase_error = Some(arrival.as_secs_f64() - s.as_secs_f64() - lead.as_secs_f64());
            }
            if self.pose_lost {
                self.pose_lost = false;
                if let Some(l) = log.as_deref_mut() {
                    let r = l.loop_event(clock.now(), 2, "pose_resumed", "camera frames again");
                    self.logged(r);
                }
            }
            radio.poll(Duration::ZERO)?;
            let telemetry = radio.telemetry();
            self.out.clear();
            let t0 = clock.now();
            let progress = controller.step(&frame, &telemetry, &mut self.out);
            let t1 = clock.now();
            let report = radio.send(&self.out)?;
            let sent = clock.now();
            let latency = sent.saturating_sub(arrival);
            let cost = t1.saturating_sub(t0);
            self.latency.record(latency);
            self.controller_cost.record(cost);
            self.frames += 1;
            self.commands += self.out.len() as u64;
            timing.latency_us = Some(us(latency));
            timing.controller_us = Some(us(cost));
            timing.frame_t_us = Some(frame.t_us);
            let events = controller.take_events();
            self.controller_events += events.len() as u64;
            if let Some(l) = log.as_deref_mut() {
                let mut r = l.frame(sent, &frame);
                if r.is_ok() {
                    r = l.commands(sent, frame.t_us, &self.out, &report);
                }
                for e in &events {
                    if r.is_ok() {
                        r = l.controller_event(sent, e);
                    }
                }
                self.logged(r);
            }
            if progress == Progress::Done {
                end = Some(EndReason::Done);
            }
        } else {
            self.cycles_without_frame += 1;
        }
        // The pose time-out: every fish is told to stop, every cycle until
        // frames come back (deduplicated by the radio).
        let now = clock.now();
        if end.is_none() && now.saturating_sub(self.last_arrival) > self.cfg.pose_timeout {
            if !self.pose_lost {
                self.pose_lost = true;
                self.pose_timeouts += 1;
                if let Some(l) = log.as_deref_mut() {
                    let text = format!(
                        "no camera frame for {:.0} ms: stopping every fish",
                        now.saturating_sub(self.last_arrival).as_secs_f64() * 1e3
                    );
                    let r = l.loop_event(now, 3, "pose_timeout", &text);
                    self.logged(r);
                }
            }
            let stops: Vec<Addressed> = radio
                .fish()
                .iter()
                .map(|&fish| Addressed {
                    fish,
                    command: Command::Stop,
                })
                .collect();
            radio.send(&stops)?;
        }
        radio.poll(Duration::ZERO)?;
        let link_events = radio.take_events();
        let link_due = self
            .last_link_log
            .is_none_or(|t| now.saturating_sub(t) >= self.cfg.link_state_every);
        if let Some(l) = log.as_deref_mut() {
            let mut r = Ok(());
            for e in &link_events {
                if r.is_ok() {
                    r = l.link_event(now, e);
                }
            }
            if link_due && r.is_ok() {
                r = l.link_states(now, &radio.link_states());
            }
            self.logged(r);
        }
        if link_due {
            self.last_link_log = Some(now);
        }
        if end.is_none() && self.fresh.is_none() && poses.is_finished() {
            end = Some(EndReason::PosesEnded);
        }
        let done = clock.now();
        let cycle = done.saturating_sub(s);
        self.jitter.record(jitter);
        self.cycle_time.record(cycle);
        timing.cycle_us = us(cycle);
        let mut next = s + self.cfg.period;
        if done > next {
            self.overruns += 1;
            timing.overrun = true;
            let p = self.cfg.period.as_nanos();
            let skip = (done - next).as_nanos() / p;
            let skip = u64::try_from(skip).unwrap_or(u64::MAX);
            next += self
                .cfg
                .period
                .saturating_mul(u32::try_from(skip).unwrap_or(u32::MAX));
            self.missed += skip;
            timing.missed = skip;
        }
        if !timing.overrun
            && let (Schedule::FrameLocked { gain, .. }, Some(e)) = (self.cfg.schedule, phase_error)
        {
            let half = self.cfg.period.as_secs_f64() / 2.0;
            let shift = (gain * e).clamp(-half, half);
            timing.phase_shift_us = Some((shift * 1e6).round() as i64);
            let moved = if shift >= 0.0 {
                next + Duration::from_secs_f64(shift)
            } else {
                next.saturating_sub(Duration::from_secs_f64(-shift))
            };
            // Never into the past of this cycle's end.
            next = moved.max(done);
        }
        self.next_start = next;
        if let Some(l) = log {
            let r = l.timing(done, &timing);
            self.logged(r);
        }
        self.last_timing = Some(timing);
        self.cycle += 1;
        if end.is_none()
            && let Some(m) = self.cfg.max_cycles
            && self.cycle >= m
        {
            end = Some(EndReason::MaxCycles);
        }
        if end.is_none()
            && let Some(m) = self.cfg.max_duration
            && done.saturating_sub(self.origin) >= m
        {
            end = Some(EndReason::MaxDuration);
        }
        Ok(end)
    }

    /// Ends the run: STOP to every fish (acknowledged, retried, up to
    /// [`LoopConfig::stop_timeout`]), the last events, the report (also
    /// logged on `/control/report`), and the log closed.
    pub fn finish<C, P, R, K>(
        mut self,
        end: EndReason,
        controller: &mut C,
        poses: &P,
        radio: &mut R,
        clock: &K,
        mut log: Option<&mut ControlLog>,
    ) -> LoopReport
    where
        C: Controller + ?Sized,
        P: PoseSource + ?Sized,
        R: Radio + ?Sized,
        K: Clock + ?Sized,
    {
        let t = clock.now();
        if let Some(l) = log.as_deref_mut() {
            let text = format!("{end:?}: stopping every fish");
            let r = l.loop_event(t, 2, "stop", &text);
            self.logged(r);
        }
        let (stop, stop_error) = match radio.stop_all(self.cfg.stop_timeout) {
            Ok(r) => (Some(r), None),
            Err(e) => (None, Some(e.to_string())),
        };
        let t = clock.now();
        let link_events = radio.take_events();
        let events = controller.take_events();
        self.controller_events += events.len() as u64;
        let link = radio.link_states();
        if let Some(l) = log.as_deref_mut() {
            let mut r = Ok(());
            for e in &link_events {
                if r.is_ok() {
                    r = l.link_event(t, e);
                }
            }
            for e in &events {
                if r.is_ok() {
                    r = l.controller_event(t, e);
                }
            }
            if r.is_ok() {
                r = l.link_states(t, &link);
            }
            if r.is_ok()
                && let Some(s) = &stop
            {
                let level = if s.all_acknowledged() { 2 } else { 4 };
                let text = format!(
                    "STOP acknowledged by {:?}, not by {:?}",
                    s.acknowledged, s.unacknowledged
                );
                r = l.loop_event(t, level, "stopped", &text);
            }
            self.logged(r);
        }
        let mut report = LoopReport {
            controller_name: controller.name(),
            end,
            cycles: self.cycle,
            frames: self.frames,
            frames_superseded: self.frames_superseded,
            cycles_without_frame: self.cycles_without_frame,
            overruns: self.overruns,
            missed_cycles: self.missed,
            pose_timeouts: self.pose_timeouts,
            latency: self.latency.summary(),
            jitter: self.jitter.summary(),
            cycle_time: self.cycle_time.summary(),
            controller_cost: self.controller_cost.summary(),
            commands: self.commands,
            controller_events: self.controller_events,
            stop,
            stop_error,
            log_error: None,
            poses: poses.stats(),
            link,
            duration_s: t.saturating_sub(self.origin).as_secs_f64(),
            controller: controller.summary(),
        };
        if let Some(l) = log {
            let mut r = Ok(());
            if self.log_error.is_none() {
                r = l.report(t, &report);
            }
            let closed = l.finish();
            self.logged(r);
            self.logged(closed);
        }
        report.log_error = self.log_error;
        report
    }
}

/// Runs `controller` against `poses` and `radio` on the wall clock until
/// `stop` is set (Ctrl-C, SIGTERM), the controller is done, the poses end
/// or a configured limit is reached; then stops every fish and closes the
/// log. See [`run_with_clock`].
pub fn run<C, P, R>(
    controller: &mut C,
    poses: &mut P,
    radio: &mut R,
    config: &LoopConfig,
    log: Option<&mut ControlLog>,
    stop: &AtomicBool,
) -> Result<LoopReport, ControlIoError>
where
    C: Controller + ?Sized,
    P: PoseSource + ?Sized,
    R: Radio + ?Sized,
{
    run_with_clock(
        controller,
        poses,
        radio,
        &RealClock::new(),
        config,
        log,
        stop,
    )
}

/// [`run`] on any [`Clock`]. An error of the pose source or the radio ends
/// the loop: every fish is still sent STOP and the log closed before the
/// error is returned.
pub fn run_with_clock<C, P, R, K>(
    controller: &mut C,
    poses: &mut P,
    radio: &mut R,
    clock: &K,
    config: &LoopConfig,
    mut log: Option<&mut ControlLog>,
    stop: &AtomicBool,
) -> Result<LoopReport, ControlIoError>
where
    C: Controller + ?Sized,
    P: PoseSource + ?Sized,
    R: Radio + ?Sized,
    K: Clock + ?Sized,
{
    let mut lp = RtLoop::new(config.clone(), clock)?;
    let end = loop {
        if stop.load(Ordering::SeqCst) {
            break Ok(EndReason::Stopped);
        }
        match lp.cycle(controller, poses, radio, clock, log.as_deref_mut()) {
            Ok(Some(e)) => break Ok(e),
            Ok(None) => {}
            Err(e) => break Err(e),
        }
    };
    match end {
        Ok(e) => Ok(lp.finish(e, controller, poses, radio, clock, log)),
        Err(err) => {
            if let Some(l) = &mut log {
                let _ = l.loop_event(clock.now(), 4, "error", &err.to_string());
            }
            let _ = lp.finish(EndReason::Error, controller, poses, radio, clock, log);
            Err(err)
        }
    }
}

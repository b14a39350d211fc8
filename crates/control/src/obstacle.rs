//! The obstacle-removal task of chapter 6 (sections 6.1-6.3), the host part
//! on camera observations only (the simulator's obstacle runs,
//! `shoal_sim2d::run`, drive it too, resetting the tank between tasks).
//!
//! # One task
//!
//! * **Start.** A task begins at the first frame after the controller is
//!   created, after [`ObstacleTask::next_task`], or after the return to the
//!   start poses (`return_to_start`), as soon as the camera sees the
//!   obstacle (event `task_start`; `waiting_obstacle` until then). Its
//!   observed pose then is the task's start pose; t counts from that frame.
//! * **Roles** (section 6.2.1, shoal-games' [`ObstacleFish`]): every fish
//!   draws its decision time t_D ~ Exp(mean 1/s_i), in units of
//!   `decision_time_unit` seconds (default 0.04 s, one camera frame of the
//!   host's loop, as the simulator). At the first frame with t >= min t_D
//!   the fish with the smallest t_D is the initiator, and every other fish
//!   responds with [`ObstacleFish::role`] (follower with probability
//!   1 - s_i, else free rider) (events `initiator`, `follower`,
//!   `free_rider`). With `fixed_pushers = k` there is no game: k fish drawn
//!   at random push from t = 0 (Table 6.1's measurement).
//! * **Motion.** The initiator and the followers (C-players) are given
//!   slots across the obstacle's face in fish order: slot j of m at
//!   y = y_ob + `slot_span` L ((j + 1/2)/m - 1/2), L = `obstacle_length`.
//!   A C-player first steers ([`steer_to`], gain `steer_gain`, |X| <=
//!   `max_offset`) at `push_freq` to the approach point
//!   (x_face - `approach_distance`, y_slot), x_face = x_ob -
//!   `obstacle_thickness`/2, until it is within `approach_tolerance` in x
//!   and y, then to (x_face + `push_through`, y_slot) (it pushes along +x).
//!   Undecided fish and free riders are sent STOP.
//! * **End.** Success when the OBSERVED obstacle has moved at least
//!   `success_displacement` along +x from the task's start pose (event
//!   `success`); failure at t >= `time_limit` (event `timeout`). Then only
//!   the initiator updates its personality by eq. (6.4), s <- r lambda +
//!   s (1 - lambda), r = 1 on success ([`ObstacleFish::after_task`]), every
//!   fish is sent STOP and the event `task_end` is reported.
//!
//! # Between tasks
//!
//! The fish must be back at their start poses and the obstacle in its gap.
//! Without `return_to_start` the controller waits (every fish stopped) for
//! the driver to call [`ObstacleTask::next_task`] after repositioning (a
//! human in the pool, the simulator's reset in the tank). With
//! `return_to_start` it drives the fish to their `[[fish]] start` poses
//! with [`GoTo`] (`return_law`), then waits until the camera sees the
//! obstacle back within `success_displacement` / 2 of the first task's
//! start pose, and begins the next task itself. A return that takes
//! longer than [`RETURN_TIMEOUT_S`] falls back to waiting for
//! `next_task` (event `return_failed`).
//!
//! # Random numbers
//!
//! Task k draws from [`crate::random::stream`]`(seed, k, 1)`, in the
//! simulator's order: first 3 normals per fish (the start-pose jitter the
//! simulator applies, exposed as [`ObstacleTask::start_jitter`]), then the
//! decision times in fish order, then (fixed pushers) the shuffle, then the
//! responses in fish order. So with the same seed and the same fish the
//! roles equal `shoal_sim2d`'s run task by task.

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::Rng;
use serde::{Deserialize, Serialize};
use shoal_games::obstacle::agent::{ObstacleFish, Role, UpdateRate};

use crate::error::{ControlError, address, finite, frequency, in_range, positive_max};
use crate::goto::{GoTo, GoToLaw, GoToTarget};
use crate::random::{normal, stream};
use crate::steer::{MAX_X, is_lost, steer_to};
use crate::types::{Addressed, Command, Controller, Event, Frame, Pose, Progress, Telemetry};

/// Longest return to the start poses before the controller waits for
/// [`ObstacleTask::next_task`], s.
pub const RETURN_TIMEOUT_S: f64 = 120.0;
/// Largest group.
pub const MAX_FISH: usize = 32;

/// The parameters of [`ObstacleTask`] (scenario table
/// `[controller.obstacle]`); defaults are the thesis's experiment
/// (section 6.3.3) and the simulator's tank.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObstacleParams {
    /// Master seed of the tasks' random streams.
    pub seed: u64,
    /// Tasks in the evolution, 1..=10000 (100 in the experiments).
    pub tasks: usize,
    /// Time limit of one task, s, (0, 3600] (30 s, section 6.2.2).
    pub time_limit: f64,
    /// Strategy update rate lambda of eq. (6.4), (0, 1) (0.9).
    pub lambda: f64,
    /// Personality of a fish without `s` in `[[fish]]`, (0, 1] (0.5).
    pub initial_personality: f64,
    /// Frequency the C-players swim and push at, Hz, [0.5, 3].
    pub push_freq: f64,
    /// Seconds per unit of the decision time t_D, (0, 10] (0.04 s).
    pub decision_time_unit: f64,
    /// If set, every task has exactly this many pushers from t = 0 and no
    /// game (Table 6.1), at most the number of fish.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fixed_pushers: Option<usize>,
    /// Observed displacement along +x that counts as removed, m, (0, 10]
    /// (0.15 m).
    pub success_displacement: f64,
    /// The obstacle's length across the gap (y), m, (0, 10] (0.98).
    pub obstacle_length: f64,
    /// The obstacle's thickness along x, m, (0, 2] (0.08).
    pub obstacle_thickness: f64,
    /// Fraction of the length the slots spread over, [0, 1] (0.8).
    pub slot_span: f64,
    /// Distance of the approach point before the face, m, (0, 5] (0.35).
    pub approach_distance: f64,
    /// Box half-size around the approach point that starts the push, m,
    /// (0, 1] (0.12).
    pub approach_tolerance: f64,
    /// Distance beyond the face of the push point, m, (0, 10] (1.0).
    pub push_through: f64,
    /// Steering gain (X per rad), (0, 20] (1.5).
    pub steer_gain: f64,
    /// Largest |X|, rad, (0, 1] (1.0).
    pub max_offset: f64,
    /// Drive the fish back to their start poses between tasks (needs
    /// `start` for every `[[fish]]`).
    pub return_to_start: bool,
    /// The return's motion law (only with `return_to_start`; default
    /// [`GoToLaw::default`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub return_law: Option<GoToLaw>,
}

impl Default for ObstacleParams {
    fn default() -> Self {
        Self {
            seed: 1,
            tasks: 100,
            time_limit: 30.0,
            lambda: 0.9,
            initial_personality: 0.5,
            push_freq: 2.5,
            decision_time_unit: 0.04,
            fixed_pushers: None,
            success_displacement: 0.15,
            obstacle_length: 0.98,
            obstacle_thickness: 0.08,
            slot_span: 0.8,
            approach_distance: 0.35,
            approach_tolerance: 0.12,
            push_through: 1.0,
            steer_gain: 1.5,
            max_offset: 1.0,
            return_to_start: false,
            return_law: None,
        }
    }
}

/// One fish of the group: address, personality s (None: the parameters'
/// `initial_personality`) and start pose (needed by `return_to_start`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleMember {
    /// Link address.
    pub fish: u8,
    /// Personality s in (0, 1] (section 6.2.1).
    pub personality: Option<f64>,
    /// Start pose in the starting area.
    pub start: Option<Pose>,
}

impl ObstacleParams {
    /// Checks every value for the group `members` (`prefix`: the table's
    /// name in errors; the members are the scenario's `fish`).
    pub fn validate(&self, prefix: &str, members: &[ObstacleMember]) -> Result<(), ControlError> {
        let f = |n: &str| format!("{prefix}.{n}");
        if members.is_empty() || members.len() > MAX_FISH {
            return Err(ControlError::invalid(
                "fish",
                format!(
                    "the obstacle task needs 1..={MAX_FISH} fish, got {}",
                    members.len()
                ),
            ));
        }
        for (i, m) in members.iter().enumerate() {
            address(&format!("fish[{i}].address"), m.fish)?;
            if members[..i].iter().any(|o| o.fish == m.fish) {
                return Err(ControlError::invalid(
                    format!("fish[{i}].address"),
                    format!("fish {} appears twice", m.fish),
                ));
            }
            if let Some(s) = m.personality {
                ObstacleFish::new(s)
                    .map_err(|e| ControlError::invalid(format!("fish[{i}].s"), e))?;
            }
            if let Some(p) = m.start {
                finite(&format!("fish[{i}].start.x"), p.x)?;
                finite(&format!("fish[{i}].start.y"), p.y)?;
                finite(&format!("fish[{i}].start.heading"), p.heading)?;
            } else if self.return_to_start {
                return Err(ControlError::invalid(
                    format!("fish[{i}].start"),
                    "return_to_start needs a start pose for every fish",
                ));
            }
        }
        if !(1..=10_000).contains(&self.tasks) {
            return Err(ControlError::invalid(
                f("tasks"),
                format!("must be in 1..=10000, got {}", self.tasks),
            ));
        }
        positive_max(&f("time_limit"), self.time_limit, 3600.0)?;
        UpdateRate::new(self.lambda).map_err(|e| ControlError::invalid(f("lambda"), e))?;
        ObstacleFish::new(self.initial_personality)
            .map_err(|e| ControlError::invalid(f("initial_personality"), e))?;
        frequency(&f("push_freq"), self.push_freq)?;
        positive_max(&f("decision_time_unit"), self.decision_time_unit, 10.0)?;
        if let Some(k) = self.fixed_pushers
            && k > members.len()
        {
            return Err(ControlError::invalid(
                f("fixed_pushers"),
                format!(
                    "must be at most the number of fish ({}), got {k}",
                    members.len()
                ),
            ));
        }
        positive_max(&f("success_displacement"), self.success_displacement, 10.0)?;
        positive_max(&f("obstacle_length"), self.obstacle_length, 10.0)?;
        positive_max(&f("obstacle_thickness"), self.obstacle_thickness, 2.0)?;
        in_range(&f("slot_span"), self.slot_span, 0.0, 1.0)?;
        positive_max(&f("approach_distance"), self.approach_distance, 5.0)?;
        positive_max(&f("approach_tolerance"), self.approach_tolerance, 1.0)?;
        positive_max(&f("push_through"), self.push_through, 10.0)?;
        positive_max(&f("steer_gain"), self.steer_gain, 20.0)?;
        positive_max(&f("max_offset"), self.max_offset, MAX_X)?;
        match (&self.return_law, self.return_to_start) {
            (Some(_), false) => {
                return Err(ControlError::invalid(
                    f("return_law"),
                    "is read only with return_to_start = true",
                ));
            }
            (Some(l), true) => l.validate(&f("return_law"))?,
            (None, _) => {}
        }
        Ok(())
    }
}

/// A fish's role in one task (section 6.1.2), as reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskRole {
    /// Its decision time came first: it starts pushing (C-player).
    Initiator,
    /// Pushes after the initiator (C-player).
    Follower,
    /// Waits (D-player).
    FreeRider,
    /// No role yet (nobody initiated before the task ended).
    Undecided,
}

impl TaskRole {
    fn from_role(r: Option<Role>) -> Self {
        match r {
            Some(Role::Initiator) => TaskRole::Initiator,
            Some(Role::Follower) => TaskRole::Follower,
            Some(Role::FreeRider) => TaskRole::FreeRider,
            None => TaskRole::Undecided,
        }
    }
}

/// One fish in a task's record.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FishOutcome {
    /// Link address.
    pub fish: u8,
    /// Its role.
    pub role: TaskRole,
    /// Its personality after the task (eq. 6.4).
    pub s: f64,
}

/// The summary of one task (section 6.3.3: I_n, n_C, n_B, time).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskSummary {
    /// Task index, from 0.
    pub index: usize,
    /// The initiator's address (none with fixed pushers or if nobody
    /// initiated in time).
    pub initiator: Option<u8>,
    /// Number of C-players (initiator and followers).
    pub n_c: usize,
    /// Number of bold fish (s > 0.7) at the start of the task.
    pub n_b: usize,
    /// Whether the obstacle was removed within the time limit.
    pub success: bool,
    /// Task time, s (the time limit on failure).
    pub time_s: f64,
    /// Every fish's role and personality after the task.
    pub fish: Vec<FishOutcome>,
}

/// Where the controller is between and during tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskState {
    /// A task begins as soon as the obstacle is seen.
    Starting,
    /// A task is running.
    Running,
    /// Waiting for [`ObstacleTask::next_task`].
    AwaitingReset,
    /// Driving the fish back to their start poses.
    Returning,
    /// Every task is done.
    Finished,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Motion {
    Approach,
    Push,
}

#[derive(Debug, Clone)]
struct Member {
    fish: u8,
    agent: ObstacleFish,
    start: Option<Pose>,
    role: Option<Role>,
    decision_s: f64,
    motion: Motion,
    last_seen: Option<u64>,
}

/// The obstacle-removal task (module documentation).
#[derive(Debug, Clone)]
pub struct ObstacleTask {
    p: ObstacleParams,
    rate: UpdateRate,
    members: Vec<Member>,
    state: TaskState,
    task: usize,
    rng: Xoshiro256PlusPlus,
    jitter: Vec<[f64; 3]>,
    t0: u64,
    n_b: usize,
    initiator: Option<usize>,
    ob_start: Option<Pose>,
    ob_first: Option<Pose>,
    ob_last: Option<Pose>,
    goto: Option<GoTo>,
    return_t0: u64,
    waiting_noted: bool,
    records: Vec<TaskSummary>,
    events: Vec<Event>,
}

impl ObstacleTask {
    /// The controller for the group `members` (validated).
    pub fn new(params: &ObstacleParams, members: &[ObstacleMember]) -> Result<Self, ControlError> {
        params.validate("obstacle", members)?;
        let rate = UpdateRate::new(params.lambda)
            .map_err(|e| ControlError::invalid("obstacle.lambda", e))?;
        let mut ms = Vec::with_capacity(members.len());
        for (i, m) in members.iter().enumerate() {
            let s = m.personality.unwrap_or(params.initial_personality);
            let agent = ObstacleFish::new(s)
                .map_err(|e| ControlError::invalid(format!("fish[{i}].s"), e))?;
            ms.push(Member {
                fish: m.fish,
                agent,
                start: m.start,
                role: None,
                decision_s: f64::INFINITY,
                motion: Motion::Approach,
                last_seen: None,
            });
        }
        let mut c = Self {
            p: params.clone(),
            rate,
            members: ms,
            state: TaskState::Starting,
            task: 0,
            rng: stream(params.seed, 0, 1),
            jitter: Vec::new(),
            t0: 0,
            n_b: 0,
            initiator: None,
            ob_start: None,
            ob_first: None,
            ob_last: None,
            goto: None,
            return_t0: 0,
            waiting_noted: false,
            records: Vec::new(),
            events: Vec::new(),
        };
        c.prepare();
        Ok(c)
    }

    /// Where the controller is.
    pub fn state(&self) -> TaskState {
        self.state
    }

    /// Index of the current (or next) task.
    pub fn task_index(&self) -> usize {
        self.task
    }

    /// The finished tasks.
    pub fn tasks(&self) -> &[TaskSummary] {
        &self.records
    }

    /// (fish, personality s) now.
    pub fn personalities(&self) -> Vec<(u8, f64)> {
        self.members
            .iter()
            .map(|m| (m.fish, m.agent.personality()))
            .collect()
    }

    /// The start-pose jitter of the current task (or, between tasks, of
    /// the next one): three standard normals per fish, in fish order,
    /// drawn first from the task's stream; the simulator places fish i at
    /// its start pose plus (0.05 m, 0.03 m, 0.3 rad) times these. A driver
    /// reads it at `task_end`, places the fish, then calls
    /// [`Self::next_task`].
    pub fn start_jitter(&self) -> &[[f64; 3]] {
        &self.jitter
    }

    /// Begins the next task at the next frame, after the driver has put
    /// the fish back at their start poses and the obstacle in its gap.
    /// Accepted (true) while waiting for a reset or returning; ignored
    /// (false) while a task runs or when every task is done.
    pub fn next_task(&mut self) -> bool {
        match self.state {
            TaskState::AwaitingReset | TaskState::Returning => {
                self.goto = None;
                self.state = TaskState::Starting;
                self.waiting_noted = false;
                true
            }
            TaskState::Starting => true,
            TaskState::Running | TaskState::Finished => false,
        }
    }

    fn event(&mut self, t_us: u64, kind: &str, fish: Option<u8>, text: String) {
        self.events.push(Event {
            t_us,
            kind: kind.into(),
            fish,
            text,
        });
    }

    fn stop_all(&self, out: &mut Vec<Addressed>) {
        out.clear();
        out.extend(self.members.iter().map(|m| Addressed {
            fish: m.fish,
            command: Command::Stop,
        }));
    }

    /// Seeds the stream of task `self.task` and draws its start jitter.
    fn prepare(&mut self) {
        let n = self.members.len();
        let mut rng = stream(self.p.seed, self.task as u64, 1);
        self.jitter = (0..n)
            .map(|_| [normal(&mut rng), normal(&mut rng), normal(&mut rng)])
            .collect();
        self.rng = rng;
    }

    /// Begins task `self.task` at `now` with the obstacle at `ob`.
    fn begin(&mut self, now: u64, ob: Pose) {
        let n = self.members.len();
        let mut rng = self.rng.clone();
        self.n_b = self.members.iter().filter(|m| m.agent.is_bold()).count();
        for m in self.members.iter_mut() {
            m.role = None;
            m.motion = Motion::Approach;
            m.decision_s = m.agent.decision_time(&mut rng) * self.p.decision_time_unit;
        }
        if let Some(k) = self.p.fixed_pushers {
            let mut idx: Vec<usize> = (0..n).collect();
            for a in (1..n).rev() {
                let b = (rng.next_u64() % (a as u64 + 1)) as usize;
                idx.swap(a, b);
            }
            for (r, &i) in idx.iter().enumerate() {
                if let Some(m) = self.members.get_mut(i) {
                    m.role = Some(if r < k {
                        Role::Follower
                    } else {
                        Role::FreeRider
                    });
                }
            }
        }
        self.rng = rng;
        self.t0 = now;
        self.initiator = None;
        self.ob_start = Some(ob);
        self.ob_first.get_or_insert(ob);
        self.state = TaskState::Running;
        self.waiting_noted = false;
        let text = format!(
            "task {}: obstacle at ({:.3} m, {:.3} m), n_B = {}",
            self.task, ob.x, ob.y, self.n_b
        );
        self.event(now, "task_start", None, text);
    }

    /// The game's decisions at task time `t` (section 6.2.1).
    fn decide(&mut self, now: u64, t: f64) {
        if self.p.fixed_pushers.is_some() || self.initiator.is_some() {
            return;
        }
        let Some((first, td)) = self
            .members
            .iter()
            .enumerate()
            .map(|(i, m)| (i, m.decision_s))
            .min_by(|a, b| a.1.total_cmp(&b.1))
        else {
            return;
        };
        if t < td {
            return;
        }
        self.initiator = Some(first);
        let task = self.task;
        let mut new_events = Vec::new();
        for (i, m) in self.members.iter_mut().enumerate() {
            if i == first {
                m.role = Some(Role::Initiator);
                new_events.push((
                    "initiator",
                    m.fish,
                    format!("task {task}: fish {} initiates at {t:.2} s", m.fish),
                ));
            }
        }
        for (i, m) in self.members.iter_mut().enumerate() {
            if i == first {
                continue;
            }
            let r = m.agent.role(m.decision_s, Some(td), &mut self.rng);
            m.role = Some(r);
            let kind = if r == Role::Follower {
                "follower"
            } else {
                "free_rider"
            };
            new_events.push((kind, m.fish, format!("task {task}: fish {} {kind}", m.fish)));
        }
        for (k, f, text) in new_events {
            self.event(now, k, Some(f), text);
        }
    }

    /// The commands of a running task for this frame.
    fn motion(&mut self, frame: &Frame, out: &mut Vec<Addressed>) {
        let now = frame.t_us;
        let Some(ob) = self.ob_last.or(self.ob_start) else {
            self.stop_all(out);
            return;
        };
        let c_players: Vec<u8> = self
            .members
            .iter()
            .filter(|m| m.role.is_some_and(|r| r.is_cooperator()))
            .map(|m| m.fish)
            .collect();
        let m_c = c_players.len().max(1) as f64;
        let face = ob.x - self.p.obstacle_thickness / 2.0;
        let p = &self.p;
        for m in self.members.iter_mut() {
            let Some(obs) = frame.fish(m.fish) else {
                if m.last_seen.is_some() && is_lost(m.last_seen, now) {
                    out.push(Addressed {
                        fish: m.fish,
                        command: Command::Stop,
                    });
                }
                continue;
            };
            m.last_seen = Some(now);
            if !m.role.is_some_and(|r| r.is_cooperator()) {
                out.push(Addressed {
                    fish: m.fish,
                    command: Command::Stop,
                });
                continue;
            }
            let slot = c_players.iter().position(|&c| c == m.fish).unwrap_or(0);
            let sy = ob.y + p.slot_span * p.obstacle_length * ((slot as f64 + 0.5) / m_c - 0.5);
            let target = match m.motion {
                Motion::Approach => {
                    let a = [face - p.approach_distance, sy];
                    if (obs.pose.x - a[0]).abs() < p.approach_tolerance
                        && (obs.pose.y - a[1]).abs() < p.approach_tolerance
                    {
                        m.motion = Motion::Push;
                    }
                    a
                }
                Motion::Push => [face + p.push_through, sy],
            };
            let x = steer_to(&obs.pose, target, p.steer_gain, p.max_offset);
            out.push(Addressed {
                fish: m.fish,
                command: Command::Gait { nu: p.push_freq, x },
            });
        }
    }

    /// Ends the running task at `now`.
    fn end(&mut self, now: u64, success: bool, time_s: f64) {
        let n_c = self
            .members
            .iter()
            .filter(|m| m.role.is_some_and(|r| r.is_cooperator()))
            .count();
        let rate = self.rate;
        if let Some(m) = self.initiator.and_then(|i| self.members.get_mut(i)) {
            m.agent.after_task(Role::Initiator, success, rate);
        }
        let initiator = self
            .initiator
            .and_then(|i| self.members.get(i))
            .map(|m| m.fish);
        let task = self.task;
        self.event(
            now,
            if success { "success" } else { "timeout" },
            initiator,
            format!(
                "task {task}: {} with n_C = {n_c} after {time_s:.2} s",
                if success { "removed" } else { "failed" }
            ),
        );
        self.records.push(TaskSummary {
            index: task,
            initiator,
            n_c,
            n_b: self.n_b,
            success,
            time_s,
            fish: self
                .members
                .iter()
                .map(|m| FishOutcome {
                    fish: m.fish,
                    role: TaskRole::from_role(m.role),
                    s: m.agent.personality(),
                })
                .collect(),
        });
        self.task += 1;
        self.event(
            now,
            "task_end",
            None,
            format!("task {task} over; {} of {} done", self.task, self.p.tasks),
        );
        if self.task >= self.p.tasks {
            self.state = TaskState::Finished;
            return;
        }
        self.prepare();
        if self.p.return_to_start {
            let targets: Vec<GoToTarget> = self
                .members
                .iter()
                .filter_map(|m| {
                    m.start.map(|s| GoToTarget {
                        fish: m.fish,
                        x: s.x,
                        y: s.y,
                        heading: s.heading,
                    })
                })
                .collect();
            let law = self.p.return_law.clone().unwrap_or_default();
            match GoTo::with_targets(law, &targets, Some(RETURN_TIMEOUT_S)) {
                Ok(g) => {
                    self.goto = Some(g);
                    self.return_t0 = now;
                    self.state = TaskState::Returning;
                    self.event(now, "return", None, "back to the start poses".into());
                }
                Err(e) => {
                    self.state = TaskState::AwaitingReset;
                    self.event(now, "return_failed", None, e.to_string());
                }
            }
        } else {
            self.state = TaskState::AwaitingReset;
        }
    }

    /// Whether the observed obstacle is back in its gap.
    fn obstacle_back(&self, frame: &Frame) -> bool {
        match (frame.obstacle, self.ob_first) {
            (Some(o), Some(f)) => (o.x - f.x).hypot(o.y - f.y) <= self.p.success_displacement / 2.0,
            (Some(_), None) => true,
            (None, _) => false,
        }
    }
}

impl Controller for ObstacleTask {
    fn name(&self) -> &'static str {
        "obstacle"
    }

    fn step(&mut self, frame: &Frame, link: &Telemetry, out: &mut Vec<Addressed>) -> Progress {
        let now = frame.t_us;
        if let Some(o) = frame.obstacle {
            self.ob_last = Some(o);
        }
        if self.state == TaskState::Returning {
            let mut done = false;
            let mut failed = false;
            if let Some(g) = self.goto.as_mut() {
                let p = g.step(frame, link, out);
                let evs = g.take_events();
                self.events.extend(evs);
                if p == Progress::Done {
                    if g.all_done() {
                        done = true;
                    } else {
                        failed = true;
                    }
                }
            } else {
                failed = true;
            }
            if failed {
                self.goto = None;
                self.state = TaskState::AwaitingReset;
                self.event(
                    now,
                    "return_failed",
                    None,
                    format!(
                        "the fish did not reach their start poses in {RETURN_TIMEOUT_S} s: waiting for next_task"
                    ),
                );
                self.stop_all(out);
                return Progress::Running;
            }
            if !done {
                return Progress::Running;
            }
            if !self.obstacle_back(frame) {
                if !self.waiting_noted {
                    self.waiting_noted = true;
                    self.event(
                        now,
                        "waiting_obstacle",
                        None,
                        "the fish are back; waiting for the obstacle to be put back".into(),
                    );
                }
                self.stop_all(out);
                return Progress::Running;
            }
            self.goto = None;
            self.state = TaskState::Starting;
        }
        match self.state {
            TaskState::Finished => {
                self.stop_all(out);
                return Progress::Done;
            }
            TaskState::AwaitingReset => {
                self.stop_all(out);
                return Progress::Running;
            }
            TaskState::Starting => match frame.obstacle {
                Some(ob) => self.begin(now, ob),
                None => {
                    if !self.waiting_noted {
                        self.waiting_noted = true;
                        self.event(
                            now,
                            "waiting_obstacle",
                            None,
                            "the camera does not see the obstacle: the task waits".into(),
                        );
                    }
                    self.stop_all(out);
                    return Progress::Running;
                }
            },
            TaskState::Running | TaskState::Returning => {}
        }
        // A running task.
        let t = now.saturating_sub(self.t0) as f64 * 1e-6;
        self.decide(now, t);
        let moved = match (self.ob_last, self.ob_start) {
            (Some(o), Some(s)) => o.x - s.x,
            _ => 0.0,
        };
        if moved >= self.p.success_displacement {
            self.end(now, true, t);
        } else if t >= self.p.time_limit {
            self.end(now, false, self.p.time_limit);
        } else {
            self.motion(frame, out);
            return Progress::Running;
        }
        self.stop_all(out);
        if self.state == TaskState::Finished {
            Progress::Done
        } else {
            Progress::Running
        }
    }

    fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    fn summary(&self) -> serde_json::Value {
        let nt = self.records.len().max(1) as f64;
        let done = !self.records.is_empty();
        let mean = |f: &dyn Fn(&TaskSummary) -> f64| {
            done.then(|| self.records.iter().map(f).sum::<f64>() / nt)
        };
        serde_json::json!({
            "controller": "obstacle",
            "seed": self.p.seed,
            "state": self.state,
            "tasks_done": self.records.len(),
            "tasks_planned": self.p.tasks,
            "mean_n_c": mean(&|t| t.n_c as f64),
            "mean_n_b": mean(&|t| t.n_b as f64),
            "success_rate": mean(&|t| if t.success { 1.0 } else { 0.0 }),
            "mean_task_time_s": mean(&|t| t.time_s),
            "personalities": self
                .members
                .iter()
                .map(|m| serde_json::json!({"fish": m.fish, "s": m.agent.personality()}))
                .collect::<Vec<_>>(),
            "tasks": serde_json::to_value(&self.records).unwrap_or(serde_json::Value::Null),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Observation;

    fn members(n: u8) -> Vec<ObstacleMember> {
        (1..=n)
            .map(|a| ObstacleMember {
                fish: a,
                personality: None,
                start: Some(Pose {
                    x: 0.65,
                    y: 0.3 + 0.3 * f64::from(a),
                    heading: 0.0,
                }),
            })
            .collect()
    }

    fn frame(t_us: u64, ob_x: f64, fish: &[(u8, f64, f64)]) -> Frame {
        Frame {
            t_us,
            fish: fish
                .iter()
                .map(|&(f, x, y)| Observation {
                    fish: f,
                    pose: Pose { x, y, heading: 0.0 },
                    speed: 0.0,
                })
                .collect(),
            obstacle: Some(Pose {
                x: ob_x,
                y: 1.0,
                heading: 0.0,
            }),
        }
    }

    fn starts(n: u8) -> Vec<(u8, f64, f64)> {
        (1..=n)
            .map(|a| (a, 0.65, 0.3 + 0.3 * f64::from(a)))
            .collect()
    }

    /// The roles the simulator's loop draws for task k (its code, inline).
    fn sim_roles(seed: u64, task: u64, s: &[f64], unit: f64) -> (usize, Vec<Role>) {
        let mut rng = stream(seed, task, 1);
        for _ in 0..s.len() {
            normal(&mut rng);
            normal(&mut rng);
            normal(&mut rng);
        }
        let agents: Vec<ObstacleFish> = s.iter().map(|&x| ObstacleFish::new(x).unwrap()).collect();
        let decision: Vec<f64> = agents
            .iter()
            .map(|a| a.decision_time(&mut rng) * unit)
            .collect();
        let (first, &td) = decision
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        let mut roles = vec![Role::Initiator; s.len()];
        for i in 0..s.len() {
            if i != first {
                roles[i] = agents[i].role(decision[i], Some(td), &mut rng);
            }
        }
        (first, roles)
    }

    #[test]
    fn roles_match_the_simulators_draws() {
        let p = ObstacleParams {
            seed: 7,
            tasks: 20,
            ..ObstacleParams::default()
        };
        let mut c = ObstacleTask::new(&p, &members(5)).unwrap();
        let tel = Telemetry::default();
        let mut out = Vec::new();
        let mut t = 0u64;
        for task in 0..20u64 {
            // Run frames until every fish has a role, then declare success.
            let mut decided = false;
            for _ in 0..2000 {
                out.clear();
                c.step(&frame(t, 1.5, &starts(5)), &tel, &mut out);
                t += 40_000;
                if c.members.iter().all(|m| m.role.is_some()) {
                    decided = true;
                    break;
                }
            }
            assert!(decided, "task {task}: no initiator");
            let s: Vec<f64> = c.members.iter().map(|m| m.agent.personality()).collect();
            let (first, roles) = sim_roles(7, task, &s, p.decision_time_unit);
            let got: Vec<Role> = c.members.iter().map(|m| m.role.unwrap()).collect();
            assert_eq!(got, roles, "task {task}");
            assert_eq!(c.initiator, Some(first));
            // The obstacle moves 0.2 m: success, then the reset.
            out.clear();
            c.step(&frame(t, 1.7, &starts(5)), &tel, &mut out);
            t += 40_000;
            assert_eq!(
                c.state(),
                if task < 19 {
                    TaskState::AwaitingReset
                } else {
                    TaskState::Finished
                }
            );
            assert!(c.next_task() || task == 19);
        }
        assert_eq!(c.tasks().len(), 20);
        assert!(c.tasks().iter().all(|r| r.success));
        // Only initiators learn, and successes raise s (eq. 6.4).
        let n_init: Vec<u8> = c.tasks().iter().filter_map(|r| r.initiator).collect();
        for (f, s) in c.personalities() {
            if n_init.contains(&f) {
                assert!(s > 0.9, "fish {f}: {s}");
            } else {
                assert_eq!(s, 0.5);
            }
        }
    }

    #[test]
    fn success_is_the_observed_displacement_and_timeout_the_limit() {
        let p = ObstacleParams {
            tasks: 2,
            time_limit: 2.0,
            ..ObstacleParams::default()
        };
        let mut c = ObstacleTask::new(&p, &members(3)).unwrap();
        let tel = Telemetry::default();
        let mut out = Vec::new();
        // No obstacle seen: wait.
        let mut f0 = frame(0, 1.5, &starts(3));
        f0.obstacle = None;
        assert_eq!(c.step(&f0, &tel, &mut out), Progress::Running);
        assert_eq!(c.state(), TaskState::Starting);
        assert_eq!(c.take_events()[0].kind, "waiting_obstacle");
        assert!(out.iter().all(|a| a.command == Command::Stop) && out.len() == 3);
        // Task 0 starts at 1 s with the obstacle at x = 1.52.
        let t0 = 1_000_000;
        out.clear();
        c.step(&frame(t0, 1.52, &starts(3)), &tel, &mut out);
        assert_eq!(c.state(), TaskState::Running);
        assert_eq!(c.take_events()[0].kind, "task_start");
        // 0.14 m is not enough (from the task's start pose 1.52).
        out.clear();
        c.step(&frame(t0 + 1_000_000, 1.66, &starts(3)), &tel, &mut out);
        assert_eq!(c.state(), TaskState::Running);
        out.clear();
        c.step(&frame(t0 + 1_200_000, 1.68, &starts(3)), &tel, &mut out);
        assert_eq!(c.state(), TaskState::AwaitingReset);
        assert!(out.iter().all(|a| a.command == Command::Stop));
        let r = &c.tasks()[0];
        assert!(r.success);
        assert!((r.time_s - 1.2).abs() < 1e-9);
        let kinds: Vec<String> = c.take_events().into_iter().map(|e| e.kind).collect();
        assert!(
            kinds.contains(&"success".to_string()) && kinds.last().unwrap() == "task_end",
            "{kinds:?}"
        );
        // Waiting: STOP until next_task.
        out.clear();
        c.step(&frame(t0 + 5_000_000, 1.5, &starts(3)), &tel, &mut out);
        assert_eq!(c.state(), TaskState::AwaitingReset);
        assert!(c.next_task());
        out.clear();
        c.step(&frame(t0 + 6_000_000, 1.5, &starts(3)), &tel, &mut out);
        assert_eq!(c.state(), TaskState::Running);
        assert!(!c.next_task());
        // Task 1 times out at 2 s.
        out.clear();
        assert_eq!(
            c.step(&frame(t0 + 7_960_000, 1.5, &starts(3)), &tel, &mut out),
            Progress::Running
        );
        out.clear();
        assert_eq!(
            c.step(&frame(t0 + 8_000_000, 1.5, &starts(3)), &tel, &mut out),
            Progress::Done
        );
        let r = &c.tasks()[1];
        assert!(!r.success);
        assert_eq!(r.time_s, 2.0);
        assert_eq!(c.state(), TaskState::Finished);
        let s = c.summary();
        assert_eq!(s["tasks_done"], 2);
        assert_eq!(s["success_rate"], 0.5);
        assert_eq!(s["tasks"][1]["success"], false);
    }

    #[test]
    fn c_players_approach_their_slot_then_push_free_riders_stop() {
        let p = ObstacleParams {
            fixed_pushers: Some(2),
            ..ObstacleParams::default()
        };
        let mut c = ObstacleTask::new(&p, &members(3)).unwrap();
        let tel = Telemetry::default();
        let mut out = Vec::new();
        c.step(&frame(0, 1.5, &starts(3)), &tel, &mut out);
        let pushers: Vec<u8> = c
            .members
            .iter()
            .filter(|m| m.role == Some(Role::Follower))
            .map(|m| m.fish)
            .collect();
        assert_eq!(pushers.len(), 2);
        for a in &out {
            match a.command {
                Command::Gait { nu, .. } => {
                    assert!(pushers.contains(&a.fish));
                    assert_eq!(nu, 2.5);
                }
                Command::Stop => assert!(!pushers.contains(&a.fish)),
            }
        }
        // Put the first pusher on its approach point: it switches to push
        // and aims beyond the face, straight ahead (X ~ 0).
        let f = pushers[0];
        let face = 1.5 - 0.04;
        let sy = 1.0 + 0.8 * 0.98 * (0.5 / 2.0 - 0.5);
        out.clear();
        c.step(&frame(40_000, 1.5, &[(f, face - 0.35, sy)]), &tel, &mut out);
        let m = c.members.iter().find(|m| m.fish == f).unwrap();
        assert_eq!(m.motion, Motion::Push);
        match out[0].command {
            Command::Gait { x, .. } => assert!(x.abs() < 1e-9, "{x}"),
            Command::Stop => panic!(),
        }
    }

    #[test]
    fn return_to_start_drives_the_fish_back_and_waits_for_the_obstacle() {
        let p = ObstacleParams {
            tasks: 2,
            return_to_start: true,
            ..ObstacleParams::default()
        };
        let mut c = ObstacleTask::new(&p, &members(2)).unwrap();
        let tel = Telemetry::default();
        let mut out = Vec::new();
        c.step(&frame(0, 1.5, &starts(2)), &tel, &mut out);
        c.step(&frame(40_000, 1.7, &starts(2)), &tel, &mut out);
        assert_eq!(c.state(), TaskState::Returning);
        // Away from the starts: GoTo commands.
        out.clear();
        c.step(
            &frame(80_000, 1.7, &[(1, 1.2, 0.6), (2, 1.2, 1.2)]),
            &tel,
            &mut out,
        );
        assert!(
            out.iter()
                .all(|a| matches!(a.command, Command::Gait { .. })),
            "{out:?}"
        );
        // At the starts (held for the law's hold_s) but the obstacle is
        // still out: wait.
        let mut t = 120_000;
        for _ in 0..40 {
            out.clear();
            c.step(&frame(t, 1.7, &starts(2)), &tel, &mut out);
            t += 40_000;
        }
        assert_eq!(c.state(), TaskState::Returning);
        assert!(c.take_events().iter().any(|e| e.kind == "waiting_obstacle"));
        // The obstacle is back: task 1 starts by itself.
        out.clear();
        c.step(&frame(t, 1.51, &starts(2)), &tel, &mut out);
        assert_eq!(c.state(), TaskState::Running);
        assert_eq!(c.task_index(), 1);
    }

    #[test]
    fn validation() {
        let ok = ObstacleParams::default();
        let m = members(3);
        assert!(ObstacleTask::new(&ok, &m).is_ok());
        let field = |p: &ObstacleParams, m: &[ObstacleMember]| {
            ObstacleTask::new(p, m)
                .unwrap_err()
                .field()
                .map(str::to_string)
        };
        let mut p = ok.clone();
        p.lambda = 1.0;
        assert_eq!(field(&p, &m).as_deref(), Some("obstacle.lambda"));
        p = ok.clone();
        p.time_limit = f64::NAN;
        assert_eq!(field(&p, &m).as_deref(), Some("obstacle.time_limit"));
        p = ok.clone();
        p.fixed_pushers = Some(4);
        assert_eq!(field(&p, &m).as_deref(), Some("obstacle.fixed_pushers"));
        p = ok.clone();
        p.return_law = Some(GoToLaw::default());
        assert_eq!(field(&p, &m).as_deref(), Some("obstacle.return_law"));
        p = ok.clone();
        p.return_to_start = true;
        let mut m2 = m.clone();
        m2[1].start = None;
        assert_eq!(field(&p, &m2).as_deref(), Some("fish[1].start"));
        let mut m3 = m.clone();
        m3[2].personality = Some(0.0);
        assert_eq!(field(&ok, &m3).as_deref(), Some("fish[2].s"));
        let mut m4 = m.clone();
        m4[2].fish = 1;
        assert_eq!(field(&ok, &m4).as_deref(), Some("fish[2].address"));
        assert!(ObstacleTask::new(&ok, &[]).is_err());
        p = ok.clone();
        p.tasks = 0;
        assert_eq!(field(&p, &m).as_deref(), Some("obstacle.tasks"));
    }
}

//! Running scenarios: the controllers in the loop, the measurements and the
//! records that the log, the render and the summary are made from.

use serde::Serialize;
use shoal_control::{ObstacleMember, ObstacleTask};

use crate::board::{fish_config, whole_us};
use crate::camera::{Camera, Observation, stream};
use crate::error::SimError;
use crate::fleet::{Fleet, LinkSummary};
use crate::host::{Host, address};
use crate::hydro::V2;
use crate::measure::{fit_circle, steady_speed};
use crate::scenario::{Kind, ObstacleScenario, Scenario};
use crate::world::{ObstacleParams, Pose2, TankParams, World};

/// The state of one fish in a logged frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FishFrame {
    /// Head pose (joint 1 point, head heading).
    pub pose: Pose2,
    /// Centre of mass.
    pub com: V2,
    /// Body outline: nose, joints 1-3, fin root, trailing edge.
    pub outline: [V2; 6],
    /// Measured joint angles, rad.
    pub joints: [f64; 3],
    /// Servo targets theta_i (the controller's CPG output), rad.
    pub targets: [f64; 3],
    /// The controller's CPG phases, rad (shoal-fish wraps them by multiples
    /// of 2 pi only beyond 1e5 rad).
    pub phases: [f64; 3],
    /// The (nu, X) command the fish has in force ((0, 0) when stopped).
    pub command: (f64, f64),
}

/// One logged frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Frame {
    /// Time, s.
    pub t: f64,
    /// Every fish.
    pub fish: Vec<FishFrame>,
    /// Obstacle pose, if any.
    pub obstacle: Option<Pose2>,
}

/// Something that happened.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// Time, s.
    pub t: f64,
    /// Kind: "command", "initiator", "follower", "free_rider", "success", "failure", "task".
    pub kind: String,
    /// The fish concerned, if any.
    pub fish: Option<usize>,
    /// Human-readable text.
    pub text: String,
}

/// One obstacle task (section 6.3.3).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskRecord {
    /// Task index.
    pub index: usize,
    /// Initiator (None in fixed-pusher mode or if nobody initiated).
    pub initiator: Option<usize>,
    /// Number of C-players.
    pub n_c: usize,
    /// Number of bold fish (s > 0.7) at the start of the task.
    pub n_b: usize,
    /// Whether the obstacle was removed within the time limit.
    pub success: bool,
    /// Task time, s (the time limit on failure).
    pub time: f64,
    /// Personalities after the task.
    pub personalities: Vec<f64>,
}

/// The summary printed by the CLI (`--json`): fields not relevant to a kind
/// are omitted.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Summary {
    /// Scenario kind.
    pub kind: String,
    /// Master seed.
    pub seed: u64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Physics steps.
    pub steps: u64,
    /// Steady speed of the centre of mass along its beat-averaged path, cm/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed_cm_s: Option<f64>,
    /// Mean speed seen by the camera over the same interval, cm/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera_speed_cm_s: Option<f64>,
    /// Radius of the circle fitted to the centre of mass, cm (turn).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius_cm: Option<f64>,
    /// Mean yaw rate, rad/s (negative: turning right).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub yaw_rate_rad_s: Option<f64>,
    /// Mean number of C-players per task (Table 6.3).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_n_c: Option<f64>,
    /// Mean number of bold fish per task (Table 6.3).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_n_b: Option<f64>,
    /// Fraction of tasks succeeded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub success_rate: Option<f64>,
    /// Mean task time, s (failures count as the time limit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_task_time_s: Option<f64>,
    /// Number of tasks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tasks: Option<usize>,
    /// Final personalities.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub personalities: Option<Vec<f64>>,
    /// What the link between the host and the fish did (commands, frames,
    /// air time).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkSummary>,
    /// The run was ended early by its monitor ([`Flow::Stop`], e.g. Ctrl-C);
    /// the other fields cover the time simulated.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub interrupted: bool,
    /// The formation scenario's results (flattened: `max_antiphase_error`,
    /// `sync_time`, `radio`, ...).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub formation: Option<crate::formation_run::FormationSummary>,
}

/// Everything a run produces.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunOutput {
    /// The summary.
    pub summary: Summary,
    /// Logged frames (every `log_period`).
    pub frames: Vec<Frame>,
    /// Camera observations (every camera period).
    pub camera: Vec<Observation>,
    /// Events.
    pub events: Vec<Event>,
    /// Obstacle tasks.
    pub tasks: Vec<TaskRecord>,
    /// The tank, if any.
    pub tank: Option<TankParams>,
    /// The obstacle and its initial pose, if any.
    pub obstacle: Option<(ObstacleParams, Pose2)>,
    /// Per-frame formation data (formation scenario).
    pub formation: Option<crate::formation_run::FormationRecord>,
    /// The commands the host transmitted (time ns, packet), for the log's
    /// `/link/tx`.
    #[serde(skip)]
    pub link_tx: Vec<(u64, shoal_link::Packet)>,
    /// The host controller's own summary (`shoal_control::Controller::summary`,
    /// what `shoal control --json` reports as `controller`): obstacle and
    /// formation runs, which run shoal-control's controllers.
    pub controller: Option<serde_json::Value>,
}

impl RunOutput {
    /// An output with nothing recorded yet, for a run in `tank` (if any).
    pub fn empty(tank: Option<TankParams>) -> Self {
        Self {
            summary: Summary::default(),
            frames: Vec::new(),
            camera: Vec::new(),
            events: Vec::new(),
            tasks: Vec::new(),
            tank,
            obstacle: None,
            formation: None,
            link_tx: Vec::new(),
            controller: None,
        }
    }

    /// Brings `link_tx` up to the frames the fleet has sent (before a
    /// [`Monitor::tick`], so that a log written during the run sees them).
    pub(crate) fn sync_sent(&mut self, fleet: &Fleet) {
        let sent = fleet.sent();
        if let Some(new) = sent.get(self.link_tx.len()..) {
            self.link_tx.extend_from_slice(new);
        }
    }

    /// Adds the fleet's link notes to the events.
    pub(crate) fn take_notes(&mut self, fleet: &mut Fleet) {
        for (t, fish, kind, text) in fleet.take_notes() {
            self.events.push(Event {
                t,
                kind: kind.into(),
                fish,
                text,
            });
        }
    }
}

/// What a [`Monitor`] wants the run to do next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// End the run now (e.g. on Ctrl-C): the run returns what it has, its
    /// summary over the time simulated, with [`Summary::interrupted`] set.
    Stop,
}

/// Receives the run as it goes (progress bars, pacing, a log written while
/// the run goes on, a live view).
pub trait Monitor {
    /// Called after every logged frame with everything recorded so far
    /// (`out.frames.last()` is the frame just taken; the summary is not yet
    /// filled in) and the fraction done.
    fn tick(&mut self, out: &RunOutput, fraction: f64) -> Flow;
}

/// A monitor that does nothing.
pub struct Quiet;

impl Monitor for Quiet {
    fn tick(&mut self, _: &RunOutput, _: f64) -> Flow {
        Flow::Continue
    }
}

pub(crate) fn frame(world: &World, fleet: &Fleet) -> Frame {
    let fish = (0..world.fish().len())
        .filter_map(|i| {
            let f = &world.fish()[i];
            Some(FishFrame {
                pose: world.fish_pose(i)?.0,
                com: world.fish_com(i)?,
                outline: world.fish_outline(i)?,
                joints: f.angles(),
                targets: f.targets(),
                phases: fleet.phases(i),
                command: fleet.command_in_force(i),
            })
        })
        .collect();
    Frame {
        t: world.time(),
        fish,
        obstacle: world.obstacle_pose(),
    }
}

/// Runs a scenario.
pub fn run(s: &Scenario, monitor: &mut dyn Monitor) -> Result<RunOutput, SimError> {
    s.validate()?;
    match s.kind {
        Kind::Swim | Kind::Turn => run_single(s, monitor),
        Kind::Formation => {
            let fs = s.formation.clone().unwrap_or_default();
            crate::formation_run::run_formation(s, &fs, monitor)
        }
        Kind::Obstacle => {
            let o = s
                .obstacle
                .as_ref()
                .ok_or_else(|| SimError::param("obstacle", "missing [obstacle]"))?;
            run_obstacle(s, o, monitor)
        }
    }
}

fn run_single(s: &Scenario, monitor: &mut dyn Monitor) -> Result<RunOutput, SimError> {
    let mut world = World::new(s.dt)?;
    let start = if let Some(t) = &s.tank {
        world.add_tank(t)?;
        Pose2 {
            x: t.length * 0.25,
            y: t.width * 0.5,
            heading: 0.0,
        }
    } else {
        Pose2::default()
    };
    let table = s.load_speed_table()?;
    world.add_fish(s.fish.clone(), start)?;
    let dt_us = whole_us("dt", s.dt)?;
    let period_us = s.board.period_us(s.dt)?;
    let mut fleet = Fleet::new(
        &[fish_config(0, period_us)?],
        &table,
        s.command_radio()?,
        dt_us,
        None,
    )?;
    let mut camera = Camera::new(s.camera.clone(), stream(s.seed, 0, 0))?;
    let total = (s.duration / s.dt).round() as u64;
    let log_every = ((s.log_period / s.dt).round() as u64).max(1);
    let mut out = RunOutput::empty(s.tank.clone());
    // Measurement over the last command segment, after it settles.
    let last = s
        .command
        .last()
        .copied()
        .ok_or_else(|| SimError::param("command", "empty"))?;
    let seg = (s.duration - last.t).max(0.0);
    let period = if last.freq > 0.0 {
        1.0 / last.freq
    } else {
        0.5
    };
    let settle = last.t + (0.3 * seg).max(2.0 * period).min(seg * 0.8);
    let every = ((period / s.dt).round() as u64).max(1);
    let mut next_cmd = 0;
    let (mut acc, mut n_acc) = ([0.0; 2], 0u64);
    let mut samples: Vec<(f64, V2)> = Vec::new();
    let mut heads: Vec<(f64, f64)> = Vec::new();
    let mut cam_speed = (0.0, 0u64);
    let mut interrupted = false;
    out.frames.push(frame(&world, &fleet));
    for k in 1..=total {
        let now_us = world.steps() * u64::from(dt_us);
        // The host: the schedule's commands, through the radio.
        while next_cmd < s.command.len() && s.command[next_cmd].t <= world.time() + 1e-9 {
            let c = s.command[next_cmd];
            fleet.command(0, c.freq, c.offset, now_us)?;
            out.events.push(Event {
                t: world.time(),
                kind: "command".into(),
                fish: Some(0),
                text: format!("nu = {} Hz, X = {} rad", c.freq, c.offset),
            });
            next_cmd += 1;
        }
        // The fish's board: radio in, CPG step, servo targets out.
        fleet.step(now_us)?;
        fleet.apply(&mut world)?;
        out.take_notes(&mut fleet);
        world.step()?;
        if camera.due(&world) {
            for o in camera.capture(&world) {
                if o.t >= settle {
                    cam_speed.0 += o.speed;
                    cam_speed.1 += 1;
                }
                out.camera.push(o);
            }
        }
        if world.time() >= settle {
            let c = world.fish_com(0).unwrap_or([0.0; 2]);
            acc = [acc[0] + c[0], acc[1] + c[1]];
            n_acc += 1;
            if n_acc == every {
                let n = n_acc as f64;
                samples.push((world.time(), [acc[0] / n, acc[1] / n]));
                heads.push((
                    world.time(),
                    world.fish_pose(0).map(|p| p.0.heading).unwrap_or(0.0),
                ));
                acc = [0.0; 2];
                n_acc = 0;
            }
        }
        if k % log_every == 0 {
            out.frames.push(frame(&world, &fleet));
            out.sync_sent(&fleet);
            if monitor.tick(&out, k as f64 / total as f64) == Flow::Stop {
                interrupted = true;
                break;
            }
        }
    }
    out.link_tx = fleet.sent().to_vec();
    // Speed along the period-averaged path (equal to the net speed when
    // swimming straight; the circle's tangential speed when turning).
    let path: f64 = samples
        .windows(2)
        .map(|w| (w[1].1[0] - w[0].1[0]).hypot(w[1].1[1] - w[0].1[1]))
        .sum();
    let path_time =
        samples.last().map(|l| l.0).unwrap_or(0.0) - samples.first().map(|f| f.0).unwrap_or(0.0);
    let speed = if path_time > 0.0 {
        Some(path / path_time)
    } else {
        steady_speed(&samples, settle)
    };
    if speed.is_none() && !interrupted {
        out.events.push(Event {
            t: world.time(),
            kind: "warning".into(),
            fish: Some(0),
            text: format!(
                "the run is too short to measure the speed: it settles until t = {settle:.2} s \
                 and needs two beat periods ({:.2} s) after that",
                2.0 * period
            ),
        });
    }
    let pts: Vec<V2> = samples.iter().map(|p| p.1).collect();
    let mut turn = 0.0;
    for w in heads.windows(2) {
        let d = (w[1].1 - w[0].1 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        turn += d;
    }
    let span = heads.last().map(|h| h.0).unwrap_or(0.0) - heads.first().map(|h| h.0).unwrap_or(0.0);
    let yaw = if span > 0.0 { turn / span } else { 0.0 };
    out.summary = Summary {
        kind: format!("{:?}", s.kind).to_lowercase(),
        seed: s.seed,
        sim_time_s: world.time(),
        steps: world.steps(),
        speed_cm_s: speed.map(|v| v * 100.0),
        camera_speed_cm_s: (cam_speed.1 > 0).then(|| cam_speed.0 / cam_speed.1 as f64 * 100.0),
        yaw_rate_rad_s: Some(yaw),
        link: Some(fleet.summary(world.time())),
        interrupted,
        ..Summary::default()
    };
    if s.kind == Kind::Turn {
        // A circle needs the fish to have turned at least about a quarter.
        let r = if (turn.abs()) > 1.0 {
            fit_circle(&pts).map(|c| c.1 * 100.0)
        } else {
            None
        };
        out.summary.radius_cm = Some(r.unwrap_or(f64::INFINITY)).filter(|r| r.is_finite());
        if out.summary.radius_cm.is_none() && !interrupted {
            out.events.push(Event {
                t: world.time(),
                kind: "warning".into(),
                fish: Some(0),
                text: "the fish did not turn enough to fit a circle".into(),
            });
        }
    }
    Ok(out)
}

/// Start pose of fish `i` of `n` in the starting area.
fn start_pose(
    i: usize,
    n: usize,
    tank: &TankParams,
    ob: &ObstacleParams,
    jitter: [f64; 3],
) -> Pose2 {
    let y = tank.width * (0.15 + 0.7 * (i as f64 + 0.5) / n as f64);
    Pose2 {
        x: (ob.x - 0.85).max(0.3) + 0.05 * jitter[0],
        y: y + 0.03 * jitter[1],
        heading: 0.3 * jitter[2],
    }
}

/// The obstacle task's host: shoal-control's [`ObstacleTask`] with this
/// scenario's parameters (the simulator's reset between tasks replaces its
/// `return_to_start`).
fn obstacle_controller(
    s: &Scenario,
    o: &ObstacleScenario,
    ob: &ObstacleParams,
    starts: &[Pose2],
) -> Result<ObstacleTask, SimError> {
    let members = starts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            Ok(ObstacleMember {
                fish: address(i)?,
                personality: Some(o.initial_personality),
                start: Some(shoal_control::Pose {
                    x: p.x,
                    y: p.y,
                    heading: p.heading,
                }),
            })
        })
        .collect::<Result<Vec<_>, SimError>>()?;
    let params = shoal_control::ObstacleParams {
        seed: s.seed,
        tasks: o.tasks,
        time_limit: o.time_limit,
        lambda: o.lambda,
        initial_personality: o.initial_personality,
        push_freq: o.push_freq,
        decision_time_unit: o.decision_time_unit,
        fixed_pushers: o.fixed_pushers,
        success_displacement: ob.success_displacement,
        obstacle_length: ob.length,
        obstacle_thickness: ob.thickness,
        return_to_start: false,
        return_law: None,
        ..shoal_control::ObstacleParams::default()
    };
    ObstacleTask::new(&params, &members).map_err(|e| SimError::param("obstacle", e))
}

fn run_obstacle(
    s: &Scenario,
    o: &ObstacleScenario,
    monitor: &mut dyn Monitor,
) -> Result<RunOutput, SimError> {
    let tank = s.tank.clone().unwrap_or_default();
    let ob = o.obstacle_params();
    let mut world = World::new(s.dt)?;
    world.add_tank(&tank)?;
    world.add_obstacle(&ob)?;
    let (_, ob_start) = world
        .obstacle_params()
        .map(|(p, st)| (p.clone(), st))
        .ok_or_else(|| SimError::param("obstacle", "not built"))?;
    let n = o.fish;
    let table = s.load_speed_table()?;
    let dt_us = whole_us("dt", s.dt)?;
    let period_us = s.board.period_us(s.dt)?;
    let mut configs = Vec::with_capacity(n);
    let mut starts = Vec::with_capacity(n);
    for i in 0..n {
        let p = start_pose(i, n, &tank, &ob, [0.0; 3]);
        world.add_fish(s.fish.clone(), p)?;
        configs.push(fish_config(i, period_us)?);
        starts.push(p);
    }
    let mut fleet = Fleet::new(&configs, &table, s.command_radio()?, dt_us, None)?;
    let now = |w: &World| w.steps() * u64::from(dt_us);
    let mut host = Host::new(obstacle_controller(s, o, &ob, &starts)?);
    let mut camera = Camera::new(s.camera.clone(), stream(s.seed, u64::MAX, 0))?;
    let log_every = ((s.log_period / s.dt).round() as u64).max(1);
    // The controller ends a task at the first frame at or after the time
    // limit; two frames of margin, then the run is in error.
    let max_steps = ((o.time_limit + 2.0 * camera.period()) / s.dt).ceil() as u64 + 1;
    let mut out = RunOutput {
        obstacle: Some((ob.clone(), ob_start)),
        ..RunOutput::empty(Some(tank.clone()))
    };
    let mut interrupted = false;
    for task in 0..o.tasks {
        // The simulator's reset: the obstacle back in its gap, the fish at
        // their start poses with the task's jitter, stopped.
        world.reset_obstacle();
        let jitter = host.controller().start_jitter().to_vec();
        for i in 0..n {
            let j = jitter.get(i).copied().unwrap_or([0.0; 3]);
            world.place_fish(i, start_pose(i, n, &tank, &ob, j))?;
            fleet.command(i, 0.0, 0.0, now(&world))?;
        }
        camera.reset_history();
        host.controller_mut().next_task();
        let mut ended = false;
        for k in 1..=max_steps {
            fleet.step(now(&world))?;
            fleet.apply(&mut world)?;
            out.take_notes(&mut fleet);
            world.step()?;
            if camera.due(&world) {
                let obs = camera.capture(&world);
                host.frame(&obs, &world, &mut fleet, now(&world), &mut out)?;
                out.camera.extend(obs);
                ended = host.controller().tasks().len() > task;
            }
            if k % log_every == 0 {
                out.frames.push(frame(&world, &fleet));
                out.sync_sent(&fleet);
                let frac =
                    (task as f64 + (k as f64 * s.dt / o.time_limit).min(1.0)) / o.tasks as f64;
                if monitor.tick(&out, frac) == Flow::Stop {
                    interrupted = true;
                    break;
                }
            }
            if ended {
                break;
            }
        }
        if interrupted {
            // The task under way is not counted.
            out.frames.push(frame(&world, &fleet));
            break;
        }
        if !ended {
            return Err(SimError::param(
                "obstacle",
                format!(
                    "task {task} did not end within its time limit of {} s",
                    o.time_limit
                ),
            ));
        }
        // A frame at the end of every task (before the reset).
        out.frames.push(frame(&world, &fleet));
    }
    let ctl = host.controller();
    out.tasks = ctl
        .tasks()
        .iter()
        .map(|t| TaskRecord {
            index: t.index,
            initiator: t.initiator.and_then(|a| usize::from(a).checked_sub(1)),
            n_c: t.n_c,
            n_b: t.n_b,
            success: t.success,
            time: t.time_s,
            personalities: t.fish.iter().map(|f| f.s).collect(),
        })
        .collect();
    let nt = out.tasks.len().max(1) as f64;
    out.summary = Summary {
        kind: "obstacle".into(),
        seed: s.seed,
        sim_time_s: world.time(),
        steps: world.steps(),
        mean_n_c: Some(out.tasks.iter().map(|t| t.n_c as f64).sum::<f64>() / nt),
        mean_n_b: Some(out.tasks.iter().map(|t| t.n_b as f64).sum::<f64>() / nt),
        success_rate: Some(out.tasks.iter().filter(|t| t.success).count() as f64 / nt),
        mean_task_time_s: Some(out.tasks.iter().map(|t| t.time).sum::<f64>() / nt),
        tasks: Some(out.tasks.len()),
        personalities: Some(ctl.personalities().iter().map(|p| p.1).collect()),
        link: Some(fleet.summary(world.time())),
        interrupted,
        ..Summary::default()
    };
    out.link_tx = fleet.sent().to_vec();
    out.controller = Some(host.summary());
    Ok(out)
}

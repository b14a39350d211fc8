//! Fish agents in the tank among the robotic fish (thesis section 7.2): a
//! mixed shoal (`kind = "shoal"`, table `[shoal]`). The agents are
//! [`super::couzin`]'s model in the plane, in metres, with the speeds and
//! turning rate of a species ([`Species`]); they see and avoid the tank's
//! walls ([`TankWalls`]) and see the robots as neighbours, accepted as
//! conspecifics with a weight (`acceptance`). The robots are the full
//! simulated robots (rapier bodies, shoal-fish on board, the radio)
//! driven by shoal-control's go-to controller ([`shoal_control::GoTo`])
//! from the overhead camera: the informed individuals of Couzin et al.
//! 2005 ([`super::leadership`]). The agents are not rapier bodies: they
//! do not push the robots, and they avoid them by the zone of repulsion.

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use shoal_control::{GoTo, GoToLaw, GoToTarget};

use super::couzin::{Agent, Boundary, Other, Rule, Shoal, ZoneParams};
use super::order::{angular_momentum, centroid, polarisation};
use super::vector::{self, Vector};
use crate::board::{fish_config, whole_us};
use crate::camera::{Camera, stream};
use crate::error::SimError;
use crate::fleet::Fleet;
use crate::host::{Host, address};
use crate::output::{Flow, Frame, Monitor, RunOutput, Summary, frame};
use crate::scenario::Scenario;
use crate::world::{Pose2, TankParams, World};

/// The species whose speed and turning rate the agents have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Species {
    /// Golden shiner, *Notemigonus crysoleucas*, the schooling species of
    /// Tunstrøm et al. 2013 (PLoS Comput. Biol. 9:e1002915): body length
    /// about 5 cm; speed 10 cm/s (2 BL/s) and a turning rate of 2
    /// rad/s are our reading of their polarised and milling groups
    /// (docs/fish-agents.md).
    #[default]
    GoldenShiner,
    /// Rummy-nose tetra, *Hemigrammus rhodostomus*, of Calovi et al. 2018
    /// (PLoS Comput. Biol. 14:e1005933): body length about 3.5 cm, mean
    /// speed about 1.5 BL/s (5 cm/s) as we read it.
    RummyNoseTetra,
}

impl Species {
    /// Body length BL, m.
    pub fn body_length(self) -> f64 {
        match self {
            Species::GoldenShiner => 0.05,
            Species::RummyNoseTetra => 0.035,
        }
    }

    /// The zone model of the species in metres (Couzin 2005's rule, in
    /// body lengths: r_r = 1 BL, rho = 6 BL, all-round perception but a
    /// 270 deg field as Couzin 2002; sigma = 0.05 rad; tau = 0.04 s, the
    /// camera's period).
    pub fn zones(self) -> ZoneParams {
        let bl = self.body_length();
        let (speed, turn) = match self {
            Species::GoldenShiner => (2.0 * bl, 2.0f64.to_degrees()),
            Species::RummyNoseTetra => (1.5 * bl, 2.0f64.to_degrees()),
        };
        ZoneParams {
            rule: Rule::Leadership2005,
            r_r: bl,
            delta_ro: 5.0 * bl,
            delta_ra: 0.0,
            field_of_perception_deg: 270.0,
            turning_rate_deg_s: turn,
            speed,
            noise: 0.05,
            tau: 0.04,
        }
    }
}

/// The tank's walls as the agents see them: within `range` of a wall an
/// agent's desired direction gets the wall's inward normal with weight
/// `strength (1 - d / range)^2` (d the distance); an agent that would
/// leave the water is put back at a 1 mm margin with the normal part of
/// its heading reflected (the wall is hard).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TankWalls {
    /// Inner length (x), m.
    pub length: f64,
    /// Inner width (y), m.
    pub width: f64,
    /// Range at which walls are avoided, m.
    pub range: f64,
    /// Weight of the avoidance at the wall.
    pub strength: f64,
}

impl Boundary<2> for TankWalls {
    fn avoidance(&self, c: &Vector<2>) -> Vector<2> {
        let mut a = [0.0; 2];
        let f = |d: f64| {
            if d < self.range {
                let x = 1.0 - d.max(0.0) / self.range;
                self.strength * x * x
            } else {
                0.0
            }
        };
        a[0] += f(c[0]) - f(self.length - c[0]);
        a[1] += f(c[1]) - f(self.width - c[1]);
        a
    }

    fn confine(&self, c: &mut Vector<2>, v: &mut Vector<2>) {
        let m = 1e-3;
        for (k, hi) in [(0, self.length), (1, self.width)] {
            if c[k] < m {
                c[k] = m;
                v[k] = v[k].abs();
            } else if c[k] > hi - m {
                c[k] = hi - m;
                v[k] = -v[k].abs();
            }
        }
    }
}

/// A disc, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disc {
    /// Centre x, m.
    pub x: f64,
    /// Centre y, m.
    pub y: f64,
    /// Radius, m.
    pub radius: f64,
}

/// A robot of the mixed shoal: its start pose and its go-to target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Start x, m.
    pub x: f64,
    /// Start y, m.
    pub y: f64,
    /// Start heading, rad.
    #[serde(default)]
    pub heading: f64,
    /// Target x, m.
    pub target_x: f64,
    /// Target y, m.
    pub target_y: f64,
}

/// The mixed shoal (`[shoal]`): fish agents and robots led by the go-to
/// controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShoalScenario {
    /// Number of fish agents, 1..=1000.
    pub fish: usize,
    /// Their species (speeds, turning rate, body length).
    pub species: Species,
    /// The zone model in metres, replacing the species' (`[shoal.zones]`).
    pub zones: Option<ZoneParams>,
    /// How far the fish accept a robot as a conspecific: the weight of a
    /// robot's heading and position in their orientation and attraction,
    /// [0, 1] (0: only avoided, 1: one of them).
    pub acceptance: f64,
    /// Radius around a robot's centre of mass within which the fish avoid
    /// it, m (half the 40 cm robot plus a body length), [0, 2].
    pub robot_radius: f64,
    /// Range at which the fish avoid the walls, m, (0, 1].
    pub wall_range: f64,
    /// Weight of the wall avoidance at the wall, (0, 100].
    pub wall_strength: f64,
    /// Where the fish start (uniform in the disc, random headings).
    pub start: Disc,
    /// The robots (`[[shoal.robot]]`), 0..=14.
    pub robot: Vec<RobotSpec>,
    /// The go-to law of the robots (`[shoal.law]`): slow, the fish's speed
    /// (0.75 Hz, about 10 cm/s in the tank).
    pub law: GoToLaw,
    /// Fish closer than this to the robots' mean target count as arrived,
    /// m, (0, 10].
    pub arrival_radius: f64,
}

impl Default for ShoalScenario {
    fn default() -> Self {
        Self {
            fish: 30,
            species: Species::GoldenShiner,
            zones: None,
            acceptance: 1.0,
            robot_radius: 0.25,
            wall_range: 0.15,
            wall_strength: 3.0,
            start: Disc {
                x: 0.6,
                y: 1.0,
                radius: 0.3,
            },
            robot: vec![RobotSpec {
                x: 0.5,
                y: 1.0,
                heading: 0.0,
                target_x: 2.5,
                target_y: 1.0,
            }],
            law: GoToLaw {
                nu: 0.75,
                slow_nu: 0.5,
                tolerance: 0.15,
                ..GoToLaw::default()
            },
            arrival_radius: 0.5,
        }
    }
}

impl ShoalScenario {
    /// The zone model the agents use.
    pub fn zones(&self) -> ZoneParams {
        self.zones.clone().unwrap_or_else(|| self.species.zones())
    }

    /// Checks every value against `tank` and the physics step `dt`.
    pub fn validate(&self, tank: &TankParams, dt: f64) -> Result<(), SimError> {
        if !(1..=1000).contains(&self.fish) {
            return Err(SimError::param(
                "shoal.fish",
                format!("must be in 1..=1000, got {}", self.fish),
            ));
        }
        let z = self.zones();
        z.validate("shoal.zones.")?;
        let every = z.tau / dt;
        if (every - every.round()).abs() > 1e-6 || every.round() < 1.0 {
            return Err(SimError::param(
                "shoal.zones.tau",
                format!(
                    "must be a whole number of physics steps dt = {dt} s, got {}",
                    z.tau
                ),
            ));
        }
        let unit = |n: &str, v: f64, lo: f64, hi: f64, open: bool| {
            let ok = v.is_finite() && v <= hi && if open { v > lo } else { v >= lo };
            if ok {
                Ok(())
            } else {
                Err(SimError::param(
                    n,
                    format!(
                        "must be in {}{lo}, {hi}], got {v}",
                        if open { "(" } else { "[" }
                    ),
                ))
            }
        };
        unit("shoal.acceptance", self.acceptance, 0.0, 1.0, false)?;
        unit("shoal.robot_radius", self.robot_radius, 0.0, 2.0, false)?;
        unit("shoal.wall_range", self.wall_range, 0.0, 1.0, true)?;
        unit("shoal.wall_strength", self.wall_strength, 0.0, 100.0, true)?;
        unit("shoal.arrival_radius", self.arrival_radius, 0.0, 10.0, true)?;
        let inside = |n: &str, x: f64, y: f64| {
            if x.is_finite()
                && y.is_finite()
                && x > 0.0
                && x < tank.length
                && y > 0.0
                && y < tank.width
            {
                Ok(())
            } else {
                Err(SimError::param(
                    n,
                    format!(
                        "({x}, {y}) is not inside the {} x {} m tank",
                        tank.length, tank.width
                    ),
                ))
            }
        };
        inside("shoal.start", self.start.x, self.start.y)?;
        unit(
            "shoal.start.radius",
            self.start.radius,
            0.0,
            tank.length.max(tank.width),
            true,
        )?;
        if self.robot.len() > 14 {
            return Err(SimError::param("shoal.robot", "at most 14 robots"));
        }
        for r in &self.robot {
            inside("shoal.robot", r.x, r.y)?;
            inside("shoal.robot.target", r.target_x, r.target_y)?;
            if !r.heading.is_finite() {
                return Err(SimError::param("shoal.robot.heading", "must be finite"));
            }
        }
        self.law
            .validate("shoal.law")
            .map_err(|e| SimError::param("shoal.law", e))?;
        Ok(())
    }
}

/// One agent's pose in a logged frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AgentPose {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub heading: f64,
}

/// The agents of every logged frame (aligned with `RunOutput::frames`)
/// and their body length (for the views).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct AgentRecord {
    /// Body length, m.
    pub body_length: f64,
    /// Per frame, every agent.
    pub frames: Vec<Vec<AgentPose>>,
}

/// The mixed shoal's results (summary field `shoal`).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct ShoalSummary {
    /// Fish agents.
    pub fish: usize,
    /// Robots.
    pub robots: usize,
    /// The fish's acceptance of the robots.
    pub acceptance: f64,
    /// Fraction of robots in the group, robots / (fish + robots).
    pub robot_fraction: f64,
    /// The fish's polarisation p_group, mean over the last quarter (in the
    /// obstacle task: at the end).
    pub polarisation: f64,
    /// The fish's angular momentum m_group, mean over the last quarter (in
    /// the obstacle task: at the end).
    pub angular_momentum: f64,
    /// Cosine between the fish's centroid displacement while the robots
    /// lead (from the start until every robot is done, or the end) and
    /// the direction from the fish's start centroid to the robots' mean
    /// target (absent without robots).
    pub accuracy: Option<f64>,
    /// Fraction of fish that came within `arrival_radius` of the robots'
    /// mean target at some time (absent without robots; in the obstacle
    /// task: the mean over tasks of the fraction in the feeding area at the
    /// task's end).
    pub arrived: Option<f64>,
    /// When every robot was done, s (absent: not within the run).
    pub lead_time_s: Option<f64>,
    /// Robots the go-to controller counts as done (held their target).
    pub robots_done: usize,
}

fn poses(shoal: &Shoal<2>) -> Vec<AgentPose> {
    shoal
        .agents
        .iter()
        .map(|a| AgentPose {
            x: a.c[0],
            y: a.c[1],
            heading: a.v[1].atan2(a.v[0]),
        })
        .collect()
}

/// Runs a `kind = "shoal"` scenario (module documentation).
pub fn run_shoal(
    s: &Scenario,
    sh: &ShoalScenario,
    monitor: &mut dyn Monitor,
) -> Result<RunOutput, SimError> {
    let tank = s.tank.clone().unwrap_or_default();
    sh.validate(&tank, s.dt)?;
    let zones = sh.zones();
    let mut world = World::new(s.dt)?;
    world.add_tank(&tank)?;
    let table = s.load_speed_table()?;
    let dt_us = whole_us("dt", s.dt)?;
    let period_us = s.board.period_us(s.dt)?;
    let mut configs = Vec::new();
    let mut targets = Vec::new();
    for (i, r) in sh.robot.iter().enumerate() {
        world.add_fish(
            s.fish.clone(),
            Pose2 {
                x: r.x,
                y: r.y,
                heading: r.heading,
            },
        )?;
        configs.push(fish_config(i, period_us)?);
        targets.push(GoToTarget {
            fish: address(i)?,
            x: r.target_x,
            y: r.target_y,
            heading: 0.0,
        });
    }
    // No robots: no fleet and no radio (a radio needs two nodes).
    let mut fleet = if configs.is_empty() {
        None
    } else {
        Some(Fleet::new(
            &configs,
            &table,
            s.command_radio()?,
            dt_us,
            None,
        )?)
    };
    let frame_of = |world: &World, fleet: &Option<Fleet>| match fleet {
        Some(f) => frame(world, f),
        None => Frame {
            t: world.time(),
            fish: Vec::new(),
            obstacle: None,
        },
    };
    let mut host = if targets.is_empty() {
        None
    } else {
        Some(Host::new(
            GoTo::with_targets(sh.law.clone(), &targets, None)
                .map_err(|e| SimError::param("shoal.law", e))?,
        ))
    };
    let mut camera = Camera::new(s.camera.clone(), stream(s.seed, 0, 0))?;
    // The agents' stream: (seed, 0, 2) (the camera has (seed, 0, 0)).
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(shoal_seed::stream_key(s.seed, 0, 2));
    let agents = start_in_disc(sh.fish, &sh.start, &mut rng);
    let mut shoal = Shoal::new(zones.clone(), 0.0, agents, rng)?;
    let walls = TankWalls {
        length: tank.length,
        width: tank.width,
        range: sh.wall_range,
        strength: sh.wall_strength,
    };
    let agent_every = (zones.tau / s.dt).round() as u64;
    let total = (s.duration / s.dt).round() as u64;
    let log_every = ((s.log_period / s.dt).round() as u64).max(1);
    let now = |w: &World| w.steps() * u64::from(dt_us);
    let mut out = RunOutput::empty(Some(tank.clone()));
    let mut record = AgentRecord {
        body_length: sh.species.body_length(),
        frames: Vec::new(),
    };
    let c_start = centroid(&shoal.agents);
    let quarter = total - total / 4;
    let (mut p_sum, mut m_sum, mut n_sum) = (0.0, 0.0, 0u64);
    let mut interrupted = false;
    out.frames.push(frame_of(&world, &fleet));
    record.frames.push(poses(&shoal));
    let mut others: Vec<Other<2>> = Vec::with_capacity(sh.robot.len());
    let goal = mean_target(&sh.robot);
    let r2 = sh.arrival_radius * sh.arrival_radius;
    let mut reached = vec![false; sh.fish];
    let mut lead_end: Option<(f64, Vector<2>)> = None;
    for k in 1..=total {
        if let Some(f) = fleet.as_mut() {
            f.step(now(&world))?;
            f.apply(&mut world)?;
            out.take_notes(f);
        }
        world.step()?;
        if camera.due(&world) {
            let obs = camera.capture(&world);
            if let (Some(h), Some(f)) = (host.as_mut(), fleet.as_mut()) {
                h.frame(&obs, &world, f, now(&world), &mut out)?;
            }
            out.camera.extend(obs);
        }
        if k % agent_every == 0 {
            others.clear();
            for i in 0..sh.robot.len() {
                if let (Some((pose, _)), Some(com)) = (world.fish_pose(i), world.fish_com(i)) {
                    others.push(Other {
                        c: com,
                        v: [pose.heading.cos(), pose.heading.sin()],
                        weight: sh.acceptance,
                        r_rep: sh.robot_radius,
                    });
                }
            }
            shoal.step(&others, &walls);
            if let Some(g) = goal {
                for (r, a) in reached.iter_mut().zip(&shoal.agents) {
                    let d = vector::sub(&a.c, &g);
                    *r |= vector::dot(&d, &d) <= r2;
                }
            }
            if lead_end.is_none() && host.as_ref().is_some_and(|h| h.controller().all_done()) {
                lead_end = Some((world.time(), centroid(&shoal.agents)));
            }
            if k >= quarter {
                p_sum += polarisation(&shoal.agents);
                m_sum += angular_momentum(&shoal.agents);
                n_sum += 1;
            }
        }
        if k % log_every == 0 {
            out.frames.push(frame_of(&world, &fleet));
            record.frames.push(poses(&shoal));
            if let Some(f) = &fleet {
                out.sync_sent(f);
            }
            if monitor.tick(&out, k as f64 / total as f64) == Flow::Stop {
                interrupted = true;
                break;
            }
        }
    }
    let c_end = lead_end.map_or_else(|| centroid(&shoal.agents), |l| l.1);
    let accuracy = goal.map(|g| {
        match (
            vector::unit(&vector::sub(&c_end, &c_start)),
            vector::unit(&vector::sub(&g, &c_start)),
        ) {
            (Some(a), Some(b)) => vector::dot(&a, &b),
            _ => 0.0,
        }
    });
    let arrived = goal.map(|_| reached.iter().filter(|&&r| r).count() as f64 / sh.fish as f64);
    let robots_done = host.as_ref().map_or(0, |h| {
        (0..sh.robot.len())
            .filter(|&i| {
                address(i).ok().and_then(|a| h.controller().phase(a))
                    == Some(shoal_control::GoToPhase::Done)
            })
            .count()
    });
    let n = n_sum.max(1) as f64;
    out.summary = Summary {
        kind: "shoal".into(),
        seed: s.seed,
        sim_time_s: world.time(),
        steps: world.steps(),
        link: fleet.as_ref().map(|f| f.summary(world.time())),
        interrupted,
        shoal: Some(ShoalSummary {
            fish: sh.fish,
            robots: sh.robot.len(),
            acceptance: sh.acceptance,
            robot_fraction: sh.robot.len() as f64 / (sh.fish + sh.robot.len()) as f64,
            polarisation: p_sum / n,
            angular_momentum: m_sum / n,
            accuracy,
            arrived,
            lead_time_s: lead_end.map(|l| l.0),
            robots_done,
        }),
        ..Summary::default()
    };
    out.link_tx = fleet
        .as_ref()
        .map(|f| f.sent().to_vec())
        .unwrap_or_default();
    if let Some(h) = &host {
        out.controller = Some(h.summary());
    }
    out.agents = Some(record);
    Ok(out)
}

/// The robots' mean target (none without robots).
fn mean_target(robots: &[RobotSpec]) -> Option<Vector<2>> {
    (!robots.is_empty()).then(|| {
        let k = robots.len() as f64;
        [
            robots.iter().map(|r| r.target_x).sum::<f64>() / k,
            robots.iter().map(|r| r.target_y).sum::<f64>() / k,
        ]
    })
}

/// `n` agents uniform in the disc, random headings.
pub fn start_in_disc(n: usize, d: &Disc, rng: &mut Xoshiro256PlusPlus) -> Vec<Agent<2>> {
    use rand::RngExt;
    (0..n)
        .map(|_| {
            let a = std::f64::consts::TAU * rng.random::<f64>();
            let r = d.radius * rng.random::<f64>().sqrt();
            let h = std::f64::consts::TAU * rng.random::<f64>();
            Agent {
                c: [d.x + r * a.cos(), d.y + r * a.sin()],
                v: [h.cos(), h.sin()],
                goal: None,
            }
        })
        .collect()
}

/// One row of [`tank_leadership`]: `robots` robots among the scenario's
/// fish, the results averaged over the runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TankLeadershipPoint {
    /// Robots.
    pub robots: usize,
    /// robots / (fish + robots).
    pub robot_fraction: f64,
    /// Mean accuracy (cosine, [`ShoalSummary::accuracy`]; 0 without robots:
    /// the fish's displacement against the +x direction).
    pub accuracy: f64,
    /// Mean fraction of fish arrived (the target region around the robots'
    /// mean target; without robots, the default target at 0.9 of the
    /// tank's length).
    pub arrived: f64,
}

/// The robots of a tank leadership run: `k` robots spread across the
/// starting disc, heading +x, targets at 0.85 of the tank's length.
pub fn leadership_robots(k: usize, start: &Disc, tank: &TankParams) -> Vec<RobotSpec> {
    (0..k)
        .map(|i| {
            let y = start.y + start.radius * (2.0 * (i as f64 + 0.5) / k as f64 - 1.0) * 0.8;
            RobotSpec {
                x: start.x - 0.1,
                y,
                heading: 0.0,
                target_x: tank.length * 0.85,
                target_y: tank.width / 2.0 + (y - start.y) * 0.5,
            }
        })
        .collect()
}

/// Effective leadership in the tank: the scenario `base` (kind shoal) run
/// with each number of robots in `robots` ([`leadership_robots`]) and
/// `runs` seeds each (run r of k robots has the scenario seed
/// `stream_key(base.seed, k, r)`), in parallel (rayon); `progress` is
/// called with 1 after each run. Without robots the fish's accuracy is
/// measured toward the robots' target direction, +x.
pub fn tank_leadership(
    base: &Scenario,
    robots: &[usize],
    runs: u64,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<TankLeadershipPoint>, SimError> {
    tank_leadership_until(base, robots, runs, progress, &|| false)
}

/// A run's monitor that stops it once `stop` returns true.
struct StopMonitor<'a>(&'a (dyn Fn() -> bool + Sync));

impl Monitor for StopMonitor<'_> {
    fn tick(&mut self, _: &RunOutput, _: f64) -> Flow {
        if (self.0)() {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

/// [`tank_leadership`], ending early with an error once `stop` returns
/// true (checked before and during every run). Without a stop the result
/// is [`tank_leadership`]'s, bit for bit.
pub fn tank_leadership_until(
    base: &Scenario,
    robots: &[usize],
    runs: u64,
    progress: &(dyn Fn(u64) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<TankLeadershipPoint>, SimError> {
    let sh = base
        .shoal
        .clone()
        .ok_or_else(|| SimError::param("shoal", "needs a [shoal] scenario"))?;
    if !(1..=1000).contains(&runs) {
        return Err(SimError::param("runs", "must be in 1..=1000"));
    }
    if robots.is_empty() || robots.iter().any(|&k| k > 14) {
        return Err(SimError::param(
            "robots",
            "needs 1..=14 numbers, each in 0..=14",
        ));
    }
    let tank = base.tank.clone().unwrap_or_default();
    let units: Vec<(usize, u64)> = robots
        .iter()
        .flat_map(|&k| (0..runs).map(move |r| (k, r)))
        .collect();
    let rows: Vec<(f64, f64)> = units
        .par_iter()
        .map(|&(k, r)| {
            let mut s = base.clone();
            s.seed = shoal_seed::stream_key(base.seed, k as u64, r);
            let mut shk = sh.clone();
            shk.robot = leadership_robots(k.max(1), &sh.start, &tank);
            let target = shk.robot[0];
            if k == 0 {
                shk.robot.clear();
            }
            s.shoal = Some(shk.clone());
            s.validate()?;
            if stop() {
                return Err(super::states::stopped());
            }
            let out = run_shoal(&s, &shk, &mut StopMonitor(stop))?;
            if out.summary.interrupted || stop() {
                return Err(super::states::stopped());
            }
            progress(1);
            let sum = out.summary.shoal.unwrap_or_default();
            let (acc, arr) = match (sum.accuracy, sum.arrived) {
                (Some(a), Some(b)) => (a, b),
                _ => {
                    // No robots: the same measures toward the robots' target.
                    let rec = out.agents.unwrap_or_default();
                    let first = rec.frames.first().cloned().unwrap_or_default();
                    let last = rec.frames.last().cloned().unwrap_or_default();
                    let c = |f: &[AgentPose]| {
                        let n = f.len().max(1) as f64;
                        [
                            f.iter().map(|a| a.x).sum::<f64>() / n,
                            f.iter().map(|a| a.y).sum::<f64>() / n,
                        ]
                    };
                    let (c0, c1) = (c(&first), c(&last));
                    let g = [target.target_x, target.target_y];
                    let acc = match (
                        vector::unit(&vector::sub(&c1, &c0)),
                        vector::unit(&vector::sub(&g, &c0)),
                    ) {
                        (Some(a), Some(b)) => vector::dot(&a, &b),
                        _ => 0.0,
                    };
                    let r2 = shk.arrival_radius * shk.arrival_radius;
                    let arr = last
                        .iter()
                        .filter(|a| (a.x - g[0]).powi(2) + (a.y - g[1]).powi(2) <= r2)
                        .count() as f64
                        / last.len().max(1) as f64;
                    (acc, arr)
                }
            };
            Ok((acc, arr))
        })
        .collect::<Result<_, SimError>>()?;
    Ok(rows
        .chunks(runs as usize)
        .zip(robots)
        .map(|(c, &k)| TankLeadershipPoint {
            robots: k,
            robot_fraction: k as f64 / (sh.fish + k) as f64,
            accuracy: c.iter().map(|r| r.0).sum::<f64>() / c.len() as f64,
            arrived: c.iter().map(|r| r.1).sum::<f64>() / c.len() as f64,
        })
        .collect())
}

/// Fish agents in the obstacle task (issue 19, part 4; `[obstacle.agents]`):
/// real fish in the starting area, not controlled, drawn to the feeding
/// area by a drive (Couzin 2005's preferred direction g = +x with weight
/// `drive`), among the robots that play the chapter 6 game. They are not
/// rigid bodies: they cannot push the obstacle (a 5 cm fish exerts about
/// 2.5e-4 N, the obstacles need 1.7-4.0 N; docs/fish-agents.md), and the
/// robots' controller does not see them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObstacleAgents {
    /// Number of fish agents, 1..=200.
    pub fish: usize,
    /// Their species.
    pub species: Species,
    /// Weight of the drive toward the feeding area (omega), [0, 100].
    pub drive: f64,
    /// How far they accept a robot as a conspecific, [0, 1].
    pub acceptance: f64,
}

impl Default for ObstacleAgents {
    fn default() -> Self {
        Self {
            fish: 20,
            species: Species::GoldenShiner,
            drive: 0.5,
            acceptance: 1.0,
        }
    }
}

impl ObstacleAgents {
    /// Checks every value.
    pub fn validate(&self) -> Result<(), SimError> {
        if !(1..=200).contains(&self.fish) {
            return Err(SimError::param("agents.fish", "must be in 1..=200"));
        }
        if !(self.drive.is_finite() && (0.0..=100.0).contains(&self.drive)) {
            return Err(SimError::param("agents.drive", "must be in [0, 100]"));
        }
        if !(self.acceptance.is_finite() && (0.0..=1.0).contains(&self.acceptance)) {
            return Err(SimError::param("agents.acceptance", "must be in [0, 1]"));
        }
        Ok(())
    }
}

/// An axis-aligned box the agents avoid and cannot enter: `[x0, x1] x [y0,
/// y1]`, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Block {
    /// Lower x.
    pub x0: f64,
    /// Upper x.
    pub x1: f64,
    /// Lower y.
    pub y0: f64,
    /// Upper y.
    pub y1: f64,
}

/// The tank of the obstacle task as the agents see it: the walls, the
/// divider's two pieces and the obstacle (its bounding box at its current
/// pose), avoided like the walls ([`TankWalls`]).
#[derive(Debug, Clone, PartialEq)]
pub struct DividedTank {
    /// The outer walls.
    pub walls: TankWalls,
    /// Divider pieces and the obstacle.
    pub blocks: Vec<Block>,
}

impl DividedTank {
    /// The divider of `ob` (as `World::add_obstacle` builds it) and the
    /// obstacle at `pose`, in `tank`.
    pub fn new(
        walls: TankWalls,
        ob: &crate::world::ObstacleParams,
        start: Pose2,
        pose: Option<Pose2>,
    ) -> Self {
        let gap = ob.length + 0.02;
        let wall = (walls.width - gap) / 2.0;
        let dx = start.x + ob.thickness / 4.0;
        let half = ob.thickness / 4.0;
        let mut blocks = vec![
            Block {
                x0: dx - half,
                x1: dx + half,
                y0: 0.0,
                y1: wall,
            },
            Block {
                x0: dx - half,
                x1: dx + half,
                y0: walls.width - wall,
                y1: walls.width,
            },
        ];
        if let Some(p) = pose {
            let (s, c) = p.heading.sin_cos();
            let hx = (c * ob.thickness / 2.0).abs() + (s * ob.length / 2.0).abs();
            let hy = (s * ob.thickness / 2.0).abs() + (c * ob.length / 2.0).abs();
            blocks.push(Block {
                x0: p.x - hx,
                x1: p.x + hx,
                y0: p.y - hy,
                y1: p.y + hy,
            });
        }
        Self { walls, blocks }
    }
}

impl Boundary<2> for DividedTank {
    fn avoidance(&self, c: &Vector<2>) -> Vector<2> {
        let mut a = self.walls.avoidance(c);
        let range = self.walls.range;
        for b in &self.blocks {
            let q = [c[0].clamp(b.x0, b.x1), c[1].clamp(b.y0, b.y1)];
            let d = vector::sub(c, &q);
            let r = vector::norm(&d);
            if r > 1e-9 && r < range {
                let x = 1.0 - r / range;
                vector::add_scaled(&mut a, &d, self.walls.strength * x * x / r);
            }
        }
        a
    }

    fn confine(&self, c: &mut Vector<2>, v: &mut Vector<2>) {
        self.walls.confine(c, v);
        let m = 1e-3;
        for b in &self.blocks {
            if c[0] > b.x0 && c[0] < b.x1 && c[1] > b.y0 && c[1] < b.y1 {
                // Out through the nearest face, the heading reflected.
                let faces = [c[0] - b.x0, b.x1 - c[0], c[1] - b.y0, b.y1 - c[1]];
                let k = (0..4)
                    .min_by(|&i, &j| faces[i].total_cmp(&faces[j]))
                    .unwrap_or(0);
                match k {
                    0 => {
                        c[0] = b.x0 - m;
                        v[0] = -v[0].abs();
                    }
                    1 => {
                        c[0] = b.x1 + m;
                        v[0] = v[0].abs();
                    }
                    2 => {
                        c[1] = b.y0 - m;
                        v[1] = -v[1].abs();
                    }
                    _ => {
                        c[1] = b.y1 + m;
                        v[1] = v[1].abs();
                    }
                }
            }
        }
        self.walls.confine(c, v);
    }
}

/// The fish agents of an obstacle run: their group, stream and record.
pub(crate) struct ObstacleShoal {
    cfg: ObstacleAgents,
    shoal: Shoal<2>,
    seed: u64,
    every: u64,
    walls: TankWalls,
    /// The record aligned with the run's frames.
    pub record: AgentRecord,
    fed: Vec<f64>,
}

impl ObstacleShoal {
    /// The agents for scenario seed `seed`, physics step `dt`, in `tank`.
    pub fn new(
        cfg: &ObstacleAgents,
        seed: u64,
        dt: f64,
        tank: &TankParams,
    ) -> Result<Self, SimError> {
        cfg.validate()?;
        let zones = cfg.species.zones();
        let every = zones.tau / dt;
        if (every - every.round()).abs() > 1e-6 || every.round() < 1.0 {
            return Err(SimError::param(
                "agents",
                format!(
                    "the species' tau = {} s is not a whole number of physics steps dt = {dt} s",
                    zones.tau
                ),
            ));
        }
        let rng = Xoshiro256PlusPlus::seed_from_u64(shoal_seed::stream_key(seed, 0, 3));
        Ok(Self {
            cfg: cfg.clone(),
            shoal: Shoal::new(zones, cfg.drive, Vec::new(), rng)?,
            seed,
            every: every.round() as u64,
            walls: TankWalls {
                length: tank.length,
                width: tank.width,
                range: 0.15,
                strength: 3.0,
            },
            record: AgentRecord {
                body_length: cfg.species.body_length(),
                frames: Vec::new(),
            },
            fed: Vec::new(),
        })
    }

    /// Task `k` starts: the agents are put back in the starting area
    /// (uniform in x in [0.2, divider - 0.3], y in [0.2, width - 0.2] m,
    /// random headings; stream (seed, k, 3)), all driven toward +x.
    pub fn reset(&mut self, k: usize, divider_x: f64) -> Result<(), SimError> {
        use rand::RngExt;
        let mut rng =
            Xoshiro256PlusPlus::seed_from_u64(shoal_seed::stream_key(self.seed, k as u64, 3));
        let x1 = (divider_x - 0.3).max(0.3);
        let w = self.walls.width;
        let agents: Vec<Agent<2>> = (0..self.cfg.fish)
            .map(|_| {
                let h = std::f64::consts::TAU * rng.random::<f64>();
                Agent {
                    c: [
                        0.2 + (x1 - 0.2) * rng.random::<f64>(),
                        0.2 + (w - 0.4) * rng.random::<f64>(),
                    ],
                    v: [h.cos(), h.sin()],
                    goal: Some([1.0, 0.0]),
                }
            })
            .collect();
        self.shoal = Shoal::new(self.shoal.params().clone(), self.cfg.drive, agents, rng)?;
        Ok(())
    }

    /// After physics step `k` of a task: steps the agents every tau among
    /// the robots of `world`.
    pub fn step(&mut self, k: u64, world: &World, ob: &crate::world::ObstacleParams, start: Pose2) {
        if !k.is_multiple_of(self.every) {
            return;
        }
        let others: Vec<Other<2>> = (0..world.fish().len())
            .filter_map(|i| {
                let (pose, _) = world.fish_pose(i)?;
                Some(Other {
                    c: world.fish_com(i)?,
                    v: [pose.heading.cos(), pose.heading.sin()],
                    weight: self.cfg.acceptance,
                    r_rep: 0.25,
                })
            })
            .collect();
        let b = DividedTank::new(self.walls, ob, start, world.obstacle_pose());
        self.shoal.step(&others, &b);
    }

    /// Records the agents (with every logged frame).
    pub fn record(&mut self) {
        self.record.frames.push(poses(&self.shoal));
    }

    /// At the end of a task: the fraction of agents in the feeding area
    /// (beyond the divider).
    pub fn task_end(&mut self, divider_x: f64) {
        let n = self.shoal.agents.len().max(1) as f64;
        self.fed.push(
            self.shoal
                .agents
                .iter()
                .filter(|a| a.c[0] > divider_x)
                .count() as f64
                / n,
        );
    }

    /// The summary: `arrived` is the mean over tasks of the fraction of
    /// agents in the feeding area at the task's end.
    pub fn summary(&self, robots: usize) -> ShoalSummary {
        let nf = self.fed.len().max(1) as f64;
        ShoalSummary {
            fish: self.cfg.fish,
            robots,
            acceptance: self.cfg.acceptance,
            robot_fraction: robots as f64 / (self.cfg.fish + robots) as f64,
            polarisation: polarisation(&self.shoal.agents),
            angular_momentum: angular_momentum(&self.shoal.agents),
            accuracy: None,
            arrived: Some(self.fed.iter().sum::<f64>() / nf),
            lead_time_s: None,
            robots_done: 0,
        }
    }
}

//! The rapier2d tank: fish multibodies with servos and hydrodynamic strips,
//! walls, the removable obstacle of section 6.1.1, stepped at a fixed dt.

use rapier2d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::hydro::{self, SegmentStrips, V2};
use crate::params::{FishParams, G, WakeParams, non_negative, positive};
use crate::wake::{TailState, Wake};

/// The tank of section 6.1.1 (300 x 200 cm) and its optional obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TankParams {
    /// Length along x, m.
    pub length: f64,
    /// Width along y, m.
    pub width: f64,
    /// Wall thickness, m.
    pub wall: f64,
}

impl Default for TankParams {
    fn default() -> Self {
        Self {
            length: 3.0,
            width: 2.0,
            wall: 0.05,
        }
    }
}

impl TankParams {
    /// Checks the values.
    /// Length and width must lie in [[`MIN_TANK_SIDE`], [`MAX_TANK_SIDE`]]
    /// = [0.2, 1000] m, the wall thickness in (0, [`MAX_WALL`]] = (0, 1] m
    /// and at most a quarter of the shorter side.
    pub fn validate(&self) -> Result<(), SimError> {
        for (name, v) in [("tank.length", self.length), ("tank.width", self.width)] {
            positive(name, v)?;
            if !(MIN_TANK_SIDE..=MAX_TANK_SIDE).contains(&v) {
                return Err(SimError::param(
                    name,
                    format!("must be in [{MIN_TANK_SIDE}, {MAX_TANK_SIDE}] m, got {v}"),
                ));
            }
        }
        positive("tank.wall", self.wall)?;
        let max_wall = MAX_WALL.min(self.length.min(self.width) / 4.0);
        if self.wall > max_wall {
            return Err(SimError::param(
                "tank.wall",
                format!(
                    "must be in (0, {max_wall}] m (at most {MAX_WALL} m and a quarter of the tank's shorter side), got {}",
                    self.wall
                ),
            ));
        }
        Ok(())
    }
}

/// Shortest side of a tank (m): 0.2 m, half a fish's length.
pub const MIN_TANK_SIDE: f64 = 0.2;

/// Longest side of a tank (m): 1 km, far beyond a pool or flume (the
/// formation flume is 10 m) and small enough that positions keep
/// sub-millimetre resolution in rapier's `f32`.
pub const MAX_TANK_SIDE: f64 = 1000.0;

/// Thickest tank wall (m); a wall is also at most a quarter of the tank's
/// shorter side.
pub const MAX_WALL: f64 = 1.0;

/// The removable obstacle (98 x 8 x 26 cm; 1.6, 2.0 or 2.5 kg, section
/// 6.3.1) standing on the floor across the gap of a divider at `x`, between
/// the starting area (x smaller) and the feeding area.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObstacleParams {
    /// Mass, kg (obstacles 1, 2, 3: 1.6, 2.0, 2.5).
    pub mass: f64,
    /// Length across the gap (y), m.
    pub length: f64,
    /// Thickness along x, m.
    pub thickness: f64,
    /// Height (vertical, for water drag), m.
    pub height: f64,
    /// Position of the obstacle's centre (and of the divider) along x, m.
    pub x: f64,
    /// Floor friction coefficient on the effective normal load m g (the
    /// obstacle is nearly buoyant, so this lumps buoyancy in; calibrated
    /// against Table 6.1, see docs/sim-calibration.md).
    pub friction: f64,
    /// Speed below which friction is regularised (viscous), m/s.
    pub stick_speed: f64,
    /// Broadside drag coefficient in water.
    pub drag_cd: f64,
    /// Added-mass coefficient on the broadside added mass rho pi (h/2)^2 L.
    pub added_mass_ca: f64,
    /// Displacement along +x counted as "removed", m.
    pub success_displacement: f64,
}

impl Default for ObstacleParams {
    fn default() -> Self {
        Self::number(1)
    }
}

impl ObstacleParams {
    /// Obstacle 1, 2 or 3 of section 6.3.1 (1.6, 2.0 or 2.5 kg); others give
    /// obstacle 1.
    pub fn number(k: u8) -> Self {
        // Friction fitted per obstacle against Tables 6.1/6.2 (the thesis's
        // thresholds T are not proportional to the masses, so one Coulomb
        // coefficient cannot fit all three; docs/sim-calibration.md).
        let (mass, friction) = match k {
            2 => (2.0, 0.12),
            3 => (2.5, 0.165),
            _ => (1.6, 0.106),
        };
        Self {
            mass,
            length: 0.98,
            thickness: 0.08,
            height: 0.26,
            x: 1.5,
            friction,
            stick_speed: 0.002,
            drag_cd: 2.0,
            added_mass_ca: 0.2,
            success_displacement: 0.15,
        }
    }

    /// Checks the values.
    pub fn validate(&self) -> Result<(), SimError> {
        positive("obstacle.mass", self.mass)?;
        positive("obstacle.length", self.length)?;
        positive("obstacle.thickness", self.thickness)?;
        positive("obstacle.height", self.height)?;
        positive("obstacle.x", self.x)?;
        non_negative("obstacle.friction", self.friction)?;
        positive("obstacle.stick_speed", self.stick_speed)?;
        non_negative("obstacle.drag_cd", self.drag_cd)?;
        non_negative("obstacle.added_mass_ca", self.added_mass_ca)?;
        positive("obstacle.success_displacement", self.success_displacement)
    }
}

/// Pose of a fish or of the obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading (rad, counterclockwise from +x).
    pub heading: f64,
}

struct StripState {
    v: V2,
    n: V2,
    /// The wake's velocity at the strip at the previous step (zero without
    /// a wake).
    u: V2,
}

/// One simulated robot: four rigid bodies on three revolute multibody joints.
pub struct Fish {
    params: FishParams,
    bodies: [RigidBodyHandle; 4],
    /// Dry mass (kg) and centre of mass along the body's local x (m) of
    /// each body, without the folded-in added mass of the water.
    dry: [(f64, f64); 4],
    strips: [SegmentStrips; 4],
    prev: [Vec<StripState>; 4],
    targets: [f64; 3],
    angles: [f64; 3],
    torques: [f64; 3],
    /// Joint angular speeds at the start of the last step, rad/s (CPG
    /// convention).
    speeds: [f64; 3],
    /// Mechanical power of each servo over the step before the last, W.
    power: [f64; 3],
    /// Net mechanical work of each servo since the fish was added, J.
    work: [f64; 3],
    /// Positive mechanical work of each servo since the fish was added, J.
    positive_work: [f64; 3],
    /// The head's mass and rotational inertia about its centre (water
    /// folded in), for [`World::hold_fish`].
    head_inertia: (f64, f64),
    /// Where [`World::hold_fish`] holds the head: its joint-1 point and
    /// heading, the spring's (linear, angular) stiffness and how
    /// ([`Hold`]) with, on a rail, the lateral damping coefficient.
    hold: Option<HoldState>,
    started: bool,
}

impl Fish {
    /// The servo targets theta_i in force (rad, CPG convention): what the
    /// fish's controller last commanded ([`World::set_targets`]).
    pub fn targets(&self) -> [f64; 3] {
        self.targets
    }

    /// Measured joint angles (rad, CPG convention).
    pub fn angles(&self) -> [f64; 3] {
        self.angles
    }

    /// Servo torques of the last step, N·m.
    pub fn torques(&self) -> [f64; 3] {
        self.torques
    }

    /// Joint angular speeds at the start of the last step, rad/s (CPG
    /// convention, the sign of [`Fish::angles`]).
    pub fn joint_speeds(&self) -> [f64; 3] {
        self.speeds
    }

    /// Mechanical power of each servo over the step before the last, W:
    /// joint torque times joint angular speed, `P_j = tau_j theta_j'`, as
    /// the torque of step k times the angle the joint moved in it,
    /// `tau_k (theta_{k+1} - theta_k) / dt` (known at the start of step
    /// k + 1; zero on a fish's first step and after [`World::place_fish`]).
    /// Positive when the servo does work on the body (and through it on
    /// the water), negative when the water drives the joint (docs/wake.md,
    /// "Energy": +2 % against the dt -> 0 limit at 1 ms).
    pub fn power(&self) -> [f64; 3] {
        self.power
    }

    /// Net mechanical work of each servo since the fish was added, J: the
    /// sum of [`Fish::power`] times dt over the steps, `sum_k tau_k
    /// (theta_{k+1} - theta_k)` up to the start of the last step.
    pub fn work(&self) -> [f64; 3] {
        self.work
    }

    /// Positive mechanical work of each servo since the fish was added, J:
    /// the integral of `max(P_j, 0)` (an R/C servo cannot recover the
    /// negative work; its motor brakes it).
    pub fn positive_work(&self) -> [f64; 3] {
        self.positive_work
    }

    /// Physical parameters.
    pub fn params(&self) -> &FishParams {
        &self.params
    }
}

/// Sign of the joint angle: theta_i of the CPG is the counterclockwise angle
/// of link i relative to its parent times this. With +1, theta > 0 bends the
/// tail to the right (seen from above, fish heading +x: the tail end moves to
/// -y), and a positive offset X turns the fish to the right as section 3.1.4 requires (checked by `turn_direction` test).
pub const JOINT_SIGN: f64 = 1.0;

/// Natural frequency of the spring of [`World::hold_fish`], rad/s.
pub const HOLD_OMEGA: f64 = 100.0;

/// How [`World::hold_fish_as`] holds a fish's head.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Hold {
    /// Clamped to a sting: the head's joint-1 point and heading held by a
    /// critically damped spring (the phase-matching sweep, the held
    /// formation-energy comparison).
    #[default]
    Clamped,
    /// On a rail along its heading (the self-propelled swimmer's rig, a
    /// thrust balance): the same spring holds the lateral position and the
    /// heading, the head is free along the heading, so the fish drifts
    /// back when its thrust is below its drag and forward when above.
    Rail,
}

/// A held fish's spring (see [`World::hold_fish_as`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct HoldState {
    origin: V2,
    heading: f64,
    k_lin: f64,
    k_ang: f64,
    hold: Hold,
    /// Lateral damping coefficient of a rail, N s/m (explicit).
    c_lat: f64,
}

/// rapier solver iterations (substeps) per step. The joints are reduced
/// coordinates (exact), so iterations only refine contacts; 1 instead of
/// rapier's default 4 changes the swimming speed by < 1 % and halves the cost
/// (docs/sim2d.md).
pub const SOLVER_ITERATIONS: usize = 1;

/// The whole simulated tank.
pub struct World {
    dt: f64,
    time: f64,
    steps: u64,
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    islands: IslandManager,
    broad: BroadPhaseBvh,
    narrow: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft: SoftBodySet,
    ccd: CCDSolver,
    fish: Vec<Fish>,
    tank: Option<TankParams>,
    obstacle: Option<(ObstacleParams, RigidBodyHandle, Pose2)>,
    /// The wake (issue 18), if switched on ([`World::set_wake`]).
    wake: Option<Wake>,
    /// A uniform current of the tank's water, m/s ([`World::set_current`]).
    current: Option<V2>,
}

fn v2(v: Vector) -> V2 {
    [v.x as f64, v.y as f64]
}

fn vr(v: V2) -> Vector {
    Vector::new(v[0] as Real, v[1] as Real)
}

use shoal_math::wrap_pi as wrap;

impl World {
    /// An empty world (no walls) stepped at `dt` seconds.
    pub fn new(dt: f64) -> Result<Self, SimError> {
        if !dt.is_finite() || !(1e-5..=0.01).contains(&dt) {
            return Err(SimError::param(
                "dt",
                format!("must be in [1e-5, 0.01] s, got {dt}"),
            ));
        }
        let params = IntegrationParameters {
            dt: dt as Real,
            num_solver_iterations: SOLVER_ITERATIONS,
            ..IntegrationParameters::default()
        };
        Ok(Self {
            dt,
            time: 0.0,
            steps: 0,
            pipeline: PhysicsPipeline::new(),
            params,
            islands: IslandManager::new(),
            broad: BroadPhaseBvh::new(),
            narrow: NarrowPhase::new(),
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            fish: Vec::new(),
            tank: None,
            obstacle: None,
            wake: None,
            current: None,
        })
    }

    /// Switches the wake on (docs/wake.md): from the next step every fish
    /// sheds vortices at its tail-beat extremes and the other fish's strips
    /// feel their velocity. Without this call there is no wake and the
    /// world steps exactly as before the wake existed. Bad parameters are an
    /// error; a wake already on is replaced by an empty one.
    pub fn set_wake(&mut self, params: WakeParams) -> Result<(), SimError> {
        let mut w = Wake::new(params)?;
        for _ in &self.fish {
            w.add_fish();
        }
        self.wake = Some(w);
        Ok(())
    }

    /// The wake, if on.
    pub fn wake(&self) -> Option<&Wake> {
        self.wake.as_ref()
    }

    /// The water's velocity at `p` (m/s, tank frame) as fish `fish` feels
    /// it: the current ([`World::set_current`]) plus the wake's, without
    /// that fish's own vortices unless `self_induced` (zero without either).
    /// For sensing, e.g. a lateral-line stand-in.
    pub fn flow_at(&self, fish: usize, p: V2) -> V2 {
        let u = self.wake.as_ref().map_or([0.0; 2], |w| w.flow_for(fish, p));
        hydro::add(u, self.current.unwrap_or([0.0; 2]))
    }

    /// Sets a uniform current of the water, m/s (a flume; docs/wake.md):
    /// every strip's force is computed from its velocity relative to the
    /// current (plus the wake), and the wake's vortices drift with it.
    /// Without this call the water is at rest and the world steps exactly
    /// as before. Non-finite or faster than 5 m/s is an error.
    pub fn set_current(&mut self, current: V2) -> Result<(), SimError> {
        if !(current[0].is_finite() && current[1].is_finite()) || current[0].hypot(current[1]) > 5.0
        {
            return Err(SimError::param(
                "current",
                format!("must be finite and at most 5 m/s, got {current:?}"),
            ));
        }
        self.current = Some(current);
        Ok(())
    }

    /// The current, if set.
    pub fn current(&self) -> Option<V2> {
        self.current
    }

    /// Holds fish `i`'s head where it is (the phase-matching experiment,
    /// docs/wake.md), as if clamped to a sting in a flume
    /// ([`World::set_current`]): a critically damped spring of natural
    /// frequency [`HOLD_OMEGA`] on the head's joint-1 point and heading
    /// (the damping implicit, as the multibody's root damping; the spring
    /// explicit, `omega^2 dt^2` = 0.01 at 1 ms). Links 1-3 and the fin still
    /// move under their servos and the water; the head's recoil is cut by
    /// `(omega_beat / HOLD_OMEGA)^2` (0.025 at 2.5 Hz). (A kinematic head is
    /// not used: rapier 0.36 then reports the links' angular velocities at
    /// half their rate, which the strips would read.)
    pub fn hold_fish(&mut self, i: usize) -> Result<(), SimError> {
        self.hold_fish_as(i, Hold::Clamped)
    }

    /// Holds fish `i`'s head where it is, as `hold` says: [`Hold::Clamped`]
    /// is [`World::hold_fish`] (bit for bit); [`Hold::Rail`] applies the
    /// spring only across the heading and to the heading, with the lateral
    /// damping explicit (`2 m HOLD_OMEGA` on the joint-1 point's lateral
    /// speed; the multibody's root damping is left on the angle only, so
    /// the head moves freely along the heading). A rail needs
    /// `HOLD_OMEGA dt <= 0.5` (the explicit damping's stability, with
    /// margin): a larger step is an error.
    pub fn hold_fish_as(&mut self, i: usize, hold: Hold) -> Result<(), SimError> {
        if hold == Hold::Rail && HOLD_OMEGA * self.dt > 0.5 {
            return Err(SimError::param(
                "hold",
                format!(
                    "a rail needs dt <= {} s (explicit lateral damping), got {}",
                    0.5 / HOLD_OMEGA,
                    self.dt
                ),
            ));
        }
        let f = self
            .fish
            .get_mut(i)
            .ok_or_else(|| SimError::param("fish", format!("no fish {i}")))?;
        let (m, j) = f.head_inertia;
        let w = HOLD_OMEGA;
        let rb = &self.bodies[f.bodies[0]];
        let origin = v2(rb.translation());
        let heading = rb.rotation().angle() as f64;
        f.hold = Some(HoldState {
            origin,
            heading,
            k_lin: m * w * w,
            k_ang: j * w * w,
            hold,
            c_lat: 2.0 * m * w,
        });
        if let Some(link) = self.multibody_joints.rigid_body_link(f.bodies[0]).copied()
            && let Some(mb) = self.multibody_joints.get_multibody_mut(link.multibody)
            && mb.damping().len() >= 3
        {
            // The free root's generalized velocities: x, y, angle.
            let lin = match hold {
                Hold::Clamped => (2.0 * m * w) as Real,
                Hold::Rail => 0.0,
            };
            let d = mb.damping_mut();
            d[0] = lin;
            d[1] = lin;
            d[2] = (2.0 * j * w) as Real;
        }
        Ok(())
    }

    /// Adds the tank's four walls (inner corner at the origin).
    pub fn add_tank(&mut self, tank: &TankParams) -> Result<(), SimError> {
        tank.validate()?;
        let (l, w, t) = (tank.length, tank.width, tank.wall);
        let walls = [
            (l / 2.0, -t / 2.0, l / 2.0 + t, t / 2.0),
            (l / 2.0, w + t / 2.0, l / 2.0 + t, t / 2.0),
            (-t / 2.0, w / 2.0, t / 2.0, w / 2.0 + t),
            (l + t / 2.0, w / 2.0, t / 2.0, w / 2.0 + t),
        ];
        for (cx, cy, hx, hy) in walls {
            self.add_wall(cx, cy, hx, hy);
        }
        self.tank = Some(tank.clone());
        Ok(())
    }

    fn add_wall(&mut self, cx: f64, cy: f64, hx: f64, hy: f64) {
        let c = ColliderBuilder::cuboid(hx as Real, hy as Real)
            .translation(Vector::new(cx as Real, cy as Real))
            .friction(0.3)
            .build();
        self.colliders.insert(c);
    }

    /// Adds the divider at `obstacle.x` with a gap plugged by the obstacle,
    /// centred in the tank's width.
    pub fn add_obstacle(&mut self, ob: &ObstacleParams) -> Result<(), SimError> {
        ob.validate()?;
        let tank = self
            .tank
            .clone()
            .ok_or_else(|| SimError::param("obstacle", "needs a tank"))?;
        if ob.x <= 0.3 || ob.x >= tank.length - 0.3 || ob.length >= tank.width - 0.1 {
            return Err(SimError::param(
                "obstacle.x",
                "obstacle does not fit the tank",
            ));
        }
        let cy = tank.width / 2.0;
        let gap = ob.length + 0.02;
        // The divider: two fixed walls beside the gap, half as thick as the
        // obstacle and flush with its downstream face, so that a pushed
        // obstacle slides freely into the feeding area.
        let half_wall = (tank.width - gap) / 4.0;
        let dx = ob.x + ob.thickness / 4.0;
        self.add_wall(dx, half_wall, ob.thickness / 4.0, half_wall);
        self.add_wall(dx, tank.width - half_wall, ob.thickness / 4.0, half_wall);
        let added = ob.added_mass_ca
            * 1000.0
            * std::f64::consts::PI
            * (ob.height / 2.0).powi(2)
            * ob.length;
        let m = ob.mass + added;
        let inertia = m * (ob.length.powi(2) + ob.thickness.powi(2)) / 12.0;
        let body = RigidBodyBuilder::dynamic()
            .translation(Vector::new(ob.x as Real, cy as Real))
            .additional_mass_properties(MassProperties::new(
                Vector::ZERO,
                m as Real,
                inertia as Real,
            ))
            .build();
        let h = self.bodies.insert(body);
        let c = ColliderBuilder::cuboid((ob.thickness / 2.0) as Real, (ob.length / 2.0) as Real)
            .density(0.0)
            .friction(0.3)
            .build();
        self.colliders.insert_with_parent(c, h, &mut self.bodies);
        self.obstacle = Some((
            ob.clone(),
            h,
            Pose2 {
                x: ob.x,
                y: cy,
                heading: 0.0,
            },
        ));
        Ok(())
    }

    /// Adds a fish with its head's joint 1 at `(x, y)` heading `heading`,
    /// its servo targets at 0 (straight) until [`World::set_targets`].
    /// Returns its index.
    pub fn add_fish(&mut self, params: FishParams, pose: Pose2) -> Result<usize, SimError> {
        params.validate()?;
        for (n, v) in [("x", pose.x), ("y", pose.y), ("heading", pose.heading)] {
            if !v.is_finite() {
                return Err(SimError::param(n, "pose must be finite"));
            }
        }
        let b = &params.body;
        let h = &params.hydro;
        let strips = hydro::build_strips(b, h);
        let dir = [pose.heading.cos(), pose.heading.sin()];
        let kappa = h.added_mass_folded;
        // (origin offset along -dir, mass, com x, inertia about com, half length, radius)
        let l3 = b.link_lengths[2];
        let segs: [(f64, f64, f64, f64); 4] = {
            let hl = b.head_length;
            let hm = b.head_mass;
            let head = (
                hm,
                hl / 2.0,
                hm * (hl * hl + b.head_width.powi(2)) / 12.0,
                0.0,
            );
            let mut out = [head, head, head, head];
            let mut off = 0.0;
            for i in 0..3 {
                let l = b.link_lengths[i];
                let m = b.link_masses[i];
                let (mut mm, mut com, mut j) =
                    (m, -l / 2.0, m * (l * l + b.link_widths[i].powi(2)) / 12.0);
                if i == 2 {
                    // Fold the fin into link 3.
                    let fm = b.fin_mass;
                    let fc = -l3 - b.fin_chord / 2.0;
                    let fj = fm * b.fin_chord.powi(2) / 12.0;
                    let tot = mm + fm;
                    let c = (mm * com + fm * fc) / tot;
                    j = j + mm * (com - c).powi(2) + fj + fm * (fc - c).powi(2);
                    mm = tot;
                    com = c;
                }
                out[i + 1] = (mm, com, j, off);
                off += l;
            }
            out
        };
        let mut handles = [RigidBodyHandle::invalid(); 4];
        let mut head_inertia = (0.0, 0.0);
        for (k, &(m, com, j, off)) in segs.iter().enumerate() {
            // Fold kappa of the strips' lateral added mass into the body.
            let (ma, ca) = {
                let ma = strips[k].added_mass() * kappa;
                let (c, ja) = strips[k].added_mass_com_inertia();
                (ma, (c, ja * kappa))
            };
            let tot = m + ma;
            let c = (m * com + ma * ca.0) / tot;
            let jj = j + m * (com - c).powi(2) + ca.1 + ma * (ca.0 - c).powi(2);
            if k == 0 {
                head_inertia = (tot, jj);
            }
            let origin = [pose.x - dir[0] * off, pose.y - dir[1] * off];
            let rb = RigidBodyBuilder::dynamic()
                .translation(vr(origin))
                .rotation(pose.heading as Real)
                .additional_mass_properties(MassProperties::new(
                    Vector::new(c as Real, 0.0),
                    tot as Real,
                    jj as Real,
                ))
                .build();
            let handle = self.bodies.insert(rb);
            handles[k] = handle;
            // Colliders (contact geometry only, no mass).
            let (hl, r, cx) = if k == 0 {
                (b.head_length / 2.0, b.head_width / 2.0, b.head_length / 2.0)
            } else {
                let l = b.link_lengths[k - 1];
                (l / 2.0, b.link_widths[k - 1] / 2.0, -l / 2.0)
            };
            let seg_half = (hl - r).max(0.001);
            let col = ColliderBuilder::capsule_x(seg_half as Real, r as Real)
                .translation(Vector::new(cx as Real, 0.0))
                .density(0.0)
                .friction(0.2)
                .build();
            self.colliders
                .insert_with_parent(col, handle, &mut self.bodies);
        }
        for i in 0..3 {
            let anchor1 = if i == 0 { 0.0 } else { -b.link_lengths[i - 1] };
            let joint = RevoluteJointBuilder::new()
                .local_anchor1(Vector::new(anchor1 as Real, 0.0))
                .local_anchor2(Vector::ZERO)
                .contacts_enabled(false);
            self.multibody_joints
                .insert(handles[i], handles[i + 1], joint, true)
                .ok_or_else(|| SimError::param("fish", "could not build the multibody"))?;
        }
        // Replace rapier's default joint damping by the servos' back-EMF
        // damping, and add their reflected rotor inertia (armature).
        let ids: Vec<Option<usize>> = handles[1..]
            .iter()
            .map(|&h| {
                let l = self.multibody_joints.rigid_body_link(h).copied()?;
                let mb = self.multibody_joints.get_multibody(l.multibody)?;
                mb.link(l.id).map(|x| x.assembly_id())
            })
            .collect();
        if let Some(link) = self.multibody_joints.rigid_body_link(handles[0]).copied()
            && let Some(mb) = self.multibody_joints.get_multibody_mut(link.multibody)
        {
            mb.damping_mut().fill(0.0);
            mb.armature_mut().fill(0.0);
            for (j, id) in ids.iter().enumerate() {
                if let Some(id) = *id {
                    let s = &params.servos[j];
                    mb.damping_mut()[id] = s.back_emf_damping() as Real;
                    mb.armature_mut()[id] = s.rotor_inertia() as Real;
                }
            }
        }
        let prev = std::array::from_fn(|k| {
            strips[k]
                .strips
                .iter()
                .map(|_| StripState {
                    v: [0.0; 2],
                    n: [0.0; 2],
                    u: [0.0; 2],
                })
                .collect()
        });
        self.fish.push(Fish {
            params,
            bodies: handles,
            dry: segs.map(|(m, com, _, _)| (m, com)),
            strips,
            prev,
            targets: [0.0; 3],
            angles: [0.0; 3],
            torques: [0.0; 3],
            speeds: [0.0; 3],
            power: [0.0; 3],
            work: [0.0; 3],
            positive_work: [0.0; 3],
            head_inertia,
            hold: None,
            started: false,
        });
        if let Some(w) = self.wake.as_mut() {
            w.add_fish();
        }
        Ok(self.fish.len() - 1)
    }

    /// Sets fish `i`'s servo targets theta_1..3 (rad, CPG convention), held
    /// by its servos from the next [`World::step`] on until changed: what the
    /// fish's on-board controller (shoal-fish) outputs every control tick.
    /// Non-finite targets are an error.
    pub fn set_targets(&mut self, i: usize, targets: [f64; 3]) -> Result<(), SimError> {
        if targets.iter().any(|t| !t.is_finite()) {
            return Err(SimError::param(
                "targets",
                format!("servo targets of fish {i} must be finite, got {targets:?}"),
            ));
        }
        let f = self
            .fish
            .get_mut(i)
            .ok_or_else(|| SimError::param("fish", format!("no fish {i}")))?;
        f.targets = targets;
        Ok(())
    }

    /// Time step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The fish.
    pub fn fish(&self) -> &[Fish] {
        &self.fish
    }

    /// The tank, if any.
    pub fn tank(&self) -> Option<&TankParams> {
        self.tank.as_ref()
    }

    /// The obstacle's parameters and initial pose, if any.
    pub fn obstacle_params(&self) -> Option<(&ObstacleParams, Pose2)> {
        self.obstacle.as_ref().map(|(p, _, s)| (p, *s))
    }

    /// The obstacle's current pose.
    pub fn obstacle_pose(&self) -> Option<Pose2> {
        let (_, h, _) = self.obstacle.as_ref()?;
        let rb = &self.bodies[*h];
        let t = rb.translation();
        Some(Pose2 {
            x: t.x as f64,
            y: t.y as f64,
            heading: rb.rotation().angle() as f64,
        })
    }

    /// The obstacle's displacement along +x since the start, m.
    pub fn obstacle_displacement(&self) -> Option<f64> {
        let (_, _, start) = self.obstacle.as_ref()?;
        Some(self.obstacle_pose()?.x - start.x)
    }

    /// Resets the obstacle to its initial pose, at rest.
    pub fn reset_obstacle(&mut self) {
        if let Some((_, h, start)) = &self.obstacle {
            let rb = &mut self.bodies[*h];
            rb.set_position(
                Pose::new(Vector::new(start.x as Real, start.y as Real), 0.0),
                true,
            );
            rb.set_linvel(Vector::ZERO, true);
            rb.set_angvel(0.0, true);
        }
    }

    /// Moves fish `i`'s head (joint 1) to a new pose, at rest; the joint
    /// angles are kept (the fish is lifted and put back, as between tasks).
    pub fn place_fish(&mut self, i: usize, pose: Pose2) -> Result<(), SimError> {
        let f = self
            .fish
            .get(i)
            .ok_or_else(|| SimError::param("fish", format!("no fish {i}")))?;
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.heading.is_finite()) {
            return Err(SimError::param("pose", "must be finite"));
        }
        let handles = f.bodies;
        self.bodies[handles[0]].set_position(
            Pose::new(
                Vector::new(pose.x as Real, pose.y as Real),
                pose.heading as Real,
            ),
            true,
        );
        if let Some(link) = self.multibody_joints.rigid_body_link(handles[0]).copied()
            && let Some(mb) = self.multibody_joints.get_multibody_mut(link.multibody)
        {
            mb.generalized_velocity_mut().fill(0.0);
            mb.forward_kinematics(&self.bodies, true);
            mb.update_rigid_bodies(&mut self.bodies, false);
        }
        for h in handles {
            let rb = &mut self.bodies[h];
            rb.set_linvel(Vector::ZERO, true);
            rb.set_angvel(0.0, true);
        }
        let f = &mut self.fish[i];
        f.started = false;
        Ok(())
    }

    /// The pose of fish `i`'s head (joint 1 point, head heading) and its
    /// centre-of-head velocity.
    pub fn fish_pose(&self, i: usize) -> Option<(Pose2, V2)> {
        let f = self.fish.get(i)?;
        let rb = &self.bodies[f.bodies[0]];
        let t = rb.translation();
        Some((
            Pose2 {
                x: t.x as f64,
                y: t.y as f64,
                heading: rb.rotation().angle() as f64,
            },
            v2(rb.linvel()),
        ))
    }

    /// The centre of mass of fish `i` (all four bodies, dry masses: the
    /// robot itself, not the water entrained with it), m.
    pub fn fish_com(&self, i: usize) -> Option<V2> {
        let f = self.fish.get(i)?;
        let mut m = 0.0;
        let mut c = [0.0; 2];
        for (&h, &(mm, x)) in f.bodies.iter().zip(&f.dry) {
            let p = v2(self.bodies[h]
                .position()
                .transform_point(Vector::new(x as Real, 0.0)));
            c = hydro::add(c, hydro::scale(p, mm));
            m += mm;
        }
        (m > 0.0).then(|| hydro::scale(c, 1.0 / m))
    }

    /// The outline points of fish `i`: nose, joints 1..3, fin root, trailing
    /// edge (world frame), for rendering and logs.
    pub fn fish_outline(&self, i: usize) -> Option<[V2; 6]> {
        let f = self.fish.get(i)?;
        let b = &f.params.body;
        let p = |k: usize, x: f64| {
            let rb = &self.bodies[f.bodies[k]];
            v2(rb.position().transform_point(Vector::new(x as Real, 0.0)))
        };
        Some([
            p(0, b.head_length),
            p(0, 0.0),
            p(1, -b.link_lengths[0]),
            p(2, -b.link_lengths[1]),
            p(3, -b.link_lengths[2]),
            p(3, -b.link_lengths[2] - b.fin_chord),
        ])
    }

    /// Advances the world by one step: servos (toward the targets in force),
    /// hydrodynamics, rapier.
    pub fn step(&mut self) -> Result<(), SimError> {
        let dt = self.dt;
        for fi in 0..self.fish.len() {
            self.apply_fish_forces(fi, dt);
        }
        // Energy (issue 18): every servo's power over this step.
        for f in &mut self.fish {
            for j in 0..3 {
                f.work[j] += f.power[j] * dt;
                f.positive_work[j] += f.power[j].max(0.0) * dt;
            }
        }
        self.apply_obstacle_forces();
        self.pipeline.step(
            Vector::ZERO,
            &self.params,
            &mut self.islands,
            &mut self.broad,
            &mut self.narrow,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft,
            &mut self.ccd,
            &(),
            &(),
        );
        self.time += dt;
        self.steps += 1;
        if self.wake.is_some() {
            self.step_wake(dt);
        }
        for (i, f) in self.fish.iter().enumerate() {
            let rb = &self.bodies[f.bodies[0]];
            let v = rb.linvel();
            if !v.x.is_finite() || !v.y.is_finite() || v.length() > 20.0 {
                return Err(SimError::Diverged(format!(
                    "fish {i} at t = {:.3} s (head speed {:?})",
                    self.time, v
                )));
            }
        }
        Ok(())
    }

    /// Computes and applies the servos' and hydrodynamic forces of
    /// every fish without stepping the physics (for benchmarks; [`World::step`]
    /// does this itself). It also takes the servos' power of the last step
    /// ([`Fish::power`]), so a [`World::step`] right after it counts none
    /// for that step: not for energy measurements.
    pub fn apply_forces(&mut self) {
        let dt = self.dt;
        for fi in 0..self.fish.len() {
            self.apply_fish_forces(fi, dt);
        }
    }

    /// Runs `n` steps.
    pub fn run_steps(&mut self, n: u64) -> Result<(), SimError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Moves the wake's vortices and lets every fish shed at its tail-beat
    /// extremes (after the physics step).
    fn step_wake(&mut self, dt: f64) {
        let Some(wake) = self.wake.as_mut() else {
            return;
        };
        wake.advance(dt, self.current.unwrap_or([0.0; 2]));
        for (i, f) in self.fish.iter().enumerate() {
            let b = &f.params.body;
            let head = &self.bodies[f.bodies[0]];
            let tail = &self.bodies[f.bodies[3]];
            let pose = *tail.position();
            let te =
                pose.transform_point(Vector::new((-b.link_lengths[2] - b.fin_chord) as Real, 0.0));
            let t = v2(pose.rotation.transform_vector(Vector::X));
            let n = [-t[1], t[0]];
            let v = v2(tail.velocity_at_point(te));
            let h = &f.params.hydro;
            wake.observe(
                i,
                &TailState {
                    trailing_edge: v2(te),
                    head: v2(head.translation()),
                    heading: head.rotation().angle() as f64,
                    lateral_velocity: hydro::dot(v, n),
                    velocity: v2(head.linvel()),
                    circulation_per_velocity: h.c_tail * std::f64::consts::PI * b.fin_span_tip
                        / 4.0,
                },
            );
        }
    }

    fn apply_fish_forces(&mut self, fi: usize, dt: f64) {
        let f = &mut self.fish[fi];
        // The bodies' angles (one atan2 each) and angular velocities.
        let mut angle = [0.0f64; 4];
        let mut angvel = [0.0f64; 4];
        for (k, &h) in f.bodies.iter().enumerate() {
            let rb = &self.bodies[h];
            angle[k] = rb.rotation().angle() as f64;
            angvel[k] = rb.angvel() as f64;
        }
        // Servos (section 2.1) tracking the controller's theta_i.
        let targets = f.targets;
        let mut drives: [Real; 3] = [0.0; 3];
        for (j, &target) in targets.iter().enumerate() {
            let ang = wrap(angle[j + 1] - angle[j]);
            let spd = angvel[j + 1] - angvel[j];
            // Servo works in the CPG's sign convention.
            let servo = &f.params.servos[j];
            let drive = servo.drive_torque(target, JOINT_SIGN * ang, JOINT_SIGN * spd);
            // Energy: the previous step's torque times the angle the joint
            // moved in that step (docs/wake.md, "Energy").
            if f.started {
                let moved = wrap(JOINT_SIGN * ang - f.angles[j]);
                f.power[j] = f.torques[j] * moved / dt;
            }
            f.angles[j] = JOINT_SIGN * ang;
            f.torques[j] = drive - servo.back_emf_damping() * JOINT_SIGN * spd;
            f.speeds[j] = JOINT_SIGN * spd;
            // The back-EMF part is the multibody's implicit joint damping.
            drives[j] = (JOINT_SIGN * drive) as Real;
        }
        // Per body: its forces reset, the servo torques, then the
        // hydrodynamic forces per strip, each added as soon as it is computed
        // (adding a force changes neither the body's pose nor its velocities,
        // which the next strips read). Per body, the forces and torques
        // accumulate in the same order as when all servo torques were added
        // first.
        let h = &f.params.hydro;
        let b = &f.params.body;
        let kappa = h.added_mass_folded;
        let first = !f.started;
        f.started = true;
        // The wake's velocity as this fish feels it (None: no wake, the
        // arithmetic below is exactly that of the model without one).
        let wake = self.wake.as_ref();
        let current = self.current;
        let flow = |p: Vector| match (wake, current) {
            (None, None) => None,
            (Some(w), None) => Some(w.flow_for(fi, v2(p))),
            (None, Some(c)) => Some(c),
            (Some(w), Some(c)) => Some(hydro::add(w.flow_for(fi, v2(p)), c)),
        };
        for k in 0..4 {
            let rb = &mut self.bodies[f.bodies[k]];
            rb.reset_forces(false);
            rb.reset_torques(false);
            // Servo j drives link j + 1 against link j: body k gets
            // +drive_{k-1}, then -drive_k (the order of the accumulation in
            // f32 is that of the joints).
            if k > 0 {
                rb.add_torque(drives[k - 1], true);
            }
            if k < 3 {
                rb.add_torque(-drives[k], true);
            }
            let pose = *rb.position();
            let t = v2(pose.rotation.transform_vector(Vector::X));
            let n = [-t[1], t[0]];
            for (s, prev) in f.strips[k].strips.iter().zip(f.prev[k].iter_mut()) {
                let p = pose.transform_point(Vector::new(s.x as Real, 0.0));
                let v = v2(rb.velocity_at_point(p));
                // In a wake: the strip's velocity relative to the water,
                // and the folded added mass's reaction to the water's
                // acceleration along the strip's path, kappa m_a du/dt.
                let u = flow(p);
                let v = match u {
                    Some(u) => hydro::sub(v, u),
                    None => v,
                };
                let mut force = hydro::resistive_force(s, v, t, n);
                if !first {
                    let fa = hydro::added_mass_force(s.added_mass, kappa, v, n, prev.v, prev.n, dt);
                    force = hydro::add(force, fa);
                    if let Some(u) = u {
                        let du = hydro::scale(hydro::sub(u, prev.u), kappa * s.added_mass / dt);
                        force = hydro::add(force, du);
                    }
                }
                prev.v = v;
                prev.n = n;
                if let Some(u) = u {
                    prev.u = u;
                }
                rb.add_force_at_point(vr(force), p, true);
            }
            if k == 0
                && let Some(hs) = f.hold
            {
                // The sting of `hold_fish` (its damping is the multibody's).
                let o = pose.translation;
                let d = hydro::sub(v2(o), hs.origin);
                let force = match hs.hold {
                    Hold::Clamped => hydro::scale(d, -hs.k_lin),
                    Hold::Rail => {
                        // Across the rail only: spring and explicit damping.
                        let nl = [-hs.heading.sin(), hs.heading.cos()];
                        let vl = hydro::dot(v2(rb.velocity_at_point(o)), nl);
                        hydro::scale(nl, -hs.k_lin * hydro::dot(d, nl) - hs.c_lat * vl)
                    }
                };
                rb.add_force_at_point(vr(force), o, true);
                rb.add_torque(
                    (-hs.k_ang * wrap(pose.rotation.angle() as f64 - hs.heading)) as Real,
                    true,
                );
            }
            if k == 0 {
                // Nose drag and the pectoral fins' lateral resistance.
                let nose = pose.transform_point(Vector::new(b.head_length as Real, 0.0));
                let v = v2(rb.velocity_at_point(nose));
                let v = flow(nose).map_or(v, |u| hydro::sub(v, u));
                let area = b.head_width * b.head_depth * std::f64::consts::FRAC_PI_4;
                let fd = hydro::nose_drag(h.rho, h.cd_nose, area, v, t);
                let pp = pose.transform_point(Vector::new(
                    (b.head_length - b.pectoral_position) as Real,
                    0.0,
                ));
                let v = v2(rb.velocity_at_point(pp));
                let v = flow(pp).map_or(v, |u| hydro::sub(v, u));
                let vn = hydro::dot(v, n);
                let fp = hydro::scale(
                    n,
                    -0.5 * h.rho * h.cn_pectoral * b.pectoral_area * vn.abs() * vn,
                );
                rb.add_force_at_point(vr(fd), nose, true);
                rb.add_force_at_point(vr(fp), pp, true);
            }
            if k == 3 {
                let te = pose
                    .transform_point(Vector::new((-b.link_lengths[2] - b.fin_chord) as Real, 0.0));
                let v = v2(rb.velocity_at_point(te));
                let v = flow(te).map_or(v, |u| hydro::sub(v, u));
                let fl = hydro::lighthill_force(h.rho, b.fin_span_tip, h.c_tail, v, t, n);
                rb.add_force_at_point(vr(fl), te, true);
            }
        }
    }

    fn apply_obstacle_forces(&mut self) {
        let Some((ob, h, _)) = &self.obstacle else {
            return;
        };
        let rb = &mut self.bodies[*h];
        rb.reset_forces(false);
        rb.reset_torques(false);
        let v = v2(rb.linvel());
        let w = rb.angvel() as f64;
        let m_tot = rb.mass() as f64;
        let speed = hydro::dot(v, v).sqrt();
        // Coulomb floor friction, regularised below `stick_speed`, applied as
        // an (implicit) velocity damping so that it cannot overshoot.
        let fric = ob.friction * ob.mass * G;
        let c_lin = fric / (m_tot * speed.max(ob.stick_speed));
        let inertia = m_tot * (ob.length.powi(2) + ob.thickness.powi(2)) / 12.0;
        let torque = fric * ob.length / 4.0;
        let c_ang = torque / (inertia * w.abs().max(2.0 * ob.stick_speed / ob.length));
        // Water drag, broadside (along the obstacle's local x) and edgewise.
        let rot = *rb.rotation();
        let t = v2(rot.transform_vector(Vector::X));
        let n = [-t[1], t[0]];
        let vx = hydro::dot(v, t);
        let vy = hydro::dot(v, n);
        let kx = 0.5 * 1000.0 * ob.drag_cd * ob.length * ob.height;
        let ky = 0.5 * 1000.0 * 1.0 * ob.thickness * ob.height;
        let drag = hydro::add(
            hydro::scale(t, -kx * vx.abs() * vx),
            hydro::scale(n, -ky * vy.abs() * vy),
        );
        rb.set_linear_damping(c_lin as Real);
        rb.set_angular_damping(c_ang as Real);
        rb.add_force(vr(drag), true);
    }
}

//! The host computer in the tank: a `shoal-control` controller (the same
//! code `shoal control` runs against the pool's camera and radio) driven by
//! the simulated overhead camera and talking to the simulated fish only
//! through the fleet's link session.
//!
//! Every camera frame the run loop calls [`Host::frame`]: the camera's
//! observations become a [`shoal_control::Frame`] (fish i has link address
//! i + 1; time stamps are the simulated clock in µs, so a run is as
//! deterministic as the physics), the controller steps on it and on the
//! fleet's [`Telemetry`](shoal_control::Telemetry), and its commands go out through
//! [`Fleet::command`] (SET_GAIT, or STOP as nu = 0). The fleet sends a
//! command only when it differs from the last one sent to that fish, as
//! `shoal control`'s radio deduplicates. The controller's events become run
//! events, with the time in seconds and the fish as an index.
//!
//! The simulated camera reports the obstacle's true pose (no noise): the
//! thesis gives no figure for how well its camera tracked the obstacle.

use shoal_control::{Addressed, Command, Controller, Frame, Observation, Pose, Progress};

use crate::camera;
use crate::error::SimError;
use crate::fleet::Fleet;
use crate::output::{Event, RunOutput};
use crate::world::World;

/// The link address of fish index `i` (the fleet numbers fish 1, 2, ...).
pub fn address(i: usize) -> Result<u8, SimError> {
    u8::try_from(i + 1)
        .ok()
        .filter(|a| (1..=254).contains(a))
        .ok_or_else(|| SimError::param("fish", format!("no link address for fish index {i}")))
}

/// The camera's observations (and the world's obstacle) as the frame a
/// host controller sees, stamped `t_us`.
pub fn to_frame(obs: &[camera::Observation], world: &World, t_us: u64) -> Result<Frame, SimError> {
    let fish = obs
        .iter()
        .map(|o| {
            Ok(Observation {
                fish: address(o.fish)?,
                pose: Pose {
                    x: o.x,
                    y: o.y,
                    heading: o.heading,
                },
                speed: o.speed,
            })
        })
        .collect::<Result<Vec<_>, SimError>>()?;
    Ok(Frame {
        t_us,
        fish,
        obstacle: world.obstacle_pose().map(|p| Pose {
            x: p.x,
            y: p.y,
            heading: p.heading,
        }),
    })
}

/// A host controller in the loop of a simulated run (module documentation).
pub struct Host<C: Controller> {
    ctl: C,
    cmds: Vec<Addressed>,
}

impl<C: Controller> Host<C> {
    /// The host running `ctl`.
    pub fn new(ctl: C) -> Self {
        Self {
            ctl,
            cmds: Vec::new(),
        }
    }

    /// The controller.
    pub fn controller(&self) -> &C {
        &self.ctl
    }

    /// The controller, mutably (for its own methods, e.g. the obstacle
    /// task's `next_task`).
    pub fn controller_mut(&mut self) -> &mut C {
        &mut self.ctl
    }

    /// One host cycle on the camera frame `obs` taken at `now_us`: the
    /// controller steps, its commands go to the fleet, its events to
    /// `out`. A command to an address that is not a fish of the fleet, or
    /// one the protocol cannot carry, is an error (the controllers'
    /// validation keeps theirs in range).
    pub fn frame(
        &mut self,
        obs: &[camera::Observation],
        world: &World,
        fleet: &mut Fleet,
        now_us: u64,
        out: &mut RunOutput,
    ) -> Result<Progress, SimError> {
        let frame = to_frame(obs, world, now_us)?;
        let link = fleet.telemetry();
        self.cmds.clear();
        let progress = self.ctl.step(&frame, &link, &mut self.cmds);
        for c in &self.cmds {
            let i = usize::from(c.fish)
                .checked_sub(1)
                .filter(|&i| i < fleet.len())
                .ok_or_else(|| {
                    SimError::param(
                        "fish",
                        format!("the {} controller commanded address {}, which is not a fish of the tank", self.ctl.name(), c.fish),
                    )
                })?;
            match c.command {
                Command::Gait { nu, x } => fleet.command(i, nu, x, now_us)?,
                Command::Stop => fleet.command(i, 0.0, 0.0, now_us)?,
            };
        }
        self.take_events(out);
        Ok(progress)
    }

    /// Moves the controller's pending events into `out`.
    pub fn take_events(&mut self, out: &mut RunOutput) {
        for e in self.ctl.take_events() {
            out.events.push(Event {
                t: e.t_us as f64 * 1e-6,
                kind: e.kind,
                fish: e.fish.and_then(|a| usize::from(a).checked_sub(1)),
                text: e.text,
            });
        }
    }

    /// The controller's summary (`Controller::summary`).
    pub fn summary(&self) -> serde_json::Value {
        self.ctl.summary()
    }
}

//! One fish swimming or turning under a command schedule (sections 3.1.4,
//! 3.3): the speed along the beat-averaged path, the camera's speed, the
//! yaw rate and, turning, the radius of the fitted circle (Table 3.2,
//! Fig. 3.7).

use crate::board::{fish_config, whole_us};
use crate::camera::{Camera, stream};
use crate::energy::EnergyRecord;
use crate::error::SimError;
use crate::fleet::Fleet;
use crate::hydro::V2;
use crate::measure::{fit_circle, steady_speed};
use crate::output::{Event, Flow, Monitor, RunOutput, Summary, frame};
use crate::scenario::{Kind, Scenario};
use crate::world::{Pose2, World};

pub(crate) fn run_single(s: &Scenario, monitor: &mut dyn Monitor) -> Result<RunOutput, SimError> {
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
    if let Some(w) = &s.wake {
        world.set_wake(w.clone())?;
    }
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
    out.energy = s.energy.clone().map(EnergyRecord::new);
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
    // The heading hold: sent once at its time; the board reads the head's
    // yaw every tick from the start (off, the reading changes nothing).
    let mut hold = s
        .heading
        .as_ref()
        .map(|h| (h, false, crate::heading::HeadingTrace::new(every), 0.0f64));
    out.frames.push(frame(&world, &fleet));
    out.sample_energy(&world);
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
        if let Some((h, sent, _, e0)) = hold.as_mut()
            && !*sent
            && h.t <= world.time() + 1e-9
        {
            fleet.heading(0, Some((h.target_rad(), h.gain, h.limit)), now_us)?;
            *sent = true;
            let yaw = world.fish_pose(0).map(|p| p.0.heading).unwrap_or(0.0);
            *e0 = crate::heading::wrap_pi(h.target_rad() - yaw);
            out.events.push(Event {
                t: world.time(),
                kind: "command".into(),
                fish: Some(0),
                text: format!(
                    "SET_HEADING target = {:.1} deg, gain = {}, limit = {} rad",
                    h.target_rad().to_degrees(),
                    h.gain,
                    h.limit
                ),
            });
        }
        if hold.is_some() {
            // The board's heading sensor: the head's yaw.
            let yaw = world.fish_pose(0).map(|p| p.0.heading).unwrap_or(0.0);
            fleet.sense_heading(0, yaw)?;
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
        if let Some((h, true, trace, _)) = hold.as_mut() {
            let yaw = world.fish_pose(0).map(|p| p.0.heading).unwrap_or(0.0);
            trace.push(world.time(), crate::heading::wrap_pi(h.target_rad() - yaw));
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
            out.sample_energy(&world);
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
        energy: out.energy.as_ref().map(|e| e.summary(&world)),
        ..Summary::default()
    };
    if let Some((h, _, trace, e0)) = &hold {
        out.summary.heading = Some(trace.summary(h, last.freq, *e0, h.t, world.time())?);
    }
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

//! The MCAP log of a run (via `shoal_link::mcap_log`), with Foxglove
//! JSON-schema channels: `/tf` (a frame per fish), `/scene` (tank, obstacle,
//! fish outlines and trails), `/events` (foxglove.Log), and per fish
//! `/fish_i/state` (joint angles, CPG targets and phases, commands) and
//! `/fish_i/camera` (the camera's observations); `/obstacle` (pose);
//! `/formation/phases` (formation scenario: first-joint phases, the
//! neighbour pairs' phase differences and the max antiphase error);
//! `/link/tx` (`shoal.link.Packet`: every command frame the host put on the
//! radio, SET_GAIT and STOP, retries included, decoded and as wire hex).

use serde_json::json;
use shoal_link::mcap_log::{ChannelId, McapLogger, foxglove};

use crate::error::SimError;
use crate::run::RunOutput;

fn ns(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

fn link_err(e: shoal_link::Error) -> SimError {
    SimError::Peer(format!("link: {e}"))
}

fn colour(i: usize) -> foxglove::Color {
    const C: [[f64; 3]; 8] = [
        [0.12, 0.47, 0.71],
        [1.0, 0.5, 0.05],
        [0.17, 0.63, 0.17],
        [0.84, 0.15, 0.16],
        [0.58, 0.4, 0.74],
        [0.55, 0.34, 0.29],
        [0.89, 0.47, 0.76],
        [0.09, 0.75, 0.81],
    ];
    let c = C[i % C.len()];
    foxglove::Color {
        r: c[0],
        g: c[1],
        b: c[2],
        a: 1.0,
    }
}

fn pt(p: [f64; 2]) -> foxglove::Vector3 {
    foxglove::Vector3 {
        x: p[0],
        y: p[1],
        z: 0.0,
    }
}

fn line(
    points: Vec<foxglove::Vector3>,
    thickness: f64,
    color: foxglove::Color,
) -> foxglove::LinePrimitive {
    foxglove::LinePrimitive {
        kind: 0,
        pose: foxglove::Pose::planar(0.0, 0.0, 0.0),
        thickness,
        scale_invariant: false,
        points,
        color,
        ..Default::default()
    }
}

/// Trail length in the scene (frames).
const TRAIL: usize = 250;
/// The trails are rewritten every this many frames (they persist between).
const TRAIL_EVERY: usize = 10;
/// Trail points are every this many frames.
const TRAIL_STRIDE: usize = 5;

/// Writes the run's MCAP log to any seekable writer.
pub fn write_mcap<W: std::io::Write + std::io::Seek>(out: &RunOutput, w: W) -> Result<W, SimError> {
    let mut log = McapLogger::new(w).map_err(link_err)?;
    let tf = log
        .add_foxglove_channel("/tf", foxglove::Schema::FrameTransform)
        .map_err(link_err)?;
    let scene = log
        .add_foxglove_channel("/scene", foxglove::Schema::SceneUpdate)
        .map_err(link_err)?;
    let events = log
        .add_foxglove_channel("/events", foxglove::Schema::Log)
        .map_err(link_err)?;
    let nfish = out.frames.first().map(|f| f.fish.len()).unwrap_or(0);
    let state_schema = json!({
        "type": "object",
        "properties": {
            "timestamp": {"type": "object"},
            "joints": {"type": "array", "items": {"type": "number"}},
            "targets": {"type": "array", "items": {"type": "number"}},
            "phases": {"type": "array", "items": {"type": "number"}},
            "nu": {"type": "number"}, "x": {"type": "number"},
            "com": {"type": "array", "items": {"type": "number"}}
        }
    });
    let cam_schema = json!({
        "type": "object",
        "properties": {
            "timestamp": {"type": "object"},
            "x": {"type": "number"}, "y": {"type": "number"},
            "heading": {"type": "number"}, "speed": {"type": "number"}
        }
    });
    let mut state: Vec<ChannelId> = Vec::new();
    let mut cam: Vec<ChannelId> = Vec::new();
    for i in 0..nfish {
        state.push(
            log.add_channel(
                &format!("/fish_{i}/state"),
                "shoal.sim.FishState",
                &state_schema,
            )
            .map_err(link_err)?,
        );
        cam.push(
            log.add_channel(
                &format!("/fish_{i}/camera"),
                "shoal.sim.Observation",
                &cam_schema,
            )
            .map_err(link_err)?,
        );
    }
    let obstacle_ch = log
        .add_foxglove_channel("/obstacle", foxglove::Schema::PosesInFrame)
        .map_err(link_err)?;
    let formation_ch = match &out.formation {
        Some(_) => Some(
            log.add_channel(
                "/formation/phases",
                "shoal.sim.FormationPhases",
                &json!({
                    "type": "object",
                    "properties": {
                        "timestamp": {"type": "object"},
                        "phases": {"type": "array", "items": {"type": "number"}},
                        "pairs": {"type": "array", "items": {"type": "array"}},
                        "differences": {"type": "array", "items": {"type": "number"}},
                        "max_error": {"type": "number"}
                    }
                }),
            )
            .map_err(link_err)?,
        ),
        None => None,
    };
    // Merge the streams in time order (frames, camera, events), frames first
    // at equal times, so that the file is sorted by log time.
    let mut cam_i = 0;
    let mut ev_i = 0;
    let mut tx_i = 0;
    let static_entities = static_scene(out);
    for (fi, f) in out.frames.iter().enumerate() {
        let t = ns(f.t);
        while ev_i < out.events.len() && ns(out.events[ev_i].t) <= t {
            let e = &out.events[ev_i];
            let level = if e.kind == "timeout" || e.kind == "warning" {
                3
            } else {
                2
            };
            log.log(events, ns(e.t), level, &e.kind, &e.text)
                .map_err(link_err)?;
            ev_i += 1;
        }
        while tx_i < out.link_tx.len() && out.link_tx[tx_i].0 <= t {
            let (at, p) = &out.link_tx[tx_i];
            log.log_packet("/link/tx", *at, p).map_err(link_err)?;
            tx_i += 1;
        }
        while cam_i < out.camera.len() && ns(out.camera[cam_i].t) <= t {
            let o = &out.camera[cam_i];
            if let Some(&ch) = cam.get(o.fish) {
                log.write_json(
                    ch,
                    ns(o.t),
                    &json!({"timestamp": foxglove::Time::from_ns(ns(o.t)), "x": o.x, "y": o.y,
                            "heading": o.heading, "speed": o.speed}),
                )
                .map_err(link_err)?;
            }
            cam_i += 1;
        }
        for (i, fish) in f.fish.iter().enumerate() {
            log.write(
                tf,
                t,
                &foxglove::FrameTransform::planar(
                    t,
                    "tank",
                    &format!("fish_{i}"),
                    fish.pose.x,
                    fish.pose.y,
                    fish.pose.heading,
                ),
            )
            .map_err(link_err)?;
            log.write_json(
                state[i],
                t,
                &json!({"timestamp": foxglove::Time::from_ns(t), "joints": fish.joints,
                        "targets": fish.targets, "phases": fish.phases,
                        "nu": fish.command.0, "x": fish.command.1, "com": fish.com}),
            )
            .map_err(link_err)?;
        }
        if let (Some(ch), Some(rec)) = (formation_ch, &out.formation)
            && fi < rec.errors.len()
        {
            let np = rec.pairs.len();
            let phases: Vec<f64> = f.fish.iter().map(|x| x.phases[0]).collect();
            log.write_json(
                ch,
                t,
                &json!({"timestamp": foxglove::Time::from_ns(t), "phases": phases,
                        "pairs": rec.pairs, "differences": &rec.differences[fi * np..(fi + 1) * np],
                        "max_error": rec.errors[fi]}),
            )
            .map_err(link_err)?;
        }
        if let Some(p) = f.obstacle {
            log.write(
                obstacle_ch,
                t,
                &foxglove::PosesInFrame {
                    timestamp: foxglove::Time::from_ns(t),
                    frame_id: "tank".into(),
                    poses: vec![foxglove::Pose::planar(p.x, p.y, p.heading)],
                },
            )
            .map_err(link_err)?;
        }
        // The scene: static parts, obstacle, fish outlines and trails.
        let mut entities = static_entities.clone();
        for e in entities.iter_mut() {
            e.timestamp = foxglove::Time::from_ns(t);
        }
        if let (Some(p), Some((ob, _))) = (f.obstacle, &out.obstacle) {
            entities.push(foxglove::SceneEntity {
                timestamp: foxglove::Time::from_ns(t),
                frame_id: "tank".into(),
                id: "obstacle".into(),
                cubes: vec![foxglove::ShapePrimitive {
                    pose: foxglove::Pose::planar(p.x, p.y, p.heading),
                    size: foxglove::Vector3 {
                        x: ob.thickness,
                        y: ob.length,
                        z: ob.height,
                    },
                    color: foxglove::Color {
                        r: 0.55,
                        g: 0.3,
                        b: 0.1,
                        a: 1.0,
                    },
                }],
                ..Default::default()
            });
        }
        let trail_due = fi % TRAIL_EVERY == 0 || fi + 1 == out.frames.len();
        let from = fi.saturating_sub(TRAIL);
        for (i, fish) in f.fish.iter().enumerate() {
            if trail_due {
                let trail: Vec<_> = out.frames[from..=fi]
                    .iter()
                    .step_by(TRAIL_STRIDE)
                    .filter_map(|g| g.fish.get(i).map(|x| pt([x.pose.x, x.pose.y])))
                    .collect();
                let mut faded = colour(i);
                faded.a = 0.5;
                entities.push(foxglove::SceneEntity {
                    timestamp: foxglove::Time::from_ns(t),
                    frame_id: "tank".into(),
                    id: format!("fish_{i}_trail"),
                    lines: vec![line(trail, 0.005, faded)],
                    ..Default::default()
                });
            }
            entities.push(foxglove::SceneEntity {
                timestamp: foxglove::Time::from_ns(t),
                frame_id: "tank".into(),
                id: format!("fish_{i}"),
                lines: vec![line(
                    fish.outline.iter().map(|&p| pt(p)).collect(),
                    0.02,
                    colour(i),
                )],
                ..Default::default()
            });
        }
        log.write(
            scene,
            t,
            &foxglove::SceneUpdate {
                deletions: vec![],
                entities,
            },
        )
        .map_err(link_err)?;
    }
    while ev_i < out.events.len() {
        let e = &out.events[ev_i];
        log.log(events, ns(e.t), 2, &e.kind, &e.text)
            .map_err(link_err)?;
        ev_i += 1;
    }
    for (at, p) in &out.link_tx[tx_i..] {
        log.log_packet("/link/tx", *at, p).map_err(link_err)?;
    }
    log.finish().map_err(link_err)
}

fn static_scene(out: &RunOutput) -> Vec<foxglove::SceneEntity> {
    let mut v = Vec::new();
    let grey = foxglove::Color {
        r: 0.4,
        g: 0.4,
        b: 0.4,
        a: 1.0,
    };
    if let Some(t) = &out.tank {
        let (l, w) = (t.length, t.width);
        let mut lines = vec![line(
            vec![
                pt([0.0, 0.0]),
                pt([l, 0.0]),
                pt([l, w]),
                pt([0.0, w]),
                pt([0.0, 0.0]),
            ],
            t.wall,
            grey,
        )];
        if let Some((ob, start)) = &out.obstacle {
            let wall = (w - ob.length - 0.02) / 2.0;
            let dx = start.x + ob.thickness / 4.0;
            lines.push(line(
                vec![pt([dx, 0.0]), pt([dx, wall])],
                ob.thickness / 2.0,
                grey,
            ));
            lines.push(line(
                vec![pt([dx, w - wall]), pt([dx, w])],
                ob.thickness / 2.0,
                grey,
            ));
        }
        v.push(foxglove::SceneEntity {
            frame_id: "tank".into(),
            id: "tank".into(),
            lines,
            ..Default::default()
        });
    }
    v
}

/// Writes the MCAP log to a file.
pub fn write_mcap_file(out: &RunOutput, path: &str) -> Result<(), SimError> {
    let f = std::fs::File::create(path).map_err(|e| SimError::io(path, e))?;
    let w = std::io::BufWriter::new(f);
    let mut w = write_mcap(out, w)?;
    std::io::Write::flush(&mut w).map_err(|e| SimError::io(path, e))?;
    Ok(())
}

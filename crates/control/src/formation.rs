//! Formation swimming (section 4.3): a diamond of fish swims along +x, each
//! on its own lane, at the common frequency; the host only steers. The
//! antiphase coupling of the body waves (eq. 4.9) runs on board
//! (shoal-fish's `set_coupling` with the neighbours' PHASE frames); this
//! controller is the host of the simulator's formation runs too
//! (`shoal_sim2d::formation_run`).
//!
//! * **Lanes.** `shoal_formation::Formation::diamond(&diamond)` gives the
//!   lattice (column c, front = 0; lateral l in half-steps, left = smaller
//!   l); the scenario's fish are its positions in label order, and fish i's
//!   lane is y_i = W/2 - l_i `lateral_spacing` / 2 (W the arena's width;
//!   left = +y).
//! * **Steering.** Every frame each fish is sent SET_GAIT (`freq`, X) with
//!   X = [`steer_to`] of its pose averaged over the last beat period
//!   ([`PoseAverager`], 1 / `freq` s of frames at the loop's rate: the head
//!   yaws at the beat frequency) to the point `lookahead` ahead on its lane,
//!   (x_avg + `lookahead`, y_i), gain `steer_gain`, |X| <= `max_offset`. The
//!   frequency never changes: it is the common omega of the coupling law.
//!   Longitudinal spacing is not controlled.
//! * **End.** Done (event `far_wall`) when the camera sees a nose (the pose
//!   plus `nose` along +x, the swimming direction, as the simulator)
//!   within `wall_margin` of the far wall x = L; or at `duration` if given
//!   (event `end`).

use serde::{Deserialize, Serialize};

use crate::error::{ControlError, frequency, in_range, positive_max};
use crate::goto::MAX_DURATION_S;
use crate::scenario::Arena;
use crate::steer::{MAX_X, PoseAverager, is_lost, steer_to};
use crate::types::{Addressed, Command, Controller, Event, Frame, Progress, Telemetry};

/// Half-width a fish needs beside its lane (pectoral fins, tail beat), m
/// (`shoal_sim2d::formation_run`).
pub const HALF_WIDTH_M: f64 = 0.15;

/// How the fish's PHASE frames reach their neighbours (eq. 4.9's coupling
/// runs on the fish; this only says which way the frames travel).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseLink {
    /// The fish hear each other's PHASE broadcasts on the one shared radio
    /// (the thesis's set-up): the host does nothing.
    #[default]
    Broadcast,
    /// Each fish has its own radio to the host, which relays every PHASE
    /// frame to the other fish's ports (`RadioConfig::relay_phase`).
    Relayed,
}

impl PhaseLink {
    /// Checks the choice against the radio: a shared radio already carries
    /// the broadcasts (relaying would double every frame), fish on their own
    /// ports hear nothing of each other without the relay. Returns whether
    /// the host relays.
    pub fn relay_on(self, radio_shared: bool, field: &str) -> Result<bool, ControlError> {
        match (self, radio_shared) {
            (PhaseLink::Broadcast, true) => Ok(false),
            (PhaseLink::Relayed, false) => Ok(true),
            (PhaseLink::Relayed, true) => Err(ControlError::invalid(
                field,
                "`relayed` needs one radio per fish: on a shared radio every fish hears the PHASE broadcasts, and relaying would send each frame twice",
            )),
            (PhaseLink::Broadcast, false) => Err(ControlError::invalid(
                field,
                "fish on their own radios do not hear each other's PHASE broadcasts: use `relayed`",
            )),
        }
    }
}

/// The parameters of [`FormationSwim`] (scenario table
/// `[controller.formation]`), section 4.3.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FormationParams {
    /// Column lengths of the diamond, front first (consecutive lengths
    /// differ by an odd number), e.g. [2, 3, 2]; 2..=14 fish.
    pub diamond: Vec<usize>,
    /// Distance between adjacent fish of a column, m (two lattice
    /// half-steps), [0.3, 10].
    pub lateral_spacing: f64,
    /// Common frequency nu, Hz, [0.5, 3].
    pub freq: f64,
    /// Steering gain (X per rad of bearing error), (0, 20].
    pub steer_gain: f64,
    /// Largest |X|, rad, (0, 1].
    pub max_offset: f64,
    /// Distance ahead of the fish of its steering point, m, (0, 10].
    pub lookahead: f64,
    /// Done when a nose is this close to the far wall, m, (0, L).
    pub wall_margin: f64,
    /// Distance from the camera's pose point (joint 1) to the nose, m,
    /// [0, 1] (0.16 for the thesis robot, section 2.1).
    pub nose: f64,
    /// Done after this long, s, (0, 36000]; none: only the far wall ends it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
    /// How the PHASE frames travel between the fish (read by the loop's
    /// radio, not by the steering).
    pub phase_link: PhaseLink,
}

impl Default for FormationParams {
    fn default() -> Self {
        Self {
            diamond: vec![2, 3, 2],
            lateral_spacing: 0.5,
            freq: 1.0,
            steer_gain: 1.0,
            max_offset: 0.3,
            lookahead: 0.5,
            wall_margin: 0.3,
            nose: 0.16,
            duration: None,
            phase_link: PhaseLink::Broadcast,
        }
    }
}

impl FormationParams {
    /// The diamond.
    pub fn formation(&self, prefix: &str) -> Result<shoal_formation::Formation, ControlError> {
        shoal_formation::Formation::diamond(&self.diamond)
            .map_err(|e| ControlError::invalid(format!("{prefix}.diamond"), e))
    }

    /// Each position's lane y in label order, m (module documentation).
    pub fn lanes(&self, arena: &Arena) -> Result<Vec<f64>, ControlError> {
        let f = self.formation("formation")?;
        Ok(f.positions()
            .iter()
            .map(|p| arena.width / 2.0 - p.lateral as f64 * self.lateral_spacing / 2.0)
            .collect())
    }

    /// Checks every value against the arena and the number of fish
    /// (`prefix`: the table's name in errors).
    pub fn validate(&self, prefix: &str, arena: &Arena, fish: usize) -> Result<(), ControlError> {
        let f = |n: &str| format!("{prefix}.{n}");
        let form = self.formation(prefix)?;
        let n = form.len();
        if !(2..=14).contains(&n) {
            return Err(ControlError::invalid(
                f("diamond"),
                format!("needs 2..=14 fish, got {n}"),
            ));
        }
        if fish != n {
            return Err(ControlError::invalid(
                f("diamond"),
                format!(
                    "the diamond {:?} has {n} positions, the scenario {fish} fish",
                    self.diamond
                ),
            ));
        }
        in_range(
            &f("lateral_spacing"),
            self.lateral_spacing,
            2.0 * HALF_WIDTH_M,
            10.0,
        )?;
        frequency(&f("freq"), self.freq)?;
        positive_max(&f("steer_gain"), self.steer_gain, 20.0)?;
        positive_max(&f("max_offset"), self.max_offset, MAX_X)?;
        positive_max(&f("lookahead"), self.lookahead, 10.0)?;
        in_range(&f("nose"), self.nose, 0.0, 1.0)?;
        if !(self.wall_margin.is_finite()
            && self.wall_margin > 0.0
            && self.wall_margin < arena.length)
        {
            return Err(ControlError::invalid(
                f("wall_margin"),
                format!(
                    "must be in (0, {}) m (the arena's length), got {}",
                    arena.length, self.wall_margin
                ),
            ));
        }
        if let Some(d) = self.duration {
            positive_max(&f("duration"), d, MAX_DURATION_S)?;
        }
        let lanes = self.lanes(arena)?;
        let lo = lanes.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = lanes.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if lo - HALF_WIDTH_M <= 0.0 || hi + HALF_WIDTH_M >= arena.width {
            return Err(ControlError::invalid(
                f("lateral_spacing"),
                format!(
                    "the diamond's lanes span y = {lo:.2} .. {hi:.2} m, which does not fit the arena's width {} m",
                    arena.width
                ),
            ));
        }
        Ok(())
    }
}

#[derive(Debug, Clone)]
struct FishState {
    fish: u8,
    lane: f64,
    avg: PoseAverager,
    last_seen: Option<u64>,
    lane_err_sum: f64,
    lane_err_n: u64,
    last_x: Option<f64>,
}

/// Formation swimming (module documentation).
#[derive(Debug, Clone)]
pub struct FormationSwim {
    params: FormationParams,
    arena: Arena,
    fish: Vec<FishState>,
    t0: Option<u64>,
    elapsed_s: f64,
    ended_at_wall: bool,
    done: bool,
    events: Vec<Event>,
}

impl FormationSwim {
    /// The controller for the scenario's fish `fish` (label order) in
    /// `arena`, with camera frames at `frame_rate_hz` (the beat window).
    pub fn new(
        params: &FormationParams,
        arena: &Arena,
        fish: &[u8],
        frame_rate_hz: f64,
    ) -> Result<Self, ControlError> {
        arena.validate("arena")?;
        params.validate("formation", arena, fish.len())?;
        positive_max("loop.rate_hz", frame_rate_hz, 1000.0)?;
        let lanes = params.lanes(arena)?;
        let window = PoseAverager::beat_frames(params.freq, frame_rate_hz);
        Ok(Self {
            params: params.clone(),
            arena: *arena,
            fish: fish
                .iter()
                .zip(lanes)
                .map(|(&a, lane)| FishState {
                    fish: a,
                    lane,
                    avg: PoseAverager::new(window),
                    last_seen: None,
                    lane_err_sum: 0.0,
                    lane_err_n: 0,
                    last_x: None,
                })
                .collect(),
            t0: None,
            elapsed_s: 0.0,
            ended_at_wall: false,
            done: false,
            events: Vec::new(),
        })
    }

    /// (fish, lane y) in label order.
    pub fn lanes(&self) -> Vec<(u8, f64)> {
        self.fish.iter().map(|f| (f.fish, f.lane)).collect()
    }

    /// The beat window, frames.
    pub fn window(&self) -> usize {
        self.fish.first().map_or(1, |f| f.avg.window())
    }

    /// Whether a fish reached the far wall.
    pub fn ended_at_wall(&self) -> bool {
        self.ended_at_wall
    }

    fn finish(&mut self, now: u64, kind: &str, text: String, out: &mut Vec<Addressed>) -> Progress {
        if !self.done {
            self.done = true;
            self.events.push(Event {
                t_us: now,
                kind: kind.into(),
                fish: None,
                text,
            });
        }
        out.clear();
        out.extend(self.fish.iter().map(|f| Addressed {
            fish: f.fish,
            command: Command::Stop,
        }));
        Progress::Done
    }
}

impl Controller for FormationSwim {
    fn name(&self) -> &'static str {
        "formation"
    }

    fn step(&mut self, frame: &Frame, _link: &Telemetry, out: &mut Vec<Addressed>) -> Progress {
        let now = frame.t_us;
        let t0 = *self.t0.get_or_insert(now);
        let el = now.saturating_sub(t0);
        self.elapsed_s = el as f64 * 1e-6;
        if self.done {
            return self.finish(now, "end", String::new(), out);
        }
        if let Some(d) = self.params.duration
            && el >= (d * 1e6).round() as u64
        {
            let text = format!("formation over after {:.2} s", self.elapsed_s);
            return self.finish(now, "end", text, out);
        }
        let p = &self.params;
        let mut wall = None;
        for f in self.fish.iter_mut() {
            let Some(obs) = frame.fish(f.fish) else {
                if f.last_seen.is_some() && is_lost(f.last_seen, now) {
                    f.avg.reset();
                    out.push(Addressed {
                        fish: f.fish,
                        command: Command::Stop,
                    });
                }
                continue;
            };
            f.last_seen = Some(now);
            let avg = f.avg.push(obs.pose);
            let x = steer_to(
                &avg,
                [avg.x + p.lookahead, f.lane],
                p.steer_gain,
                p.max_offset,
            );
            out.push(Addressed {
                fish: f.fish,
                command: Command::Gait { nu: p.freq, x },
            });
            let e = (obs.pose.y - f.lane).abs();
            if e.is_finite() {
                f.lane_err_sum += e;
                f.lane_err_n += 1;
            }
            f.last_x = Some(obs.pose.x);
            if obs.pose.x + p.nose > self.arena.length - p.wall_margin && wall.is_none() {
                wall = Some(f.fish);
            }
        }
        if let Some(w) = wall {
            self.ended_at_wall = true;
            let text = format!(
                "fish {w} reached the far wall after {:.2} s: run ended",
                self.elapsed_s
            );
            return self.finish(now, "far_wall", text, out);
        }
        Progress::Running
    }

    fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    fn summary(&self) -> serde_json::Value {
        let fish: Vec<serde_json::Value> = self
            .fish
            .iter()
            .map(|f| {
                serde_json::json!({
                    "fish": f.fish,
                    "lane_y_m": f.lane,
                    "mean_lane_error_m": (f.lane_err_n > 0).then(|| f.lane_err_sum / f.lane_err_n as f64),
                    "x_m": f.last_x,
                })
            })
            .collect();
        serde_json::json!({
            "controller": "formation",
            "diamond": self.params.diamond,
            "freq_hz": self.params.freq,
            "elapsed_s": self.elapsed_s,
            "ended_at_wall": self.ended_at_wall,
            "done": self.done,
            "fish": fish,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::{Observation, Pose};

    fn flume() -> Arena {
        Arena {
            length: 10.0,
            width: 2.0,
        }
    }

    fn frame(t_us: u64, poses: &[(u8, f64, f64, f64)]) -> Frame {
        Frame {
            t_us,
            fish: poses
                .iter()
                .map(|&(fish, x, y, heading)| Observation {
                    fish,
                    pose: Pose { x, y, heading },
                    speed: 0.0,
                })
                .collect(),
            obstacle: None,
        }
    }

    #[test]
    fn lanes_of_the_2_3_2_diamond() {
        let f = FormationSwim::new(
            &FormationParams::default(),
            &flume(),
            &[1, 2, 3, 4, 5, 6, 7],
            25.0,
        )
        .unwrap();
        let lanes: Vec<f64> = f.lanes().iter().map(|l| l.1).collect();
        // Front column (2 fish) at l = -1, +1; middle -2, 0, 2; rear -1, 1.
        assert_eq!(lanes, vec![1.25, 0.75, 1.5, 1.0, 0.5, 1.25, 0.75]);
        assert_eq!(f.window(), 25);
    }

    #[test]
    fn steers_back_to_the_lane_at_the_common_frequency() {
        let p = FormationParams {
            diamond: vec![2],
            ..FormationParams::default()
        };
        let mut f = FormationSwim::new(&p, &flume(), &[1, 2], 25.0).unwrap();
        let tel = Telemetry::default();
        let mut out = Vec::new();
        // Fish 1 (lane 1.25) is 0.2 m right of its lane: steer left (X < 0);
        // fish 2 (lane 0.75) is on it, heading +x: X = 0.
        assert_eq!(
            f.step(
                &frame(0, &[(1, 1.0, 1.05, 0.0), (2, 1.0, 0.75, 0.0)]),
                &tel,
                &mut out
            ),
            Progress::Running
        );
        match out[0].command {
            Command::Gait { nu, x } => {
                assert_eq!(nu, 1.0);
                assert!((-0.3..-0.1).contains(&x), "{x}");
            }
            Command::Stop => panic!(),
        }
        assert_eq!(out[1].command, Command::Gait { nu: 1.0, x: 0.0 });
    }

    #[test]
    fn the_far_wall_ends_the_run() {
        let p = FormationParams {
            diamond: vec![2],
            ..FormationParams::default()
        };
        let mut f = FormationSwim::new(&p, &flume(), &[1, 2], 25.0).unwrap();
        let tel = Telemetry::default();
        let mut out = Vec::new();
        // Nose at 9.0 + 0.16 < 9.7: running; at 9.6 + 0.16 > 9.7: done.
        assert_eq!(
            f.step(
                &frame(0, &[(1, 9.0, 1.25, 0.0), (2, 8.0, 0.75, 0.0)]),
                &tel,
                &mut out
            ),
            Progress::Running
        );
        out.clear();
        assert_eq!(
            f.step(
                &frame(40_000, &[(1, 9.0, 1.25, 0.0), (2, 9.6, 0.75, 0.0)]),
                &tel,
                &mut out
            ),
            Progress::Done
        );
        assert!(f.ended_at_wall());
        assert!(out.iter().all(|a| a.command == Command::Stop) && out.len() == 2);
        let ev = f.take_events();
        assert_eq!(ev.len(), 1);
        assert_eq!(ev[0].kind, "far_wall");
        assert_eq!(f.summary()["ended_at_wall"], true);
    }

    #[test]
    fn validation() {
        let a = flume();
        let p = FormationParams::default();
        assert!(FormationSwim::new(&p, &a, &[1, 2, 3], 25.0).is_err());
        let bad = |q: FormationParams| {
            FormationSwim::new(&q, &a, &[1, 2, 3, 4, 5, 6, 7], 25.0)
                .unwrap_err()
                .field()
                .map(str::to_string)
        };
        assert_eq!(
            bad(FormationParams {
                diamond: vec![2, 2],
                ..p.clone()
            })
            .as_deref(),
            Some("formation.diamond")
        );
        assert_eq!(
            bad(FormationParams {
                freq: f64::NAN,
                ..p.clone()
            })
            .as_deref(),
            Some("formation.freq")
        );
        assert_eq!(
            bad(FormationParams {
                wall_margin: 20.0,
                ..p.clone()
            })
            .as_deref(),
            Some("formation.wall_margin")
        );
        // 1.0 m between the outer lanes + 0.3 m does not fit 1.2 m.
        let narrow = Arena {
            length: 10.0,
            width: 1.2,
        };
        assert_eq!(
            FormationSwim::new(&p, &narrow, &[1, 2, 3, 4, 5, 6, 7], 25.0)
                .unwrap_err()
                .field(),
            Some("formation.lateral_spacing")
        );
        assert!(FormationSwim::new(&p, &a, &[1, 2, 3, 4, 5, 6, 7], f64::NAN).is_err());
    }
}

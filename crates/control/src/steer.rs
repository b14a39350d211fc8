//! The heading controller of every closed-loop behaviour and the beat
//! average of camera poses.
//!
//! * **Steering** (section 3.1.4: X > 0 turns right): X = clamp(-gain *
//!   wrap(bearing - heading), -max_offset, max_offset), operation for
//!   operation the formula the simulator's run loops used before they ran
//!   these controllers (so the simulated figures kept their bits).
//! * **Beat average** ([`PoseAverager`]): the head yaws at the beat
//!   frequency (the travelling wave of chapter 3 swings the head), so
//!   steering on the raw heading modulates X at that frequency. The
//!   formation controller averages the poses over the frames of one beat
//!   period (positions arithmetically, headings as a circular mean).

use std::collections::VecDeque;

use crate::types::Pose;

/// Lowest frequency nu of the transition layer, Hz (section 3.3.3).
pub const MIN_NU: f64 = 0.5;
/// Highest frequency nu of the transition layer, Hz (section 3.3.3).
pub const MAX_NU: f64 = 3.0;
/// Largest |X| the direction controller takes, rad (Fig. 3.7a: 0..1 rad).
pub const MAX_X: f64 = 1.0;
/// A fish that the camera has not seen for this long (while frames keep
/// coming) is sent STOP by the closed-loop controllers, µs.
pub const LOST_AFTER_US: u64 = 1_000_000;
/// Largest window of a [`PoseAverager`], frames (40 s at 25 Hz).
pub const MAX_WINDOW: usize = 1000;

/// An angle wrapped to (-pi, pi] (NaN stays NaN): shoal-math's one angle
/// wrap (exact remainder, at most one rounding; the identity inside the
/// range), shared with the simulator and the pose sources.
pub use shoal_math::wrap_pi;

/// `max_offset` made safe for `clamp`: NaN and negative values give 0.
fn safe_max(max_offset: f64) -> f64 {
    if max_offset >= 0.0 { max_offset } else { 0.0 }
}

/// `x` clamped to [-max_offset, max_offset]; 0 (straight) for a NaN `x`.
pub fn clamp_offset(x: f64, max_offset: f64) -> f64 {
    if x.is_nan() {
        return 0.0;
    }
    let m = safe_max(max_offset);
    x.clamp(-m, m)
}

/// Bearing from `pose` to `target` (rad, counter-clockwise from +x).
pub fn bearing(pose: &Pose, target: [f64; 2]) -> f64 {
    (target[1] - pose.y).atan2(target[0] - pose.x)
}

/// The heading controller (section 3.1.4): the offset X that turns a fish
/// with heading `heading` toward the heading `want`, X = clamp(-gain *
/// wrap(want - heading), ±max_offset). A target on the right (negative
/// error) gives X > 0, which turns right. Non-finite inputs give 0.
pub fn heading_offset(heading: f64, want: f64, gain: f64, max_offset: f64) -> f64 {
    let err = wrap_pi(want - heading);
    clamp_offset(-gain * err, max_offset)
}

/// Steering to a point (section 3.1.4):
/// the offset X that heads the fish at `pose` for `target`,
/// X = clamp(-gain * wrap(bearing - heading), ±max_offset). Non-finite
/// inputs give 0 (straight).
pub fn steer_to(pose: &Pose, target: [f64; 2], gain: f64, max_offset: f64) -> f64 {
    let want = bearing(pose, target);
    let err = wrap_pi(want - pose.heading);
    clamp_offset(-gain * err, max_offset)
}

/// Whether a fish last seen at `last_seen_us` counts as lost at `now_us`
/// ([`LOST_AFTER_US`]); a fish never seen is lost.
pub fn is_lost(last_seen_us: Option<u64>, now_us: u64) -> bool {
    match last_seen_us {
        Some(t) => now_us.saturating_sub(t) > LOST_AFTER_US,
        None => true,
    }
}

/// The mean of the last `window` poses of one fish: x and y
/// arithmetically, the heading as the circular mean atan2(sum sin, sum
/// cos) (the formation's beat average, section 4.3).
#[derive(Debug, Clone, PartialEq)]
pub struct PoseAverager {
    window: usize,
    buf: VecDeque<Pose>,
}

impl PoseAverager {
    /// An averager over `window` frames (clamped to 1..=[`MAX_WINDOW`]).
    pub fn new(window: usize) -> Self {
        let window = window.clamp(1, MAX_WINDOW);
        Self {
            window,
            buf: VecDeque::with_capacity(window + 1),
        }
    }

    /// The number of frames in one beat period: round(frame_rate / nu),
    /// at least 1 (`shoal_sim2d::formation_run`: 25 frames at 1 Hz and
    /// 25 Hz). Non-finite or non-positive inputs give 1.
    pub fn beat_frames(nu_hz: f64, frame_rate_hz: f64) -> usize {
        let n = (frame_rate_hz / nu_hz).round();
        if n.is_finite() && n >= 1.0 {
            (n as usize).min(MAX_WINDOW)
        } else {
            1
        }
    }

    /// An averager over one beat period of frequency `nu_hz` at
    /// `frame_rate_hz` frames per second ([`Self::beat_frames`]).
    pub fn for_beat(nu_hz: f64, frame_rate_hz: f64) -> Self {
        Self::new(Self::beat_frames(nu_hz, frame_rate_hz))
    }

    /// The window, frames.
    pub fn window(&self) -> usize {
        self.window
    }

    /// Changes the window (clamped to 1..=[`MAX_WINDOW`]); the oldest
    /// poses beyond it are dropped.
    pub fn set_window(&mut self, window: usize) {
        self.window = window.clamp(1, MAX_WINDOW);
        while self.buf.len() > self.window {
            self.buf.pop_front();
        }
    }

    /// Poses held (at most the window).
    pub fn len(&self) -> usize {
        self.buf.len()
    }

    /// Whether no pose is held.
    pub fn is_empty(&self) -> bool {
        self.buf.is_empty()
    }

    /// Forgets every pose (after a fish was moved or lost).
    pub fn reset(&mut self) {
        self.buf.clear();
    }

    /// Adds the newest pose and returns the average over the window.
    pub fn push(&mut self, pose: Pose) -> Pose {
        self.buf.push_back(pose);
        while self.buf.len() > self.window {
            self.buf.pop_front();
        }
        self.average().unwrap_or(pose)
    }

    /// The average of the poses held, if any.
    pub fn average(&self) -> Option<Pose> {
        if self.buf.is_empty() {
            return None;
        }
        let m = self.buf.len() as f64;
        let (sx, sy, ss, sc) = self.buf.iter().fold((0.0, 0.0, 0.0, 0.0), |a, q| {
            (
                a.0 + q.x,
                a.1 + q.y,
                a.2 + q.heading.sin(),
                a.3 + q.heading.cos(),
            )
        });
        Some(Pose {
            x: sx / m,
            y: sy / m,
            heading: ss.atan2(sc),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    fn pose(x: f64, y: f64, heading: f64) -> Pose {
        Pose { x, y, heading }
    }

    #[test]
    fn steering_sign_turns_right_for_targets_on_the_right() {
        let o = pose(0.0, 0.0, 0.0);
        // Target at -y is on the right of a fish heading +x: X > 0.
        assert!(steer_to(&o, [1.0, -1.0], 1.0, 1.0) > 0.0);
        assert!(steer_to(&o, [1.0, 1.0], 1.0, 1.0) < 0.0);
        assert_eq!(steer_to(&o, [-1.0, -0.01], 5.0, 1.0), 1.0);
        assert_eq!(steer_to(&o, [-1.0, 0.01], 5.0, 1.0), -1.0);
        // Proportional inside the bound: 45 degrees right, gain 1.
        let x = steer_to(&o, [1.0, -1.0], 1.0, 2.0);
        assert!((x - PI / 4.0).abs() < 1e-12, "{x}");
        // Wrapping: a fish heading -pi + 0.05 with its target at bearing
        // pi - 0.05 turns the short way, 0.1 rad to its right (X > 0).
        let f = pose(0.0, 0.0, -PI + 0.05);
        let t = [(PI - 0.05).cos(), (PI - 0.05).sin()];
        let x = steer_to(&f, t, 1.0, 1.0);
        assert!((x - 0.1).abs() < 1e-9, "{x}");
    }

    /// The heading error of a target within (-pi, pi] of the heading is
    /// used as it is (the wrap adds no rounding), and a turn beyond pi is
    /// taken the short way round.
    #[test]
    fn steering_error_is_the_exact_heading_difference() {
        for k in 0..200 {
            let a = k as f64 * 0.37;
            let (x, y, h) = (a.sin(), (1.3 * a).cos(), 0.9 * (0.7 * a).sin());
            let t = [x + (0.3 * a).cos() * 2.0, y + (0.11 * a).sin()];
            let err = bearing(&pose(x, y, h), t) - h;
            if err.abs() >= PI {
                continue;
            }
            let got = steer_to(&pose(x, y, h), t, 1.5, 10.0);
            assert_eq!(got.to_bits(), (-1.5 * err).to_bits());
        }
        // Heading 3, target at bearing -3: the short way is +0.28 rad.
        let e = wrap_pi(-3.0 - 3.0);
        assert!((e - (TAU - 6.0)).abs() < 1e-15, "{e}");
    }

    #[test]
    fn heading_offset_and_bad_inputs() {
        assert!(heading_offset(0.0, -0.5, 1.0, 1.0) > 0.0);
        assert!(heading_offset(0.0, 0.5, 1.0, 1.0) < 0.0);
        assert_eq!(heading_offset(0.0, 3.0, 10.0, 0.3), -0.3);
        assert_eq!(heading_offset(f64::NAN, 0.0, 1.0, 1.0), 0.0);
        assert_eq!(
            steer_to(&pose(f64::NAN, 0.0, 0.0), [1.0, 0.0], 1.0, 1.0),
            0.0
        );
        // A bad bound never panics.
        assert_eq!(clamp_offset(0.5, f64::NAN), 0.0);
        assert_eq!(clamp_offset(0.5, -1.0), 0.0);
        assert_eq!(clamp_offset(0.5, f64::INFINITY), 0.5);
        assert_eq!(wrap_pi(PI), PI);
        assert_eq!(wrap_pi(-PI), PI);
        assert!((wrap_pi(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
    }

    #[test]
    fn lost_after_one_second() {
        assert!(is_lost(None, 0));
        assert!(!is_lost(Some(0), LOST_AFTER_US));
        assert!(is_lost(Some(0), LOST_AFTER_US + 1));
        // A clock that goes back is not a loss.
        assert!(!is_lost(Some(5_000_000), 0));
    }

    #[test]
    fn beat_average_removes_the_head_yaw() {
        // 1 Hz beat at 25 Hz: 25 frames; the heading swings +-0.3 rad
        // around 0.5 rad, the fish swims straight along it.
        assert_eq!(PoseAverager::beat_frames(1.0, 25.0), 25);
        assert_eq!(PoseAverager::beat_frames(2.5, 25.0), 10);
        assert_eq!(PoseAverager::beat_frames(0.0, 25.0), 1);
        assert_eq!(PoseAverager::beat_frames(f64::NAN, 25.0), 1);
        let mut a = PoseAverager::for_beat(1.0, 25.0);
        let mut last = Pose::default();
        for k in 0..100 {
            let t = k as f64 * 0.04;
            let h = 0.5 + 0.3 * (TAU * t).sin();
            last = a.push(pose(0.1 * t * 0.5f64.cos(), 0.1 * t * 0.5f64.sin(), h));
        }
        assert_eq!(a.len(), 25);
        assert!((last.heading - 0.5).abs() < 1e-9, "{}", last.heading);
        // The position is the window's centre: 12 frames behind the last.
        let lag = 0.1 * 12.0 * 0.04;
        let tx = 0.1 * 99.0 * 0.04 * 0.5f64.cos() - lag * 0.5f64.cos();
        assert!((last.x - tx).abs() < 1e-12, "{} {tx}", last.x);
        // A plain mean of headings near +-pi would be 0; the circular mean
        // is pi.
        let mut b = PoseAverager::new(2);
        b.push(pose(0.0, 0.0, PI - 0.1));
        let m = b.push(pose(0.0, 0.0, -PI + 0.1));
        assert!((m.heading.abs() - PI).abs() < 1e-9, "{}", m.heading);
        b.set_window(1);
        assert_eq!(b.len(), 1);
        b.reset();
        assert!(b.is_empty() && b.average().is_none());
        assert_eq!(PoseAverager::new(0).window(), 1);
        assert_eq!(PoseAverager::new(usize::MAX).window(), MAX_WINDOW);
    }

    #[test]
    fn same_bits_as_the_formation_run_average() {
        // formation_run: push, drop the oldest beyond the window, fold.
        let mut h: Vec<Pose> = Vec::new();
        let mut a = PoseAverager::new(7);
        for k in 0..40 {
            let q = pose((k as f64).sin(), (k as f64 * 0.3).cos(), k as f64 * 0.9);
            h.push(q);
            if h.len() > 7 {
                h.remove(0);
            }
            let m = h.len() as f64;
            let (sx, sy, ss, sc) = h.iter().fold((0.0, 0.0, 0.0, 0.0), |a, q| {
                (
                    a.0 + q.x,
                    a.1 + q.y,
                    a.2 + q.heading.sin(),
                    a.3 + q.heading.cos(),
                )
            });
            let got = a.push(q);
            assert_eq!(got.x.to_bits(), (sx / m).to_bits());
            assert_eq!(got.y.to_bits(), (sy / m).to_bits());
            assert_eq!(got.heading.to_bits(), ss.atan2(sc).to_bits());
        }
    }
}

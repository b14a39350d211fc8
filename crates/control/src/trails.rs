//! The run as the camera saw it: every fish's observed path (and the
//! obstacle's) recorded from the frames the controller got, drawn as a PNG
//! of the arena (`shoal control --png`).
//!
//! * **Recording.** [`Trails::record`] keeps a point of a fish when it is at
//!   least [`MIN_STEP_M`] from the fish's last kept point, so a fish that
//!   holds still adds nothing; past [`MAX_POINTS`] points per path every
//!   other point is dropped (the path keeps its shape at half the
//!   resolution), so memory is bounded whatever the run's length.
//! * **Picture.** The arena [0, L] x [0, W] with +y up, a 0.5 m grid, each
//!   fish's path in its colour ([`PALETTE`], in the scenario's fish order),
//!   a hollow square where it was first seen and a filled disc where it was
//!   last seen; the obstacle's path in dark grey.

use crate::error::ControlError;
use crate::scenario::Arena;
use crate::types::Frame;

/// Smallest displacement that adds a point to a path, m.
pub const MIN_STEP_M: f64 = 0.005;
/// Most points kept per path before it is thinned by half.
pub const MAX_POINTS: usize = 20_000;
/// Longest side of the picture, pixels.
pub const MAX_SIDE_PX: f64 = 4000.0;

/// The fish's colours, in the scenario's fish order (repeating).
pub const PALETTE: [[u8; 3]; 8] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [23, 190, 207],
];
const OBSTACLE: [u8; 3] = [90, 90, 90];
const GRID: [u8; 3] = [225, 225, 225];
const BORDER: [u8; 3] = [0, 0, 0];

#[derive(Debug, Clone, Default, PartialEq)]
struct Path {
    points: Vec<[f64; 2]>,
}

impl Path {
    fn push(&mut self, p: [f64; 2]) {
        if let Some(l) = self.points.last()
            && (p[0] - l[0]).hypot(p[1] - l[1]) < MIN_STEP_M
        {
            return;
        }
        if self.points.len() >= MAX_POINTS {
            let kept: Vec<[f64; 2]> = self.points.iter().copied().step_by(2).collect();
            self.points = kept;
        }
        self.points.push(p);
    }
}

/// The observed paths of one run (module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Trails {
    arena: Arena,
    fish: Vec<(u8, Path)>,
    obstacle: Path,
}

impl Trails {
    /// Empty paths for the fish `fish` (scenario order: the colours) in
    /// `arena`.
    pub fn new(arena: Arena, fish: &[u8]) -> Self {
        Self {
            arena,
            fish: fish.iter().map(|&a| (a, Path::default())).collect(),
            obstacle: Path::default(),
        }
    }

    /// Adds the frame's observations (fish not of the scenario are
    /// ignored; the pose sources guarantee finite poses).
    pub fn record(&mut self, frame: &Frame) {
        for o in &frame.fish {
            if let Some((_, p)) = self.fish.iter_mut().find(|(a, _)| *a == o.fish) {
                p.push([o.pose.x, o.pose.y]);
            }
        }
        if let Some(o) = frame.obstacle {
            self.obstacle.push([o.x, o.y]);
        }
    }

    /// The points kept of fish `fish`'s path, in order.
    pub fn path(&self, fish: u8) -> Option<&[[f64; 2]]> {
        self.fish
            .iter()
            .find(|(a, _)| *a == fish)
            .map(|(_, p)| p.points.as_slice())
    }

    /// The points kept of the obstacle's path.
    pub fn obstacle_path(&self) -> &[[f64; 2]] {
        &self.obstacle.points
    }

    /// The picture's scale for a requested `px_per_m`: at most
    /// [`MAX_SIDE_PX`] on the arena's longer side.
    pub fn scale(&self, px_per_m: f64) -> f64 {
        let side = self.arena.length.max(self.arena.width);
        px_per_m.min(MAX_SIDE_PX / side)
    }

    /// The PNG (module documentation) at `px_per_m` pixels per metre (in
    /// (0, 2000]; capped so the longer side has at most [`MAX_SIDE_PX`]
    /// pixels).
    pub fn render_png(&self, px_per_m: f64) -> Result<Vec<u8>, ControlError> {
        if !(px_per_m.is_finite() && px_per_m > 0.0 && px_per_m <= 2000.0) {
            return Err(ControlError::invalid(
                "png.px_per_m",
                format!("must be in (0, 2000], got {px_per_m}"),
            ));
        }
        let s = self.scale(px_per_m);
        let margin = 10usize;
        let w = (self.arena.length * s).ceil() as usize + 2 * margin;
        let h = (self.arena.width * s).ceil() as usize + 2 * margin;
        let mut img = Canvas::new(w, h);
        let to_px = |p: [f64; 2]| -> (f64, f64) {
            (
                margin as f64 + p[0] * s,
                margin as f64 + (self.arena.width - p[1]) * s,
            )
        };
        // The grid every 0.5 m, then the arena's border.
        let mut g = 0.0;
        while g <= self.arena.length + 1e-9 {
            img.line(to_px([g, 0.0]), to_px([g, self.arena.width]), GRID, 0);
            g += 0.5;
        }
        let mut g = 0.0;
        while g <= self.arena.width + 1e-9 {
            img.line(to_px([0.0, g]), to_px([self.arena.length, g]), GRID, 0);
            g += 0.5;
        }
        let corners = [
            [0.0, 0.0],
            [self.arena.length, 0.0],
            [self.arena.length, self.arena.width],
            [0.0, self.arena.width],
        ];
        for k in 0..4 {
            img.line(to_px(corners[k]), to_px(corners[(k + 1) % 4]), BORDER, 1);
        }
        let draw = |img: &mut Canvas, pts: &[[f64; 2]], c: [u8; 3]| {
            for w in pts.windows(2) {
                img.line(to_px(w[0]), to_px(w[1]), c, 1);
            }
            if let (Some(&a), Some(&b)) = (pts.first(), pts.last()) {
                img.square(to_px(a), 5, c);
                img.disc(to_px(b), 5, c);
            }
        };
        draw(&mut img, &self.obstacle.points, OBSTACLE);
        for (k, (_, p)) in self.fish.iter().enumerate() {
            draw(&mut img, &p.points, PALETTE[k % PALETTE.len()]);
        }
        img.png()
    }
}

/// An RGB picture being drawn.
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            px: vec![255; w * h * 3],
        }
    }

    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x < 0 || y < 0 || x as usize >= self.w || y as usize >= self.h {
            return;
        }
        let i = (y as usize * self.w + x as usize) * 3;
        self.px[i..i + 3].copy_from_slice(&c);
    }

    /// A line from `a` to `b` (pixels), `r` pixels either side.
    fn line(&mut self, a: (f64, f64), b: (f64, f64), c: [u8; 3], r: i64) {
        let n = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil().max(1.0) as usize;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let x = (a.0 + (b.0 - a.0) * t).round() as i64;
            let y = (a.1 + (b.1 - a.1) * t).round() as i64;
            for dy in -r..=r {
                for dx in -r..=r {
                    self.set(x + dx, y + dy, c);
                }
            }
        }
    }

    /// A hollow square of half-side `r` around `p`.
    fn square(&mut self, p: (f64, f64), r: i64, c: [u8; 3]) {
        let (x, y) = (p.0.round() as i64, p.1.round() as i64);
        for d in -r..=r {
            self.set(x + d, y - r, c);
            self.set(x + d, y + r, c);
            self.set(x - r, y + d, c);
            self.set(x + r, y + d, c);
        }
    }

    /// A filled disc of radius `r` around `p`.
    fn disc(&mut self, p: (f64, f64), r: i64, c: [u8; 3]) {
        let (x, y) = (p.0.round() as i64, p.1.round() as i64);
        for dy in -r..=r {
            for dx in -r..=r {
                if dx * dx + dy * dy <= r * r {
                    self.set(x + dx, y + dy, c);
                }
            }
        }
    }

    fn png(&self) -> Result<Vec<u8>, ControlError> {
        let mut out = Vec::new();
        let err = |e: png::EncodingError| ControlError::invalid("png", e.to_string());
        {
            let mut enc = png::Encoder::new(&mut out, self.w as u32, self.h as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut wr = enc.write_header().map_err(err)?;
            wr.write_image_data(&self.px).map_err(err)?;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::{Observation, Pose};

    fn frame(t_us: u64, fish: &[(u8, f64, f64)]) -> Frame {
        Frame {
            t_us,
            fish: fish
                .iter()
                .map(|&(fish, x, y)| Observation {
                    fish,
                    pose: Pose { x, y, heading: 0.0 },
                    speed: 0.0,
                })
                .collect(),
            obstacle: Some(Pose {
                x: 1.5,
                y: 1.0,
                heading: 0.0,
            }),
        }
    }

    fn decode(png_bytes: &[u8]) -> (usize, usize, Vec<u8>) {
        let dec = png::Decoder::new(std::io::Cursor::new(png_bytes));
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        (info.width as usize, info.height as usize, buf)
    }

    #[test]
    fn paths_keep_moving_points_only_and_stay_bounded() {
        let mut t = Trails::new(Arena::THESIS_TANK, &[1, 2]);
        for k in 0..100 {
            // Fish 1 moves 1 cm a frame, fish 2 holds still, fish 9 is not
            // of the scenario.
            t.record(&frame(
                k * 40_000,
                &[
                    (1, 0.5 + 0.01 * k as f64, 1.0),
                    (2, 2.0, 0.5),
                    (9, 1.0, 1.0),
                ],
            ));
        }
        assert_eq!(t.path(1).unwrap().len(), 100);
        assert_eq!(t.path(2).unwrap().len(), 1);
        assert!(t.path(9).is_none());
        assert_eq!(t.obstacle_path().len(), 1);
        let mut long = Trails::new(Arena::THESIS_TANK, &[1]);
        for k in 0..(3 * MAX_POINTS) {
            let x = (k % 2000) as f64 * 0.001;
            long.record(&frame(k as u64, &[(1, x, (k / 2000) as f64 * 0.01)]));
        }
        assert!(long.path(1).unwrap().len() <= MAX_POINTS);
    }

    #[test]
    fn the_picture_shows_each_path_in_its_colour_where_it_was() {
        let mut t = Trails::new(Arena::THESIS_TANK, &[1, 2]);
        for k in 0..=100 {
            let x = 0.5 + 0.02 * k as f64;
            t.record(&frame(k * 40_000, &[(1, x, 1.5), (2, x, 0.5)]));
        }
        let png_bytes = t.render_png(100.0).unwrap();
        let (w, h, px) = decode(&png_bytes);
        // 3 m x 2 m at 100 px/m with a 10 px margin.
        assert_eq!((w, h), (320, 220));
        let at = |x: f64, y: f64| {
            let (c, r) = (
                (10.0 + x * 100.0).round() as usize,
                (10.0 + (2.0 - y) * 100.0).round() as usize,
            );
            let i = (r * w + c) * 3;
            [px[i], px[i + 1], px[i + 2]]
        };
        // Mid-path: fish 1 (y = 1.5) in the first colour, fish 2 (y = 0.5)
        // in the second, open water white.
        assert_eq!(at(1.5, 1.5), PALETTE[0]);
        assert_eq!(at(1.5, 0.5), PALETTE[1]);
        assert_eq!(at(1.6, 1.25), [255, 255, 255]);
        assert_eq!(at(1.5, 1.25), GRID);
        // The obstacle's one point is drawn as its end disc.
        assert_eq!(at(1.5, 1.0), OBSTACLE);
        // The border is black.
        assert_eq!(at(0.0, 0.25), BORDER);
    }

    #[test]
    fn a_bad_scale_is_an_error_and_a_huge_arena_is_capped() {
        let t = Trails::new(Arena::THESIS_TANK, &[1]);
        for s in [0.0, -1.0, f64::NAN, f64::INFINITY, 5000.0] {
            assert!(t.render_png(s).is_err(), "{s}");
        }
        let big = Trails::new(
            Arena {
                length: 1000.0,
                width: 10.0,
            },
            &[1],
        );
        assert_eq!(big.scale(100.0), 4.0);
        let (w, _, _) = decode(&big.render_png(100.0).unwrap());
        assert_eq!(w, 4020);
    }
}

//! Mirror-symmetry check (development aid).
use shoal_sim2d::{FishParams, Gait, GaitShape, Pose2, TravellingWave, World};
fn main() {
    let p = FishParams::default();
    let mut ws = Vec::new();
    for x in [1.0, -1.0] {
        let mut w = World::new(1e-3).unwrap();
        let mut g = TravellingWave::new(GaitShape::thesis_2p5hz());
        if x < 0.0 && std::env::var("SHIFT").is_ok() {
            g.shift_phase(std::f64::consts::PI);
        }
        w.add_fish(p.clone(), Pose2::default(), Box::new(g))
            .unwrap();
        w.set_command(0, 1.0, x).unwrap();
        ws.push(w);
    }
    for k in 0..20000 {
        for w in ws.iter_mut() {
            w.step().unwrap();
        }
        if k % 1000 == 999 {
            let a = ws[0].fish_com(0).unwrap();
            let b = ws[1].fish_com(0).unwrap();
            let ha = ws[0].fish_pose(0).unwrap().0.heading;
            let hb = ws[1].fish_pose(0).unwrap().0.heading;
            println!(
                "t {:.1} a ({:.4},{:.4}) b ({:.4},{:.4}) h {:.4} {:.4} ang {:.3?} {:.3?}",
                ws[0].time(),
                a[0],
                a[1],
                b[0],
                b[1],
                ha,
                hb,
                ws[0].fish()[0].angles(),
                ws[1].fish()[0].angles()
            );
        }
    }
}

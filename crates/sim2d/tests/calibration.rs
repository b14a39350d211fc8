//! Calibration against the thesis at reduced resolution (section 3.2,
//! Fig. 3.2b; section 3.3.3, Fig. 3.7a). The full-resolution curves are made
//! by `python/examples/sim_calibration.py` / `shoal sim swim|turn`.

use shoal_sim2d::{CpgGait, FishParams, GaitShape, TravellingWave, measure::measure};

fn swim(nu: f64) -> f64 {
    let g = Box::new(CpgGait::new().unwrap());
    measure(&FishParams::default(), g, nu, 0.0, 10.0, 5.0, 1e-3)
        .unwrap()
        .speed
}

#[test]
fn forward_speed_peaks_at_2p5_hz_near_38_cm_s() {
    let v: Vec<f64> = [0.5, 1.0, 2.0, 2.5, 3.0].iter().map(|&f| swim(f)).collect();
    eprintln!(
        "speeds (cm/s): {:?}",
        v.iter().map(|x| x * 100.0).collect::<Vec<_>>()
    );
    // 38.2 cm/s at 2.5 Hz within 15 %.
    assert!(
        (v[3] - 0.382).abs() <= 0.15 * 0.382,
        "speed at 2.5 Hz {}",
        v[3]
    );
    // Rising with frequency at low frequency, and 2.5 Hz above 2.0 Hz.
    assert!(v[0] < v[1] && v[1] < v[3] && v[2] < v[3]);
    // Falling beyond 2.5 Hz (servo saturation).
    assert!(v[4] < v[3]);
}

#[test]
fn cpg_and_reference_wave_swim_alike() {
    // The CPG's limit cycle (eq. 3.10) is the travelling wave: after the
    // transients both must give the same speed (within 2 %).
    let g = Box::new(TravellingWave::new(GaitShape::thesis_2p5hz()));
    let wave = measure(&FishParams::default(), g, 2.5, 0.0, 10.0, 5.0, 1e-3).unwrap();
    let cpg = swim(2.5);
    assert!(
        (wave.speed - cpg).abs() < 0.02 * cpg,
        "{} vs {}",
        wave.speed,
        cpg
    );
}

#[test]
fn turning_radius_13_cm_at_one_radian_and_symmetric() {
    let p = FishParams::default();
    let r = |x: f64| {
        let g = Box::new(CpgGait::new().unwrap());
        measure(&p, g, 1.0, x, 20.0, 8.0, 1e-3).unwrap()
    };
    let right = r(1.0);
    let left = r(-1.0);
    let gentle = r(0.5);
    eprintln!(
        "radius X=+1 {} X=-1 {} X=0.5 {}",
        right.radius, left.radius, gentle.radius
    );
    // 13.34 cm within 25 % (Fig. 3.7a).
    assert!((right.radius - 0.1334).abs() <= 0.25 * 0.1334);
    // X > 0 turns right (clockwise, negative yaw rate), X < 0 left.
    assert!(right.yaw_rate < 0.0 && left.yaw_rate > 0.0);
    // Left/right symmetric within 3 %.
    assert!((right.radius - left.radius).abs() < 0.03 * right.radius);
    assert!((right.yaw_rate + left.yaw_rate).abs() < 0.03 * right.yaw_rate.abs());
    // Radius shrinks as |X| grows.
    assert!(gentle.radius > 1.5 * right.radius);
}

#[test]
fn stable_at_the_chosen_step_and_converged_in_dt() {
    // Halving dt changes the speed by < 2 %: 1 ms is converged.
    let p = FishParams::default();
    let m = |dt: f64| {
        let g = Box::new(TravellingWave::new(GaitShape::thesis_2p5hz()));
        measure(&p, g, 2.5, 0.0, 6.0, 3.0, dt).unwrap().speed
    };
    let (a, b) = (m(1e-3), m(5e-4));
    assert!((a - b).abs() < 0.02 * b, "{a} vs {b}");
}

//! Benchmarks of shoal-sim2d: real-time factor (simulated s per wall s) for
//! 1, 5 and 14 fish swimming in the tank, the 5-fish obstacle scenario, and
//! the cost of the hydrodynamic force model per fish-step.

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use shoal_sim2d::scenario::ObstacleScenario;
use shoal_sim2d::{CpgGait, FishParams, Pose2, Quiet, Scenario, TankParams, World, run};

fn tank_with(n: usize, dt: f64) -> World {
    let mut w = World::new(dt).unwrap();
    w.add_tank(&TankParams::default()).unwrap();
    for i in 0..n {
        let (row, col) = (i % 7, i / 7);
        let pose = Pose2 {
            x: 0.6 + 1.0 * col as f64,
            y: 0.2 + 0.26 * row as f64,
            heading: 0.0,
        };
        w.add_fish(
            FishParams::default(),
            pose,
            Box::new(CpgGait::new().unwrap()),
        )
        .unwrap();
        w.set_command(i, 1.5, 0.3).unwrap();
    }
    w
}

fn rtf(n: usize, dt: f64, seconds: f64) -> f64 {
    let mut w = tank_with(n, dt);
    let steps = (seconds / dt) as u64;
    let t0 = Instant::now();
    w.run_steps(steps).unwrap();
    seconds / t0.elapsed().as_secs_f64()
}

fn obstacle_rtf() -> f64 {
    let cfg = ObstacleScenario {
        number: 1,
        fish: 5,
        tasks: 3,
        ..Default::default()
    };
    let mut s = Scenario::obstacle(cfg, 1);
    s.dt = 2e-3;
    let t0 = Instant::now();
    let o = run(&s, &mut Quiet).unwrap();
    o.summary.sim_time_s / t0.elapsed().as_secs_f64()
}

fn bench(c: &mut Criterion) {
    for n in [1usize, 5, 14] {
        for dt in [1e-3, 2e-3] {
            println!(
                "real-time factor, {n} fish, dt = {} ms: {:.1}",
                dt * 1e3,
                rtf(n, dt, 4.0)
            );
        }
    }
    println!(
        "real-time factor, 5-fish obstacle scenario (dt = 2 ms): {:.1}",
        obstacle_rtf()
    );
    for n in [1usize, 5] {
        let mut w = tank_with(n, 1e-3);
        w.run_steps(200).unwrap();
        c.bench_function(&format!("world step, {n} fish"), |b| {
            b.iter(|| w.step().unwrap())
        });
        let mut w = tank_with(n, 1e-3);
        w.run_steps(200).unwrap();
        c.bench_function(&format!("servo+hydro forces, {n} fish (per step)"), |b| {
            b.iter(|| {
                w.apply_forces();
                black_box(&w);
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

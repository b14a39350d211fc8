//! Benchmarks of shoal-sim2d: real-time factor (simulated s per wall s) for
//! 1, 5 and 14 fish swimming in the tank, the 5-fish obstacle scenario, the
//! scaling from 1 to 50 fish (issue 16, item 3) and the cost of the
//! hydrodynamic force model per fish-step.

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use shoal_sim2d::scenario::ObstacleScenario;
use shoal_sim2d::{
    FishParams, Pilot, Pose2, Quiet, Scenario, TankParams, World, default_speed_table, run,
};

/// A tank with `n` fish, each with its shoal-fish controller commanded on
/// board (no radio).
fn tank_with(n: usize, dt: f64) -> (World, Vec<Pilot>) {
    let mut w = World::new(dt).unwrap();
    w.add_tank(&TankParams::default()).unwrap();
    let mut pilots = Vec::with_capacity(n);
    for i in 0..n {
        let (row, col) = (i % 7, i / 7);
        let pose = Pose2 {
            x: 0.6 + 1.0 * col as f64,
            y: 0.2 + 0.26 * row as f64,
            heading: 0.0,
        };
        w.add_fish(FishParams::default(), pose).unwrap();
        let mut p = Pilot::new(default_speed_table().unwrap(), dt).unwrap();
        p.command(1.5, 0.3).unwrap();
        pilots.push(p);
    }
    (w, pilots)
}

/// One step: the controllers' ticks, then the physics.
fn step(w: &mut World, pilots: &mut [Pilot]) {
    for (i, p) in pilots.iter_mut().enumerate() {
        w.set_targets(i, p.tick()).unwrap();
    }
    w.step().unwrap();
}

fn rtf(n: usize, dt: f64, seconds: f64) -> f64 {
    let (mut w, mut pilots) = tank_with(n, dt);
    let steps = (seconds / dt) as u64;
    let t0 = Instant::now();
    for _ in 0..steps {
        step(&mut w, &mut pilots);
    }
    seconds / t0.elapsed().as_secs_f64()
}

/// A tank with `n` <= 50 fish on a grid of 5 columns x 10 rows (0.55 x
/// 0.2 m apart; the layout of `crates/sim2d/examples/scaling.rs`), each
/// commanded on board (no radio).
fn grid_tank(n: usize, dt: f64) -> (World, Vec<Pilot>) {
    let mut w = World::new(dt).unwrap();
    w.add_tank(&TankParams::default()).unwrap();
    let mut pilots = Vec::with_capacity(n);
    for i in 0..n {
        let pose = Pose2 {
            x: 0.35 + 0.55 * (i / 10) as f64,
            y: 0.1 + 0.2 * (i % 10) as f64,
            heading: 0.0,
        };
        w.add_fish(FishParams::default(), pose).unwrap();
        let mut p = Pilot::new(default_speed_table().unwrap(), dt).unwrap();
        p.command(1.5, 0.3).unwrap();
        pilots.push(p);
    }
    (w, pilots)
}

/// Real-time factor of `n` grid fish (dt = 2 ms) over `seconds`.
fn grid_rtf(n: usize, seconds: f64) -> f64 {
    let dt = 2e-3;
    let (mut w, mut pilots) = grid_tank(n, dt);
    let steps = (seconds / dt) as u64;
    let t0 = Instant::now();
    for _ in 0..steps {
        step(&mut w, &mut pilots);
    }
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
    for n in [1usize, 2, 5, 10, 14, 20, 30, 40, 50] {
        let r = grid_rtf(n, 2.0);
        println!(
            "scaling, {n} fish on the grid, dt = 2 ms: real-time factor {r:.1}, {:.1} fish-s per wall s",
            r * n as f64
        );
    }
    for n in [1usize, 5] {
        let (mut w, mut pilots) = tank_with(n, 1e-3);
        for _ in 0..200 {
            step(&mut w, &mut pilots);
        }
        c.bench_function(&format!("world step, {n} fish"), |b| {
            b.iter(|| step(&mut w, &mut pilots))
        });
        let (mut w, mut pilots) = tank_with(n, 1e-3);
        for _ in 0..200 {
            step(&mut w, &mut pilots);
        }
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

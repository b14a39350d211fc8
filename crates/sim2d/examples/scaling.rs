//! The simulator's cost from 1 to 50 fish (issue 16, item 3): `n` fish in
//! the 3 x 2 m tank on a grid of up to 5 columns x 10 rows, every fish
//! running its on-board program (shoal-fish) on the shared 115 200-baud
//! radio, all commanded by one broadcast SET_GAIT (nu = 1.5 Hz, X = 0.3
//! rad, so they turn and meet walls and each other), dt = 2 ms as in
//! `shoal sim obstacle`; no camera, no host
//! controller, no per-fish commands (the obstacle scenario's per-fish
//! commands are limited to shoal-control's 32 fish and would overload the
//! radio beyond about 15).
//!
//! `cargo run --release -p shoal-sim2d --example scaling -- [N...] [--seconds S]`
//! prints, per N, the simulated and wall seconds and the real-time factor;
//! under `valgrind --tool=callgrind` one N at a time gives instructions per
//! simulated second.

use std::time::Instant;

use shoal_sim2d::board::{fish_config, whole_us};
use shoal_sim2d::scenario::ObstacleScenario;
use shoal_sim2d::{Fleet, Pose2, Scenario, SimError, World};

/// Head pose of fish `i`: column `i / 10` (0.55 m apart, heads from x =
/// 0.35 m), row `i % 10` (0.2 m apart from y = 0.1 m), heading +x.
fn grid_pose(i: usize) -> Pose2 {
    Pose2 {
        x: 0.35 + 0.55 * (i / 10) as f64,
        y: 0.1 + 0.2 * (i % 10) as f64,
        heading: 0.0,
    }
}

/// Runs `n` fish for `seconds`; returns (simulated s, wall s, mean head x).
fn run(n: usize, seconds: f64) -> Result<(f64, f64, f64), SimError> {
    let mut s = Scenario::obstacle(ObstacleScenario::default(), 1);
    // The obstacle scenario's physics step (`shoal sim obstacle`).
    s.dt = 2e-3;
    let mut world = World::new(s.dt)?;
    world.add_tank(
        s.tank
            .as_ref()
            .ok_or_else(|| SimError::param("tank", "none"))?,
    )?;
    let table = s.load_speed_table()?;
    let dt_us = whole_us("dt", s.dt)?;
    let period_us = s.board.period_us(s.dt)?;
    let mut configs = Vec::with_capacity(n);
    for i in 0..n {
        world.add_fish(s.fish.clone(), grid_pose(i))?;
        configs.push(fish_config(i, period_us)?);
    }
    let mut fleet = Fleet::new(&configs, &table, s.command_radio()?, dt_us, None)?;
    fleet.broadcast(1.5, 0.3, 0)?;
    let steps = (seconds / s.dt).round() as u64;
    let t0 = Instant::now();
    for _ in 0..steps {
        let now_us = world.steps() * u64::from(dt_us);
        fleet.step(now_us)?;
        fleet.apply(&mut world)?;
        world.step()?;
    }
    let wall = t0.elapsed().as_secs_f64();
    let x = (0..n)
        .filter_map(|i| world.fish_pose(i).map(|p| p.0.x))
        .sum::<f64>()
        / n as f64;
    Ok((world.time(), wall, x))
}

fn main() -> Result<(), SimError> {
    let mut ns = Vec::new();
    let mut seconds = 10.0;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--seconds" {
            seconds = args
                .next()
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| SimError::param("--seconds", "needs a number"))?;
        } else {
            ns.push(
                a.parse::<usize>()
                    .map_err(|e| SimError::param("N", e.to_string()))?,
            );
        }
    }
    if ns.is_empty() {
        ns = vec![1, 2, 5, 10, 14, 20, 30, 40, 50];
    }
    println!("fish  sim_s  wall_s  real_time_factor  mean_head_x_m");
    for n in ns {
        if !(1..=50).contains(&n) {
            return Err(SimError::param("N", "must be in 1..=50"));
        }
        let (sim, wall, x) = run(n, seconds)?;
        println!("{n:4}  {sim:5.1}  {wall:6.3}  {:16.1}  {x:.4}", sim / wall);
    }
    Ok(())
}

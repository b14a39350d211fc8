//! Table 6.1 at full size: success rate of n_C = 1..6 pushing fish for the
//! three obstacles (`cargo run --release -p shoal-sim2d --example table6_1 -- [TASKS]`).
//! For refitting, `MU1`, `MU2`, `MU3` override the floor friction of an
//! obstacle and `OBSTACLES=1,3` selects obstacles.
use shoal_sim2d::scenario::ObstacleScenario;
use shoal_sim2d::{Quiet, Scenario, run};

fn main() -> Result<(), shoal_sim2d::SimError> {
    let tasks: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(100);
    println!("success rate (mean task time) of n_C pushers, {tasks} tasks each");
    let only: Vec<u8> = std::env::var("OBSTACLES")
        .unwrap_or_else(|_| "1,2,3".into())
        .split(',')
        .filter_map(|x| x.trim().parse().ok())
        .collect();
    for number in only {
        let mut body = shoal_sim2d::ObstacleParams::number(number);
        if let Some(mu) = std::env::var(format!("MU{number}"))
            .ok()
            .and_then(|v| v.parse().ok())
        {
            body.friction = mu;
        }
        print!("obstacle {number} (mu = {}):", body.friction);
        for k in 1..=6usize {
            let cfg = ObstacleScenario {
                number,
                fish: 6,
                tasks,
                fixed_pushers: Some(k),
                body: Some(body.clone()),
                ..Default::default()
            };
            let mut s = Scenario::obstacle(cfg, 7);
            s.dt = 2e-3;
            let o = run(&s, &mut Quiet)?;
            print!(
                "  n_C={k}: {:.0}% ({:.1} s)",
                o.summary.success_rate.unwrap_or(0.0) * 100.0,
                o.summary.mean_task_time_s.unwrap_or(0.0)
            );
        }
        println!();
    }
    Ok(())
}

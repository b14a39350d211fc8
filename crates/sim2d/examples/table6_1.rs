//! Table 6.1 at full size: success rate of n_C = 1..6 pushing fish for the
//! three obstacles (`cargo run --release -p shoal-sim2d --example table6_1 -- [TASKS]`).
use shoal_sim2d::scenario::ObstacleScenario;
use shoal_sim2d::{Quiet, Scenario, run};

fn main() -> Result<(), shoal_sim2d::SimError> {
    let tasks: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(100);
    println!("success rate (mean task time) of n_C pushers, {tasks} tasks each");
    for number in 1..=3u8 {
        print!("obstacle {number}:");
        for k in 1..=6usize {
            let cfg = ObstacleScenario {
                number,
                fish: 6,
                tasks,
                fixed_pushers: Some(k),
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

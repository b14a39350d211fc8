//! Real-time factor probe (development aid).
use shoal_sim2d::scenario::ObstacleScenario;
use shoal_sim2d::{Quiet, Scenario, run};
fn main() {
    for fish in [1usize, 5] {
        let cfg = ObstacleScenario {
            number: 1,
            fish,
            tasks: 2,
            ..Default::default()
        };
        let mut s = Scenario::obstacle(cfg, 3);
        s.dt = std::env::var("DT")
            .map(|v| v.parse().unwrap())
            .unwrap_or(2e-3);
        let t0 = std::time::Instant::now();
        let o = run(&s, &mut Quiet).unwrap();
        let w = t0.elapsed().as_secs_f64();
        println!(
            "fish {fish}: {:.1} s sim in {:.2} s wall: RTF {:.1}",
            o.summary.sim_time_s,
            w,
            o.summary.sim_time_s / w
        );
    }
}

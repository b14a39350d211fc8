//! Table 6.1 probe: success rate of k pushers (development aid).
use shoal_sim2d::scenario::ObstacleScenario;
use shoal_sim2d::{Quiet, Scenario, run};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let tasks: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(10);
    let fric: f64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(-1.0);
    let t0 = std::time::Instant::now();
    for number in 1..=3u8 {
        print!("obstacle {number}: ");
        for k in ks() {
            let mut cfg = ObstacleScenario {
                number,
                fish: 6,
                tasks,
                fixed_pushers: Some(k),
                ..Default::default()
            };
            if fric >= 0.0 {
                let mut b = cfg.obstacle_params();
                b.friction = fric;
                cfg.body = Some(b);
            }
            let mut s = Scenario::obstacle(cfg, 7);
            if let Ok(dt) = std::env::var("DT") {
                s.dt = dt.parse().unwrap();
            }
            let o = run(&s, &mut Quiet).unwrap();
            print!(
                "k{k} {:.0}% ({:.1}s) ",
                o.summary.success_rate.unwrap() * 100.0,
                o.summary.mean_task_time_s.unwrap()
            );
        }
        println!();
    }
    eprintln!("{:?}", t0.elapsed());
}

fn ks() -> Vec<usize> {
    std::env::var("KS")
        .map(|v| v.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![1, 2, 3, 4, 5, 6])
}

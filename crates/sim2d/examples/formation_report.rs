//! The formation scenario's measured results (docs/sim2d.md, "Formation
//! scenario"): sync time and final / steady antiphase error of the default
//! [2, 3, 2] diamond against the phase quantization, the radio delay (with
//! and without delay compensation) and the formation size, beside the
//! prediction of shoal-formation's coupled-CPG model (exact phases).
//!
//! `cargo run --release -p shoal-sim2d --example formation_report [duration_s]`

use shoal_sim2d::Estimator;
use shoal_sim2d::{FormationScenario, Quiet, Scenario, SimError};

fn row(label: &str, fs: FormationScenario, duration: f64) -> Result<(), SimError> {
    let out = shoal_sim2d::run(&Scenario::formation(fs, duration, 1), &mut Quiet)?;
    let Some(f) = out.summary.formation.as_ref() else {
        return Ok(());
    };
    let t = |x: Option<f64>| x.map(|t| format!("{t:.2}")).unwrap_or_else(|| "-".into());
    println!(
        "| {label} | {} | {:.4} | {:.4} | {} | {:.4} | {:.1} |",
        t(f.sync_time),
        f.max_antiphase_error,
        f.steady_antiphase_error,
        t(f.model_sync_time),
        f.model_max_antiphase_error,
        out.summary.speed_cm_s.unwrap_or(f64::NAN)
    );
    Ok(())
}

fn header(title: &str) {
    println!("\n{title}\n");
    println!(
        "| | sync time (s) | final error (rad) | steady error (rad) | model sync (s) | model final (rad) | speed (cm/s) |"
    );
    println!("|---|---|---|---|---|---|---|");
}

fn main() -> Result<(), SimError> {
    let duration: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(30.0);
    let d = FormationScenario::default;
    println!(
        "seed 1, {duration} s, gamma 1.5, coupling from 2 s, 5 Hz, {} baud (one channel with the host's commands)",
        d().baud
    );
    header("Quantization ([2, 3, 2], 20 ms latency):");
    for bits in [16, 12, 8, 6, 5, 4, 3, 2] {
        row(
            &format!("{bits} bits"),
            FormationScenario { bits, ..d() },
            duration,
        )?;
    }
    header("Latency ([2, 3, 2], 16 bits):");
    for delay in [0.0, 0.02, 0.05, 0.1, 0.2] {
        for (name, estimator) in [
            ("sample", Estimator::Sample),
            ("arrival", Estimator::Arrival),
        ] {
            let fs = FormationScenario {
                delay,
                estimator,
                ..d()
            };
            row(&format!("{:.0} ms, {name}", delay * 1e3), fs, duration)?;
        }
    }
    header("Broadcast rate ([2, 3, 2], 16 bits, 20 ms):");
    for rate in [1.0, 2.0, 5.0, 10.0] {
        row(
            &format!("{rate} Hz"),
            FormationScenario { rate, ..d() },
            duration,
        )?;
    }
    header("Formations (16 bits, 20 ms, 5 Hz):");
    for diamond in [vec![2], vec![1, 2, 1], vec![2, 3, 2], vec![2, 3, 4, 3, 2]] {
        let fs = FormationScenario {
            diamond: diamond.clone(),
            rate: if diamond.len() > 3 { 4.0 } else { 5.0 },
            ..d()
        };
        row(&format!("{diamond:?}"), fs, duration)?;
    }
    Ok(())
}

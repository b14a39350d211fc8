//! The experiments of sections 6.3.3 and 6.4 as ready-made point sets (the
//! CLI presets of `shoal games obstacle|sweep` and the Python figure
//! scripts use these).

use super::evolution::{Evolution, ThresholdSchedule};
use super::fit::{fit_all, table_6_1};
use super::montecarlo::grid;
use super::task::THESIS_BETA;
use crate::GamesError;

/// Group sizes of the statistical sweep (section 6.4.2).
pub const SWEEP_N: [usize; 12] = [2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 20, 30];

/// Tasks per evolution in the simulations (section 6.2.2).
pub const SIM_TASKS: u64 = 10_000;

/// Runs per point of the statistical sweep (section 6.4.2).
pub const SWEEP_RUNS: u64 = 100;

/// Tasks per evolution in the robot experiments (section 6.2.2).
pub const EXPERIMENT_TASKS: u64 = 100;

/// lambda = 0.1, 0.2, ..., 0.9 (section 6.4.2), as k / 10 exactly rounded.
pub fn sweep_lambdas() -> Vec<f64> {
    (1..=9).map(|k| f64::from(k) / 10.0).collect()
}

/// T / N = 0.1, 0.2, ..., 1.0 (section 6.4.2).
pub fn sweep_threshold_fracs() -> Vec<f64> {
    (1..=10).map(|k| f64::from(k) / 10.0).collect()
}

/// The full statistical sweep of section 6.4.2: 12 x 9 x 10 = 1080 points of
/// 10^4 tasks (run it with [`SWEEP_RUNS`] = 100 runs: 1.08e9 tasks).
pub fn thesis_sweep() -> Result<Vec<Evolution>, GamesError> {
    grid(
        &SWEEP_N,
        &sweep_lambdas(),
        &sweep_threshold_fracs(),
        SIM_TASKS,
        THESIS_BETA,
    )
}

/// One named evolution of a figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// The thesis figure it redraws, e.g. "6.13".
    pub figure: &'static str,
    /// The evolution.
    pub evolution: Evolution,
}

/// Fixed tasks of section 6.4.1 (Figs. 6.13-6.18): N = 10, T = 0.1N, 0.4N,
/// 0.9N, lambda = 0.4 and 0.9, 10^4 tasks; in the thesis's figure order.
pub fn fixed_tasks() -> Result<Vec<Case>, GamesError> {
    let figs = ["6.13", "6.14", "6.15", "6.16", "6.17", "6.18"];
    let mut out = Vec::new();
    let mut k = 0;
    for tf in [0.1, 0.4, 0.9] {
        for l in [0.4, 0.9] {
            out.push(Case {
                figure: figs[k],
                evolution: Evolution::new(10, l, tf * 10.0, SIM_TASKS)?,
            });
            k += 1;
        }
    }
    Ok(out)
}

/// Changed tasks of section 6.4.3 (Figs. 6.35-6.37): N = 10, T = 0.1N for
/// tasks 1-2000, 0.9N for 2001-4000, 0.1N from 4001 (errata 3), lambda =
/// 0.1, 0.4, 0.9, 10^4 tasks.
pub fn changed_tasks() -> Result<Vec<Case>, GamesError> {
    [("6.35", 0.1), ("6.36", 0.4), ("6.37", 0.9)]
        .iter()
        .map(|&(figure, l)| {
            Ok(Case {
                figure,
                evolution: Evolution::new(10, l, 1.0, SIM_TASKS)?
                    .with_schedule(ThresholdSchedule::thesis_changed(10))?,
            })
        })
        .collect()
}

/// Table 6.3 as printed: (N, obstacle 1-3, mean n_C, mean n_B, success rate)
/// of the robot experiments (one evolution of 100 tasks each).
pub const TABLE_6_3: [(usize, usize, f64, f64, f64); 7] = [
    (2, 1, 1.9300, 0.4158, 0.41),
    (3, 1, 2.7500, 0.9109, 0.86),
    (4, 1, 2.8800, 1.6949, 0.87),
    (5, 1, 3.3700, 2.2673, 0.91),
    (3, 2, 2.7500, 0.5545, 0.56),
    (4, 2, 3.1000, 0.7723, 0.66),
    (5, 2, 3.9600, 0.9109, 0.76),
];

/// Table 6.3's last cell (N = 5, obstacle 3), kept apart so that
/// [`TABLE_6_3`] lists obstacles 1-2 in the table's order.
/// (Its n_B, 0.6931, is written as 69.31 / 100: the literal happens to look
/// like ln 2 to clippy.)
pub const TABLE_6_3_OBSTACLE_3: (usize, usize, f64, f64, f64) = (5, 3, 4.7900, 69.31 / 100.0, 0.69);

/// T_1, T_2, T_3 fitted to Table 6.1 at beta = 10 (Table 6.2).
pub fn fitted_thresholds() -> Result<[f64; 3], GamesError> {
    let f = fit_all(&table_6_1(), THESIS_BETA)?;
    Ok([f[0].t, f[1].t, f[2].t])
}

/// One cell of the experimental setting (section 6.3.3).
#[derive(Clone, Debug, PartialEq)]
pub struct ExperimentCase {
    /// Group size N.
    pub n: usize,
    /// Obstacle 1, 2 or 3.
    pub obstacle: usize,
    /// The model's evolution: lambda = 0.9, 100 tasks, T = T_obstacle.
    pub evolution: Evolution,
}

/// The model's counterpart of Table 6.3: N = 2..5 for T_1, 3..5 for T_2, 5
/// for T_3 (the thresholds of Table 6.2), lambda = 0.9, 100 tasks.
pub fn experimental_setting(thresholds: [f64; 3]) -> Result<Vec<ExperimentCase>, GamesError> {
    let cells = TABLE_6_3
        .iter()
        .chain(core::iter::once(&TABLE_6_3_OBSTACLE_3));
    cells
        .map(|&(n, obstacle, ..)| {
            Ok(ExperimentCase {
                n,
                obstacle,
                evolution: Evolution::new(n, 0.9, thresholds[obstacle - 1], EXPERIMENT_TASKS)?,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_has_1080_points_and_1_08e9_tasks() {
        let pts = thesis_sweep().unwrap();
        assert_eq!(pts.len(), 1080);
        let tasks: u64 = pts.iter().map(|p| p.tasks()).sum::<u64>() * SWEEP_RUNS;
        assert_eq!(tasks, 1_080_000_000);
        assert_eq!(fixed_tasks().unwrap().len(), 6);
        assert_eq!(
            changed_tasks().unwrap()[0]
                .evolution
                .schedule()
                .threshold_at(4001),
            1.0
        );
        assert_eq!(
            changed_tasks().unwrap()[0]
                .evolution
                .schedule()
                .threshold_at(4000),
            9.0
        );
        assert_eq!(
            experimental_setting(fitted_thresholds().unwrap())
                .unwrap()
                .len(),
            8
        );
    }
}

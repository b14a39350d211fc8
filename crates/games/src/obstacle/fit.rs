//! Estimating the threshold T of an obstacle from measured success rates
//! (section 6.3.2): nonlinear least squares of eq. (6.2) at fixed beta,
//! with the goodness-of-fit figures of Table 6.2 (SSE, R-square, RMSE).
//!
//! The model has one free parameter, so the fit is a one-dimensional
//! minimisation of SSE(T): a grid scan over T in [min n_C - 2, max n_C + 2]
//! finds the basin, golden-section search narrows it and Gauss-Newton steps
//! (analytic Jacobian df/dT = -beta f (1 - f)) polish the minimum to ~1e-12.
//! RMSE is `sqrt(SSE / (m - 1))` with m data points (MATLAB's "degrees of
//! freedom" convention: m minus one fitted parameter).

use serde::Serialize;

use super::task::success_probability;
use crate::GamesError;

/// Success rates of one obstacle: pairs (n_C, rate in [0, 1]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SuccessTable {
    /// Label, e.g. "obstacle 1".
    pub label: String,
    /// Numbers of C-players.
    pub n_c: Vec<f64>,
    /// Observed success rates (fractions).
    pub rate: Vec<f64>,
}

impl SuccessTable {
    /// A table, validated: same lengths, at least two points, finite n_C,
    /// rates in [0, 1].
    pub fn new(
        label: impl Into<String>,
        n_c: Vec<f64>,
        rate: Vec<f64>,
    ) -> Result<Self, GamesError> {
        let label = label.into();
        if n_c.len() != rate.len() || n_c.len() < 2 {
            return Err(GamesError::MalformedTable(format!(
                "{label}: needs as many rates as n_C values, at least two"
            )));
        }
        if n_c.iter().any(|x| !x.is_finite()) || rate.iter().any(|r| !(0.0..=1.0).contains(r)) {
            return Err(GamesError::MalformedTable(format!(
                "{label}: n_C must be finite and rates in [0, 1] (or 0%..100%)"
            )));
        }
        Ok(Self { label, n_c, rate })
    }
}

/// Table 6.1: success rates of obstacles 1-3 (1.6, 2.0, 2.5 kg) for
/// n_C = 1..6, 100 trials each.
pub fn table_6_1() -> Vec<SuccessTable> {
    let n: Vec<f64> = (1..=6).map(f64::from).collect();
    let rows: [(&str, [f64; 6]); 3] = [
        ("obstacle 1", [0.0, 0.57, 1.0, 1.0, 1.0, 1.0]),
        ("obstacle 2", [0.0, 0.0, 0.88, 1.0, 1.0, 1.0]),
        ("obstacle 3", [0.0, 0.0, 0.0, 0.0, 0.86, 1.0]),
    ];
    rows.iter()
        .map(|(l, r)| SuccessTable {
            label: (*l).to_string(),
            n_c: n.clone(),
            rate: r.to_vec(),
        })
        .collect()
}

/// Table 6.2 as printed: (T, SSE, R-square, RMSE) per obstacle at beta = 10.
pub const TABLE_6_2: [(f64, f64, f64, f64); 3] = [
    (1.972, 4.974e-9, 1.0, 3.097e-5),
    (2.801, 1.108e-7, 1.0, 0.0001489),
    (4.818, 7.779e-8, 1.0, 0.0001247),
];

/// Parses a success-rate table laid out as Table 6.1: a header row
/// `label, n_C1, n_C2, ...` and one row per obstacle `name, r1, r2, ...`;
/// comma, semicolon or tab separated; rates as fractions or percentages
/// (`57%`); blank lines and `#` comments ignored.
pub fn parse_table(text: &str) -> Result<Vec<SuccessTable>, GamesError> {
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    let split = |l: &str| -> Vec<String> {
        l.split([',', ';', '\t'])
            .map(|c| c.trim().to_string())
            .collect()
    };
    let header = lines
        .next()
        .ok_or_else(|| GamesError::MalformedTable("empty table".to_string()))?;
    let header = split(header);
    let n_c: Vec<f64> = header[1..]
        .iter()
        .map(|h| {
            let h = h
                .trim_start_matches("n_C")
                .trim_start_matches("n_c")
                .trim_start_matches('=')
                .trim();
            h.parse::<f64>().map_err(|_| {
                GamesError::MalformedTable(format!(
                    "header cell `{h}` is not a number of C-players"
                ))
            })
        })
        .collect::<Result<_, _>>()?;
    let mut out = Vec::new();
    for line in lines {
        let cells = split(line);
        if cells.len() != n_c.len() + 1 {
            return Err(GamesError::MalformedTable(format!(
                "row `{}` has {} rates, the header {} n_C values",
                cells[0],
                cells.len() - 1,
                n_c.len()
            )));
        }
        let rate = cells[1..]
            .iter()
            .map(|c| {
                let (v, pct) = match c.strip_suffix('%') {
                    Some(v) => (v.trim(), true),
                    None => (c.as_str(), false),
                };
                let x: f64 = v
                    .parse()
                    .map_err(|_| GamesError::MalformedTable(format!("cell `{c}` is not a rate")))?;
                Ok(if pct { x / 100.0 } else { x })
            })
            .collect::<Result<Vec<f64>, GamesError>>()?;
        out.push(SuccessTable::new(cells[0].clone(), n_c.clone(), rate)?);
    }
    if out.is_empty() {
        return Err(GamesError::MalformedTable("no data row".to_string()));
    }
    Ok(out)
}

/// The result of fitting T to one table (one row of Table 6.2).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitResult {
    /// Label of the table.
    pub label: String,
    /// The steepness used.
    pub beta: f64,
    /// Estimated threshold T.
    #[serde(rename = "T")]
    pub t: f64,
    /// Sum of squared errors.
    pub sse: f64,
    /// R-square = 1 - SSE / SST.
    pub r2: f64,
    /// Root mean squared error sqrt(SSE / (m - 1)).
    pub rmse: f64,
}

fn sse(table: &SuccessTable, t: f64, beta: f64) -> f64 {
    table
        .n_c
        .iter()
        .zip(&table.rate)
        .map(|(&n, &y)| (y - success_probability(n, t, beta)).powi(2))
        .sum()
}

/// Fits T of eq. (6.2) to `table` at fixed `beta` > 0 (finite) by least
/// squares (section 6.3.2).
pub fn fit_threshold(table: &SuccessTable, beta: f64) -> Result<FitResult, GamesError> {
    if !(beta.is_finite() && beta > 0.0) {
        return Err(GamesError::OutOfRange {
            name: "beta",
            value: beta,
            rule: "the fit needs a finite beta > 0 (T is not identifiable at beta = 0)",
        });
    }
    let lo = table.n_c.iter().cloned().fold(f64::INFINITY, f64::min) - 2.0;
    let hi = table.n_c.iter().cloned().fold(f64::NEG_INFINITY, f64::max) + 2.0;
    let steps = 4000;
    let h = (hi - lo) / steps as f64;
    let (mut best_t, mut best) = (lo, f64::INFINITY);
    for k in 0..=steps {
        let t = lo + h * k as f64;
        let e = sse(table, t, beta);
        if e < best {
            best = e;
            best_t = t;
        }
    }
    // Golden-section search on [best - h, best + h].
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (best_t - h, best_t + h);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (sse(table, c, beta), sse(table, d, beta));
    for _ in 0..200 {
        if (b - a).abs() < 1e-13 {
            break;
        }
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = sse(table, c, beta);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = sse(table, d, beta);
        }
    }
    let mut t = 0.5 * (a + b);
    // Gauss-Newton polish (accepted only if it lowers SSE).
    for _ in 0..20 {
        let (mut num, mut den) = (0.0, 0.0);
        for (&n, &y) in table.n_c.iter().zip(&table.rate) {
            let f = success_probability(n, t, beta);
            let j = -beta * f * (1.0 - f);
            num += j * (y - f);
            den += j * j;
        }
        if den <= 0.0 {
            break;
        }
        let cand = t + num / den;
        if sse(table, cand, beta) < sse(table, t, beta) {
            t = cand;
        } else {
            break;
        }
    }
    let e = sse(table, t, beta);
    let m = table.rate.len() as f64;
    let mean = table.rate.iter().sum::<f64>() / m;
    let sst: f64 = table.rate.iter().map(|y| (y - mean).powi(2)).sum();
    Ok(FitResult {
        label: table.label.clone(),
        beta,
        t,
        sse: e,
        r2: if sst > 0.0 { 1.0 - e / sst } else { f64::NAN },
        rmse: (e / (m - 1.0)).sqrt(),
    })
}

/// Fits every table at `beta` (Table 6.2 for Table 6.1 and beta = 10).
pub fn fit_all(tables: &[SuccessTable], beta: f64) -> Result<Vec<FitResult>, GamesError> {
    tables.iter().map(|t| fit_threshold(t, beta)).collect()
}

/// Goodness of fit as a function of beta (section 6.3.2): for each beta,
/// the fits of every table.
pub fn goodness_vs_beta(
    tables: &[SuccessTable],
    betas: &[f64],
) -> Result<Vec<Vec<FitResult>>, GamesError> {
    betas.iter().map(|&b| fit_all(tables, b)).collect()
}

/// The smallest beta in [lo, hi] from which on the worst RMSE over the
/// tables stays below `rmse_max` (bisection on a monotone decreasing worst
/// RMSE; checked at the ends). The thesis's claim "beta >= 9 is acceptable
/// (RMSE < 0.001)" is the statement that this is at most 9.
pub fn min_acceptable_beta(
    tables: &[SuccessTable],
    rmse_max: f64,
    lo: f64,
    hi: f64,
) -> Result<Option<f64>, GamesError> {
    if !(rmse_max.is_finite() && rmse_max > 0.0) {
        return Err(GamesError::OutOfRange {
            name: "rmse_max",
            value: rmse_max,
            rule: "must be a finite number > 0",
        });
    }
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo) {
        return Err(GamesError::OutOfRange {
            name: "beta range",
            value: if lo.is_finite() && lo > 0.0 { hi } else { lo },
            rule: "need finite 0 < lo <= hi",
        });
    }
    let worst = |b: f64| -> Result<f64, GamesError> {
        Ok(fit_all(tables, b)?
            .iter()
            .map(|f| f.rmse)
            .fold(0.0, f64::max))
    };
    if worst(hi)? >= rmse_max {
        return Ok(None);
    }
    if worst(lo)? < rmse_max {
        return Ok(Some(lo));
    }
    let (mut a, mut b) = (lo, hi);
    for _ in 0..60 {
        let mid = 0.5 * (a + b);
        if worst(mid)? < rmse_max {
            b = mid;
        } else {
            a = mid;
        }
    }
    Ok(Some(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_6_2_reproduced() {
        let fits = fit_all(&table_6_1(), 10.0).unwrap();
        for (k, (f, &(t, sse, r2, rmse))) in fits.iter().zip(TABLE_6_2.iter()).enumerate() {
            // T to the printed 3 decimals.
            assert!((f.t - t).abs() < 5e-4, "{}: T {} vs {t}", f.label, f.t);
            // Obstacle 1's printed SSE 4.974e-9 is a digit swap of 4.794e-9:
            // its own RMSE 3.097e-5 gives SSE = 5 RMSE^2 = 4.796e-9.
            let sse = if k == 0 { 4.794e-9 } else { sse };
            assert!(
                (f.sse / sse - 1.0).abs() < 5e-3,
                "{}: SSE {} vs {sse}",
                f.label,
                f.sse
            );
            assert!((f.r2 - r2).abs() < 1e-6);
            assert!(
                (f.rmse / rmse - 1.0).abs() < 5e-3,
                "{}: RMSE {} vs {rmse}",
                f.label,
                f.rmse
            );
        }
        assert!((TABLE_6_2[0].3.powi(2) * 5.0 / 4.794e-9 - 1.0).abs() < 1e-3);
    }

    #[test]
    fn beta_of_at_least_nine_is_acceptable() {
        // Section 6.3.2: for beta >= 9 the SSEs are O(1e-6) and the RMSEs
        // below 0.001; our worst RMSE crosses 0.001 near beta = 8.09.
        let b = min_acceptable_beta(&table_6_1(), 1e-3, 1.0, 50.0)
            .unwrap()
            .unwrap();
        assert!(b > 8.0 && b <= 9.0, "{b}");
        for fits in goodness_vs_beta(&table_6_1(), &[9.0, 12.0, 30.0]).unwrap() {
            for f in fits {
                assert!(f.rmse < 1e-3 && f.sse < 1e-5, "{f:?}");
            }
        }
        assert!(fit_threshold(&table_6_1()[0], 0.0).is_err());
        assert!(fit_threshold(&table_6_1()[0], f64::NAN).is_err());
    }

    #[test]
    fn fit_recovers_a_synthetic_threshold() {
        let n: Vec<f64> = (0..=8).map(f64::from).collect();
        let y: Vec<f64> = n
            .iter()
            .map(|&k| success_probability(k, 3.37, 4.0))
            .collect();
        let f = fit_threshold(&SuccessTable::new("s", n, y).unwrap(), 4.0).unwrap();
        assert!((f.t - 3.37).abs() < 1e-9 && f.sse < 1e-20, "{f:?}");
    }

    #[test]
    fn parse_thesis_layout() {
        let text = "success rate, 1, 2, 3, 4, 5, 6\nobstacle 1, 0%, 57%, 100%, 100%, 100%, 100%\n";
        let t = parse_table(text).unwrap();
        assert_eq!(t[0].rate, vec![0.0, 0.57, 1.0, 1.0, 1.0, 1.0]);
        assert!(parse_table("x,1,2\nrow,0.5\n").is_err());
        assert!(parse_table("x,1,2\nrow,0.5,1.5\n").is_err());
        assert!(parse_table("x,a,2\nrow,0.5,1\n").is_err());
        assert!(parse_table("").is_err());
    }
}

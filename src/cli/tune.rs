//! `shoal tune`: APSO gait tuning on the simulator (thesis section 3.2).

use std::path::Path;
use std::sync::Mutex;

use shoal_sim2d::FishParams;
use shoal_sim2d::tune::{TuneSettings, search_amplitude_bounds, to_table, tune};

use super::outfile::OutFile;
use super::{CliError, CliResult};

/// Arguments of `shoal tune`.
#[derive(Debug, clap::Args)]
pub struct TuneArgs {
    /// Where to write the speed table (TOML, loadable by the transition layer).
    #[arg(
        short = 'o',
        long = "output",
        visible_alias = "out",
        value_name = "FILE",
        default_value = "scenarios/speed_table_sim.toml"
    )]
    pub out: String,
    /// Lowest frequency, Hz.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub min_freq: f64,
    /// Highest frequency, Hz.
    #[arg(long, default_value_t = 3.0, allow_negative_numbers = true)]
    pub max_freq: f64,
    /// Frequency step, Hz.
    #[arg(long, default_value_t = 0.25, allow_negative_numbers = true)]
    pub step: f64,
    /// Particles (thesis: 10).
    #[arg(long, default_value_t = 10)]
    pub particles: usize,
    /// APSO iterations (thesis: 12).
    #[arg(long, default_value_t = 12)]
    pub iterations: usize,
    /// Simulated seconds per fitness evaluation.
    #[arg(long, default_value_t = 8.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Master seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Servo limit of the amplitudes: the fraction of its small-signal
    /// amplitude every servo must still reproduce at --servo-limit-freq
    /// (0.85: the 15 % compression point; 0 disables the limit).
    #[arg(long, default_value_t = 0.85, allow_negative_numbers = true)]
    pub servo_tracking: f64,
    /// Frequency of the servo limit, Hz (the thesis: servos limit the
    /// amplitude beyond 2.5 Hz).
    #[arg(long, default_value_t = 2.5, allow_negative_numbers = true)]
    pub servo_limit_freq: f64,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// `shoal tune ...`.
pub fn run(a: TuneArgs) -> CliResult {
    for (n, v) in [
        ("min-freq", a.min_freq),
        ("max-freq", a.max_freq),
        ("step", a.step),
        ("duration", a.duration),
    ] {
        if !v.is_finite() || v <= 0.0 {
            return Err(CliError::Usage(format!("--{n} must be finite and > 0")));
        }
    }
    if a.max_freq < a.min_freq {
        return Err(CliError::Usage("--max-freq must be >= --min-freq".into()));
    }
    let n = ((a.max_freq - a.min_freq) / a.step + 1e-9).floor() as usize + 1;
    if n > 64 {
        return Err(CliError::Usage("at most 64 frequencies".into()));
    }
    if n < 2 {
        // Checked before the search: a one-row table is useless.
        return Err(CliError::Usage(
            "a speed table needs at least two frequencies (--min-freq < --max-freq, --step small enough)".into(),
        ));
    }
    let mut settings = TuneSettings {
        freqs: (0..n).map(|k| a.min_freq + a.step * k as f64).collect(),
        particles: a.particles,
        iterations: a.iterations,
        seed: a.seed,
        servo_tracking: a.servo_tracking,
        servo_limit_freq: a.servo_limit_freq,
        ..TuneSettings::default()
    };
    settings.set_duration(a.duration);
    if !(a.servo_tracking == 0.0 || (a.servo_tracking > 0.0 && a.servo_tracking < 1.0)) {
        return Err(CliError::Usage(
            "--servo-tracking must be 0 or in (0, 1)".into(),
        ));
    }
    settings
        .validate()
        .map_err(|e| CliError::Usage(e.to_string()))?;
    // The output is reserved before the (long) search: a path that cannot be
    // written, e.g. the default `scenarios/...` outside the repository, fails
    // now, and a failed run leaves no file.
    let out = OutFile::reserve(Path::new(&a.out))?;
    let (lo, hi) = search_amplitude_bounds(&FishParams::default(), &settings)?;
    let bar = Mutex::new(if a.quiet {
        None
    } else {
        let b = indicatif::ProgressBar::new(n as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "tuning {bar:40} {pos}/{len} frequencies {elapsed} (eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(b)
    });
    let progress = |_k: usize| {
        if let Ok(b) = bar.lock()
            && let Some(b) = b.as_ref()
        {
            b.inc(1);
        }
    };
    let rows = tune(&FishParams::default(), &settings, &progress)?;
    if let Ok(b) = bar.lock()
        && let Some(b) = b.as_ref()
    {
        b.finish_and_clear();
    }
    if rows.len() < 2 {
        return Err(CliError::Usage(
            "a speed table needs at least two frequencies".into(),
        ));
    }
    let table = to_table(&rows).map_err(|e| CliError::Core(e.to_string()))?;
    let mut text = String::from(
        "# Speed table tuned by `shoal tune` (APSO, thesis section 3.2) on the\n\
         # simulator shoal-sim2d; load with SpeedTable::load / the transition layer.\n",
    );
    text.push_str(&table.to_toml_string());
    out.commit(text.as_bytes())?;
    println!("freq_hz  speed_cm_s  R1     R2     R3     phi12   phi13");
    for r in &rows {
        println!(
            "{:<8.2} {:<11.1} {:.3}  {:.3}  {:.3}  {:+.3}  {:+.3}",
            r.freq,
            r.speed * 100.0,
            r.amplitudes[0],
            r.amplitudes[1],
            r.amplitudes[2],
            r.biases[0],
            r.biases[1]
        );
    }
    println!("amplitude bounds: [{lo:.4}, {hi:.4}] rad (servo limit)");
    println!("speed table: {}", a.out);
    println!(
        "(the simulated fish load crates/sim2d/data/speed_table_sim.toml by default; \
         use it in a scenario with speed_table = \"PATH\")"
    );
    Ok(())
}

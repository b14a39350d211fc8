//! The formation scenario (issue 7, item 7; thesis section 4.3): a diamond
//! swimming forward in the tank with CPGs coupled through the simulated
//! radio. Reduced durations; every run costs ~0.05 s of CPU per simulated
//! second (the dev profile optimizes sim2d and rapier).

use shoal_formation::cpg::{CoupledCpgParams, simulate_coupled_cpgs};
use shoal_formation::dynamics::{PhaseModel, SimOptions, simulate};
use shoal_formation::math::{antiphase_error, wrap_2pi};
use shoal_formation::{Formation, Integrator};
use shoal_sim2d::Estimator;
use shoal_sim2d::formation_run::neighbour_pairs;
use shoal_sim2d::{
    FormationScenario, FormationSummary, Kind, Quiet, RunOutput, Scenario, TankParams,
};

fn run(fs: FormationScenario, duration: f64, seed: u64) -> RunOutput {
    let s = Scenario::formation(fs, duration, seed);
    shoal_sim2d::run(&s, &mut Quiet).expect("formation run")
}

fn summary(out: &RunOutput) -> &FormationSummary {
    out.summary.formation.as_ref().expect("formation summary")
}

/// First-joint phases of every fish at frame k.
fn phi1(out: &RunOutput, k: usize) -> Vec<f64> {
    out.frames[k].fish.iter().map(|f| f.phases[0]).collect()
}

/// The antiphase pattern of a connected bipartite neighbour graph: 0 or pi
/// by the parity of the BFS distance from fish 0.
fn antiphase_pattern(f: &Formation) -> Vec<f64> {
    let nb = f.neighbour_lists();
    let n = f.len();
    let mut und = vec![Vec::new(); n];
    for (i, l) in nb.iter().enumerate() {
        for &j in l {
            und[i].push(j);
            und[j].push(i);
        }
    }
    let mut col = vec![None; n];
    col[0] = Some(0usize);
    let mut q = vec![0usize];
    while let Some(i) = q.pop() {
        for &j in &und[i] {
            if col[j].is_none() {
                col[j] = Some(1 - col[i].unwrap());
                q.push(j);
            }
        }
    }
    col.iter()
        .map(|c| c.unwrap() as f64 * std::f64::consts::PI)
        .collect()
}

#[test]
fn diamond_reaches_antiphase_as_the_models_predict() {
    let fs = FormationScenario::default(); // [2, 3, 2], gamma 1.5, 16 bits, 5 Hz, 20 ms
    let out = run(fs.clone(), 24.0, 1);
    let s = summary(&out);
    let f = Formation::diamond(&fs.diamond).unwrap();
    let pairs = neighbour_pairs(&f);
    assert_eq!(s.pairs, pairs.len());
    // Neighbours start far from antiphase (seed 1: error 2.96 rad) ...
    assert!(out.formation.as_ref().unwrap().errors[0] > 1.0);
    // ... and end within 0.05 rad of pi (measured 0.020 at 24 s).
    assert!(s.max_antiphase_error < 0.05, "{}", s.max_antiphase_error);
    // shoal-formation's coupled-CPG model (eq. 4.9 with exact phases) from
    // the same phases at the coupling start predicts the same convergence:
    // sync times within 1.5 s (measured 13.2 vs 12.4 s), final errors
    // within a factor 2.
    let ts = s.sync_time.expect("synchronized");
    let tm = s.model_sync_time.expect("model synchronized");
    assert!((ts - tm).abs() < 1.5, "sim {ts} vs model {tm}");
    assert!(
        ts > fs.coupling_start + 3.0,
        "cannot be instantaneous: {ts}"
    );
    let r = s.max_antiphase_error / s.model_max_antiphase_error;
    assert!((0.5..2.0).contains(&r), "{r}");
    // The pure phase model (eq. 4.4) from the sim's phases at the coupling
    // start predicts the final pattern: every pair of fish (neighbours or
    // not) ends 0 or pi apart as the two-colouring says.
    let k_on = out
        .frames
        .iter()
        .position(|fr| fr.t >= fs.coupling_start - 1e-9)
        .unwrap();
    let model = PhaseModel::new(f.graph(), std::f64::consts::TAU * fs.freq, fs.gamma).unwrap();
    let traj = simulate(
        &model,
        &phi1(&out, k_on),
        &SimOptions {
            t_end: 60.0,
            sample_interval: 1.0,
            integrator: Integrator::Rk4 { dt: 0.01 },
            ..SimOptions::default()
        },
    )
    .unwrap();
    let fin = traj.last();
    let sim_fin = phi1(&out, out.frames.len() - 1);
    for i in 0..f.len() {
        for j in 0..f.len() {
            let dm = wrap_2pi(fin[i] - fin[j]);
            let ds = wrap_2pi(sim_fin[i] - sim_fin[j]);
            let d = (dm - ds).abs().min(std::f64::consts::TAU - (dm - ds).abs());
            assert!(d < 0.1, "pair ({i}, {j}): model {dm}, sim {ds}");
        }
    }
    // The formation swam forward in its lanes (camera-only heading control)
    // at the speed of one fish alone in open water at the same frequency
    // (no hydrodynamic interaction between fish is modelled): within 10 %.
    let speed = out.summary.speed_cm_s.unwrap();
    let alone = shoal_sim2d::run(
        &Scenario::single(Kind::Swim, fs.freq, 0.0, 16.0),
        &mut Quiet,
    )
    .unwrap()
    .summary
    .speed_cm_s
    .unwrap();
    assert!((speed / alone - 1.0).abs() < 0.1, "{speed} vs {alone} cm/s");
    let last = out.frames.last().unwrap();
    let lanes = &out.formation.as_ref().unwrap().lanes;
    for (i, fr) in last.fish.iter().enumerate() {
        assert!((fr.pose.y - lanes[i]).abs() < 0.1, "fish {i} off its lane");
        assert!(fr.pose.x > out.frames[0].fish[i].pose.x + 2.0);
    }
    assert!(!s.ended_at_wall);
    // Radio: 5 Hz x 7 fish x 24 s frames, each heard by the 6 others (but
    // the last round, still in the air at the end).
    assert_eq!(s.radio.frames_sent, 5 * 7 * 24);
    assert!(s.radio.frames_received >= 6 * (s.radio.frames_sent - 7));
    assert_eq!(s.radio.deliveries_lost, 0);
    // The TDMA schedule holds on the channel shared with the host: no PHASE
    // frame waited, so its delay is the known constant the estimator
    // compensates; the host's commands fit (every ACK came back).
    let link = out.summary.link.as_ref().unwrap();
    assert_eq!(link.max_phase_queue_ms, 0.0, "{link:?}");
    assert!(link.utilization < 0.6, "{link:?}");
    assert_eq!(link.commands_failed + link.safe_states, 0, "{link:?}");
}

#[test]
fn fig46_two_fish_follow_the_coupled_cpg_model_to_pi() {
    // Fig. 4.6: two fish, phi_11(0) = 2.79, phi_21(0) = 2.88 (errata 4),
    // omega = 4.69 rad/s, gamma = 1.5, coupling on at 2 s.
    let fs = FormationScenario {
        diamond: vec![2],
        freq: 4.69 / std::f64::consts::TAU,
        initial_phases: Some(vec![2.79, 2.88]),
        ..FormationScenario::default()
    };
    let out = run(fs.clone(), 14.0, 1);
    let d = |k: usize| {
        let p = phi1(&out, k);
        p[0] - p[1]
    };
    // Before the coupling the difference stays at -0.09 rad.
    let k2 = out.frames.iter().position(|f| f.t >= 1.9).unwrap();
    assert!((d(k2) + 0.09).abs() < 1e-9, "{}", d(k2));
    // The model of shoal-formation (Fig. 4.6's parameters, exact phases):
    let p = CoupledCpgParams::fig46();
    let m = simulate_coupled_cpgs(
        &Formation::diamond(&[2]).unwrap().graph(),
        &p,
        &[2.79, 2.88],
        14.0,
        1e-3,
        0.04,
    )
    .unwrap();
    let mut worst = 0.0f64;
    let (mut t_sim, mut t_model) = (None, None);
    for (k, f) in out.frames.iter().enumerate() {
        let km = ((f.t / 0.04).round() as usize).min(m.times.len() - 1);
        let dm = m.phase(km, 0, 0) - m.phase(km, 1, 0);
        let (es, em) = (antiphase_error(d(k)), antiphase_error(dm));
        worst = worst.max((es - em).abs());
        if es < 0.1 && t_sim.is_none() {
            t_sim = Some(f.t);
        }
        if em < 0.1 && t_model.is_none() {
            t_model = Some(f.t);
        }
    }
    // The radio (5 Hz, 20 ms, 16 bits, nu sent as 0.74 Hz) delays the
    // feedback: the sim lags the model by ~0.15 s on the steep part of the
    // curve (largest gap 0.22 rad at t = 3.8 s), and agrees within 1e-3 rad
    // from 9 s on.
    assert!(worst < 0.3, "{worst}");
    let (ts, tm) = (t_sim.unwrap(), t_model.unwrap());
    assert!(
        (ts - tm).abs() < 0.4,
        "error < 0.1 rad at {ts} s (sim) vs {tm} s (model)"
    );
    let km = ((13.0f64 / 0.04).round()) as usize;
    let k13 = out.frames.iter().position(|f| f.t >= 13.0 - 1e-9).unwrap();
    let dm13 = m.phase(km, 0, 0) - m.phase(km, 1, 0);
    assert!((antiphase_error(d(k13)) - antiphase_error(dm13)).abs() < 2e-3);
    // Convergence to pi: docs/formation.md's model error at 12 s is 1.1e-2.
    let k12 = out.frames.iter().position(|f| f.t >= 12.0 - 1e-9).unwrap();
    let e12 = antiphase_error(d(k12));
    assert!(e12 < 0.03, "{e12}");
    assert!(antiphase_error(d(k2)) > 3.0);
}

#[test]
fn without_coupling_neighbours_do_not_reach_antiphase() {
    let fs = FormationScenario {
        coupling: false,
        ..FormationScenario::default()
    };
    let out = run(fs, 12.0, 1);
    let s = summary(&out);
    let rec = out.formation.as_ref().unwrap();
    // Same frequency, no coupling: the phase differences do not move.
    assert!(
        (s.max_antiphase_error - rec.errors[0]).abs() < 1e-6,
        "{} vs {}",
        s.max_antiphase_error,
        rec.errors[0]
    );
    assert!(s.max_antiphase_error > 1.0);
    assert!(s.sync_time.is_none());
    // The radio still carried the phases.
    assert!(s.radio.frames_received > 0);
}

#[test]
fn coarser_quantization_gives_a_larger_steady_error() {
    // Start 0.3 rad off the antiphase pattern so that the steady state is
    // reached early; then the residual error is the quantization's.
    let f = Formation::diamond(&[1, 2, 1]).unwrap();
    let pat = antiphase_pattern(&f);
    let start: Vec<f64> = pat
        .iter()
        .enumerate()
        .map(|(i, p)| p + 0.3 * ((i as f64) * 1.7).sin())
        .collect();
    let steady = |bits: u32| {
        let fs = FormationScenario {
            diamond: vec![1, 2, 1],
            bits,
            coupling_start: 0.5,
            initial_phases: Some(start.clone()),
            ..FormationScenario::default()
        };
        summary(&run(fs, 16.0, 3)).steady_antiphase_error
    };
    let (e16, e4, e2) = (steady(16), steady(4), steady(2));
    eprintln!("steady error: 16 bits {e16:.5}, 4 bits {e4:.5}, 2 bits {e2:.5}");
    assert!(e16 < 0.01, "{e16}");
    assert!(e4 > 2.0 * e16, "{e4} vs {e16}");
    assert!(e2 > e4, "{e2} vs {e4}");
}

#[test]
fn same_seed_same_bytes() {
    let go = |seed: u64| {
        let mut s = Scenario::formation(FormationScenario::default(), 4.0, seed);
        s.log_period = 0.1;
        let out = shoal_sim2d::run(&s, &mut Quiet).unwrap();
        let mcap = shoal_sim2d::log::write_mcap(&out, std::io::Cursor::new(Vec::new()))
            .unwrap()
            .into_inner();
        let png = shoal_sim2d::render::render_png(&out, 50.0).unwrap();
        (out.summary, mcap, png)
    };
    let (a, b) = (go(5), go(5));
    assert_eq!(a.0, b.0);
    assert!(a.1 == b.1, "MCAP bytes differ");
    assert!(a.2 == b.2, "PNG bytes differ");
    assert!(a.1.len() > 10_000 && a.2.len() > 1_000);
    // The phases channel is in the log.
    let needle = b"/formation/phases";
    assert!(a.1.windows(needle.len()).any(|w| w == needle));
    let c = go(6);
    assert_ne!(a.0, c.0, "another seed draws other initial phases");
}

#[test]
fn radio_loss_and_bit_errors_are_counted_and_survived() {
    let fs = FormationScenario {
        diamond: vec![2],
        initial_phases: Some(vec![0.0, 1.0]),
        loss: 0.2,
        bit_error_rate: 5e-4,
        ..FormationScenario::default()
    };
    let out = run(fs, 16.0, 2);
    let s = summary(&out);
    let r = &s.radio;
    // Every write (commands, ACKs, heartbeats, PHASE) reaches the 2 other
    // nodes (the other fish and the host); 20 % of the deliveries are lost.
    let lost = r.deliveries_lost as f64 / r.deliveries as f64;
    assert!((0.15..0.25).contains(&lost), "{lost}");
    assert!(r.bits_flipped > 0 && r.frames_corrupt > 0);
    // A PHASE frame (14 bytes) survives the bit errors with probability
    // (1 - 5e-4)^112 = 0.95: 0.8 x 0.95 = 0.76 of the other fish's PHASE
    // frames are decoded.
    assert!(r.frames_received <= r.frames_sent, "{r:?}");
    let got = r.frames_received as f64 / r.frames_sent as f64;
    assert!((0.64..0.88).contains(&got), "{got}: {r:?}");
    // Commands are lost too; the host's next camera frame sends a newer one
    // (superseding the unacknowledged one), the fish never lose the host.
    let link = out.summary.link.as_ref().unwrap();
    assert!(
        link.frames_lost > 0 && link.commands_accepted > 0,
        "{link:?}"
    );
    assert_eq!(link.safe_states, 0);
    assert!(s.max_antiphase_error < 0.1, "{}", s.max_antiphase_error);
}

#[test]
fn estimators_hold_is_worse_than_dead_reckoning() {
    // Stale estimates shift the frequency of a fish by gamma * deg_i * sin(lag):
    // fish with more neighbours slow down more, which breaks exact antiphase
    // in a diamond whose degrees differ ([1, 2, 1]: 1, 2, 2, 1... see
    // formation.rs). Compensating the known delay removes it.
    let f = Formation::diamond(&[1, 2, 1]).unwrap();
    let pat = antiphase_pattern(&f);
    let e = |est: Estimator| {
        let fs = FormationScenario {
            diamond: vec![1, 2, 1],
            estimator: est,
            delay: 0.05,
            coupling_start: 0.5,
            initial_phases: Some(pat.clone()),
            ..FormationScenario::default()
        };
        summary(&run(fs, 8.0, 1)).steady_antiphase_error
    };
    let (hold, arrival, sample) = (
        e(Estimator::Hold),
        e(Estimator::Arrival),
        e(Estimator::Sample),
    );
    eprintln!("hold {hold:.4}, arrival {arrival:.4}, sample {sample:.4}");
    assert!(
        sample < arrival && arrival < hold,
        "{sample} {arrival} {hold}"
    );
}

#[test]
fn the_far_wall_ends_the_run_in_the_3_m_tank() {
    let mut s = Scenario::formation(FormationScenario::default(), 20.0, 1);
    s.tank = Some(TankParams::default());
    let out = shoal_sim2d::run(&s, &mut Quiet).unwrap();
    let f = summary(&out);
    assert!(f.ended_at_wall);
    assert!(out.summary.sim_time_s < 12.0, "{}", out.summary.sim_time_s);
    assert!(out.events.iter().any(|e| e.kind == "far_wall"));
    // The host is shoal-control's FormationSwim: its summary is the run's.
    let c = out.controller.as_ref().expect("controller summary");
    assert_eq!(c["controller"], "formation");
    assert_eq!(c["ended_at_wall"], true);
    let tank = TankParams::default();
    for fr in &out.frames.last().unwrap().fish {
        assert!(
            fr.outline[0][0] < tank.length,
            "no fish went through the wall"
        );
    }
}

fn err_of(text: &str) -> String {
    Scenario::from_toml_str(text, "f.toml")
        .expect_err("must be rejected")
        .to_string()
}

#[test]
fn bad_scenario_values_are_errors_with_file_and_line() {
    let ok = "kind = \"formation\"\nduration = 5.0\n[formation]\ndiamond = [1, 2, 1]\n";
    Scenario::from_toml_str(ok, "f.toml").unwrap();
    // Missing [formation]: the defaults.
    Scenario::from_toml_str("kind = \"formation\"\n", "f.toml").unwrap();
    let cases = [
        // (text, line, words in the message)
        (
            "kind = \"formation\"\n[formation]\ndiamond = [2, 2]\n",
            3,
            "diamond",
        ),
        (
            "kind = \"formation\"\n[formation]\ngamma = 1.5\nbits = 17\n",
            4,
            "bits",
        ),
        ("kind = \"formation\"\n[formation]\ngama = 1.5\n", 3, "gama"),
        (
            "kind = \"formation\"\n[formation]\ngamma = -1.0\n",
            3,
            "gamma",
        ),
        (
            "kind = \"formation\"\n[formation]\nbaud = 9600\nrate = 50.0\n",
            4,
            "air time",
        ),
        // 9600 baud fits the PHASE rounds but not the host's commands.
        (
            "kind = \"formation\"\n[formation]\nbaud = 9600\nrate = 5.0\n",
            3,
            "cannot carry",
        ),
        // The formation's radio is in [formation].
        (
            "kind = \"formation\"\n[radio]\nbaud = 9600\n",
            2,
            "[formation]",
        ),
        // The PHASE period must hold the board's control period.
        (
            "kind = \"formation\"\n[board]\ncontrol_period = 0.02\n[formation]\nrate = 80.0\n",
            5,
            "control period",
        ),
        (
            "kind = \"formation\"\n[formation]\ndelay = nan\n",
            3,
            "delay",
        ),
        ("kind = \"formation\"\n[formation]\nfreq = 5.0\n", 3, "freq"),
        ("kind = \"formation\"\n[formation]\nloss = 1.0\n", 3, "loss"),
        (
            "kind = \"formation\"\nduration = 5.0\n[formation]\ncoupling_start = 9.0\n",
            4,
            "coupling_start",
        ),
        (
            "kind = \"formation\"\n[formation]\ninitial_phases = [1.0]\n",
            3,
            "initial_phases",
        ),
        (
            "kind = \"formation\"\n[formation]\nestimator = \"guess\"\n",
            3,
            "guess",
        ),
        (
            "kind = \"formation\"\n[tank]\nlength = 3.0\nwidth = 0.8\n[formation]\nlateral_spacing = 0.5\n",
            6,
            "does not fit",
        ),
        (
            "kind = \"formation\"\n[formation]\ndiamond = [14, 15]\n",
            3,
            "2..=14",
        ),
        (
            "kind = \"formation\"\n[formation]\ncolumn_spacing = 0.3\n",
            3,
            "body length",
        ),
        ("kind = \"formation\"\n[formation]\nbaud = 0\n", 3, "baud"),
    ];
    for (text, line, word) in cases {
        let e = err_of(text);
        assert!(
            e.starts_with(&format!("f.toml:{line}:")),
            "{e}\n--- for ---\n{text}"
        );
        assert!(e.contains(word), "{e}");
    }
    // A formation takes no commands.
    let e = err_of("kind = \"formation\"\n[[command]]\nt = 0.0\nfreq = 1.0\noffset = 0.0\n");
    assert!(e.contains("command"), "{e}");
}

#[test]
fn scenario_file_round_trips_and_ships() {
    let s = Scenario::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/formation.toml"
    ))
    .unwrap();
    assert_eq!(s.kind, shoal_sim2d::Kind::Formation);
    let t = s.to_toml().unwrap();
    assert_eq!(Scenario::from_toml_str(&t, "t").unwrap(), s);
}

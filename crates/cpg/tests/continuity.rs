//! Smooth transitions (issue item 3): step changes of nu, R_i, X_i and the
//! biases keep theta_i continuous with a continuous first derivative, on the
//! Fig. 3.5 sequence and the frequency change of Fig. 3.4.
//!
//! A jump of size J in theta (or theta') at a switch would show up as a
//! one-step change >= J whatever dt; for a C^1 output the one-step change of
//! theta' at a switch is <= max|theta''| dt, so it shrinks linearly with dt.

use shoal_cpg::TransitionLayer;
use shoal_cpg::dynamic::{DynCommand, Model, Schedule, new_dyn};

/// Max one-step change of theta and of theta' across the switches, and the
/// max |theta''| estimate away from them, at step dt.
fn jumps(schedule: &Schedule, duration: f64, dt: f64) -> (f64, f64, f64) {
    let e = schedule.entries();
    let mut cpg = new_dyn(&Model::linear(), &e[0].command).unwrap();
    let steps = (duration / dt).round() as usize;
    let starts: Vec<usize> = e.iter().map(|x| (x.t / dt).round() as usize).collect();
    let (mut jt, mut jd, mut acc) = (0.0f64, 0.0f64, 0.0f64);
    let mut next = 1;
    for k in 0..steps {
        let th0 = cpg.theta();
        let d0 = cpg.theta_dot();
        let switching = next < e.len() && starts[next] == k;
        if switching {
            cpg.set_command(&e[next].command).unwrap();
            next += 1;
        }
        cpg.step(dt).unwrap();
        let th1 = cpg.theta();
        let d1 = cpg.theta_dot();
        for i in 0..th0.len() {
            if switching {
                jt = jt.max((th1[i] - th0[i]).abs());
                jd = jd.max((d1[i] - d0[i]).abs());
            } else if k > 0 {
                acc = acc.max((d1[i] - d0[i]).abs() / dt);
            }
        }
    }
    assert_eq!(next, e.len(), "every transition applied");
    (jt, jd, acc)
}

fn check(schedule: &Schedule, duration: f64) {
    let (jt1, jd1, acc1) = jumps(schedule, duration, 1e-3);
    let (jt2, jd2, _) = jumps(schedule, duration, 1e-4);
    eprintln!(
        "dt=1e-3: |dtheta| {jt1:e} |dtheta'| {jd1:e} max|theta''| {acc1:e}; dt=1e-4: {jt2:e} {jd2:e}"
    );
    // theta' at a switch changes no more than max|theta''| dt (C^1) ...
    assert!(jd1 <= 1.5 * acc1 * 1e-3, "theta' jump {jd1} vs {acc1} dt");
    // ... and both one-step changes shrink ~linearly with dt (no jump).
    assert!(jt2 < jt1 / 5.0, "theta: {jt1} -> {jt2}");
    assert!(jd2 < jd1 / 5.0, "theta': {jd1} -> {jd2}");
}

#[test]
fn fig_3_5_sequence_is_c1() {
    let layer = TransitionLayer::<f64>::default();
    let s = Schedule::fig_3_5(&layer).unwrap();
    // All four inputs change at the switches: nu and R/biases at 4 s, X at
    // 8 s and 12 s.
    let e = s.entries();
    assert_ne!(e[0].command.freq, e[1].command.freq);
    assert_ne!(e[0].command.amplitudes, e[1].command.amplitudes);
    assert_ne!(e[0].command.biases, e[1].command.biases);
    assert_ne!(e[1].command.offsets, e[2].command.offsets);
    assert_eq!(e[2].command.offsets, vec![-0.3, -0.3, 0.0]);
    assert_eq!(e[3].command.offsets, vec![0.8, 0.8, 0.0]);
    check(&s, 16.0);
}

#[test]
fn fig_3_4_frequency_change_is_c1() {
    check(&Schedule::fig_3_4().unwrap(), 12.0);
}

#[test]
fn fig_3_3_bias_switch_is_c1() {
    check(&Schedule::fig_3_3(3.0).unwrap(), 6.0);
}

/// A step of the command *outputs* (the naive alternative) is not C^0: the
/// test's measure does detect jumps.
#[test]
fn measure_detects_a_jump() {
    let a = DynCommand::new(1.0, vec![0.5; 3], vec![0.0; 3], vec![-0.7, -1.6]).unwrap();
    let mut cpg = new_dyn(&Model::linear(), &a).unwrap();
    for _ in 0..3000 {
        cpg.step(1e-3).unwrap();
    }
    let before = cpg.theta();
    // Replace the state by one on the new limit cycle: theta jumps.
    let mut st = cpg.state();
    st.phi[1] += 1.9;
    cpg.set_state(&st).unwrap();
    cpg.step(1e-3).unwrap();
    let after = cpg.theta();
    assert!((after[1] - before[1]).abs() > 0.05);
}

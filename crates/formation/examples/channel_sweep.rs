//! Steady-state antiphase error through a radio channel (issue item 7):
//! prints the tables of docs/formation.md. Run in release:
//! `cargo run --release -p shoal-formation --example channel_sweep`.

use shoal_formation::channel::{Channel, Receiver, simulate_channel};
use shoal_formation::dynamics::PhaseModel;
use shoal_formation::formation::Formation;
use shoal_formation::graph::Graph;
use shoal_formation::rng;

fn main() {
    let pair = Graph::from_neighbour_lists(&[vec![1], vec![0]]).expect("pair");
    let model = PhaseModel::new(pair, 4.69, 1.5).expect("model");
    let th0 = [2.79, 2.88];
    let (t_end, dt) = (60.0, 0.01);
    println!(
        "Two fish (section 4.3), omega 4.69, gamma 1.5, 60 s, steady = last 12 s, receiver: from-sample"
    );
    println!("| bits \\ period | 0.01 s | 0.05 s | 0.2 s | 0.5 s |");
    println!("|---|---|---|---|---|");
    for bits in [None, Some(16), Some(12), Some(8), Some(6), Some(4)] {
        let mut row = format!("| {} |", bits.map_or("f64".to_string(), |b| b.to_string()));
        for period in [0.01, 0.05, 0.2, 0.5] {
            let ch = Channel {
                sample_period: period,
                delay: 0.0,
                bits,
                receiver: Receiver::FromSample,
            };
            let r = simulate_channel(&model, &th0, &ch, t_end, dt, 0.2).expect("run");
            row.push_str(&format!(" {:.2e} / {:.2e} |", r.steady_max, r.steady_mean));
        }
        println!("{row}");
    }
    println!();
    println!("Delay and receiver (two fish, 16 bits, period 0.05 s): max / mean steady error");
    println!("| delay | hold | from-sample | from-arrival |");
    println!("|---|---|---|---|");
    for delay in [0.0, 0.02, 0.05, 0.1, 0.2] {
        let mut row = format!("| {delay} s |");
        for rx in [Receiver::Hold, Receiver::FromSample, Receiver::FromArrival] {
            let ch = Channel {
                sample_period: 0.05,
                delay,
                bits: Some(16),
                receiver: rx,
            };
            let r = simulate_channel(&model, &th0, &ch, t_end, dt, 0.2).expect("run");
            row.push_str(&format!(" {:.2e} / {:.2e} |", r.steady_max, r.steady_mean));
        }
        println!("{row}");
    }
    println!();
    let f = Formation::diamond(&[2, 3, 4, 3, 2]).expect("Fig. 4.3");
    let m14 = PhaseModel::new(f.graph(), 4.69, 1.5).expect("model");
    let th14 = rng::initial_phases(1, 0, 14);
    println!("14 fish (Fig. 4.3), 120 s, steady = last 24 s: max / mean steady error");
    println!("| channel | from-sample | from-arrival | hold |");
    println!("|---|---|---|---|");
    for (label, period, delay, bits) in [
        ("16 bit, 20 Hz, no delay", 0.05, 0.0, Some(16)),
        ("16 bit, 20 Hz, 50 ms", 0.05, 0.05, Some(16)),
        ("8 bit, 20 Hz, 50 ms", 0.05, 0.05, Some(8)),
        ("16 bit, 5 Hz, 50 ms", 0.2, 0.05, Some(16)),
    ] {
        let mut row = format!("| {label} |");
        for rx in [Receiver::FromSample, Receiver::FromArrival, Receiver::Hold] {
            let ch = Channel {
                sample_period: period,
                delay,
                bits,
                receiver: rx,
            };
            let r = simulate_channel(&m14, &th14, &ch, 120.0, dt, 0.2).expect("run");
            row.push_str(&format!(" {:.2e} / {:.2e} |", r.steady_max, r.steady_mean));
        }
        println!("{row}");
    }
}

//! `tick_cost FLOAT COUPLING TICKS`: runs TICKS control ticks of one
//! shoal-fish controller (3 joints, thesis speed table, 16 rows, 6
//! neighbour slots) for scripts/fish-cost, which counts its instructions
//! with callgrind and subtracts a run with 0 ticks.
//!
//! * FLOAT: `f32` or `f64`.
//! * COUPLING: `coupled` (eq. 4.9 to two neighbours, dead-reckoned phase
//!   estimates), `uncoupled`, or `worst`: coupled, and every tick receives
//!   both neighbours' PHASE and a host heartbeat and sends FEEDBACK and
//!   PHASE (an upper bound of a tick without catch-up steps); or
//!   `heading`: uncoupled, with the heading hold on (issue 18) and a new
//!   heading reading before every tick.
//!
//! Each tick is one 20 ms control period (one CPG step) of a fish swimming
//! at 1.5 Hz, X = 0.2 rad, that hears what it would hear in a formation:
//! two neighbours' PHASE frames at 4 Hz each (in their TDMA slots) and the
//! host's heartbeat at 1 Hz, and sends its own FEEDBACK (10 Hz), PHASE
//! (4 Hz) and heartbeats (1 Hz). Both COUPLING modes receive the same bytes;
//! they differ by the coupling term only. All frames are encoded before the
//! loop (a fixed pool of 256 per sender, the length of the sequence
//! counter), so the driver's own work per tick is a few comparisons and a
//! copy of at most ~60 bytes.
//!
//! shoal-fish is built here exactly as on firmware: no `std` feature, libm
//! math (this package depends on it with `default-features = false` and on
//! nothing that enables `std` in it).

use std::hint::black_box;
use std::process::ExitCode;

use shoal_fish::{Estimator, FishConfig, FishController, FishFloat, SpeedTable};
use shoal_link::{
    BROADCAST, FreqCoarse, Heartbeat, MAX_WIRE, Message, Mode, Packet, Phase, Phase16, Voltage,
};

const PERIOD_US: u64 = 20_000;
const PHASE_PERIOD_US: u64 = 250_000;
const HEARTBEAT_US: u64 = 1_000_000;
const POOL: usize = 256;
const FISH: u8 = 1;
const HOST: u8 = 0;
const NEIGHBOURS: [u8; 2] = [2, 3];

/// A pre-encoded frame.
#[derive(Clone, Copy)]
struct Wire {
    bytes: [u8; MAX_WIRE],
    len: usize,
}

fn wire(p: Packet) -> Wire {
    let mut bytes = [0u8; MAX_WIRE];
    let len = p.encode(&mut bytes).unwrap_or(0);
    Wire { bytes, len }
}

/// 256 PHASE frames of neighbour `src` swimming at 1.5 Hz, one per 250 ms.
fn phase_pool(src: u8, start_phase: f64) -> Vec<Wire> {
    (0..POOL)
        .map(|k| {
            let turns = start_phase + 1.5 * 0.25 * k as f64;
            let raw = ((turns - turns.floor()) * 65536.0).round() as u32 & 0xFFFF;
            let m = Message::Phase(Phase {
                phase: Phase16(raw as u16),
                nu: FreqCoarse((1.5 * FreqCoarse::STEPS).round() as u8),
            });
            wire(Packet::new(k as u8, src, BROADCAST, m).with_epoch(src))
        })
        .collect()
}

/// 256 host heartbeats.
fn heartbeat_pool() -> Vec<Wire> {
    (0..POOL)
        .map(|k| {
            let m = Message::Heartbeat(Heartbeat {
                mode: Mode::Host,
                status: 1,
                battery: Voltage(0),
                rx_errors: 0,
            });
            wire(Packet::new(k as u8, HOST, BROADCAST, m).with_epoch(7))
        })
        .collect()
}

/// Which ticks [`run`] measures.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Load {
    Uncoupled,
    Coupled,
    Worst,
    Heading,
}

fn run<T: FishFloat>(load: Load, ticks: u64) -> Result<(), String> {
    let coupled = !matches!(load, Load::Uncoupled | Load::Heading);
    let heading = load == Load::Heading;
    let every = if load == Load::Worst { PERIOD_US } else { 0 };
    let mut cfg = FishConfig::<T>::new(FISH);
    cfg.host = HOST;
    if every > 0 {
        cfg.feedback_period_us = PERIOD_US as u32;
        cfg.phase_period_us = PERIOD_US as u32;
    }
    let phase_period = if every > 0 { every } else { PHASE_PERIOD_US };
    let heartbeat = if every > 0 { every } else { HEARTBEAT_US };
    let mut fish: FishController<T, 16, 6> =
        FishController::new(cfg, SpeedTable::thesis()).map_err(|e| e.to_string())?;
    let nu = <T as shoal_fish::Real>::of(1.5);
    let x = <T as shoal_fish::Real>::of(0.2);
    if fish.command_gait(nu, x) != shoal_link::AckResult::Accepted {
        return Err("gait 1.5 Hz, 0.2 rad refused".into());
    }
    if heading {
        let r = |v: f64| <T as shoal_fish::Real>::of(v);
        fish.set_heading_hold(r(1.0), r(1.0), r(1.0))
            .map_err(|e| e.to_string())?;
    }
    // Heading readings (rad) swinging around the target, precomputed.
    let yaws: Vec<T> = (0..POOL)
        .map(|i| <T as shoal_fish::Real>::of(1.0 + 0.3 * (i as f64 * 0.1).sin()))
        .collect();
    if coupled {
        let gamma = <T as shoal_fish::Real>::of(1.0);
        fish.set_coupling(
            gamma,
            &NEIGHBOURS,
            Estimator::DeadReckon { latency_us: 2000 },
        )
        .map_err(|e| e.to_string())?;
    }
    let pools = [
        phase_pool(NEIGHBOURS[0], 0.1),
        phase_pool(NEIGHBOURS[1], 0.6),
    ];
    let hb = heartbeat_pool();
    // Slots: neighbour k broadcasts at k * 80 ms + n * 250 ms.
    let slot = if every > 0 {
        [0, 0]
    } else {
        [80_000u64, 160_000]
    };
    let mut next_phase = slot;
    let mut sent_phase = [0usize; 2];
    let mut next_hb = 0u64;
    let mut sent_hb = 0usize;
    let mut rx = [0u8; 3 * MAX_WIRE];
    let mut tx = [0u8; shoal_fish::OUTBOX * MAX_WIRE];
    let mut sent = 0usize;
    for k in 1..=ticks {
        let now = k * PERIOD_US;
        let mut n = 0;
        for j in 0..2 {
            if now >= next_phase[j] {
                let w = &pools[j][sent_phase[j] % POOL];
                rx[n..n + w.len].copy_from_slice(&w.bytes[..w.len]);
                n += w.len;
                sent_phase[j] += 1;
                next_phase[j] += phase_period;
            }
        }
        if now >= next_hb {
            let w = &hb[sent_hb % POOL];
            rx[n..n + w.len].copy_from_slice(&w.bytes[..w.len]);
            n += w.len;
            sent_hb += 1;
            next_hb += heartbeat;
        }
        if heading {
            // Readings are finite: never refused.
            let _ = fish.set_heading(black_box(yaws[k as usize % POOL]));
        }
        let out = fish.tick(black_box(now), black_box(&rx[..n]), &mut tx);
        black_box(out.angles);
        sent += out.tx_len;
    }
    let s = fish.status();
    black_box(&s);
    if ticks > 0 {
        // The run is what it claims: swimming, host heard, neighbours heard.
        if s.mode != Mode::Swim || !s.host_link_up {
            return Err(format!("fish not swimming under its host: {:?}", s.mode));
        }
        if coupled && ticks >= 20 && s.neighbours_heard != 2 {
            return Err(format!(
                "{} neighbours heard, expected 2",
                s.neighbours_heard
            ));
        }
    }
    eprintln!(
        "ticks {ticks}: mode {:?}, nu {:?} Hz, {} neighbours heard, {} bytes sent, {} phases received",
        s.mode, s.nu, s.neighbours_heard, sent, s.link.phases
    );
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let usage = || {
        eprintln!("usage: tick_cost f32|f64 uncoupled|coupled|worst|heading TICKS");
        ExitCode::from(2)
    };
    if args.len() != 4 {
        return usage();
    }
    let load = match args[2].as_str() {
        "uncoupled" => Load::Uncoupled,
        "coupled" => Load::Coupled,
        "worst" => Load::Worst,
        "heading" => Load::Heading,
        _ => return usage(),
    };
    let Ok(ticks) = args[3].parse::<u64>() else {
        return usage();
    };
    let r = match args[1].as_str() {
        "f32" => run::<f32>(load, ticks),
        "f64" => run::<f64>(load, ticks),
        _ => return usage(),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tick_cost: {e}");
            ExitCode::FAILURE
        }
    }
}

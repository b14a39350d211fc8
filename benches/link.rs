//! Benchmarks of shoal-link: encode and decode ns per message (every type),
//! MB/s of the streaming decoder on a mixed stream with 1% corrupted frames,
//! and the table of wire bytes per message (printed).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::{Rng, SeedableRng};
use shoal_link::frame::wire_len;
use shoal_link::message::*;
use shoal_link::*;

fn samples() -> Vec<Packet> {
    let ms = [
        Message::Heartbeat(Heartbeat {
            mode: Mode::Swim,
            status: 1,
            battery: Voltage(100),
            rx_errors: 2,
        }),
        Message::Ack(Ack {
            msg_id: 3,
            seq: 7,
            result: AckResult::Accepted,
        }),
        Message::TimeSync(TimeSync {
            t1_ms: 123_456,
            t2_ms: 654_321,
        }),
        Message::SetGait(SetGait::new(1.5, -0.3).unwrap()),
        Message::SetCpg(SetCpg::new(2.5, [0.42, 0.31, 0.40], [-0.70, -1.41], [0.0; 3]).unwrap()),
        Message::Phase(Phase::new(1.0, 1.0).unwrap()),
        Message::Feedback(Feedback {
            t_ms: 1000,
            phase: Phase16(1234),
            nu: Freq(1000),
            x: Angle(-100),
            theta: [Angle(100), Angle(-200), Angle(300)],
            mode: Mode::Swim,
        }),
        Message::Stop,
    ];
    ms.iter()
        .enumerate()
        .map(|(k, m)| Packet::new(k as u8, 1, 3, *m))
        .collect()
}

fn print_table() {
    println!("\nwire bytes per message (header 5 + payload + CRC 2 + COBS 1 + 2 delimiters):");
    println!("{:<10} {:>8} {:>6}", "message", "payload", "wire");
    for s in SPECS.iter() {
        println!("{:<10} {:>8} {:>6}", s.name, s.len, wire_len(s.len));
    }
}

fn mixed_stream(frames: usize, corrupt: f64, seed: u64) -> Vec<u8> {
    let ps = samples();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut out = Vec::with_capacity(frames * 20);
    let mut b = [0u8; MAX_WIRE];
    for k in 0..frames {
        let p = ps[k % ps.len()];
        let n = p.encode(&mut b).unwrap();
        let mut w = b[..n].to_vec();
        if ((rng.next_u64() >> 11) as f64) / ((1u64 << 53) as f64) < corrupt {
            let at = 1 + (rng.next_u64() as usize) % (n - 2);
            w[at] ^= 1 << (rng.next_u64() % 8);
        }
        out.extend_from_slice(&w);
    }
    out
}

fn bench(c: &mut Criterion) {
    print_table();
    let ps = samples();
    let mut g = c.benchmark_group("link_encode");
    for p in &ps {
        let name = SPECS[p.message.id() as usize].name;
        g.bench_with_input(BenchmarkId::from_parameter(name), p, |bch, p| {
            let mut buf = [0u8; MAX_WIRE];
            bch.iter(|| black_box(p).encode(&mut buf).unwrap())
        });
    }
    g.finish();
    let mut g = c.benchmark_group("link_decode");
    for p in &ps {
        let name = SPECS[p.message.id() as usize].name;
        let mut buf = [0u8; MAX_WIRE];
        let n = p.encode(&mut buf).unwrap();
        let w = buf[..n].to_vec();
        g.bench_with_input(BenchmarkId::from_parameter(name), &w, |bch, w| {
            let mut d = Decoder::new();
            bch.iter(|| {
                let mut got = 0;
                d.feed_packets(black_box(w), |_| got += 1);
                got
            })
        });
    }
    g.finish();
    let stream = mixed_stream(100_000, 0.01, 42);
    {
        let mut d = Decoder::new();
        d.feed_packets(&stream, |_| {});
        println!(
            "mixed stream: {} bytes, {} frames accepted, {} dropped ({:.2}%)",
            stream.len(),
            d.stats().frames,
            d.stats().errors(),
            100.0 * d.stats().errors() as f64 / (d.stats().frames + d.stats().errors()) as f64
        );
    }
    let mut g = c.benchmark_group("link_stream");
    g.throughput(Throughput::Bytes(stream.len() as u64));
    g.bench_function("mixed_1pct_corrupt", |bch| {
        bch.iter(|| {
            let mut d = Decoder::new();
            let mut n = 0u32;
            d.feed_packets(black_box(&stream), |_| n += 1);
            n
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! Robustness of the codec and the streaming decoder: round trips over all
//! messages and value ranges, random bytes, bit flips, dropped, duplicated and
//! cut-off bytes. No panic, no false accept beyond the CRC's rate, recovery of
//! the next good frame.
//!
//! The proptest runner uses a fixed seed, so CI runs are reproducible.

use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use shoal_link::json::{packet_from_json, packet_to_json};
use shoal_link::*;

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x05A0_2014),
        failure_persistence: None,
        ..Config::default()
    }
}

fn mode() -> impl Strategy<Value = Mode> {
    prop_oneof![
        Just(Mode::Idle),
        Just(Mode::Swim),
        Just(Mode::Safe),
        Just(Mode::Host)
    ]
}

fn result() -> impl Strategy<Value = AckResult> {
    prop_oneof![
        Just(AckResult::Accepted),
        Just(AckResult::Rejected),
        Just(AckResult::Unsupported),
        Just(AckResult::Busy)
    ]
}

fn message() -> impl Strategy<Value = Message> {
    let angle = || any::<i16>().prop_map(Angle);
    prop_oneof![
        (mode(), any::<u8>(), any::<u8>(), any::<u8>()).prop_map(|(mode, status, b, rx)| {
            Message::Heartbeat(Heartbeat {
                mode,
                status,
                battery: Voltage(b),
                rx_errors: rx,
            })
        }),
        (any::<u8>(), any::<u8>(), result()).prop_map(|(msg_id, seq, result)| Message::Ack(Ack {
            msg_id,
            seq,
            result
        })),
        (any::<u32>(), any::<u32>())
            .prop_map(|(t1_ms, t2_ms)| Message::TimeSync(TimeSync { t1_ms, t2_ms })),
        (any::<u16>(), any::<i16>()).prop_map(|(nu, x)| Message::SetGait(SetGait {
            nu: Freq(nu),
            x: Angle(x)
        })),
        (
            any::<u16>(),
            [any::<u16>(), any::<u16>(), any::<u16>()],
            [angle(), angle()],
            [angle(), angle(), angle()]
        )
            .prop_map(|(nu, r, bias, x)| Message::SetCpg(SetCpg {
                nu: Freq(nu),
                r: r.map(Amplitude),
                bias,
                x,
            })),
        (any::<u16>(), any::<u8>()).prop_map(|(p, nu)| Message::Phase(Phase {
            phase: Phase16(p),
            nu: FreqCoarse(nu)
        })),
        (
            any::<u32>(),
            any::<u16>(),
            any::<u16>(),
            angle(),
            [angle(), angle(), angle()],
            mode()
        )
            .prop_map(|(t_ms, p, nu, x, theta, mode)| Message::Feedback(Feedback {
                t_ms,
                phase: Phase16(p),
                nu: Freq(nu),
                x,
                theta,
                mode,
            })),
        Just(Message::Stop),
        (any::<bool>(), angle(), any::<u16>(), any::<u16>()).prop_map(
            |(hold, target, gain, limit)| Message::SetHeading(SetHeading {
                hold,
                target,
                gain: Gain(gain),
                limit: Amplitude(limit),
            })
        ),
    ]
}

fn packet() -> impl Strategy<Value = Packet> {
    (
        0u8..16,
        any::<u8>(),
        any::<u8>(),
        0u8..255,
        any::<u8>(),
        message(),
    )
        .prop_map(|(flags, epoch, seq, src, dst, message)| Packet {
            header: Header {
                flags,
                epoch,
                seq,
                src,
                dst,
            },
            message,
        })
}

fn wire(ps: &[Packet]) -> (Vec<u8>, Vec<(usize, usize)>) {
    let mut out = Vec::new();
    let mut spans = Vec::new();
    let mut b = [0u8; MAX_WIRE];
    for p in ps {
        let n = p.encode(&mut b).unwrap();
        spans.push((out.len(), out.len() + n));
        out.extend_from_slice(&b[..n]);
    }
    (out, spans)
}

fn decode_all(bytes: &[u8], chunk: usize) -> (Vec<Packet>, DecoderStats) {
    let mut d = Decoder::new();
    let mut got = Vec::new();
    for c in bytes.chunks(chunk.max(1)) {
        for p in d.feed(c).flatten() {
            got.push(p);
        }
    }
    (got, *d.stats())
}

/// The frames of `ps` except the one whose wire span contains byte `at`.
fn all_but(ps: &[Packet], spans: &[(usize, usize)], at: usize) -> Vec<Packet> {
    ps.iter()
        .zip(spans)
        .filter(|(_, (a, b))| !(*a <= at && at < *b))
        .map(|(p, _)| *p)
        .collect()
}

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn roundtrip_any_packet_any_chunking(ps in vec(packet(), 1..8), chunk in 1usize..40) {
        let (w, _) = wire(&ps);
        let (got, stats) = decode_all(&w, chunk);
        prop_assert_eq!(&got, &ps);
        prop_assert_eq!(stats.errors(), 0);
        prop_assert_eq!(stats.frames as usize, ps.len());
        for p in &ps {
            let mut b = [0u8; MAX_WIRE];
            let n = p.encode(&mut b).unwrap();
            prop_assert_eq!(n, p.wire_len());
            prop_assert_eq!(Packet::decode_wire(&b[..n]).unwrap(), *p);
            // The JSON form in SI units round-trips exactly too.
            prop_assert_eq!(packet_from_json(&packet_to_json(p)).unwrap(), *p);
        }
    }

    #[test]
    fn cobs_matches_the_cobs_crate(data in vec(any::<u8>(), 0..253)) {
        let mut ours = [0u8; 260];
        let n = shoal_link::frame::cobs_encode(&data, &mut ours).unwrap();
        let theirs = cobs::encode_vec(&data);
        prop_assert_eq!(&ours[..n], &theirs[..]);
        let mut back = [0u8; 260];
        let m = shoal_link::frame::cobs_decode(&ours[..n], &mut back).unwrap();
        prop_assert_eq!(&back[..m], &data[..]);
    }

    #[test]
    fn si_values_quantize_within_half_a_step(
        nu in 0.0f64..65.535, x in -3.2768f64..3.2767, r in 0.0f64..6.5535,
        ph in -100.0f64..100.0, nuc in 0.0f64..5.1,
    ) {
        let g = SetGait::new(nu, x).unwrap();
        prop_assert!((g.nu.si() - nu).abs() <= 0.5e-3 + 1e-12);
        prop_assert!((g.x.si() - x).abs() <= 0.5e-4 + 1e-12);
        let a = Amplitude::from_si(r).unwrap();
        prop_assert!((a.si() - r).abs() <= 0.5e-4 + 1e-12);
        let p = Phase::new(ph, nuc).unwrap();
        let d = (p.phase.si() - ph).rem_euclid(std::f64::consts::TAU);
        let d = d.min(std::f64::consts::TAU - d);
        prop_assert!(d <= 0.5 * Phase16::UNIT + 1e-9);
        prop_assert!((p.nu.si() - nuc).abs() <= 0.01 + 1e-12);
    }

    #[test]
    fn out_of_range_values_are_errors(
        over in 65.5356f64..1e12, under in -1e12f64..-0.0006, big in 3.27676f64..1e9,
    ) {
        prop_assert!(SetGait::new(over, 0.0).is_err());
        prop_assert!(SetGait::new(under, 0.0).is_err());
        prop_assert!(SetGait::new(1.0, big).is_err());
        prop_assert!(SetGait::new(1.0, -big).is_err());
        prop_assert!(Amplitude::from_si(-big).is_err());
        prop_assert!(FreqCoarse::from_si(over).is_err());
        prop_assert!(SetGait::new(f64::NAN, 0.0).is_err());
    }

    #[test]
    fn random_bytes_never_panic_and_accepts_are_valid(bytes in vec(any::<u8>(), 0..3000), chunk in 1usize..64) {
        let (got, stats) = decode_all(&bytes, chunk);
        prop_assert_eq!(stats.bytes as usize, bytes.len());
        let zeros = bytes.iter().filter(|b| **b == 0).count();
        prop_assert!((stats.frames + stats.errors()) as usize <= zeros);
        for p in got {
            // Anything accepted is a well-formed packet that re-encodes.
            let mut b = [0u8; MAX_WIRE];
            prop_assert!(p.encode(&mut b).is_ok());
        }
        let _ = Packet::decode_wire(&bytes);
    }

    #[test]
    fn a_bit_flip_loses_only_its_own_frame(ps in vec(packet(), 1..8), pos in any::<prop::sample::Index>(), bit in 0u8..8) {
        let (mut w, spans) = wire(&ps);
        let at = pos.index(w.len());
        w[at] ^= 1 << bit;
        let (got, stats) = decode_all(&w, 7);
        prop_assert_eq!(got, all_but(&ps, &spans, at));
        // The flipped frame is dropped and counted, unless the flip hit the
        // very last delimiter (the frame is then still waiting for it).
        prop_assert!(stats.errors() >= 1 || at == w.len() - 1);
    }

    #[test]
    fn a_dropped_byte_loses_only_its_own_frame(ps in vec(packet(), 1..8), pos in any::<prop::sample::Index>()) {
        let (mut w, spans) = wire(&ps);
        let at = pos.index(w.len());
        let removed = w.remove(at);
        let (got, _) = decode_all(&w, 5);
        let want = all_but(&ps, &spans, at);
        if removed == 0 {
            // A dropped delimiter: the two frames around it share one.
            prop_assert!(got.len() >= want.len());
            prop_assert!(got.iter().all(|p| ps.contains(p)));
        } else {
            prop_assert_eq!(got, want);
        }
    }

    #[test]
    fn a_duplicated_byte_loses_only_its_own_frame(ps in vec(packet(), 1..8), pos in any::<prop::sample::Index>()) {
        let (mut w, spans) = wire(&ps);
        let at = pos.index(w.len());
        let b = w[at];
        w.insert(at, b);
        let (got, _) = decode_all(&w, 3);
        if b == 0 {
            prop_assert_eq!(got, ps); // an extra delimiter is harmless
        } else {
            prop_assert_eq!(got, all_but(&ps, &spans, at));
        }
    }

    #[test]
    fn a_cut_off_stream_recovers_at_the_next_frame(ps in vec(packet(), 1..8), cut in any::<prop::sample::Index>(), next in packet()) {
        let (w, spans) = wire(&ps);
        let at = cut.index(w.len());
        let (tail, _) = wire(&[next]);
        let stream = [&w[..at], &tail[..]].concat();
        let (got, _) = decode_all(&stream, 11);
        // A frame missing only its closing delimiter is complete: the next
        // frame's opening delimiter ends it.
        let mut want: Vec<Packet> = ps.iter().zip(&spans).filter(|(_, s)| s.1 - 1 <= at).map(|(p, _)| *p).collect();
        want.push(next);
        prop_assert_eq!(got, want);
    }
}

/// False accepts under heavy random corruption stay at the CRC's rate.
///
/// Each of 200 000 frames gets 1-6 random bytes of its COBS body replaced by
/// random non-zero bytes (the harshest case for the CRC: structure and
/// length change too). A false accept is a decoded packet different from the
/// original. For a 16-bit CRC the rate is at most about 2^-16 per corrupted
/// frame that reaches the CRC check (1.5e-5), i.e. about 3 expected here in the
/// worst case; the bound 12 is 4 times that. Deterministic (seeded).
#[test]
fn false_accepts_stay_at_the_crc_rate() {
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::{Rng, SeedableRng};
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2014);
    let mut false_accepts = 0;
    let mut corrupted = 0;
    let mut d = Decoder::new();
    let mut b = [0u8; MAX_WIRE];
    for k in 0..200_000u32 {
        let id = (rng.next_u32() % 8) as u8;
        let mut payload = [0u8; 18];
        for v in payload.iter_mut() {
            *v = rng.next_u32() as u8;
        }
        // Keep enumerations valid so every message type is exercised.
        match id {
            0 => payload[0] %= 4,
            1 => payload[2] %= 4,
            6 => payload[16] %= 4,
            _ => {}
        }
        let spec = SPECS[id as usize];
        let Ok(message) = Message::read_payload(id, &payload[..spec.len]) else {
            continue;
        };
        let p = Packet::new(k as u8, (k % 200) as u8, 3, message);
        let n = p.encode(&mut b).unwrap();
        let hits = 1 + rng.next_u32() as usize % 6;
        let mut w = b[..n].to_vec();
        for _ in 0..hits {
            let at = 1 + rng.next_u32() as usize % (n - 2);
            w[at] = 1 + (rng.next_u32() % 255) as u8;
        }
        if w == b[..n] {
            continue;
        }
        corrupted += 1;
        false_accepts += d.feed(&w).flatten().filter(|q| *q != p).count();
    }
    assert!(corrupted > 150_000);
    assert!(
        false_accepts <= 12,
        "{false_accepts} false accepts in {corrupted} corrupted frames"
    );
    eprintln!(
        "false accepts: {false_accepts} / {corrupted}, decoder {:?}",
        d.stats()
    );
}

//! Golden byte vectors: `tests/vectors/link_vectors.json` at the repository
//! root holds, for every message, packets with their payload, frame, CRC and
//! wire bytes, plus invalid frames with the reason they must be dropped. Firmware
//! in any language can check its codec against it (the Python tests do so with
//! an independent pure-Python decoder).
//!
//! This test rebuilds the file's content from the codec and compares; run with
//! `SHOAL_BLESS_VECTORS=1` to rewrite it after a deliberate format change.

use serde_json::{Value, json};
use shoal_link::frame::{MAX_FRAME, frame_crc, wire_len};
use shoal_link::json::{packet_to_json, to_hex};
use shoal_link::message::*;
use shoal_link::*;

fn path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/vectors/link_vectors.json")
}

fn packets() -> Vec<(&'static str, Packet)> {
    let hb = |mode, status, battery, rx| {
        Message::Heartbeat(Heartbeat {
            mode,
            status,
            battery: Voltage(battery),
            rx_errors: rx,
        })
    };
    let mut v = vec![
        (
            "heartbeat_host",
            Packet::new(0, 0, BROADCAST, hb(Mode::Host, 1, 0, 0)),
        ),
        (
            "heartbeat_robot_low_battery",
            Packet::new(255, 3, BROADCAST, hb(Mode::Swim, 3, 92, 17)),
        ),
        (
            "heartbeat_safe_max",
            Packet::new(128, 254, BROADCAST, hb(Mode::Safe, 255, 255, 255)),
        ),
        (
            "ack_accepted",
            Packet::new(
                1,
                3,
                0,
                Message::Ack(Ack {
                    msg_id: 3,
                    seq: 7,
                    result: AckResult::Accepted,
                }),
            ),
        ),
        (
            "ack_rejected",
            Packet::new(
                2,
                3,
                0,
                Message::Ack(Ack {
                    msg_id: 4,
                    seq: 0,
                    result: AckResult::Rejected,
                }),
            ),
        ),
        (
            "timesync_request",
            Packet::new(
                9,
                0,
                3,
                Message::TimeSync(TimeSync {
                    t1_ms: 123_456,
                    t2_ms: 0,
                }),
            ),
        ),
        (
            "timesync_response",
            Packet {
                header: Header {
                    flags: FLAG_RESPONSE,
                    epoch: 0,
                    seq: 10,
                    src: 3,
                    dst: 0,
                },
                message: Message::TimeSync(TimeSync {
                    t1_ms: 123_456,
                    t2_ms: u32::MAX,
                }),
            },
        ),
        (
            "set_gait_acceptance",
            Packet::new(7, 0, 3, Message::SetGait(SetGait::new(1.5, -0.3).unwrap())),
        ),
        (
            "set_gait_epoch_1",
            Packet::new(7, 0, 3, Message::SetGait(SetGait::new(1.5, -0.3).unwrap())).with_epoch(1),
        ),
        (
            "set_gait_epoch_max",
            Packet::new(0, 0, 3, Message::SetGait(SetGait::new(1.0, 0.0).unwrap())).with_epoch(255),
        ),
        (
            "set_gait_zero",
            Packet::new(0, 0, 1, Message::SetGait(SetGait::new(0.0, 0.0).unwrap())),
        ),
        (
            "set_gait_extremes",
            Packet::new(
                200,
                0,
                BROADCAST,
                Message::SetGait(SetGait {
                    nu: Freq(u16::MAX),
                    x: Angle(i16::MIN),
                }),
            ),
        ),
        (
            "set_cpg_thesis_2_5hz",
            Packet::new(
                11,
                0,
                3,
                Message::SetCpg(
                    SetCpg::new(2.5, [0.42, 0.31, 0.40], [-0.70, -1.41], [0.0, 0.0, 0.0]).unwrap(),
                ),
            ),
        ),
        (
            "set_cpg_turning",
            Packet::new(
                12,
                0,
                3,
                Message::SetCpg(
                    SetCpg::new(1.0, [0.5, 0.5, 0.5], [-0.7, -1.6], [-0.5, -0.5, 0.0]).unwrap(),
                ),
            ),
        ),
        (
            "phase_zero",
            Packet::new(
                5,
                1,
                BROADCAST,
                Message::Phase(Phase::new(0.0, 1.0).unwrap()),
            ),
        ),
        (
            "phase_pi",
            Packet::new(
                6,
                2,
                BROADCAST,
                Message::Phase(Phase::new(std::f64::consts::PI, 2.5).unwrap()),
            ),
        ),
        (
            "phase_max",
            Packet::new(
                7,
                14,
                BROADCAST,
                Message::Phase(Phase {
                    phase: Phase16(u16::MAX),
                    nu: FreqCoarse(u8::MAX),
                }),
            ),
        ),
        (
            "feedback_swim",
            Packet::new(
                42,
                3,
                0,
                Message::Feedback(Feedback {
                    t_ms: 65_536_123,
                    phase: Phase16::from_si(1.0).unwrap(),
                    nu: Freq::from_si(1.25).unwrap(),
                    x: Angle::from_si(-0.25).unwrap(),
                    theta: [
                        Angle::from_si(0.4).unwrap(),
                        Angle::from_si(-0.3).unwrap(),
                        Angle::from_si(0.1).unwrap(),
                    ],
                    mode: Mode::Swim,
                }),
            ),
        ),
        (
            "feedback_idle",
            Packet::new(
                0,
                3,
                0,
                Message::Feedback(Feedback {
                    mode: Mode::Idle,
                    ..Default::default()
                }),
            ),
        ),
        ("stop", Packet::new(8, 0, 3, Message::Stop)),
        (
            "stop_epoch_a5",
            Packet::new(1, 3, 0, Message::Stop).with_epoch(0xA5),
        ),
        (
            "stop_broadcast",
            Packet::new(0, 0, BROADCAST, Message::Stop),
        ),
        (
            "set_heading_hold",
            Packet::new(
                9,
                0,
                3,
                Message::SetHeading(SetHeading::new(1.25, 2.0, 0.8).unwrap()),
            ),
        ),
        (
            "set_heading_off",
            Packet::new(10, 0, 3, Message::SetHeading(SetHeading::off())),
        ),
    ];
    v.sort_by_key(|(_, p)| p.message.id());
    v
}

fn wire(p: &Packet) -> Vec<u8> {
    let mut b = [0u8; MAX_WIRE];
    let n = p.encode(&mut b).unwrap();
    b[..n].to_vec()
}

fn frame(p: &Packet) -> Vec<u8> {
    let mut b = [0u8; MAX_FRAME];
    let n = p.encode_frame(&mut b).unwrap();
    b[..n].to_vec()
}

/// Re-frames raw (pre-COBS) bytes onto the wire, CRC untouched.
fn cobs_wire(raw: &[u8]) -> Vec<u8> {
    let mut out = vec![0u8; raw.len() + 3];
    let n = shoal_link::frame::cobs_encode(raw, &mut out[1..]).unwrap();
    out.truncate(n + 2);
    out[n + 1] = 0;
    out
}

/// Re-frames with a correct CRC for the given extra (to reach checks past the CRC).
fn with_crc(body: &[u8], extra: u8) -> Vec<u8> {
    let mut f = body.to_vec();
    f.extend_from_slice(&frame_crc(body, extra).to_le_bytes());
    cobs_wire(&f)
}

fn invalid() -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let good = packets()
        .into_iter()
        .find(|(n, _)| *n == "set_gait_acceptance")
        .unwrap()
        .1;
    let f = frame(&good);
    let w = wire(&good);
    let mut bad_crc = f.clone();
    bad_crc[7] ^= 0x01; // a payload bit
    // The same SET_GAIT in protocol version 1 (5-byte header without the
    // epoch, valid version-1 CRC): what a host or robot of version 1 sends.
    let version_1 = [&[0x10, 7, 0, 3, 3][..], &f[6..f.len() - 2]].concat();
    let mut bad_version = f[..f.len() - 2].to_vec();
    bad_version[0] = 0x30;
    let mut unknown = f[..f.len() - 2].to_vec();
    unknown[5] = 9;
    let short_len = f[..f.len() - 3].to_vec(); // SET_GAIT with a 3-byte payload
    // HEARTBEAT (ver 2, epoch 0, seq 0, src 3, broadcast) with mode 7: undefined.
    let bad_mode = vec![0x20, 0, 0, 3, 0xFF, 0, 7, 0, 100, 0];
    // SET_HEADING (ver 2, epoch 0, seq 0, host 0 to fish 3) with hold byte 2.
    let bad_hold = vec![0x20, 0, 0, 0, 3, 8, 2, 0, 0, 0, 0, 0, 0];
    vec![
        ("crc_mismatch", cobs_wire(&bad_crc), "crc"),
        ("truncated", w[..w.len() - 4].to_vec(), "incomplete"),
        (
            "version_1",
            with_crc(&version_1, SPECS[3].crc_extra),
            "bad_version",
        ),
        (
            "bad_version",
            with_crc(&bad_version, SPECS[3].crc_extra),
            "bad_version",
        ),
        ("unknown_message", with_crc(&unknown, 0), "unknown_message"),
        (
            "wrong_length",
            with_crc(&short_len, SPECS[3].crc_extra),
            "bad_length",
        ),
        (
            "bad_enum",
            with_crc(&bad_mode, SPECS[0].crc_extra),
            "bad_payload",
        ),
        (
            "bad_hold",
            with_crc(&bad_hold, SPECS[8].crc_extra),
            "bad_payload",
        ),
        (
            "too_short",
            cobs_wire(&[0x20, 1, 2, 3, 4, 5, 6]),
            "too_short",
        ),
        ("bad_cobs", vec![0x00, 0x09, 0x20, 0x01, 0x00], "cobs"),
        (
            "too_long",
            [vec![0x00], vec![0x11; 40], vec![0x00]].concat(),
            "too_long",
        ),
    ]
}

fn error_name(e: &Error) -> &'static str {
    match e {
        Error::Crc { .. } => "crc",
        Error::Incomplete => "incomplete",
        Error::BadVersion(_) => "bad_version",
        Error::UnknownMessage(_) => "unknown_message",
        Error::BadLength { .. } => "bad_length",
        Error::BadPayload { .. } => "bad_payload",
        Error::TooShort { .. } => "too_short",
        Error::Cobs => "cobs",
        Error::TooLong { .. } => "too_long",
        _ => "other",
    }
}

fn build() -> Value {
    let specs: Vec<Value> = SPECS
        .iter()
        .map(|s| {
            json!({"id": s.id, "name": s.name, "payload_len": s.len, "wire_len": wire_len(s.len),
                   "definition": s.definition, "crc_extra": s.crc_extra, "command": s.command})
        })
        .collect();
    let vectors: Vec<Value> = packets()
        .iter()
        .map(|(name, p)| {
            let f = frame(p);
            let n = f.len();
            let crc = u16::from_le_bytes([f[n - 2], f[n - 1]]);
            let mut payload = [0u8; 32];
            let plen = p.message.write_payload(&mut payload).unwrap();
            json!({"name": name, "packet": packet_to_json(p), "payload_hex": to_hex(&payload[..plen]),
                   "frame_hex": to_hex(&f), "crc": crc, "wire_hex": to_hex(&wire(p))})
        })
        .collect();
    let bad: Vec<Value> = invalid()
        .iter()
        .map(|(name, w, reason)| json!({"name": name, "wire_hex": to_hex(w), "error": reason}))
        .collect();
    // A stream: garbage, a cut-off frame, then every vector back to back.
    let mut stream = vec![0x13, 0x37, 0x00, 0xFF];
    let all = packets();
    let first = wire(&all[0].1);
    stream.extend_from_slice(&first[..5]);
    for (_, p) in &all {
        stream.extend(wire(p));
    }
    json!({
        "format": "shoal-link wire vectors, protocol version 2",
        "doc": "docs/link-protocol.md",
        "crc": {"name": "CRC-16/MCRF4XX", "width": 16, "poly": 4129, "init": 65535,
                "refin": true, "refout": true, "xorout": 0, "check": 28561,
                "covers": "header and payload, then the message's crc_extra byte; sent little endian"},
        "framing": "0x00 | COBS(header | payload | crc16 LE) | 0x00",
        "header": ["ver_flags (version << 4 | flags)", "epoch (sender's session epoch)", "seq", "src", "dst (255 = broadcast)", "msg_id"],
        "messages": specs,
        "vectors": vectors,
        "invalid": bad,
        "stream": {"wire_hex": to_hex(&stream), "frames": all.len(), "errors": 3,
                   "note": "two garbage blocks (13 37, ff) and a cut-off frame, each dropped and counted, then every vector in order"},
    })
}

#[test]
fn golden_vectors_match_the_file() {
    let v = build();
    let text = serde_json::to_string_pretty(&v).unwrap() + "\n";
    if std::env::var_os("SHOAL_BLESS_VECTORS").is_some() {
        std::fs::create_dir_all(path().parent().unwrap()).unwrap();
        std::fs::write(path(), &text).unwrap();
    }
    let on_disk = std::fs::read_to_string(path())
        .expect("tests/vectors/link_vectors.json (bless with SHOAL_BLESS_VECTORS=1)");
    assert_eq!(
        on_disk, text,
        "the codec no longer produces the golden vectors"
    );
}

#[test]
fn golden_vectors_decode() {
    let text = std::fs::read_to_string(path()).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    let mut seen = [false; SPECS.len()];
    for vec in v["vectors"].as_array().unwrap() {
        let w = shoal_link::json::from_hex(vec["wire_hex"].as_str().unwrap()).unwrap();
        let p = Packet::decode_wire(&w).unwrap();
        let expect = shoal_link::json::packet_from_json(&vec["packet"]).unwrap();
        assert_eq!(p, expect, "{}", vec["name"]);
        seen[p.message.id() as usize] = true;
    }
    assert!(seen.iter().all(|s| *s), "every message has a vector");
    for bad in v["invalid"].as_array().unwrap() {
        let w = shoal_link::json::from_hex(bad["wire_hex"].as_str().unwrap()).unwrap();
        let e = Packet::decode_wire(&w).unwrap_err();
        assert_eq!(
            error_name(&e),
            bad["error"].as_str().unwrap(),
            "{}",
            bad["name"]
        );
        // The streaming decoder drops it as well and then takes the next good frame.
        let mut d = Decoder::new();
        let good = wire(&packets()[0].1);
        let got: Vec<_> = d
            .feed(&[w.clone(), good].concat())
            .filter_map(|r| r.ok())
            .collect();
        assert_eq!(got, vec![packets()[0].1], "{}", bad["name"]);
    }
    let s = &v["stream"];
    let w = shoal_link::json::from_hex(s["wire_hex"].as_str().unwrap()).unwrap();
    let mut d = Decoder::new();
    let got: Vec<Packet> = d.feed(&w).filter_map(|r| r.ok()).collect();
    let want: Vec<Packet> = packets().into_iter().map(|(_, p)| p).collect();
    assert_eq!(got, want);
    assert_eq!(d.stats().errors() as u64, s["errors"].as_u64().unwrap());
}

//! JSON form of packets (CLI `--json`, Python dicts, MCAP logs, golden vectors)
//! and hex helpers.
//!
//! A packet is `{"seq", "src", "dst", "flags", "epoch", "message": {"type", ...}}` with
//! the message's fields in SI units (Hz, rad, V, ms), e.g.
//! `{"type": "set_gait", "nu": 1.5, "x": -0.3}`.

use serde_json::{Map, Value, json};

use crate::error::{Error, Result};
use crate::fixed::{Amplitude, Angle, Freq, Gain, Phase16, Voltage};
use crate::frame::{Header, Packet};
use crate::message::*;

/// The JSON `type` names, indexed by message id.
pub const TYPE_NAMES: [&str; 9] = [
    "heartbeat",
    "ack",
    "timesync",
    "set_gait",
    "set_cpg",
    "phase",
    "feedback",
    "stop",
    "set_heading",
];

/// Lower-case hex of `bytes`.
pub fn to_hex(bytes: &[u8]) -> String {
    let mut s = String::with_capacity(2 * bytes.len());
    for b in bytes {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

/// Parses hex (whitespace, `:` and `-` separators and a `0x` prefix allowed).
pub fn from_hex(text: &str) -> Result<Vec<u8>> {
    let t = text.trim();
    let t = t
        .strip_prefix("0x")
        .or_else(|| t.strip_prefix("0X"))
        .unwrap_or(t);
    let digits: Vec<u8> = t
        .bytes()
        .filter(|c| !c.is_ascii_whitespace() && *c != b':' && *c != b'-')
        .collect();
    if !digits.len().is_multiple_of(2) {
        return Err(Error::Parameter(format!(
            "hex string has an odd number of digits ({})",
            digits.len()
        )));
    }
    let val = |c: u8| -> Result<u8> {
        (c as char)
            .to_digit(16)
            .map(|d| d as u8)
            .ok_or_else(|| Error::Parameter(format!("invalid hex digit {:?}", c as char)))
    };
    digits
        .chunks(2)
        .map(|p| Ok(val(p[0])? << 4 | val(p[1])?))
        .collect()
}

/// The message as a JSON object in SI units.
pub fn message_to_json(m: &Message) -> Value {
    let ty = TYPE_NAMES[m.id() as usize];
    match m {
        Message::Heartbeat(h) => json!({"type": ty, "mode": h.mode.name(), "status": h.status,
            "battery": h.battery.si(), "rx_errors": h.rx_errors}),
        Message::Ack(a) => json!({"type": ty, "msg_id": a.msg_id, "seq": a.seq,
            "result": a.result.name()}),
        Message::TimeSync(t) => json!({"type": ty, "t1_ms": t.t1_ms, "t2_ms": t.t2_ms}),
        Message::SetGait(g) => json!({"type": ty, "nu": g.nu.si(), "x": g.x.si()}),
        Message::SetCpg(c) => json!({"type": ty, "nu": c.nu.si(),
            "r": c.r.iter().map(|v| v.si()).collect::<Vec<_>>(),
            "bias": c.bias.iter().map(|v| v.si()).collect::<Vec<_>>(),
            "x": c.x.iter().map(|v| v.si()).collect::<Vec<_>>()}),
        Message::Phase(p) => json!({"type": ty, "phase": p.phase.si(), "nu": p.nu.si()}),
        Message::Feedback(f) => json!({"type": ty, "t_ms": f.t_ms, "phase": f.phase.si(),
            "nu": f.nu.si(), "x": f.x.si(),
            "theta": f.theta.iter().map(|v| v.si()).collect::<Vec<_>>(),
            "mode": f.mode.name()}),
        Message::Stop => json!({"type": ty}),
        Message::SetHeading(h) => json!({"type": ty, "hold": h.hold, "target": h.target.si(),
            "gain": h.gain.si(), "limit": h.limit.si()}),
    }
}

/// The packet as JSON: header fields and a nested `message`.
pub fn packet_to_json(p: &Packet) -> Value {
    json!({
        "seq": p.header.seq,
        "src": p.header.src,
        "dst": p.header.dst,
        "flags": p.header.flags,
        "epoch": p.header.epoch,
        "message": message_to_json(&p.message),
    })
}

fn obj<'a>(v: &'a Value, what: &str) -> Result<&'a Map<String, Value>> {
    v.as_object()
        .ok_or_else(|| Error::Parameter(format!("{what} must be a JSON object")))
}

/// Rejects keys other than `type` and `allowed` (a misspelt field would
/// otherwise be silently replaced by its default).
fn only(m: &Map<String, Value>, what: &str, allowed: &[&str]) -> Result<()> {
    match m
        .keys()
        .find(|k| *k != "type" && !allowed.contains(&k.as_str()))
    {
        Some(k) => Err(Error::Parameter(format!(
            "unknown field {k:?} in {what} (fields: {})",
            if allowed.is_empty() {
                "none".to_string()
            } else {
                allowed.join(", ")
            }
        ))),
        None => Ok(()),
    }
}

fn num(m: &Map<String, Value>, key: &str) -> Result<f64> {
    m.get(key)
        .and_then(Value::as_f64)
        .ok_or_else(|| Error::Parameter(format!("missing or non-numeric field {key:?}")))
}

fn int(m: &Map<String, Value>, key: &str, max: u64, default: Option<u64>) -> Result<u64> {
    match m.get(key) {
        None if default.is_some() => Ok(default.unwrap_or(0)),
        v => {
            let x = v
                .and_then(Value::as_u64)
                .ok_or_else(|| Error::Parameter(format!("missing or non-integer field {key:?}")))?;
            if x > max {
                return Err(Error::Parameter(format!(
                    "field {key:?} = {x} exceeds {max}"
                )));
            }
            Ok(x)
        }
    }
}

fn arr<const N: usize>(m: &Map<String, Value>, key: &str) -> Result<[f64; N]> {
    let a = m
        .get(key)
        .and_then(Value::as_array)
        .ok_or_else(|| Error::Parameter(format!("missing array field {key:?}")))?;
    if a.len() != N {
        return Err(Error::Parameter(format!("field {key:?} needs {N} numbers")));
    }
    let mut out = [0.0; N];
    for (o, v) in out.iter_mut().zip(a) {
        *o = v
            .as_f64()
            .ok_or_else(|| Error::Parameter(format!("field {key:?} holds a non-number")))?;
    }
    Ok(out)
}

fn name_of<T: Copy>(m: &Map<String, Value>, key: &str, all: &[(T, &str)]) -> Result<T> {
    let s = m
        .get(key)
        .and_then(Value::as_str)
        .ok_or_else(|| Error::Parameter(format!("missing string field {key:?}")))?;
    all.iter()
        .find(|(_, n)| *n == s)
        .map(|(t, _)| *t)
        .ok_or_else(|| Error::Parameter(format!("unknown {key} {s:?}")))
}

const MODES: [(Mode, &str); 4] = [
    (Mode::Idle, "idle"),
    (Mode::Swim, "swim"),
    (Mode::Safe, "safe"),
    (Mode::Host, "host"),
];
const RESULTS: [(AckResult, &str); 4] = [
    (AckResult::Accepted, "accepted"),
    (AckResult::Rejected, "rejected"),
    (AckResult::Unsupported, "unsupported"),
    (AckResult::Busy, "busy"),
];

/// Parses a message from its JSON form (SI units; out-of-range values are
/// errors).
pub fn message_from_json(v: &Value) -> Result<Message> {
    let m = obj(v, "message")?;
    let ty = m
        .get("type")
        .and_then(Value::as_str)
        .ok_or_else(|| Error::Parameter("message needs a string \"type\"".into()))?;
    let fields: &[&str] = match ty {
        "heartbeat" => &["mode", "status", "battery", "rx_errors"],
        "ack" => &["msg_id", "seq", "result"],
        "timesync" => &["t1_ms", "t2_ms"],
        "set_gait" => &["nu", "x"],
        "set_cpg" => &["nu", "r", "bias", "x"],
        "phase" => &["phase", "nu"],
        "feedback" => &["t_ms", "phase", "nu", "x", "theta", "mode"],
        "set_heading" => &["hold", "target", "gain", "limit"],
        _ => &[],
    };
    if !fields.is_empty() || ty == "stop" {
        only(m, &format!("a {ty} message"), fields)?;
    }
    Ok(match ty {
        "heartbeat" => Message::Heartbeat(Heartbeat {
            mode: name_of(m, "mode", &MODES)?,
            status: int(m, "status", 255, Some(0))? as u8,
            battery: Voltage::from_si_named(num(m, "battery")?, "battery")?,
            rx_errors: int(m, "rx_errors", 255, Some(0))? as u8,
        }),
        "ack" => Message::Ack(Ack {
            msg_id: int(m, "msg_id", 255, None)? as u8,
            seq: int(m, "seq", 255, None)? as u8,
            result: name_of(m, "result", &RESULTS)?,
        }),
        "timesync" => Message::TimeSync(TimeSync {
            t1_ms: int(m, "t1_ms", u32::MAX as u64, None)? as u32,
            t2_ms: int(m, "t2_ms", u32::MAX as u64, Some(0))? as u32,
        }),
        "set_gait" => Message::SetGait(SetGait::new(num(m, "nu")?, num(m, "x")?)?),
        "set_cpg" => Message::SetCpg(SetCpg::new(
            num(m, "nu")?,
            arr::<3>(m, "r")?,
            arr::<2>(m, "bias")?,
            arr::<3>(m, "x")?,
        )?),
        "phase" => Message::Phase(Phase::new(num(m, "phase")?, num(m, "nu")?)?),
        "feedback" => {
            let th = arr::<3>(m, "theta")?;
            Message::Feedback(Feedback {
                t_ms: int(m, "t_ms", u32::MAX as u64, None)? as u32,
                phase: Phase16::from_si(num(m, "phase")?)?,
                nu: Freq::from_si_named(num(m, "nu")?, "nu")?,
                x: Angle::from_si_named(num(m, "x")?, "x")?,
                theta: [
                    Angle::from_si_named(th[0], "theta1")?,
                    Angle::from_si_named(th[1], "theta2")?,
                    Angle::from_si_named(th[2], "theta3")?,
                ],
                mode: name_of(m, "mode", &MODES)?,
            })
        }
        "stop" => Message::Stop,
        "set_heading" => {
            let hold = m
                .get("hold")
                .and_then(Value::as_bool)
                .ok_or_else(|| Error::Parameter("set_heading needs a boolean \"hold\"".into()))?;
            // The target as given (no reduction to [-pi, pi), so that the
            // JSON form of any payload round-trips).
            Message::SetHeading(SetHeading {
                hold,
                target: Angle::from_si_named(num(m, "target")?, "target")?,
                gain: Gain::from_si_named(num(m, "gain")?, "gain")?,
                limit: Amplitude::from_si_named(num(m, "limit")?, "limit")?,
            })
        }
        other => {
            return Err(Error::Parameter(format!(
                "unknown message type {other:?} (one of {})",
                TYPE_NAMES.join(", ")
            )));
        }
    })
}

/// Parses a packet from its JSON form; `seq`, `src`, `flags`, `epoch` default
/// to 0 and `dst` to broadcast. Unknown fields are errors.
pub fn packet_from_json(v: &Value) -> Result<Packet> {
    let m = obj(v, "packet")?;
    only(
        m,
        "a packet",
        &["seq", "src", "dst", "flags", "epoch", "message"],
    )?;
    let message = message_from_json(
        m.get("message")
            .ok_or_else(|| Error::Parameter("packet needs a \"message\"".into()))?,
    )?;
    Ok(Packet {
        header: Header {
            flags: int(m, "flags", 15, Some(0))? as u8,
            epoch: int(m, "epoch", 255, Some(0))? as u8,
            seq: int(m, "seq", 255, Some(0))? as u8,
            src: int(m, "src", 254, Some(0))? as u8,
            dst: int(m, "dst", 255, Some(255))? as u8,
        },
        message,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_roundtrip_and_errors() {
        assert_eq!(from_hex("0x00 0a:FF-10").unwrap(), vec![0, 10, 255, 16]);
        assert!(from_hex("abc").is_err());
        assert!(from_hex("zz").is_err());
        assert_eq!(to_hex(&[0, 171]), "00ab");
    }

    #[test]
    fn unknown_fields_are_errors() {
        let e = message_from_json(
            &serde_json::json!({"type": "set_gait", "nu": 1.0, "x": 0.0, "bogus": 3}),
        )
        .unwrap_err();
        assert!(e.to_string().contains("\"bogus\""), "{e}");
        assert!(message_from_json(&serde_json::json!({"type": "stop", "nu": 1.0})).is_err());
        assert!(message_from_json(&serde_json::json!({"type": "stop"})).is_ok());
        let p = serde_json::json!({"seq": 1, "sqe": 2, "message": {"type": "stop"}});
        let e = packet_from_json(&p).unwrap_err();
        assert!(e.to_string().contains("\"sqe\""), "{e}");
        let p = serde_json::json!({"epoch": 1, "epoh": 2, "message": {"type": "stop"}});
        let e = packet_from_json(&p).unwrap_err();
        assert!(e.to_string().contains("\"epoh\""), "{e}");
    }

    #[test]
    fn epoch_is_in_the_header_json() {
        let p = Packet::new(1, 2, 3, Message::Stop).with_epoch(255);
        let v = packet_to_json(&p);
        assert_eq!(v["epoch"], 255);
        assert_eq!(packet_from_json(&v).unwrap(), p);
        // Optional (default 0), an integer 0..=255.
        let v = json!({"seq": 1, "message": {"type": "stop"}});
        assert_eq!(packet_from_json(&v).unwrap().header.epoch, 0);
        for bad in [json!(256), json!(-1), json!(1.5), json!("1")] {
            let v = json!({"epoch": bad, "message": {"type": "stop"}});
            assert!(packet_from_json(&v).is_err(), "{v}");
        }
    }

    #[test]
    fn json_roundtrip_of_every_type() {
        let msgs = [
            Message::Heartbeat(Heartbeat {
                mode: Mode::Safe,
                status: 3,
                battery: Voltage(100),
                rx_errors: 9,
            }),
            Message::Ack(Ack {
                msg_id: 3,
                seq: 7,
                result: AckResult::Rejected,
            }),
            Message::TimeSync(TimeSync {
                t1_ms: 123456,
                t2_ms: 654321,
            }),
            Message::SetGait(SetGait::new(1.5, -0.3).unwrap()),
            Message::SetCpg(
                SetCpg::new(2.5, [0.42, 0.31, 0.40], [-0.70, -1.41], [0.1, 0.1, 0.0]).unwrap(),
            ),
            Message::Phase(Phase::new(4.0, 1.02).unwrap()),
            Message::Feedback(Feedback {
                t_ms: 1,
                phase: Phase16(3),
                nu: Freq(999),
                x: Angle(-5),
                theta: [Angle(1), Angle(-2), Angle(3)],
                mode: Mode::Swim,
            }),
            Message::Stop,
            Message::SetHeading(SetHeading::new(-1.25, 3.5, 0.6).unwrap()),
            Message::SetHeading(SetHeading::off()),
        ];
        for m in msgs {
            let p = Packet::new(200, 4, 9, m).with_epoch(0xE7);
            let v = packet_to_json(&p);
            assert_eq!(packet_from_json(&v).unwrap(), p, "{v}");
        }
        let bad = json!({"message": {"type": "set_gait", "nu": 99.0, "x": 0.0}});
        assert!(packet_from_json(&bad).is_err());
    }
}

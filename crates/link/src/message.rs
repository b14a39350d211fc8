//! The messages of the link and their fixed-length little-endian payloads.
//!
//! The thesis (§2.1-2.2) says only that the host "sends control commands to
//! robot and receives feedback information from the robot" through a duplex
//! wireless serial module (WAP300C), and that fish exchange oscillator phases
//! (ch. 4); the messages below are our design. Every payload has a fixed length
//! per message id; the table is in `docs/link-protocol.md`.

use crate::error::{Error, Result};
use crate::fixed::{Amplitude, Angle, Freq, FreqCoarse, Gain, Phase16, Voltage};

/// The CRC used for frames: CRC-16/MCRF4XX (poly 0x1021 reflected, init 0xFFFF,
/// no final xor; check value 0x6F91), as MAVLink's X.25 checksum.
pub const CRC16: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_MCRF4XX);

/// Derives the CRC_EXTRA byte of a message from its definition string: the
/// CRC-16/MCRF4XX of the string, high byte xor low byte (MAVLink's rule).
///
/// Peers whose definition of a message differs (field order, types, units)
/// compute different extras, so they reject each other's frames as CRC errors
/// instead of misreading them.
pub const fn crc_extra(definition: &str) -> u8 {
    let c = CRC16.checksum(definition.as_bytes());
    ((c & 0xFF) as u8) ^ ((c >> 8) as u8)
}

/// Operating mode of a node (carried by HEARTBEAT and FEEDBACK).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Mode {
    /// Powered, not swimming (after boot or STOP).
    #[default]
    Idle = 0,
    /// Swimming under the host's commands.
    Swim = 1,
    /// Link lost: holding the safe gait (no command from a silent host).
    Safe = 2,
    /// A host (ground station); not a fish.
    Host = 3,
}

impl Mode {
    /// Decodes the raw byte.
    pub fn from_u8(v: u8) -> Result<Self> {
        Ok(match v {
            0 => Mode::Idle,
            1 => Mode::Swim,
            2 => Mode::Safe,
            3 => Mode::Host,
            _ => {
                return Err(Error::BadPayload {
                    field: "mode",
                    value: v,
                });
            }
        })
    }

    /// Lower-case name (JSON, CLI).
    pub fn name(self) -> &'static str {
        match self {
            Mode::Idle => "idle",
            Mode::Swim => "swim",
            Mode::Safe => "safe",
            Mode::Host => "host",
        }
    }
}

/// The result carried by an ACK.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum AckResult {
    /// Command applied.
    #[default]
    Accepted = 0,
    /// Command understood but a value is outside what the robot accepts
    /// (e.g. ν outside the transition layer's range).
    Rejected = 1,
    /// Command not supported by this node.
    Unsupported = 2,
    /// Temporarily unable (busy); the sender may retry later.
    Busy = 3,
}

impl AckResult {
    /// Decodes the raw byte.
    pub fn from_u8(v: u8) -> Result<Self> {
        Ok(match v {
            0 => AckResult::Accepted,
            1 => AckResult::Rejected,
            2 => AckResult::Unsupported,
            3 => AckResult::Busy,
            _ => {
                return Err(Error::BadPayload {
                    field: "result",
                    value: v,
                });
            }
        })
    }

    /// Lower-case name (JSON, CLI).
    pub fn name(self) -> &'static str {
        match self {
            AckResult::Accepted => "accepted",
            AckResult::Rejected => "rejected",
            AckResult::Unsupported => "unsupported",
            AckResult::Busy => "busy",
        }
    }
}

/// HEARTBEAT status bit: the sender currently hears its peer (link up).
pub const STATUS_LINK_OK: u8 = 0x01;
/// HEARTBEAT status bit: battery below its warning threshold.
pub const STATUS_BATTERY_LOW: u8 = 0x02;

/// HEARTBEAT (id 0): sent by every node at about 1 Hz; a peer is lost after
/// 4-5 missed heartbeats.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Heartbeat {
    /// Operating mode.
    pub mode: Mode,
    /// Status bits (`STATUS_*`; undefined bits are carried unchanged).
    pub status: u8,
    /// Battery voltage (50 mV steps).
    pub battery: Voltage,
    /// Frames the sender's decoder dropped since boot, saturating at 255.
    pub rx_errors: u8,
}

/// ACK (id 1): acknowledges one command by its (msg_id, seq).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Ack {
    /// Message id of the acknowledged command.
    pub msg_id: u8,
    /// Sequence number of the acknowledged command.
    pub seq: u8,
    /// Outcome.
    pub result: AckResult,
}

/// TIMESYNC (id 2): request (header flag `FLAG_RESPONSE` clear) carries the
/// requester's clock `t1`; the response echoes `t1` and adds the responder's
/// clock `t2` (both ms, wrapping u32).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct TimeSync {
    /// Requester's clock when the request was sent (ms).
    pub t1_ms: u32,
    /// Responder's clock when the response was sent (ms); 0 in a request.
    pub t2_ms: u32,
}

/// SET_GAIT (id 3): the transition layer's two commands (thesis §3.1.4):
/// frequency ν for speed and offset X for direction (X > 0 turns right).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct SetGait {
    /// Frequency ν (1 mHz steps).
    pub nu: Freq,
    /// Direction offset X (1e-4 rad steps).
    pub x: Angle,
}

/// SET_CPG (id 4): the full CPG parameters of eqs. (3.5)-(3.8) for N = 3 joints,
/// bypassing the transition layer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct SetCpg {
    /// Frequency ν.
    pub nu: Freq,
    /// Amplitudes R_1..R_3.
    pub r: [Amplitude; 3],
    /// Phase biases φ_12, φ_13 (the others follow from φ_ij = -φ_ji,
    /// φ_ik + φ_kj = φ_ij).
    pub bias: [Angle; 2],
    /// Offsets X_1..X_3.
    pub x: [Angle; 3],
}

/// PHASE (id 5): low-precision phase broadcast for formation coupling
/// (thesis ch. 4): the phase φ_1 of the first oscillator and the current ν, so
/// receivers can extrapolate φ between broadcasts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Phase {
    /// Phase φ_1 (2π/65536 steps).
    pub phase: Phase16,
    /// Frequency ν (0.02 Hz steps).
    pub nu: FreqCoarse,
}

/// FEEDBACK (id 6): robot telemetry (thesis §2.2, "feedback information").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Feedback {
    /// Robot clock (ms, wrapping).
    pub t_ms: u32,
    /// Phase φ_1 of the first oscillator.
    pub phase: Phase16,
    /// Measured instantaneous frequency φ̇_1 / 2π of the CPG.
    pub nu: Freq,
    /// Current offset state x_1 of the first oscillator (eq. 3.6).
    pub x: Angle,
    /// Joint angles θ_1..θ_3 (eq. 3.8).
    pub theta: [Angle; 3],
    /// Operating mode.
    pub mode: Mode,
}

/// SET_HEADING (id 8): the on-board heading hold (issue 18, thesis section
/// 7.2: sensory feedback inside the CPG). With `hold` the fish steers its
/// offset from its own heading sensor, X = sat(-k wrap(psi_ref - psi)),
/// instead of SET_GAIT's X; without it the last SET_GAIT's X is back in
/// force. The codec checks only that the values are representable; the fish
/// rejects (ACK `Rejected`) a hold with gain 0 or above its bound, or a
/// limit outside (0, its largest |X|].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct SetHeading {
    /// Whether the hold is on (byte 1) or off (byte 0; other bytes are a
    /// decoding error).
    pub hold: bool,
    /// Target heading psi_ref (1e-4 rad steps, counter-clockwise from the
    /// sensor's zero; [`SetHeading::new`] reduces it to [-pi, pi)).
    pub target: Angle,
    /// Feedback gain k (rad of offset per rad of heading error, 1e-3 steps).
    pub gain: Gain,
    /// Saturation of the steering offset |X| (1e-4 rad steps).
    pub limit: Amplitude,
}

/// A message: one of the nine defined types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Message {
    /// See [`Heartbeat`].
    Heartbeat(Heartbeat),
    /// See [`Ack`].
    Ack(Ack),
    /// See [`TimeSync`].
    TimeSync(TimeSync),
    /// See [`SetGait`].
    SetGait(SetGait),
    /// See [`SetCpg`].
    SetCpg(SetCpg),
    /// See [`Phase`].
    Phase(Phase),
    /// See [`Feedback`].
    Feedback(Feedback),
    /// STOP (id 7, no payload): go to idle (zero amplitude) now.
    Stop,
    /// See [`SetHeading`].
    SetHeading(SetHeading),
}

/// Static description of one message type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MessageSpec {
    /// Message id (the frame's `msg_id` byte).
    pub id: u8,
    /// Upper-case name.
    pub name: &'static str,
    /// Fixed payload length (bytes).
    pub len: usize,
    /// The definition string CRC_EXTRA is derived from.
    pub definition: &'static str,
    /// The CRC_EXTRA byte, [`crc_extra`] of `definition`.
    pub crc_extra: u8,
    /// Whether the message is a command (acknowledged and retried).
    pub command: bool,
}

macro_rules! spec {
    ($id:expr, $name:literal, $len:expr, $def:literal, $cmd:expr) => {
        MessageSpec {
            id: $id,
            name: $name,
            len: $len,
            definition: $def,
            crc_extra: crc_extra($def),
            command: $cmd,
        }
    };
}

/// Every message type, indexed by id.
pub const SPECS: [MessageSpec; 9] = [
    spec!(
        0,
        "HEARTBEAT",
        4,
        "HEARTBEAT u8:mode u8:status u8:battery_50mV u8:rx_errors",
        false
    ),
    spec!(1, "ACK", 3, "ACK u8:msg_id u8:seq u8:result", false),
    spec!(2, "TIMESYNC", 8, "TIMESYNC u32:t1_ms u32:t2_ms", false),
    spec!(3, "SET_GAIT", 4, "SET_GAIT u16:nu_mHz i16:x_1e-4rad", true),
    spec!(
        4,
        "SET_CPG",
        18,
        "SET_CPG u16:nu_mHz u16[3]:r_1e-4rad i16[2]:bias_1e-4rad i16[3]:x_1e-4rad",
        true
    ),
    spec!(
        5,
        "PHASE",
        3,
        "PHASE u16:phase_2pi/65536 u8:nu_0.02Hz",
        false
    ),
    spec!(
        6,
        "FEEDBACK",
        17,
        "FEEDBACK u32:t_ms u16:phase_2pi/65536 u16:nu_mHz i16:x_1e-4rad i16[3]:theta_1e-4rad u8:mode",
        false
    ),
    spec!(7, "STOP", 0, "STOP", true),
    spec!(
        8,
        "SET_HEADING",
        7,
        "SET_HEADING u8:hold i16:psi_ref_1e-4rad u16:gain_1e-3 u16:limit_1e-4rad",
        true
    ),
];

/// The longest payload (SET_CPG).
pub const MAX_PAYLOAD: usize = 18;

/// The spec of a message id, if defined.
pub fn spec(id: u8) -> Option<&'static MessageSpec> {
    SPECS.get(id as usize)
}

fn put_u16(out: &mut [u8], at: usize, v: u16) {
    out[at..at + 2].copy_from_slice(&v.to_le_bytes());
}
fn put_i16(out: &mut [u8], at: usize, v: i16) {
    out[at..at + 2].copy_from_slice(&v.to_le_bytes());
}
fn put_u32(out: &mut [u8], at: usize, v: u32) {
    out[at..at + 4].copy_from_slice(&v.to_le_bytes());
}
fn get_u16(p: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([p[at], p[at + 1]])
}
fn get_i16(p: &[u8], at: usize) -> i16 {
    i16::from_le_bytes([p[at], p[at + 1]])
}
fn get_u32(p: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([p[at], p[at + 1], p[at + 2], p[at + 3]])
}

impl Message {
    /// The message id.
    pub fn id(&self) -> u8 {
        match self {
            Message::Heartbeat(_) => 0,
            Message::Ack(_) => 1,
            Message::TimeSync(_) => 2,
            Message::SetGait(_) => 3,
            Message::SetCpg(_) => 4,
            Message::Phase(_) => 5,
            Message::Feedback(_) => 6,
            Message::Stop => 7,
            Message::SetHeading(_) => 8,
        }
    }

    /// The static description of this message's type.
    pub fn spec(&self) -> &'static MessageSpec {
        &SPECS[self.id() as usize]
    }

    /// Whether this is a command (acknowledged and retried by sessions).
    pub fn is_command(&self) -> bool {
        self.spec().command
    }

    /// Writes the payload into `out[..len]` and returns `len`.
    pub fn write_payload(&self, out: &mut [u8]) -> Result<usize> {
        let len = self.spec().len;
        if out.len() < len {
            return Err(Error::BufferTooSmall { needed: len });
        }
        match self {
            Message::Heartbeat(m) => {
                out[0] = m.mode as u8;
                out[1] = m.status;
                out[2] = m.battery.0;
                out[3] = m.rx_errors;
            }
            Message::Ack(m) => {
                out[0] = m.msg_id;
                out[1] = m.seq;
                out[2] = m.result as u8;
            }
            Message::TimeSync(m) => {
                put_u32(out, 0, m.t1_ms);
                put_u32(out, 4, m.t2_ms);
            }
            Message::SetGait(m) => {
                put_u16(out, 0, m.nu.0);
                put_i16(out, 2, m.x.0);
            }
            Message::SetCpg(m) => {
                put_u16(out, 0, m.nu.0);
                for (k, r) in m.r.iter().enumerate() {
                    put_u16(out, 2 + 2 * k, r.0);
                }
                for (k, b) in m.bias.iter().enumerate() {
                    put_i16(out, 8 + 2 * k, b.0);
                }
                for (k, x) in m.x.iter().enumerate() {
                    put_i16(out, 12 + 2 * k, x.0);
                }
            }
            Message::Phase(m) => {
                put_u16(out, 0, m.phase.0);
                out[2] = m.nu.0;
            }
            Message::Feedback(m) => {
                put_u32(out, 0, m.t_ms);
                put_u16(out, 4, m.phase.0);
                put_u16(out, 6, m.nu.0);
                put_i16(out, 8, m.x.0);
                for (k, t) in m.theta.iter().enumerate() {
                    put_i16(out, 10 + 2 * k, t.0);
                }
                out[16] = m.mode as u8;
            }
            Message::Stop => {}
            Message::SetHeading(m) => {
                out[0] = u8::from(m.hold);
                put_i16(out, 1, m.target.0);
                put_u16(out, 3, m.gain.0);
                put_u16(out, 5, m.limit.0);
            }
        }
        Ok(len)
    }

    /// Parses the payload of message `id`; the length must be exact.
    pub fn read_payload(id: u8, p: &[u8]) -> Result<Message> {
        let s = spec(id).ok_or(Error::UnknownMessage(id))?;
        if p.len() != s.len {
            return Err(Error::BadLength {
                msg_id: id,
                len: p.len(),
                expected: s.len,
            });
        }
        Ok(match id {
            0 => Message::Heartbeat(Heartbeat {
                mode: Mode::from_u8(p[0])?,
                status: p[1],
                battery: Voltage(p[2]),
                rx_errors: p[3],
            }),
            1 => Message::Ack(Ack {
                msg_id: p[0],
                seq: p[1],
                result: AckResult::from_u8(p[2])?,
            }),
            2 => Message::TimeSync(TimeSync {
                t1_ms: get_u32(p, 0),
                t2_ms: get_u32(p, 4),
            }),
            3 => Message::SetGait(SetGait {
                nu: Freq(get_u16(p, 0)),
                x: Angle(get_i16(p, 2)),
            }),
            4 => Message::SetCpg(SetCpg {
                nu: Freq(get_u16(p, 0)),
                r: [
                    Amplitude(get_u16(p, 2)),
                    Amplitude(get_u16(p, 4)),
                    Amplitude(get_u16(p, 6)),
                ],
                bias: [Angle(get_i16(p, 8)), Angle(get_i16(p, 10))],
                x: [
                    Angle(get_i16(p, 12)),
                    Angle(get_i16(p, 14)),
                    Angle(get_i16(p, 16)),
                ],
            }),
            5 => Message::Phase(Phase {
                phase: Phase16(get_u16(p, 0)),
                nu: FreqCoarse(p[2]),
            }),
            6 => Message::Feedback(Feedback {
                t_ms: get_u32(p, 0),
                phase: Phase16(get_u16(p, 4)),
                nu: Freq(get_u16(p, 6)),
                x: Angle(get_i16(p, 8)),
                theta: [
                    Angle(get_i16(p, 10)),
                    Angle(get_i16(p, 12)),
                    Angle(get_i16(p, 14)),
                ],
                mode: Mode::from_u8(p[16])?,
            }),
            8 => Message::SetHeading(SetHeading {
                hold: match p[0] {
                    0 => false,
                    1 => true,
                    v => {
                        return Err(Error::BadPayload {
                            field: "hold",
                            value: v,
                        });
                    }
                },
                target: Angle(get_i16(p, 1)),
                gain: Gain(get_u16(p, 3)),
                limit: Amplitude(get_u16(p, 5)),
            }),
            _ => Message::Stop,
        })
    }
}

impl SetGait {
    /// Builds a SET_GAIT from ν (Hz) and X (rad); out-of-range values are errors.
    pub fn new(nu_hz: f64, x_rad: f64) -> Result<Self> {
        Ok(SetGait {
            nu: Freq::from_si_named(nu_hz, "nu")?,
            x: Angle::from_si_named(x_rad, "x")?,
        })
    }
}

impl SetCpg {
    /// Builds a SET_CPG from SI values: ν (Hz), R_i (rad), φ_12, φ_13 (rad), X_i (rad).
    pub fn new(nu_hz: f64, r: [f64; 3], bias: [f64; 2], x: [f64; 3]) -> Result<Self> {
        Ok(SetCpg {
            nu: Freq::from_si_named(nu_hz, "nu")?,
            r: [
                Amplitude::from_si_named(r[0], "r1")?,
                Amplitude::from_si_named(r[1], "r2")?,
                Amplitude::from_si_named(r[2], "r3")?,
            ],
            bias: [
                Angle::from_si_named(bias[0], "bias12")?,
                Angle::from_si_named(bias[1], "bias13")?,
            ],
            x: [
                Angle::from_si_named(x[0], "x1")?,
                Angle::from_si_named(x[1], "x2")?,
                Angle::from_si_named(x[2], "x3")?,
            ],
        })
    }
}

impl SetHeading {
    /// A hold of heading `target_rad` (any finite value, reduced to
    /// [-pi, pi) first: headings live on the circle) with gain `gain`
    /// (>= 0) and offset saturation `limit_rad` (>= 0). Values the payload
    /// cannot carry are errors; whether the fish accepts them is its own
    /// check.
    pub fn new(target_rad: f64, gain: f64, limit_rad: f64) -> Result<Self> {
        if !target_rad.is_finite() {
            return Err(Error::NotFinite { field: "target" });
        }
        let pi = core::f64::consts::PI;
        let tau = core::f64::consts::TAU;
        let mut t = target_rad % tau;
        if t >= pi {
            t -= tau;
        } else if t < -pi {
            t += tau;
        }
        Ok(SetHeading {
            hold: true,
            target: Angle::from_si_named(t, "target")?,
            gain: Gain::from_si_named(gain, "gain")?,
            limit: Amplitude::from_si_named(limit_rad, "limit")?,
        })
    }

    /// The hold switched off (the last SET_GAIT's X in force again).
    pub fn off() -> Self {
        SetHeading::default()
    }
}

impl Phase {
    /// Builds a PHASE from φ (rad, any finite value, reduced mod 2π) and ν (Hz).
    pub fn new(phase_rad: f64, nu_hz: f64) -> Result<Self> {
        Ok(Phase {
            phase: Phase16::from_si(phase_rad)?,
            nu: FreqCoarse::from_si_named(nu_hz, "nu")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc16_check_value() {
        assert_eq!(CRC16.checksum(b"123456789"), 0x6F91);
    }

    #[test]
    fn specs_are_consistent() {
        for (i, s) in SPECS.iter().enumerate() {
            assert_eq!(s.id as usize, i);
            assert!(s.len <= MAX_PAYLOAD);
            assert_eq!(s.crc_extra, crc_extra(s.definition));
        }
        // Extras differ between message types, so a msg_id corrupted into
        // another valid id with a matching length still fails the CRC.
        for a in &SPECS {
            for b in &SPECS {
                if a.id != b.id {
                    assert_ne!(a.crc_extra, b.crc_extra, "{} vs {}", a.name, b.name);
                }
            }
        }
    }

    #[test]
    fn wrong_length_and_enum_are_rejected() {
        assert!(matches!(
            Message::read_payload(3, &[0, 0, 0]),
            Err(Error::BadLength {
                msg_id: 3,
                len: 3,
                expected: 4
            })
        ));
        assert!(matches!(
            Message::read_payload(0, &[9, 0, 0, 0]),
            Err(Error::BadPayload {
                field: "mode",
                value: 9
            })
        ));
        assert!(matches!(
            Message::read_payload(9, &[]),
            Err(Error::UnknownMessage(9))
        ));
        // SET_HEADING: truncated, over-long, and a hold byte other than 0/1.
        assert!(matches!(
            Message::read_payload(8, &[1, 0, 0, 0, 0, 0]),
            Err(Error::BadLength {
                msg_id: 8,
                len: 6,
                expected: 7
            })
        ));
        assert!(matches!(
            Message::read_payload(8, &[1, 0, 0, 0, 0, 0, 0, 0]),
            Err(Error::BadLength { msg_id: 8, .. })
        ));
        assert!(matches!(
            Message::read_payload(8, &[2, 0, 0, 0, 0, 0, 0]),
            Err(Error::BadPayload {
                field: "hold",
                value: 2
            })
        ));
    }

    #[test]
    fn set_heading_units_round_trip_and_wrap() {
        let h = SetHeading::new(0.5, 2.0, 0.8).unwrap();
        assert_eq!(
            (h.hold, h.target, h.gain, h.limit),
            (true, Angle(5000), Gain(2000), Amplitude(8000))
        );
        let mut buf = [0u8; MAX_PAYLOAD];
        let m = Message::SetHeading(h);
        let n = m.write_payload(&mut buf).unwrap();
        assert_eq!(n, 7);
        assert_eq!(&buf[..n], &[1, 0x88, 0x13, 0xD0, 0x07, 0x40, 0x1F]);
        assert_eq!(Message::read_payload(8, &buf[..n]).unwrap(), m);
        // Headings are reduced to [-pi, pi): 3 pi / 2 is -pi / 2, -7 is
        // -7 + 2 pi.
        let pi = core::f64::consts::PI;
        assert_eq!(
            SetHeading::new(1.5 * pi, 1.0, 1.0).unwrap().target,
            Angle(-15708)
        );
        let w = SetHeading::new(-7.0, 1.0, 1.0).unwrap().target.si();
        assert!((w - (-7.0 + 2.0 * pi)).abs() < 1e-4, "{w}");
        assert!(SetHeading::new(f64::NAN, 1.0, 1.0).is_err());
        assert!(SetHeading::new(0.0, -0.1, 1.0).is_err());
        assert!(SetHeading::new(0.0, 70.0, 1.0).is_err());
        assert!(SetHeading::new(0.0, 1.0, -1.0).is_err());
        let off = Message::SetHeading(SetHeading::off());
        let n = off.write_payload(&mut buf).unwrap();
        assert_eq!(&buf[..n], &[0; 7]);
        assert_eq!(Message::read_payload(8, &buf[..n]).unwrap(), off);
        assert!(off.is_command());
    }

    #[test]
    fn set_gait_units() {
        let g = SetGait::new(1.5, -0.3).unwrap();
        assert_eq!(g.nu, Freq(1500));
        assert_eq!(g.x, Angle(-3000));
        assert!(SetGait::new(-1.0, 0.0).is_err());
        assert!(SetGait::new(1.0, 4.0).is_err());
    }
}

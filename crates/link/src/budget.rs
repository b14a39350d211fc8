//! The byte budget of a shared radio channel: how often each of `n` fish can
//! broadcast its phase (thesis ch. 4 couples the fish through these phases).
//!
//! A UART frame of 8N1 costs 10 bit times per byte, so 9600 baud carries
//! 960 B/s. All fish share one radio channel; we reserve the heartbeats (one
//! HEARTBEAT of 15 wire bytes per fish and per host, at `heartbeat_hz`) and
//! give the rest, times a utilization factor, to PHASE frames of 14 bytes
//! (protocol version 2: 6 header bytes).
//! At 9600 baud with 14 fish and 1 Hz heartbeats that is
//! (960 − 15·15) / (14·14) = 3.75 Hz per fish.

use crate::error::{Error, Result};
use crate::frame::wire_len;
use crate::message::SPECS;

/// Inputs of [`budget`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BudgetConfig {
    /// Baud rate (bit/s), > 0.
    pub baud: u32,
    /// Number of fish broadcasting, >= 1.
    pub fish: u32,
    /// Bits per byte on the UART: 10 for 8N1 (start, 8 data, stop).
    pub bits_per_byte: u32,
    /// Fraction of the channel that may be used, in (0, 1] (1 = a perfect
    /// schedule, e.g. TDMA; lower it to leave room for collisions and commands).
    pub utilization: f64,
    /// Heartbeat rate of each node (Hz), in [0, [`MAX_HEARTBEAT_HZ`]].
    pub heartbeat_hz: f64,
    /// Number of hosts also sending heartbeats, at most [`MAX_HOSTS`].
    pub hosts: u32,
}

/// Largest heartbeat rate (Hz) [`budget`] accepts: 1 kHz, far above the
/// default 1 Hz and the fish's 50 Hz control loop (a heartbeat is 15 wire
/// bytes, so 1 kHz already takes 15 kB/s per node, more than a 115200-baud
/// channel carries).
pub const MAX_HEARTBEAT_HZ: f64 = 1000.0;

/// Largest number of hosts [`budget`] accepts: the node addresses of the
/// protocol (one byte, 255 broadcast) bound fish plus hosts.
pub const MAX_HOSTS: u32 = 254;

impl BudgetConfig {
    /// 8N1, full utilization, 1 Hz heartbeats, one host.
    pub fn new(baud: u32, fish: u32) -> Self {
        BudgetConfig {
            baud,
            fish,
            bits_per_byte: 10,
            utilization: 1.0,
            heartbeat_hz: 1.0,
            hosts: 1,
        }
    }
}

/// Result of [`budget`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    /// Channel capacity (bytes per second) = baud / bits_per_byte.
    pub bytes_per_s: f64,
    /// Wire bytes of one PHASE frame (14).
    pub phase_frame_bytes: usize,
    /// Wire bytes of one HEARTBEAT frame (15).
    pub heartbeat_frame_bytes: usize,
    /// Bytes per second taken by heartbeats of all fish and hosts.
    pub heartbeat_bytes_per_s: f64,
    /// Bytes per second left for phase broadcasts.
    pub phase_bytes_per_s: f64,
    /// Maximum PHASE rate of each fish (Hz), heartbeats reserved.
    pub max_phase_hz: f64,
    /// Maximum PHASE rate of each fish (Hz) if nothing else is sent.
    pub max_phase_hz_no_heartbeat: f64,
}

/// Computes the phase-broadcast budget; invalid inputs are errors.
pub fn budget(cfg: &BudgetConfig) -> Result<Budget> {
    if cfg.baud == 0 {
        return Err(Error::FieldRange {
            field: "baud",
            value: 0,
            max: u32::MAX,
        });
    }
    if cfg.fish == 0 {
        return Err(Error::FieldRange {
            field: "fish",
            value: 0,
            max: 254,
        });
    }
    if cfg.fish > 254 {
        return Err(Error::FieldRange {
            field: "fish",
            value: cfg.fish,
            max: 254,
        });
    }
    if !(8..=16).contains(&cfg.bits_per_byte) {
        return Err(Error::FieldRange {
            field: "bits_per_byte",
            value: cfg.bits_per_byte,
            max: 16,
        });
    }
    if !cfg.utilization.is_finite() || cfg.utilization <= 0.0 || cfg.utilization > 1.0 {
        return Err(Error::OutOfRange {
            field: "utilization",
            value: cfg.utilization,
            min: 0.0,
            max: 1.0,
        });
    }
    if !cfg.heartbeat_hz.is_finite() || !(0.0..=MAX_HEARTBEAT_HZ).contains(&cfg.heartbeat_hz) {
        return Err(Error::OutOfRange {
            field: "heartbeat_hz",
            value: cfg.heartbeat_hz,
            min: 0.0,
            max: MAX_HEARTBEAT_HZ,
        });
    }
    if cfg.hosts > MAX_HOSTS {
        return Err(Error::FieldRange {
            field: "hosts",
            value: cfg.hosts,
            max: MAX_HOSTS,
        });
    }
    let bytes_per_s = cfg.baud as f64 / cfg.bits_per_byte as f64;
    let phase = wire_len(SPECS[5].len);
    let hb = wire_len(SPECS[0].len);
    let usable = bytes_per_s * cfg.utilization;
    let heartbeat_bytes_per_s = (cfg.fish + cfg.hosts) as f64 * cfg.heartbeat_hz * hb as f64;
    let left = usable - heartbeat_bytes_per_s;
    let phase_bytes_per_s = if left > 0.0 { left } else { 0.0 };
    Ok(Budget {
        bytes_per_s,
        phase_frame_bytes: phase,
        heartbeat_frame_bytes: hb,
        heartbeat_bytes_per_s,
        phase_bytes_per_s,
        max_phase_hz: phase_bytes_per_s / (cfg.fish as f64 * phase as f64),
        max_phase_hz_no_heartbeat: usable / (cfg.fish as f64 * phase as f64),
    })
}

#[cfg(test)]
mod range_tests {
    use super::*;

    #[test]
    fn heartbeat_rate_hosts_and_bits_have_physical_ranges() {
        let mut c = BudgetConfig::new(9600, 14);
        for hz in [1e308, 1000.1, -1.0, f64::NAN, f64::INFINITY] {
            c.heartbeat_hz = hz;
            assert!(budget(&c).is_err(), "{hz}");
        }
        c.heartbeat_hz = MAX_HEARTBEAT_HZ;
        assert!(budget(&c).is_ok());
        c.hosts = u32::MAX;
        assert!(budget(&c).is_err());
        c.hosts = 1;
        c.bits_per_byte = 17;
        assert!(budget(&c).is_err());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nine_thousand_six_hundred_baud_fourteen_fish() {
        let b = budget(&BudgetConfig::new(9600, 14)).unwrap();
        assert_eq!(b.bytes_per_s, 960.0);
        assert_eq!(b.phase_frame_bytes, 14);
        assert_eq!(b.heartbeat_frame_bytes, 15);
        // (960 - 15 * 15) / (14 * 14) = 735 / 196 = 3.75
        assert_eq!(b.heartbeat_bytes_per_s, 225.0);
        assert!((b.max_phase_hz - 735.0 / 196.0).abs() < 1e-12);
        assert!((b.max_phase_hz - 3.75).abs() < 1e-12);
        assert!((b.max_phase_hz_no_heartbeat - 960.0 / 196.0).abs() < 1e-12);
        assert!(budget(&BudgetConfig::new(0, 14)).is_err());
        assert!(budget(&BudgetConfig::new(9600, 0)).is_err());
        let mut c = BudgetConfig::new(9600, 3);
        c.utilization = f64::NAN;
        assert!(budget(&c).is_err());
    }
}

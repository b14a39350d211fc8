//! A simulated radio in simulated time: baud-rate pacing, latency, loss and
//! bit errors, deterministic from a seed (std).
//!
//! Nodes `0..n` share a broadcast medium: every write reaches every other
//! node. Time is the caller's simulation clock in nanoseconds; nothing reads a
//! wall clock, so a formation simulation (sim2d) can step it with its own
//! time step. A write of `k` bytes by node `s` at `t` starts when `s`'s UART is
//! free (or, with `shared_medium`, when the whole channel is free: a perfect
//! schedule, no collisions), lasts `k * bits_per_byte / baud` seconds, and is
//! delivered to each receiver `latency_ns` after its last byte. For each
//! receiver independently the write is lost with probability `loss`, and each
//! bit is flipped with probability `bit_error_rate` (sampled by geometric
//! skips). Every (sender, receiver) pair has its own Xoshiro256++ stream,
//! seeded from (seed, sender, receiver) by SplitMix64, so results do not
//! depend on the order other pairs are used in.
//!
//! ```
//! use shoal_link::radio::{RadioConfig, SimRadio};
//! use shoal_link::{BROADCAST, Decoder, MAX_WIRE, Message, Packet, Phase};
//!
//! let n_fish = 3;
//! let mut cfg = RadioConfig::new(9600, 42);
//! cfg.latency_ns = 5_000_000;
//! let mut radio = SimRadio::new(n_fish, cfg).unwrap();
//! let mut decoders = vec![Decoder::new(); n_fish];
//! let mut heard = vec![0; n_fish];
//! for step in 0..100u64 {
//!     let t_ns = step * 10_000_000; // 10 ms steps
//!     radio.advance(t_ns);
//!     if step % 25 == 0 {
//!         for k in 0..n_fish {
//!             let phase = Phase::new(0.1 * step as f64, 1.0).unwrap();
//!             let p = Packet::new(step as u8, k as u8, BROADCAST, Message::Phase(phase));
//!             let mut buf = [0u8; MAX_WIRE];
//!             let n = p.encode(&mut buf).unwrap();
//!             radio.send(k, &buf[..n], t_ns).unwrap();
//!         }
//!     }
//!     for j in 0..n_fish {
//!         decoders[j].feed_packets(&radio.recv(j), |_| heard[j] += 1);
//!     }
//! }
//! // 4 rounds, each fish hears the 2 others.
//! assert_eq!(heard, vec![8, 8, 8]);
//! ```

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::{Rng, SeedableRng};

use crate::error::{Error, Result};

/// Configuration of a [`SimRadio`].
#[derive(Clone, Debug, PartialEq)]
pub struct RadioConfig {
    /// Baud rate (bit/s), > 0.
    pub baud: u32,
    /// UART bits per byte: 10 for 8N1.
    pub bits_per_byte: u32,
    /// Latency added after the last byte (ns).
    pub latency_ns: u64,
    /// Probability that a write is lost for a given receiver, in [0, 1].
    pub loss: f64,
    /// Probability that a bit is flipped, in [0, 1).
    pub bit_error_rate: f64,
    /// One channel for everyone (transmissions queue behind each other), or
    /// one UART per node.
    pub shared_medium: bool,
    /// Master seed.
    pub seed: u64,
    /// Cancellation hook: once set, every [`SimRadio::send`] fails with
    /// [`Error::Timeout`]`("cancelled")`, which ends a simulation loop (a
    /// Ctrl-C from Python). Not set by default; ignored by `==`.
    pub cancel: CancelHook,
}

/// A flag another thread sets to stop a simulation using the radio
/// (see [`RadioConfig::cancel`]); compares equal to every other hook.
#[derive(Clone, Debug, Default)]
pub struct CancelHook(Option<Arc<AtomicBool>>);

impl CancelHook {
    /// A hook watching `flag`.
    pub fn new(flag: Arc<AtomicBool>) -> Self {
        CancelHook(Some(flag))
    }

    /// True once the flag is set.
    pub fn is_set(&self) -> bool {
        self.0.as_ref().is_some_and(|f| f.load(Ordering::Relaxed))
    }
}

impl PartialEq for CancelHook {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl RadioConfig {
    /// A perfect 8N1 link at `baud`: no latency, no loss, no bit errors,
    /// shared medium.
    pub fn new(baud: u32, seed: u64) -> Self {
        RadioConfig {
            baud,
            bits_per_byte: 10,
            latency_ns: 0,
            loss: 0.0,
            bit_error_rate: 0.0,
            shared_medium: true,
            seed,
            cancel: CancelHook::default(),
        }
    }

    fn validate(&self) -> Result<()> {
        if self.baud == 0 || self.bits_per_byte == 0 {
            return Err(Error::Parameter(
                "baud and bits per byte must be > 0".into(),
            ));
        }
        if !(0.0..=1.0).contains(&self.loss) {
            return Err(Error::Parameter(format!(
                "loss {} is outside [0, 1]",
                self.loss
            )));
        }
        if !(0.0..1.0).contains(&self.bit_error_rate) {
            return Err(Error::Parameter(format!(
                "bit error rate {} is outside [0, 1)",
                self.bit_error_rate
            )));
        }
        Ok(())
    }

    /// Air time of one byte (ns).
    pub fn byte_ns(&self) -> u64 {
        (self.bits_per_byte as u64 * 1_000_000_000).div_ceil(self.baud as u64)
    }
}

/// Counters of a [`SimRadio`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RadioStats {
    /// Writes accepted.
    pub writes: u64,
    /// Bytes written.
    pub bytes_sent: u64,
    /// Bytes delivered (all receivers).
    pub bytes_delivered: u64,
    /// (write, receiver) pairs lost.
    pub lost: u64,
    /// Bits flipped.
    pub bits_flipped: u64,
}

#[derive(Clone, Debug)]
struct Delivery {
    at_ns: u64,
    order: u64,
    dst: usize,
    bytes: Vec<u8>,
}

/// SplitMix64 step ([`shoal_seed::splitmix64_next`]).
pub use shoal_seed::splitmix64_next as splitmix64;

fn stream(seed: u64, a: u64, b: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::from_seed(shoal_seed::radio_seed_bytes(seed, a, b))
}

fn uniform(r: &mut Xoshiro256PlusPlus) -> f64 {
    (r.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The simulated radio; see the module documentation.
#[derive(Clone, Debug)]
pub struct SimRadio {
    cfg: RadioConfig,
    nodes: usize,
    free_ns: Vec<u64>,
    rngs: Vec<Xoshiro256PlusPlus>,
    flight: Vec<Delivery>,
    rx: Vec<VecDeque<u8>>,
    now_ns: u64,
    order: u64,
    stats: RadioStats,
}

impl SimRadio {
    /// A radio connecting `nodes` (>= 2) nodes.
    pub fn new(nodes: usize, cfg: RadioConfig) -> Result<Self> {
        cfg.validate()?;
        if nodes < 2 {
            return Err(Error::Parameter("a radio needs at least 2 nodes".into()));
        }
        let mut rngs = Vec::with_capacity(nodes * nodes);
        for s in 0..nodes {
            for d in 0..nodes {
                rngs.push(stream(cfg.seed, s as u64, d as u64));
            }
        }
        Ok(SimRadio {
            free_ns: vec![0; if cfg.shared_medium { 1 } else { nodes }],
            cfg,
            nodes,
            rngs,
            flight: Vec::new(),
            rx: vec![VecDeque::new(); nodes],
            now_ns: 0,
            order: 0,
            stats: RadioStats::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &RadioConfig {
        &self.cfg
    }

    /// Counters so far.
    pub fn stats(&self) -> RadioStats {
        self.stats
    }

    /// The current simulated time (ns).
    pub fn now_ns(&self) -> u64 {
        self.now_ns
    }

    /// Node `src` writes `bytes` at simulated time `now_ns` (not before the
    /// radio's current time). Returns the time its last byte leaves the air.
    pub fn send(&mut self, src: usize, bytes: &[u8], now_ns: u64) -> Result<u64> {
        if self.cfg.cancel.is_set() {
            return Err(Error::Timeout("cancelled".into()));
        }
        if src >= self.nodes {
            return Err(Error::Parameter(format!("node {src} does not exist")));
        }
        let now = now_ns.max(self.now_ns);
        let lane = if self.cfg.shared_medium { 0 } else { src };
        let start = now.max(self.free_ns[lane]);
        let end = start + bytes.len() as u64 * self.cfg.byte_ns();
        self.free_ns[lane] = end;
        self.stats.writes += 1;
        self.stats.bytes_sent += bytes.len() as u64;
        for dst in 0..self.nodes {
            if dst == src {
                continue;
            }
            let rng = &mut self.rngs[src * self.nodes + dst];
            if self.cfg.loss > 0.0 && uniform(rng) < self.cfg.loss {
                self.stats.lost += 1;
                continue;
            }
            let mut data = bytes.to_vec();
            if self.cfg.bit_error_rate > 0.0 {
                let nbits = data.len() as u64 * 8;
                let ln1p = (1.0 - self.cfg.bit_error_rate).ln();
                let mut pos: u64 = 0;
                loop {
                    // Geometric number of error-free bits before the next error.
                    let u = 1.0 - uniform(rng); // (0, 1]
                    let skip = (u.ln() / ln1p).floor();
                    if !skip.is_finite() || skip >= (nbits - pos) as f64 {
                        break;
                    }
                    pos += skip as u64;
                    data[(pos / 8) as usize] ^= 1 << (pos % 8);
                    self.stats.bits_flipped += 1;
                    pos += 1;
                    if pos >= nbits {
                        break;
                    }
                }
            }
            self.order += 1;
            self.flight.push(Delivery {
                at_ns: end + self.cfg.latency_ns,
                order: self.order,
                dst,
                bytes: data,
            });
        }
        Ok(end)
    }

    /// Advances simulated time to `now_ns`, delivering every write due by then
    /// into the receivers' buffers (in order of arrival time).
    pub fn advance(&mut self, now_ns: u64) {
        self.now_ns = self.now_ns.max(now_ns);
        let now = self.now_ns;
        let mut due: Vec<Delivery> = Vec::new();
        let mut k = 0;
        while k < self.flight.len() {
            if self.flight[k].at_ns <= now {
                due.push(self.flight.swap_remove(k));
            } else {
                k += 1;
            }
        }
        due.sort_by_key(|d| (d.at_ns, d.order));
        for d in due {
            self.stats.bytes_delivered += d.bytes.len() as u64;
            self.rx[d.dst].extend(d.bytes);
        }
    }

    /// Takes the bytes node `node` has received so far.
    pub fn recv(&mut self, node: usize) -> Vec<u8> {
        match self.rx.get_mut(node) {
            Some(q) => q.drain(..).collect(),
            None => Vec::new(),
        }
    }

    /// Time when the next in-flight write arrives, if any.
    pub fn next_delivery_ns(&self) -> Option<u64> {
        self.flight.iter().map(|d| d.at_ns).min()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decoder::Decoder;
    use crate::frame::{MAX_WIRE, Packet};
    use crate::message::{Message, Phase};

    fn phase_frame(src: u8) -> Vec<u8> {
        let p = Packet::new(
            0,
            src,
            crate::BROADCAST,
            Message::Phase(Phase::new(1.0, 1.0).unwrap()),
        );
        let mut b = [0u8; MAX_WIRE];
        let n = p.encode(&mut b).unwrap();
        b[..n].to_vec()
    }

    #[test]
    fn pacing_and_latency() {
        let mut cfg = RadioConfig::new(9600, 1);
        cfg.latency_ns = 5_000_000;
        let mut r = SimRadio::new(3, cfg).unwrap();
        let f = phase_frame(0);
        // 14 bytes at 960 B/s: 14.583... ms.
        let end = r.send(0, &f, 0).unwrap();
        assert_eq!(end, 14 * 1_041_667);
        // Shared medium: node 1's write waits for node 0's.
        let end1 = r.send(1, &f, 0).unwrap();
        assert_eq!(end1, 2 * end);
        r.advance(end + 4_999_999);
        assert!(r.recv(2).is_empty());
        r.advance(end + 5_000_000);
        assert_eq!(r.recv(2), f);
        assert_eq!(r.recv(1), f);
        assert!(r.recv(0).is_empty());
        r.advance(end1 + 5_000_000);
        assert_eq!(r.recv(0), f);
    }

    #[test]
    fn deterministic_loss_and_bit_errors_match_their_rates() {
        let mut cfg = RadioConfig::new(115_200, 42);
        cfg.loss = 0.1;
        cfg.bit_error_rate = 1e-3;
        let run = || {
            let mut r = SimRadio::new(2, cfg.clone()).unwrap();
            let f = phase_frame(0);
            let mut d = Decoder::new();
            let mut ok = 0;
            let mut t = 0;
            for _ in 0..20_000 {
                t = r.send(0, &f, t).unwrap();
                r.advance(t);
                d.feed_packets(&r.recv(1), |_| ok += 1);
            }
            (r.stats(), ok, *d.stats())
        };
        let (s, ok, ds) = run();
        assert_eq!(run(), (s, ok, ds), "same seed, same result");
        let lost = s.lost as f64 / 20_000.0;
        assert!((lost - 0.1).abs() < 0.01, "loss {lost}");
        let bits = (20_000 - s.lost) as f64 * 13.0 * 8.0;
        let ber = s.bits_flipped as f64 / bits;
        assert!((ber - 1e-3).abs() < 1e-4, "ber {ber}");
        // A frame survives iff none of its 104 bits flipped: (1 - 1e-3)^104 = 0.901.
        let p_ok = ok as f64 / (20_000 - s.lost) as f64;
        assert!((p_ok - 0.999f64.powi(104)).abs() < 0.01, "frames ok {p_ok}");
        assert_eq!(ds.frames as usize, ok);
        assert!(SimRadio::new(1, RadioConfig::new(9600, 0)).is_err());
        let mut bad = RadioConfig::new(9600, 0);
        bad.loss = 1.5;
        assert!(SimRadio::new(2, bad).is_err());
    }
}

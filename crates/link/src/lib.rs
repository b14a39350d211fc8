//! `shoal-link`: the radio protocol between the host and robotic fish.
//!
//! The thesis's robots (Wang 2014, §2.1-2.2) carry a duplex wireless serial
//! module (WAP300C) through which the host "sends control commands to robot and
//! receives feedback information", and fish exchange oscillator phases for
//! formation control (ch. 4). The thesis gives no wire format; this crate is
//! ours, documented byte by byte in `docs/link-protocol.md`:
//!
//! - [`message`], [`frame`], [`decoder`], [`fixed`], [`budget`](mod@budget): the `no_std`,
//!   heap-free codec (COBS framing with zero delimiters, CRC-16/MCRF4XX with a
//!   per-message CRC_EXTRA, fixed-point payloads) and streaming decoder, usable
//!   from firmware.
//! - with `std`: [`session`] (sequence numbers, duplicates, gaps, acks and
//!   retries, heartbeats and link loss, time sync), [`transport`] (serial
//!   port, in-memory channel), [`radio`] (a seeded simulated radio in simulated
//!   time), [`host`] (the host API), [`json`] and [`mcap_log`]
//!   (Foxglove-readable MCAP logs).
//!
//! This crate is the codec and the host side only. The fish's side of the
//! link, the on-board program, is `shoal-fish` (`FishController`); the
//! virtual robot that `shoal robot` runs on a serial port
//! (`shoal_fish::serve`) and the host-and-fish simulation on the simulated
//! radio (`shoal_fish::simulate`) live there too.
//!
//! ```
//! use shoal_link::{Decoder, MAX_WIRE, Message, Packet, SetGait};
//! // The host (address 0) asks fish 1 to swim at 2.5 Hz straight ahead.
//! let p = Packet::new(7, 0, 1, Message::SetGait(SetGait::new(2.5, 0.0)?));
//! let mut wire = [0u8; MAX_WIRE];
//! let n = p.encode(&mut wire)?;
//! // The fish's streaming decoder gets the same packet back from the bytes.
//! let mut d = Decoder::new();
//! let mut got = Vec::new();
//! d.feed_packets(&wire[..n], |q| got.push(q));
//! assert_eq!(got, vec![p]);
//! # Ok::<(), shoal_link::Error>(())
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod budget;
pub mod decoder;
pub mod error;
pub mod fixed;
pub mod frame;
pub mod message;

#[cfg(feature = "std")]
pub mod host;
#[cfg(feature = "std")]
pub mod json;
#[cfg(feature = "std")]
pub mod live;
#[cfg(feature = "std")]
pub mod mcap_log;
#[cfg(feature = "std")]
pub mod radio;
#[cfg(feature = "std")]
pub mod session;
#[cfg(feature = "std")]
pub mod transport;

pub use budget::{Budget, BudgetConfig, budget};
pub use decoder::{Decoder, DecoderStats};
pub use error::{Error, Result};
pub use fixed::{Amplitude, Angle, Freq, FreqCoarse, Gain, Phase16, Voltage};
pub use frame::{BROADCAST, FLAG_RESPONSE, Header, MAX_WIRE, Packet, VERSION};
pub use message::{
    Ack, AckResult, Feedback, Heartbeat, Message, MessageSpec, Mode, Phase, SPECS, SetCpg, SetGait,
    SetHeading, TimeSync,
};

//! The streaming decoder: bytes in any chunking, fixed buffer, no heap.

use crate::error::Error;
use crate::frame::{MAX_ENCODED, MAX_FRAME, Packet, cobs_decode};

/// Counts of everything the decoder saw (all counters wrap at 2^32).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct DecoderStats {
    /// Bytes fed.
    pub bytes: u32,
    /// Frames accepted.
    pub frames: u32,
    /// Frames dropped: invalid COBS.
    pub cobs: u32,
    /// Frames dropped: no delimiter within [`MAX_ENCODED`] bytes.
    pub too_long: u32,
    /// Frames dropped: shorter than header + CRC.
    pub too_short: u32,
    /// Frames dropped: unknown protocol version.
    pub bad_version: u32,
    /// Frames dropped: unknown message id.
    pub unknown_message: u32,
    /// Frames dropped: wrong payload length for the message id.
    pub bad_length: u32,
    /// Frames dropped: CRC mismatch.
    pub crc: u32,
    /// Frames dropped: an undefined enumeration value (or a broadcast source).
    pub bad_payload: u32,
}

impl DecoderStats {
    /// Total frames dropped.
    pub fn errors(&self) -> u32 {
        self.cobs
            .wrapping_add(self.too_long)
            .wrapping_add(self.too_short)
            .wrapping_add(self.bad_version)
            .wrapping_add(self.unknown_message)
            .wrapping_add(self.bad_length)
            .wrapping_add(self.crc)
            .wrapping_add(self.bad_payload)
    }

    fn count(&mut self, e: &Error) {
        let c = match e {
            Error::Cobs => &mut self.cobs,
            Error::TooLong { .. } => &mut self.too_long,
            Error::TooShort { .. } => &mut self.too_short,
            Error::BadVersion(_) => &mut self.bad_version,
            Error::UnknownMessage(_) => &mut self.unknown_message,
            Error::BadLength { .. } => &mut self.bad_length,
            Error::Crc { .. } => &mut self.crc,
            _ => &mut self.bad_payload,
        };
        *c = c.wrapping_add(1);
    }
}

/// A streaming frame decoder.
///
/// Bytes are accumulated between zero delimiters in a fixed buffer of
/// [`MAX_ENCODED`] bytes; at each zero the block is COBS-decoded and checked.
/// Empty blocks (two consecutive zeros) are ignored. A block longer than the
/// longest frame is discarded up to the next zero and counted once as
/// `too_long`. Every drop is counted in [`DecoderStats`]; nothing panics.
#[derive(Clone, Debug)]
pub struct Decoder {
    buf: [u8; MAX_ENCODED],
    len: usize,
    overflow: bool,
    stats: DecoderStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    /// A decoder waiting for the first delimiter-terminated block.
    pub const fn new() -> Self {
        Decoder {
            buf: [0; MAX_ENCODED],
            len: 0,
            overflow: false,
            stats: DecoderStats {
                bytes: 0,
                frames: 0,
                cobs: 0,
                too_long: 0,
                too_short: 0,
                bad_version: 0,
                unknown_message: 0,
                bad_length: 0,
                crc: 0,
                bad_payload: 0,
            },
        }
    }

    /// The counters so far.
    pub fn stats(&self) -> &DecoderStats {
        &self.stats
    }

    /// Bytes of an incomplete frame: received since the last delimiter and
    /// not yet decoded (0 when the stream ended on a delimiter). A block
    /// already longer than [`MAX_ENCODED`] reports [`MAX_ENCODED`] (see
    /// [`pending_too_long`](Self::pending_too_long)).
    pub fn pending(&self) -> usize {
        self.len
    }

    /// Whether the incomplete frame is already longer than [`MAX_ENCODED`]
    /// (it will be dropped as `too_long` at its delimiter).
    pub fn pending_too_long(&self) -> bool {
        self.overflow
    }

    /// Forgets a partial block (e.g. after a port was reopened). Counters stay.
    pub fn reset(&mut self) {
        self.len = 0;
        self.overflow = false;
    }

    /// Feeds one byte; returns a packet or the reason a frame was dropped when
    /// this byte completed a block, `None` otherwise.
    pub fn push(&mut self, byte: u8) -> Option<Result<Packet, Error>> {
        self.stats.bytes = self.stats.bytes.wrapping_add(1);
        if byte != 0 {
            if self.len < MAX_ENCODED {
                self.buf[self.len] = byte;
                self.len += 1;
            } else {
                self.overflow = true;
            }
            return None;
        }
        if self.overflow {
            self.reset();
            let e = Error::TooLong { max: MAX_ENCODED };
            self.stats.count(&e);
            return Some(Err(e));
        }
        if self.len == 0 {
            return None;
        }
        let mut frame = [0u8; MAX_FRAME];
        let result = cobs_decode(&self.buf[..self.len], &mut frame)
            .and_then(|n| Packet::decode_frame(&frame[..n]));
        self.len = 0;
        match &result {
            Ok(_) => self.stats.frames = self.stats.frames.wrapping_add(1),
            Err(e) => self.stats.count(e),
        }
        Some(result)
    }

    /// Feeds a chunk; the iterator yields each completed frame (or drop reason)
    /// in order. Bytes not consumed when the iterator is dropped are lost, so
    /// drain it.
    pub fn feed<'d, 'b>(&'d mut self, bytes: &'b [u8]) -> Feed<'d, 'b> {
        Feed {
            decoder: self,
            bytes,
            at: 0,
        }
    }

    /// Feeds a chunk and calls `on_packet` for every accepted packet
    /// (drops are only counted).
    pub fn feed_packets(&mut self, bytes: &[u8], mut on_packet: impl FnMut(Packet)) {
        for b in bytes {
            if let Some(Ok(p)) = self.push(*b) {
                on_packet(p);
            }
        }
    }
}

/// Iterator returned by [`Decoder::feed`].
#[derive(Debug)]
pub struct Feed<'d, 'b> {
    decoder: &'d mut Decoder,
    bytes: &'b [u8],
    at: usize,
}

impl Iterator for Feed<'_, '_> {
    type Item = Result<Packet, Error>;

    fn next(&mut self) -> Option<Self::Item> {
        while self.at < self.bytes.len() {
            let b = self.bytes[self.at];
            self.at += 1;
            if let Some(r) = self.decoder.push(b) {
                return Some(r);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::MAX_WIRE;
    use crate::message::*;

    fn wire(p: &Packet) -> ([u8; MAX_WIRE], usize) {
        let mut b = [0u8; MAX_WIRE];
        let n = p.encode(&mut b).unwrap();
        (b, n)
    }

    #[test]
    fn any_chunking_and_resync_after_truncation() {
        let a = Packet::new(1, 0, 3, Message::SetGait(SetGait::new(1.0, 0.5).unwrap()));
        let b = Packet::new(2, 0, 3, Message::Stop);
        let (wa, na) = wire(&a);
        let (wb, nb) = wire(&b);
        let mut stream = [0u8; 64];
        // a cut off after 6 bytes, then a full b.
        stream[..6].copy_from_slice(&wa[..6]);
        stream[6..6 + nb].copy_from_slice(&wb[..nb]);
        let total = 6 + nb;
        for chunk in 1..=total {
            let mut d = Decoder::new();
            let mut ok = 0;
            let mut bad = 0;
            for c in stream[..total].chunks(chunk) {
                for r in d.feed(c) {
                    match r {
                        Ok(p) => {
                            assert_eq!(bad, 1, "the cut-off frame comes first");
                            assert_eq!(p, b);
                            ok += 1;
                        }
                        Err(_) => bad += 1,
                    }
                }
            }
            assert_eq!((ok, bad), (1, 1), "chunk {chunk}");
            assert_eq!(d.stats().frames, 1);
            assert_eq!(d.stats().errors(), 1);
        }
        let _ = na;
    }

    #[test]
    fn overlong_garbage_is_counted_once() {
        let mut d = Decoder::new();
        let junk = [0x55u8; 100];
        assert_eq!(d.feed(&junk).count(), 0);
        let b = Packet::new(9, 4, 0, Message::Stop);
        let (wb, nb) = wire(&b);
        let got: [Option<Result<Packet, Error>>; 2] = {
            let mut it = d.feed(&wb[..nb]);
            [it.next(), it.next()]
        };
        assert!(matches!(got[0], Some(Err(Error::TooLong { .. }))));
        assert_eq!(got[1], Some(Ok(b)));
        assert_eq!(d.stats().too_long, 1);
    }
}

#[cfg(test)]
mod pending_tests {
    use super::*;

    #[test]
    fn trailing_bytes_without_a_delimiter_are_pending() {
        let mut d = Decoder::new();
        assert_eq!(d.feed(&[0x00, 0x03]).count(), 0);
        assert_eq!(d.pending(), 1);
        assert!(!d.pending_too_long());
        d.reset();
        assert_eq!(d.pending(), 0);
        let long = [1u8; MAX_ENCODED + 5];
        assert_eq!(d.feed(&long).count(), 0);
        assert_eq!(d.pending(), MAX_ENCODED);
        assert!(d.pending_too_long());
    }
}

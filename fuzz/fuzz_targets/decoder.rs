//! Fuzz target: the no_std streaming decoder and single-frame decode on
//! arbitrary bytes, split into arbitrary chunks. Properties: no panic;
//! every accepted packet re-encodes to a frame that decodes to itself;
//! counters add up.
#![no_main]

use libfuzzer_sys::fuzz_target;
use shoal_link::{Decoder, MAX_WIRE, Packet};

fuzz_target!(|data: &[u8]| {
    let (split, bytes) = match data.split_first() {
        Some((s, rest)) => (*s as usize + 1, rest),
        None => return,
    };
    let mut d = Decoder::new();
    let mut accepted = 0u32;
    for chunk in bytes.chunks(split) {
        for r in d.feed(chunk) {
            if let Ok(p) = r {
                accepted += 1;
                let mut buf = [0u8; MAX_WIRE];
                let n = p.encode(&mut buf).expect("an accepted packet re-encodes");
                assert_eq!(Packet::decode_wire(&buf[..n]), Ok(p));
            }
        }
    }
    let s = d.stats();
    assert_eq!(s.frames, accepted);
    assert_eq!(s.bytes as usize, bytes.len());
    let _ = Packet::decode_wire(bytes);
});

//! Byte transports: a real serial port and an in-memory channel (std).
//!
//! The thesis's radio module (WAP300C, §2.1) is a transparent serial link, so a
//! transport only moves bytes; framing is the codec's job.

use std::collections::VecDeque;
use std::io::{Read, Write};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::Duration;

use crate::error::{Error, Result};
use crate::frame::{MAX_WIRE, Packet};

/// A duplex byte stream.
pub trait Transport: Send {
    /// Writes all bytes.
    fn write_all(&mut self, bytes: &[u8]) -> Result<()>;
    /// Reads what is available, waiting at most `timeout`; `Ok(0)` on time-out.
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize>;

    /// Encodes and writes one packet.
    fn send_packet(&mut self, packet: &Packet) -> Result<()> {
        let mut buf = [0u8; MAX_WIRE];
        let n = packet.encode(&mut buf)?;
        self.write_all(&buf[..n])
    }
}

impl<T: Transport + ?Sized> Transport for Box<T> {
    fn write_all(&mut self, bytes: &[u8]) -> Result<()> {
        (**self).write_all(bytes)
    }
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize> {
        (**self).read(buf, timeout)
    }
}

/// A serial port (`serialport`, built without libudev), 8N1.
pub struct SerialTransport {
    port: Box<dyn serialport::SerialPort>,
    timeout: Duration,
}

impl SerialTransport {
    /// Opens `path` at `baud` (8 data bits, no parity, 1 stop bit, no flow
    /// control) with a default read time-out.
    pub fn open(path: &str, baud: u32, timeout: Duration) -> Result<Self> {
        if baud == 0 {
            return Err(Error::Parameter("baud rate must be > 0".into()));
        }
        let port = serialport::new(path, baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(timeout)
            .open()?;
        Ok(SerialTransport { port, timeout })
    }

    /// Wraps an open port (e.g. one end of `serialport::TTYPort::pair()`).
    pub fn from_port(port: Box<dyn serialport::SerialPort>) -> Self {
        let timeout = port.timeout();
        SerialTransport { port, timeout }
    }

    /// The port's name, if any.
    pub fn name(&self) -> Option<String> {
        self.port.name()
    }
}

impl Transport for SerialTransport {
    fn write_all(&mut self, bytes: &[u8]) -> Result<()> {
        self.port.write_all(bytes)?;
        self.port.flush()?;
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize> {
        if timeout != self.timeout {
            self.port.set_timeout(timeout)?;
            self.timeout = timeout;
        }
        match self.port.read(buf) {
            Ok(n) => Ok(n),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(0),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(0),
            Err(e) => Err(e.into()),
        }
    }
}

/// One end of an in-memory duplex channel; see [`memory_pair`].
pub struct MemoryTransport {
    tx: Sender<Vec<u8>>,
    rx: Receiver<Vec<u8>>,
    pending: VecDeque<u8>,
}

/// Two connected in-memory ends: bytes written to one are read from the other.
/// When one end is dropped, the other's reads fail with `BrokenPipe` once drained.
pub fn memory_pair() -> (MemoryTransport, MemoryTransport) {
    let (a_tx, b_rx) = channel();
    let (b_tx, a_rx) = channel();
    (
        MemoryTransport {
            tx: a_tx,
            rx: a_rx,
            pending: VecDeque::new(),
        },
        MemoryTransport {
            tx: b_tx,
            rx: b_rx,
            pending: VecDeque::new(),
        },
    )
}

impl Transport for MemoryTransport {
    fn write_all(&mut self, bytes: &[u8]) -> Result<()> {
        self.tx.send(bytes.to_vec()).map_err(|_| Error::Io {
            kind: std::io::ErrorKind::BrokenPipe,
            message: "the other end of the memory channel is closed".into(),
        })
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize> {
        if self.pending.is_empty() {
            match self.rx.recv_timeout(timeout) {
                Ok(v) => self.pending.extend(v),
                Err(RecvTimeoutError::Timeout) => return Ok(0),
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(Error::Io {
                        kind: std::io::ErrorKind::BrokenPipe,
                        message: "the other end of the memory channel is closed".into(),
                    });
                }
            }
        }
        while let Ok(v) = self.rx.try_recv() {
            self.pending.extend(v);
        }
        let n = buf.len().min(self.pending.len());
        for (b, p) in buf.iter_mut().zip(self.pending.drain(..n)) {
            *b = p;
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decoder::Decoder;
    use crate::message::Message;

    #[test]
    fn memory_channel_carries_packets_and_reports_closure() {
        let (mut a, mut b) = memory_pair();
        let p = Packet::new(1, 2, 3, Message::Stop);
        a.send_packet(&p).unwrap();
        let mut buf = [0u8; 64];
        let n = b.read(&mut buf, Duration::from_secs(5)).unwrap();
        let mut d = Decoder::new();
        let got: Vec<_> = d.feed(&buf[..n]).collect();
        assert_eq!(got, vec![Ok(p)]);
        assert_eq!(b.read(&mut buf, Duration::from_millis(1)).unwrap(), 0);
        drop(a);
        assert!(b.read(&mut buf, Duration::from_millis(1)).is_err());
    }
}

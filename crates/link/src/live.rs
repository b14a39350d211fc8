//! Live view: the Foxglove WebSocket server that `--live [ADDR]` starts
//! (issue 13, docs/foxglove.md).
//!
//! A run logs its channels into a [`foxglove::Context`]; the MCAP writer and
//! this server are two sinks of that context, so Foxglove sees the same
//! channels, schemas and messages live as in the log. The server advertises
//! the `time` capability: [`LiveServer::broadcast_time`] tells the app the
//! run's clock (simulated time in the simulator), so a live view of a run
//! faster or slower than real time shows it at its own time.
//!
//! ```
//! use shoal_link::live::LiveAddr;
//! let a: LiveAddr = "0.0.0.0:9000".parse().unwrap();
//! assert_eq!((a.host(), a.port()), ("0.0.0.0", 9000));
//! assert_eq!("9001".parse::<LiveAddr>().unwrap().to_string(), "127.0.0.1:9001");
//! assert!("localhost:99999".parse::<LiveAddr>().is_err());
//! ```

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use foxglove::Context;
use foxglove::websocket::Capability;
use foxglove::{WebSocketServer, WebSocketServerHandle};

/// Foxglove's default WebSocket port.
pub const DEFAULT_PORT: u16 = 8765;
/// The default address: loopback only (a run is not served to the network
/// unless the user asks, e.g. `--live 0.0.0.0:8765`).
pub const DEFAULT_HOST: &str = "127.0.0.1";
/// How many messages a slow client may fall behind before the oldest are
/// dropped (the SDK's per-client queue).
pub const BACKLOG: usize = 4096;

/// Why a live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The address is not `PORT`, `HOST:PORT` or `HOST`.
    #[error("--live {0:?}: use PORT, HOST:PORT or HOST (default {DEFAULT_HOST}:{DEFAULT_PORT})")]
    Address(String),
    /// The server could not bind or start.
    #[error("--live {addr}: {message}")]
    Start {
        /// The address asked for.
        addr: LiveAddr,
        /// The SDK's reason.
        message: String,
    },
}

/// Where the live view listens: a host (name or IP) and a TCP port
/// (0: any free port, see [`LiveServer::port`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LiveAddr {
    host: String,
    port: u16,
}

impl Default for LiveAddr {
    fn default() -> Self {
        Self {
            host: DEFAULT_HOST.into(),
            port: DEFAULT_PORT,
        }
    }
}

impl LiveAddr {
    /// Host and port.
    pub fn new(host: impl Into<String>, port: u16) -> Result<Self, LiveError> {
        let host = host.into();
        if host.is_empty() || host.chars().any(|c| c.is_whitespace() || c == '/') {
            return Err(LiveError::Address(format!("{host}:{port}")));
        }
        Ok(Self { host, port })
    }
    /// The host.
    pub fn host(&self) -> &str {
        &self.host
    }
    /// The port.
    pub fn port(&self) -> u16 {
        self.port
    }
}

impl fmt::Display for LiveAddr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.host.contains(':') {
            write!(f, "[{}]:{}", self.host, self.port)
        } else {
            write!(f, "{}:{}", self.host, self.port)
        }
    }
}

impl FromStr for LiveAddr {
    type Err = LiveError;
    fn from_str(s: &str) -> Result<Self, LiveError> {
        let bad = || LiveError::Address(s.to_string());
        let s = s.trim();
        if s.is_empty() {
            return Err(bad());
        }
        if let Ok(port) = s.parse::<u16>() {
            return Self::new(DEFAULT_HOST, port);
        }
        if s.chars().all(|c| c.is_ascii_digit()) {
            return Err(bad());
        }
        // [v6]:port, host:port, or a bare host.
        let (host, port) = if let Some(rest) = s.strip_prefix('[') {
            let (h, p) = rest.split_once(']').ok_or_else(bad)?;
            match p.strip_prefix(':') {
                Some(p) => (h, p.parse::<u16>().map_err(|_| bad())?),
                None if p.is_empty() => (h, DEFAULT_PORT),
                None => return Err(bad()),
            }
        } else {
            match s.rsplit_once(':') {
                Some((h, p)) if !h.contains(':') => (h, p.parse::<u16>().map_err(|_| bad())?),
                Some(_) => (s, DEFAULT_PORT), // a bare IPv6 address
                None => (s, DEFAULT_PORT),
            }
        };
        Self::new(host, port).map_err(|_| bad())
    }
}

/// A running Foxglove WebSocket server on a context's channels.
pub struct LiveServer {
    handle: WebSocketServerHandle,
}

impl LiveServer {
    /// Serves every channel of `ctx` (present and future) at `addr`; `name`
    /// is what Foxglove shows as the server's name.
    pub fn start(ctx: &Arc<Context>, addr: &LiveAddr, name: &str) -> Result<Self, LiveError> {
        let handle = WebSocketServer::new()
            .name(name)
            .bind(addr.host.clone(), addr.port)
            .context(ctx)
            .capabilities([Capability::Time])
            .message_backlog_size(BACKLOG)
            .start_blocking()
            .map_err(|e| LiveError::Start {
                addr: addr.clone(),
                message: e.to_string(),
            })?;
        Ok(Self { handle })
    }

    /// The port it listens on (the one chosen when asked for port 0).
    pub fn port(&self) -> u16 {
        self.handle.port()
    }

    /// How many clients are connected.
    pub fn clients(&self) -> usize {
        self.handle.client_count()
    }

    /// Tells the clients the run's clock (ns), the time Foxglove shows.
    pub fn broadcast_time(&self, t_ns: u64) {
        self.handle.broadcast_time(t_ns);
    }

    /// Closes the connections and stops the server; returns when stopped.
    pub fn stop(self) {
        self.handle.stop().wait_blocking();
    }
}

//! An I²C bus over a Unix socket: the device emulator serves its BMP180 chip model on one, and
//! the barometer's driver reaches it through the same `embedded-hal` trait as `/dev/i2c-N`.
//!
//! One request per I²C operation: `[address, op, len_lo, len_hi, bytes…]` (op 0: write the
//! bytes, 1: read `len` bytes); the answer is `[status]` (0 acknowledged, 1 not) followed, for
//! a read, by the bytes.

use embedded_hal::i2c::{ErrorKind, ErrorType, I2c, NoAcknowledgeSource, Operation};
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// The client's error: the bus's kind, and the socket's own failure when there was one.
pub struct LinkError {
    pub kind: ErrorKind,
    pub io: Option<std::io::Error>,
}

/// As the drivers' errors show it: what went wrong, in words.
impl std::fmt::Debug for LinkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.io {
            Some(e) => write!(f, "the bus's socket: {e}"),
            None => write!(f, "{}", self.kind),
        }
    }
}

impl embedded_hal::i2c::Error for LinkError {
    fn kind(&self) -> ErrorKind {
        self.kind
    }
}

pub struct SocketI2c {
    pub path: PathBuf,
    stream: UnixStream,
}

impl SocketI2c {
    pub fn connect(path: &Path) -> std::io::Result<Self> {
        let stream = UnixStream::connect(path)?;
        stream.set_read_timeout(Some(std::time::Duration::from_secs(1)))?;
        Ok(Self { path: path.to_path_buf(), stream })
    }

    fn op(&mut self, address: u8, op: &mut Operation<'_>) -> Result<(), LinkError> {
        let io = |e: std::io::Error| LinkError { kind: ErrorKind::Other, io: Some(e) };
        let mut req = vec![address];
        match op {
            Operation::Write(bytes) => {
                let n = u16::try_from(bytes.len()).unwrap_or(u16::MAX);
                req.push(0);
                req.extend_from_slice(&n.to_le_bytes());
                req.extend_from_slice(&bytes[..usize::from(n)]);
            }
            Operation::Read(buf) => {
                let n = u16::try_from(buf.len()).unwrap_or(u16::MAX);
                req.push(1);
                req.extend_from_slice(&n.to_le_bytes());
            }
        }
        self.stream.write_all(&req).map_err(io)?;
        let mut status = [0u8];
        self.stream.read_exact(&mut status).map_err(io)?;
        if status[0] != 0 {
            return Err(LinkError { kind: ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address), io: None });
        }
        if let Operation::Read(buf) = op {
            let n = buf.len().min(usize::from(u16::MAX));
            self.stream.read_exact(&mut buf[..n]).map_err(io)?;
        }
        Ok(())
    }
}

impl ErrorType for SocketI2c {
    type Error = LinkError;
}

impl I2c for SocketI2c {
    fn transaction(&mut self, address: u8, operations: &mut [Operation<'_>]) -> Result<(), Self::Error> {
        for op in operations {
            self.op(address, op)?;
        }
        Ok(())
    }
}

/// Serve `bus` to whoever connects to `listener`, one client at a time, until `stop` says so
/// (checked between clients and every second while one is connected).
pub fn serve<B: I2c + Send>(listener: &UnixListener, bus: &Arc<Mutex<B>>, stop: &dyn Fn() -> bool) {
    for conn in listener.incoming() {
        if stop() {
            return;
        }
        let Ok(mut s) = conn else { continue };
        let _ = s.set_read_timeout(Some(std::time::Duration::from_secs(1)));
        loop {
            if stop() {
                return;
            }
            let mut head = [0u8; 4];
            match s.read_exact(&mut head) {
                Ok(()) => {}
                Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => continue,
                Err(_) => break,
            }
            let n = usize::from(u16::from_le_bytes([head[2], head[3]]));
            let mut data = vec![0u8; n];
            let result = if head[1] == 0 {
                if s.read_exact(&mut data).is_err() {
                    break;
                }
                bus.lock().map_err(|_| ()).and_then(|mut b| b.write(head[0], &data).map_err(|_| ()))
            } else {
                bus.lock().map_err(|_| ()).and_then(|mut b| b.read(head[0], &mut data).map_err(|_| ()))
            };
            let mut reply = vec![u8::from(result.is_err())];
            if head[1] == 1 && result.is_ok() {
                reply.extend_from_slice(&data);
            }
            if s.write_all(&reply).is_err() {
                break;
            }
        }
    }
}

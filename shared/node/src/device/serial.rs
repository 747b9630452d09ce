//! A serial line (a USB-serial adapter, a receiver's CDC-ACM port, a pseudo-terminal): raw
//! 8N1 at the configured baud rate, read with a timeout.

use super::{DeviceError, SILENT_AFTER};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

pub struct Serial {
    path: PathBuf,
    port: Box<dyn serialport::SerialPort>,
    buf: Vec<u8>,
    /// when the line last carried anything
    heard: Instant,
}

impl Serial {
    pub fn open(path: &Path, baud: u32) -> Result<Self, DeviceError> {
        let port =
            serialport::new(path.to_string_lossy(), baud).timeout(Duration::from_millis(100)).open().map_err(|e| {
                DeviceError::Device { path: path.display().to_string(), message: format!("cannot open: {e}") }
            })?;
        // what the line queued before we opened it is old news (a replugged device's backlog)
        let _ = port.clear(serialport::ClearBuffer::Input);
        Ok(Self { path: path.to_path_buf(), port, buf: vec![0; 4096], heard: Instant::now() })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Bytes that arrive within `timeout` (none: an empty slice). A closed or failing line, or
    /// one silent for [`SILENT_AFTER`], is an error.
    pub fn read(&mut self, timeout: Duration) -> Result<&[u8], DeviceError> {
        let n = self.read_some(timeout)?;
        if n == 0 {
            if self.heard.elapsed() > SILENT_AFTER {
                let secs = self.heard.elapsed().as_secs_f64();
                return Err(DeviceError::Silent { path: self.path.display().to_string(), secs });
            }
        } else {
            self.heard = Instant::now();
        }
        Ok(&self.buf[..n])
    }

    fn read_some(&mut self, timeout: Duration) -> Result<usize, DeviceError> {
        if let Err(e) = self.port.set_timeout(timeout.max(Duration::from_millis(1))) {
            return Err(DeviceError::Device { path: self.path.display().to_string(), message: format!("{e}") });
        }
        match self.port.read(&mut self.buf) {
            // a pseudo-terminal whose other side closed reads 0 (or EIO): the device is gone
            Ok(0) => Err(DeviceError::Device { path: self.path.display().to_string(), message: "closed".into() }),
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted | std::io::ErrorKind::WouldBlock
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(DeviceError::io(&self.path, "read")(e)),
        }
    }

    pub fn write(&mut self, bytes: &[u8]) -> Result<(), DeviceError> {
        self.port.write_all(bytes).map_err(DeviceError::io(&self.path, "write"))
    }
}

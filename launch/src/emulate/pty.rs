//! A serial device's end of a pseudo-terminal: the emulator writes the device's bytes into
//! the master; the driver opens the slave (through a symbolic link, as `/dev/serial/by-id/…`
//! is one) as it would a USB-serial port. Unplugging closes both ends: the driver's reads fail
//! as on a pulled cable, and the link is gone until the device is plugged in again.

use anyhow::{Context, Result, bail};
use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{FromRawFd, OwnedFd};
use std::path::{Path, PathBuf};

pub struct Pty {
    master: File,
    /// held open so the line stays up while the driver re-opens it; raw, so the line
    /// discipline passes every byte through unchanged
    _slave: OwnedFd,
    pub slave_path: PathBuf,
    link: PathBuf,
    /// bytes dropped because the driver did not read them (a UART FIFO overflowing)
    pub overflowed: u64,
}

impl Pty {
    /// A new pseudo-terminal, linked from `link`.
    pub fn open(link: &Path) -> Result<Self> {
        let (mut m, mut s) = (-1, -1);
        // SAFETY: openpty writes two descriptors it opened into our variables
        let rc = unsafe { libc::openpty(&mut m, &mut s, std::ptr::null_mut(), std::ptr::null(), std::ptr::null()) };
        if rc != 0 {
            bail!("cannot open a pseudo-terminal: {}", std::io::Error::last_os_error());
        }
        // SAFETY: both are fresh descriptors we own from here on
        let (master, slave) = unsafe { (File::from_raw_fd(m), OwnedFd::from_raw_fd(s)) };
        // SAFETY: termios calls on the descriptor we own, with a struct we own
        unsafe {
            let mut t: libc::termios = std::mem::zeroed();
            if libc::tcgetattr(s, &mut t) == 0 {
                libc::cfmakeraw(&mut t);
                libc::tcsetattr(s, libc::TCSANOW, &t);
            }
            let flags = libc::fcntl(m, libc::F_GETFL);
            libc::fcntl(m, libc::F_SETFL, flags | libc::O_NONBLOCK);
        }
        let mut name = [0 as libc::c_char; 128];
        // SAFETY: ptsname_r writes at most name.len() bytes, NUL-terminated
        let rc = unsafe { libc::ptsname_r(m, name.as_mut_ptr(), name.len()) };
        if rc != 0 {
            bail!("cannot name the pseudo-terminal: {}", std::io::Error::from_raw_os_error(rc));
        }
        // SAFETY: NUL-terminated by ptsname_r
        let slave_path =
            PathBuf::from(unsafe { std::ffi::CStr::from_ptr(name.as_ptr()) }.to_string_lossy().into_owned());
        let _ = std::fs::remove_file(link);
        std::os::unix::fs::symlink(&slave_path, link).with_context(|| format!("cannot link {}", link.display()))?;
        Ok(Self { master, _slave: slave, slave_path, link: link.to_path_buf(), overflowed: 0 })
    }

    /// Send bytes to the driver; what the line cannot take now is dropped and counted.
    pub fn send(&mut self, bytes: &[u8]) {
        match self.master.write(bytes) {
            Ok(n) => self.overflowed += (bytes.len() - n) as u64,
            Err(_) => self.overflowed += bytes.len() as u64,
        }
    }

    /// What the driver wrote (configuration messages), if anything.
    pub fn received(&mut self) -> Vec<u8> {
        let mut buf = [0u8; 1024];
        match self.master.read(&mut buf) {
            Ok(n) => buf[..n].to_vec(),
            Err(_) => Vec::new(),
        }
    }
}

impl Drop for Pty {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.link);
    }
}

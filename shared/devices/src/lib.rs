//! The sensors' wire protocols and chips, free of I/O and IPC: bytes in, typed readings and
//! counted defects out. The driver processes' device sources (`strapnav-node`) read the bytes
//! from serial ports, I²C buses and IIO character devices; the device emulator writes them.
//!
//! Every decoder here takes any bytes: garbage, truncated frames, bad checksums and unknown
//! messages are skipped, resynchronised on and counted by kind ([`Defects`]), never a panic or
//! a stop.

pub mod bmp180;
pub mod bmp280;
pub mod defects;
pub mod gnss;
pub mod iio;
mod line;
pub mod nmea;
pub mod tcm2;
pub mod ubx;

pub use defects::{Defect, Defects};
pub use gnss::GnssFix;

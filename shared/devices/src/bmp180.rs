//! Bosch BMP180 barometer (datasheet BST-BMP180-DS000-09, §3): its integer compensation, a
//! driver over any `embedded-hal` 1.0 I²C bus, and a register-level model of the chip behind
//! the same trait (for tests and the device emulator).

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::{ErrorKind, ErrorType, I2c, NoAcknowledgeSource, Operation};

/// The chip's 7-bit I²C address.
pub const ADDRESS: u8 = 0x77;
pub const REG_CALIBRATION: u8 = 0xAA;
pub const REG_CHIP_ID: u8 = 0xD0;
pub const REG_SOFT_RESET: u8 = 0xE0;
pub const REG_CONTROL: u8 = 0xF4;
pub const REG_OUT: u8 = 0xF6;
pub const CHIP_ID: u8 = 0x55;
pub const CMD_TEMPERATURE: u8 = 0x2E;
pub const CMD_PRESSURE: u8 = 0x34;
pub const CMD_RESET: u8 = 0xB6;
/// the control register's start-of-conversion bit (set while converting)
pub const SCO: u8 = 1 << 5;

/// The factory calibration (EEPROM 0xAA..0xBF, big-endian words).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Calibration {
    pub ac1: i16,
    pub ac2: i16,
    pub ac3: i16,
    pub ac4: u16,
    pub ac5: u16,
    pub ac6: u16,
    pub b1: i16,
    pub b2: i16,
    pub mb: i16,
    pub mc: i16,
    pub md: i16,
}

impl Calibration {
    /// The datasheet's worked example (§3.5).
    pub const DATASHEET: Calibration = Calibration {
        ac1: 408,
        ac2: -72,
        ac3: -14383,
        ac4: 32741,
        ac5: 32757,
        ac6: 23153,
        b1: 6190,
        b2: 4,
        mb: -32768,
        mc: -8711,
        md: 2868,
    };

    /// From the 22 EEPROM bytes. Every word 0x0000 or 0xFFFF is a failed read (datasheet
    /// §3.4: "none of the words has the value 0 or 0xFFFF").
    pub fn from_eeprom(b: &[u8; 22]) -> Result<Self, CompensationError> {
        let w = |k: usize| u16::from_be_bytes([b[2 * k], b[2 * k + 1]]);
        if let Some(k) = (0..11).find(|&k| w(k) == 0 || w(k) == 0xFFFF) {
            return Err(CompensationError::Eeprom { word: k, value: w(k) });
        }
        let s = |k: usize| w(k) as i16;
        Ok(Self {
            ac1: s(0),
            ac2: s(1),
            ac3: s(2),
            ac4: w(3),
            ac5: w(4),
            ac6: w(5),
            b1: s(6),
            b2: s(7),
            mb: s(8),
            mc: s(9),
            md: s(10),
        })
    }

    pub fn to_eeprom(&self) -> [u8; 22] {
        let words = [
            self.ac1 as u16,
            self.ac2 as u16,
            self.ac3 as u16,
            self.ac4,
            self.ac5,
            self.ac6,
            self.b1 as u16,
            self.b2 as u16,
            self.mb as u16,
            self.mc as u16,
            self.md as u16,
        ];
        let mut out = [0u8; 22];
        for (k, w) in words.iter().enumerate() {
            out[2 * k..2 * k + 2].copy_from_slice(&w.to_be_bytes());
        }
        out
    }

    /// B5 of the datasheet (the temperature term the pressure uses).
    fn b5(&self, ut: i32) -> Result<i64, CompensationError> {
        let x1 = ((i64::from(ut) - i64::from(self.ac6)) * i64::from(self.ac5)) >> 15;
        let d = x1 + i64::from(self.md);
        if d == 0 {
            return Err(CompensationError::Degenerate);
        }
        let x2 = (i64::from(self.mc) << 11) / d;
        Ok(x1 + x2)
    }

    /// Temperature (0.1 °C) from the uncompensated UT.
    pub fn temperature_dc(&self, ut: i32) -> Result<i32, CompensationError> {
        Ok(((self.b5(ut)? + 8) >> 4) as i32)
    }

    /// Pressure (Pa) from UT and the uncompensated UP at oversampling `oss` (0..=3), exactly as
    /// the datasheet's integer algorithm (its 32-bit unsigned steps included).
    pub fn pressure_pa(&self, ut: i32, up: i32, oss: u8) -> Result<i32, CompensationError> {
        if oss > 3 {
            return Err(CompensationError::Oversampling(oss));
        }
        let b6 = self.b5(ut)? - 4000;
        let x1 = (i64::from(self.b2) * ((b6 * b6) >> 12)) >> 11;
        let x2 = (i64::from(self.ac2) * b6) >> 11;
        let x3 = x1 + x2;
        let b3 = (((i64::from(self.ac1) * 4 + x3) << oss) + 2) / 4;
        let x1 = (i64::from(self.ac3) * b6) >> 13;
        let x2 = (i64::from(self.b1) * ((b6 * b6) >> 12)) >> 16;
        let x3 = ((x1 + x2) + 2) >> 2;
        let b4 = (u64::from(self.ac4) * ((x3 + 32768) as u64 & 0xFFFF_FFFF)) >> 15;
        let b4 = b4 as u32;
        if b4 == 0 {
            return Err(CompensationError::Degenerate);
        }
        let b7 = (up as u32).wrapping_sub(b3 as u32).wrapping_mul(50000u32 >> oss);
        let p = if b7 < 0x8000_0000 { (b7 * 2) / b4 } else { (b7 / b4) * 2 };
        let p = i64::from(p);
        let x1 = (p >> 8) * (p >> 8);
        let x1 = (x1 * 3038) >> 16;
        let x2 = (-7357 * p) >> 16;
        Ok((p + ((x1 + x2 + 3791) >> 4)) as i32)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum CompensationError {
    #[error("calibration word {word} reads {value:#06x}: the EEPROM read failed")]
    Eeprom { word: usize, value: u16 },
    #[error("calibration makes the compensation divide by zero")]
    Degenerate,
    #[error("oversampling {0} (0..=3)")]
    Oversampling(u8),
}

#[derive(Debug, thiserror::Error)]
pub enum Error<E: core::fmt::Debug> {
    #[error("I²C: {0:?}")]
    Bus(E),
    #[error("chip id {0:#04x} at register 0xD0, 0x55 expected (not a BMP180)")]
    ChipId(u8),
    #[error(transparent)]
    Compensation(#[from] CompensationError),
}

/// Conversion time (µs) of a pressure reading at oversampling `oss` (datasheet table 8).
pub fn pressure_conversion_us(oss: u8) -> u32 {
    [4_500, 7_500, 13_500, 25_500][usize::from(oss.min(3))]
}
pub const TEMPERATURE_CONVERSION_US: u32 = 4_500;

/// One compensated reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    pub pressure_pa: f64,
    pub temperature_c: f64,
}

/// The BMP180 on an I²C bus.
pub struct Bmp180<I> {
    i2c: I,
    address: u8,
    oss: u8,
    calibration: Calibration,
}

impl<I: I2c> Bmp180<I> {
    /// Check the chip id, read the calibration.
    pub fn new(mut i2c: I, address: u8, oss: u8) -> Result<Self, Error<I::Error>> {
        if oss > 3 {
            return Err(CompensationError::Oversampling(oss).into());
        }
        let mut id = [0u8];
        i2c.write_read(address, &[REG_CHIP_ID], &mut id).map_err(Error::Bus)?;
        if id[0] != CHIP_ID {
            return Err(Error::ChipId(id[0]));
        }
        let mut eeprom = [0u8; 22];
        i2c.write_read(address, &[REG_CALIBRATION], &mut eeprom).map_err(Error::Bus)?;
        let calibration = Calibration::from_eeprom(&eeprom)?;
        Ok(Self { i2c, address, oss, calibration })
    }

    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// Give the bus back.
    pub fn release(self) -> I {
        self.i2c
    }

    fn convert(
        &mut self,
        command: u8,
        wait_us: u32,
        n: usize,
        delay: &mut impl DelayNs,
    ) -> Result<u32, Error<I::Error>> {
        self.i2c.write(self.address, &[REG_CONTROL, command]).map_err(Error::Bus)?;
        delay.delay_us(wait_us);
        let mut out = [0u8; 3];
        self.i2c.write_read(self.address, &[REG_OUT], &mut out[..n]).map_err(Error::Bus)?;
        Ok(out[..n].iter().fold(0u32, |a, &b| (a << 8) | u32::from(b)))
    }

    /// The uncompensated temperature and pressure (UT, UP).
    pub fn read_raw(&mut self, delay: &mut impl DelayNs) -> Result<(i32, i32), Error<I::Error>> {
        let ut = self.convert(CMD_TEMPERATURE, TEMPERATURE_CONVERSION_US, 2, delay)? as i32;
        let up = self.convert(CMD_PRESSURE + (self.oss << 6), pressure_conversion_us(self.oss), 3, delay)?;
        Ok((ut, (up >> (8 - self.oss)) as i32))
    }

    /// A compensated reading.
    pub fn read(&mut self, delay: &mut impl DelayNs) -> Result<Measurement, Error<I::Error>> {
        let (ut, up) = self.read_raw(delay)?;
        let t = self.calibration.temperature_dc(ut)?;
        let p = self.calibration.pressure_pa(ut, up, self.oss)?;
        Ok(Measurement { pressure_pa: f64::from(p), temperature_c: f64::from(t) / 10.0 })
    }
}

/// The I²C error of the chip model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelError(pub ErrorKind);

impl embedded_hal::i2c::Error for ModelError {
    fn kind(&self) -> ErrorKind {
        self.0
    }
}

/// A register-level BMP180: EEPROM, chip id, control and output registers. Conversions finish
/// at once; the conditions it measures are set with [`ChipModel::set_raw`] or
/// [`ChipModel::set_conditions`]. Unplugged, it acknowledges nothing.
#[derive(Debug, Clone)]
pub struct ChipModel {
    pub calibration: Calibration,
    pub unplugged: bool,
    ut: i32,
    /// UP at 19 bits (oss 3): the output registers hold it as the chip does
    up19: u32,
    pointer: u8,
    control: u8,
    out: [u8; 3],
}

impl ChipModel {
    /// A chip in the standard atmosphere at sea level (15 °C, 101 325 Pa) until told otherwise.
    pub fn new(calibration: Calibration) -> Self {
        let mut chip = Self { calibration, unplugged: false, ut: 0, up19: 0, pointer: 0, control: 0, out: [0; 3] };
        chip.set_conditions(15.0, 101_325.0);
        chip
    }

    /// The raw conversions the chip will report (UP at oversampling `oss`).
    pub fn set_raw(&mut self, ut: i32, up: i32, oss: u8) {
        self.ut = ut;
        self.up19 = (up.max(0) as u32) << (3 - oss.min(3));
    }

    /// The raw values whose compensation gives `temperature_c` and `pressure_pa` (to the chip's
    /// resolution, 0.1 °C and about 1 Pa).
    pub fn set_conditions(&mut self, temperature_c: f64, pressure_pa: f64) {
        let cal = self.calibration;
        let t_dc = (temperature_c * 10.0).round() as i64;
        let ut = bisect(0, 65_535, |ut| cal.temperature_dc(ut as i32).map_or(i64::MAX, i64::from) >= t_dc);
        let p = pressure_pa.round() as i64;
        let up =
            bisect(0, (1 << 19) - 1, |up| cal.pressure_pa(ut as i32, up as i32, 3).map_or(i64::MAX, i64::from) >= p);
        self.ut = ut as i32;
        self.up19 = up as u32;
    }

    fn register(&self, reg: u8) -> u8 {
        match reg {
            0xAA..=0xBF => self.calibration.to_eeprom()[usize::from(reg - 0xAA)],
            REG_CHIP_ID => CHIP_ID,
            REG_CONTROL => self.control,
            0xF6..=0xF8 => self.out[usize::from(reg - 0xF6)],
            _ => 0,
        }
    }

    fn write_register(&mut self, reg: u8, v: u8) {
        match reg {
            REG_CONTROL => {
                if v == CMD_TEMPERATURE {
                    self.out = [(self.ut >> 8) as u8, self.ut as u8, 0];
                } else if v & 0x3F == CMD_PRESSURE {
                    let oss = v >> 6;
                    let up = (self.up19 >> (3 - oss)) << (8 - oss);
                    self.out = [(up >> 16) as u8, (up >> 8) as u8, up as u8];
                }
                // finished at once: the start-of-conversion bit reads 0
                self.control = v & !SCO;
            }
            REG_SOFT_RESET if v == CMD_RESET => {
                self.control = 0;
                self.out = [0; 3];
            }
            _ => {}
        }
    }
}

/// The smallest `k` in `lo..=hi` with `ok(k)` (`ok` monotonic), `hi` if none.
pub(crate) fn bisect(mut lo: i64, mut hi: i64, ok: impl Fn(i64) -> bool) -> i64 {
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if ok(mid) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    lo
}

impl ErrorType for ChipModel {
    type Error = ModelError;
}

impl I2c for ChipModel {
    fn transaction(&mut self, address: u8, operations: &mut [Operation<'_>]) -> Result<(), Self::Error> {
        if self.unplugged || address != ADDRESS {
            return Err(ModelError(ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address)));
        }
        for op in operations {
            match op {
                Operation::Write(bytes) => {
                    if let Some((&reg, data)) = bytes.split_first() {
                        self.pointer = reg;
                        for &v in data {
                            self.write_register(self.pointer, v);
                            self.pointer = self.pointer.wrapping_add(1);
                        }
                    }
                }
                Operation::Read(buf) => {
                    for b in buf.iter_mut() {
                        *b = self.register(self.pointer);
                        self.pointer = self.pointer.wrapping_add(1);
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct NoDelay;
    impl DelayNs for NoDelay {
        fn delay_ns(&mut self, _ns: u32) {}
    }

    /// The datasheet's worked example: UT = 27898, UP = 23843 at oss 0 → 15.0 °C, 69 964 Pa.
    #[test]
    fn the_datasheet_example() {
        let c = Calibration::DATASHEET;
        assert_eq!(c.temperature_dc(27898), Ok(150));
        assert_eq!(c.pressure_pa(27898, 23843, 0), Ok(69964));
        // through the driver, over the bus, from the chip model's registers
        let mut chip = ChipModel::new(c);
        chip.set_raw(27898, 23843, 0);
        let mut bmp = Bmp180::new(chip, ADDRESS, 0).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(bmp.calibration(), &c);
        let m = bmp.read(&mut NoDelay).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((m.temperature_c, m.pressure_pa), (15.0, 69964.0));
    }

    #[test]
    fn the_model_reports_the_conditions_it_is_given() {
        for oss in 0..=3 {
            let mut chip = ChipModel::new(Calibration::DATASHEET);
            chip.set_conditions(21.7, 100_912.0);
            let mut bmp = Bmp180::new(chip, ADDRESS, oss).unwrap_or_else(|e| panic!("{e}"));
            let m = bmp.read(&mut NoDelay).unwrap_or_else(|e| panic!("{e}"));
            let tol = [9.0, 5.0, 3.0, 1.5][usize::from(oss)];
            assert!((m.temperature_c - 21.7).abs() < 0.051, "oss {oss}: {m:?}");
            assert!((m.pressure_pa - 100_912.0).abs() <= tol, "oss {oss}: {m:?}");
        }
    }

    #[test]
    fn a_missing_or_wrong_chip_is_an_error() {
        let mut chip = ChipModel::new(Calibration::DATASHEET);
        chip.unplugged = true;
        assert!(matches!(Bmp180::new(chip, ADDRESS, 0), Err(Error::Bus(_))));
        let chip = ChipModel::new(Calibration::DATASHEET);
        assert!(matches!(Bmp180::new(chip, 0x76, 0), Err(Error::Bus(_))));
        let mut eeprom = Calibration::DATASHEET.to_eeprom();
        eeprom[6] = 0xFF;
        eeprom[7] = 0xFF;
        assert_eq!(Calibration::from_eeprom(&eeprom), Err(CompensationError::Eeprom { word: 3, value: 0xFFFF }));
    }
}

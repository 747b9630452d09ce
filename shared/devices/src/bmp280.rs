//! Bosch BMP280 barometer (datasheet BST-BMP280-DS001, §3.11, §4): the BMP180's successor. Its
//! integer compensation (the 64-bit pressure path), a forced-mode driver over `embedded-hal`
//! I²C, and a register-level model of the chip behind the same trait.

use crate::bmp180::{Measurement, ModelError, bisect};
use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::{ErrorKind, ErrorType, I2c, NoAcknowledgeSource, Operation};

/// The chip's 7-bit address with SDO low (0x77 with SDO high).
pub const ADDRESS: u8 = 0x76;
pub const REG_CALIBRATION: u8 = 0x88;
pub const REG_CHIP_ID: u8 = 0xD0;
pub const REG_RESET: u8 = 0xE0;
pub const REG_STATUS: u8 = 0xF3;
pub const REG_CTRL_MEAS: u8 = 0xF4;
pub const REG_CONFIG: u8 = 0xF5;
pub const REG_DATA: u8 = 0xF7;
pub const CHIP_ID: u8 = 0x58;
const FORCED: u8 = 0b01;

/// The factory trimming parameters (0x88..0x9F, little-endian words).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Calibration {
    pub t1: u16,
    pub t2: i16,
    pub t3: i16,
    pub p1: u16,
    pub p: [i16; 8],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum CompensationError {
    #[error("calibration dig_P1 is 0 (a failed EEPROM read): the compensation divides by it")]
    Degenerate,
    #[error("oversampling ×{0}: 1, 2, 4, 8 or 16")]
    Oversampling(u8),
}

impl Calibration {
    /// The datasheet's worked example (§3.11.3).
    pub const DATASHEET: Calibration = Calibration {
        t1: 27504,
        t2: 26435,
        t3: -1000,
        p1: 36477,
        p: [-10685, 3024, 2855, 140, -7, 15500, -14600, 6000],
    };

    pub fn from_bytes(b: &[u8; 24]) -> Self {
        let u = |k: usize| u16::from_le_bytes([b[2 * k], b[2 * k + 1]]);
        let s = |k: usize| u(k) as i16;
        Self { t1: u(0), t2: s(1), t3: s(2), p1: u(3), p: std::array::from_fn(|k| s(4 + k)) }
    }

    pub fn to_bytes(&self) -> [u8; 24] {
        let mut words = vec![self.t1, self.t2 as u16, self.t3 as u16, self.p1];
        words.extend(self.p.iter().map(|&x| x as u16));
        let mut out = [0u8; 24];
        for (k, w) in words.iter().enumerate() {
            out[2 * k..2 * k + 2].copy_from_slice(&w.to_le_bytes());
        }
        out
    }

    /// t_fine from the 20-bit raw temperature.
    fn t_fine(&self, adc_t: i32) -> i64 {
        let adc = i64::from(adc_t);
        let (t1, t2, t3) = (i64::from(self.t1), i64::from(self.t2), i64::from(self.t3));
        let var1 = (((adc >> 3) - (t1 << 1)) * t2) >> 11;
        let d = (adc >> 4) - t1;
        let var2 = (((d * d) >> 12) * t3) >> 14;
        var1 + var2
    }

    /// Temperature (0.01 °C).
    pub fn temperature_cdc(&self, adc_t: i32) -> i32 {
        ((self.t_fine(adc_t) * 5 + 128) >> 8) as i32
    }

    /// Pressure (Pa, Q24.8: 1/256 Pa) by the datasheet's 64-bit integer path (here in 128
    /// bits, so no calibration a read can produce overflows).
    pub fn pressure_q24_8(&self, adc_t: i32, adc_p: i32) -> Result<u32, CompensationError> {
        let p = |k: usize| i128::from(self.p[k - 2]);
        let var1 = i128::from(self.t_fine(adc_t)) - 128_000;
        let var2 = var1 * var1 * p(6);
        let var2 = var2 + ((var1 * p(5)) << 17);
        let var2 = var2 + (p(4) << 35);
        let var1 = ((var1 * var1 * p(3)) >> 8) + ((var1 * p(2)) << 12);
        let var1 = (((1i128 << 47) + var1) * i128::from(self.p1)) >> 33;
        if var1 == 0 {
            return Err(CompensationError::Degenerate);
        }
        let pr = 1_048_576 - i128::from(adc_p);
        let pr = (((pr << 31) - var2) * 3125) / var1;
        let var1 = (p(9) * (pr >> 13) * (pr >> 13)) >> 25;
        let var2 = (p(8) * pr) >> 19;
        let pr = ((pr + var1 + var2) >> 8) + (p(7) << 4);
        Ok(pr.clamp(0, i128::from(u32::MAX)) as u32)
    }
}

/// osrs code (1..=5) of an oversampling ×1..×16.
fn osrs(oversampling: u8) -> Result<u8, CompensationError> {
    match oversampling {
        1 => Ok(1),
        2 => Ok(2),
        4 => Ok(3),
        8 => Ok(4),
        16 => Ok(5),
        x => Err(CompensationError::Oversampling(x)),
    }
}

#[derive(Debug, thiserror::Error)]
pub enum Error<E: core::fmt::Debug> {
    #[error("I²C: {0:?}")]
    Bus(E),
    #[error("chip id {0:#04x} at register 0xD0, 0x58 expected (not a BMP280)")]
    ChipId(u8),
    #[error(transparent)]
    Compensation(#[from] CompensationError),
}

/// The BMP280 on an I²C bus, measuring in forced mode (one conversion per reading).
pub struct Bmp280<I> {
    i2c: I,
    address: u8,
    /// ctrl_meas: temperature ×1 (enough for the compensation), pressure as asked, forced
    ctrl: u8,
    /// the datasheet's maximum measurement time (µs)
    wait_us: u32,
    calibration: Calibration,
}

impl<I: I2c> Bmp280<I> {
    /// Check the chip id, read the trimming parameters; `oversampling` of the pressure
    /// (×1, 2, 4, 8, 16).
    pub fn new(mut i2c: I, address: u8, oversampling: u8) -> Result<Self, Error<I::Error>> {
        let op = osrs(oversampling)?;
        let mut id = [0u8];
        i2c.write_read(address, &[REG_CHIP_ID], &mut id).map_err(Error::Bus)?;
        if id[0] != CHIP_ID {
            return Err(Error::ChipId(id[0]));
        }
        let mut cal = [0u8; 24];
        i2c.write_read(address, &[REG_CALIBRATION], &mut cal).map_err(Error::Bus)?;
        let calibration = Calibration::from_bytes(&cal);
        if calibration.p1 == 0 {
            return Err(CompensationError::Degenerate.into());
        }
        // no IIR filter: the navigation filter does the smoothing
        i2c.write(address, &[REG_CONFIG, 0]).map_err(Error::Bus)?;
        let wait_us = 1250 + 2300 + 2300 * u32::from(oversampling) + 575;
        Ok(Self { i2c, address, ctrl: (1 << 5) | (op << 2) | FORCED, wait_us, calibration })
    }

    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// The raw 20-bit temperature and pressure of one forced conversion.
    pub fn read_raw(&mut self, delay: &mut impl DelayNs) -> Result<(i32, i32), Error<I::Error>> {
        self.i2c.write(self.address, &[REG_CTRL_MEAS, self.ctrl]).map_err(Error::Bus)?;
        delay.delay_us(self.wait_us);
        let mut d = [0u8; 6];
        self.i2c.write_read(self.address, &[REG_DATA], &mut d).map_err(Error::Bus)?;
        let raw = |k: usize| (i32::from(d[k]) << 12) | (i32::from(d[k + 1]) << 4) | (i32::from(d[k + 2]) >> 4);
        Ok((raw(3), raw(0)))
    }

    pub fn read(&mut self, delay: &mut impl DelayNs) -> Result<Measurement, Error<I::Error>> {
        let (adc_t, adc_p) = self.read_raw(delay)?;
        let p = self.calibration.pressure_q24_8(adc_t, adc_p)?;
        Ok(Measurement {
            pressure_pa: f64::from(p) / 256.0,
            temperature_c: f64::from(self.calibration.temperature_cdc(adc_t)) / 100.0,
        })
    }
}

/// A register-level BMP280: trimming parameters, chip id, ctrl_meas, the data registers. A
/// forced conversion finishes at once.
#[derive(Debug, Clone)]
pub struct ChipModel {
    pub calibration: Calibration,
    pub unplugged: bool,
    adc_t: i32,
    adc_p: i32,
    pointer: u8,
    regs: [u8; 256],
}

impl ChipModel {
    /// In the standard atmosphere at sea level until told otherwise.
    pub fn new(calibration: Calibration) -> Self {
        let mut chip = Self { calibration, unplugged: false, adc_t: 0, adc_p: 0, pointer: 0, regs: [0; 256] };
        chip.regs[usize::from(REG_CHIP_ID)] = CHIP_ID;
        let cal = calibration.to_bytes();
        chip.regs[usize::from(REG_CALIBRATION)..usize::from(REG_CALIBRATION) + 24].copy_from_slice(&cal);
        chip.set_conditions(15.0, 101_325.0);
        chip
    }

    pub fn set_raw(&mut self, adc_t: i32, adc_p: i32) {
        self.adc_t = adc_t;
        self.adc_p = adc_p;
    }

    /// The raw values whose compensation gives `temperature_c` and `pressure_pa`.
    pub fn set_conditions(&mut self, temperature_c: f64, pressure_pa: f64) {
        let cal = self.calibration;
        let t = (temperature_c * 100.0).round() as i64;
        self.adc_t = bisect(0, (1 << 20) - 1, |a| i64::from(cal.temperature_cdc(a as i32)) >= t) as i32;
        let q = (pressure_pa * 256.0).round() as i64;
        let adc_t = self.adc_t;
        // pressure falls as adc_P grows
        self.adc_p = bisect(0, (1 << 20) - 1, |a| cal.pressure_q24_8(adc_t, a as i32).map_or(0, i64::from) <= q) as i32;
    }

    fn write_register(&mut self, reg: u8, v: u8) {
        match reg {
            REG_CTRL_MEAS => {
                if v & 0b11 != 0 {
                    let put = |regs: &mut [u8; 256], at: u8, raw: i32| {
                        let at = usize::from(at);
                        regs[at] = (raw >> 12) as u8;
                        regs[at + 1] = (raw >> 4) as u8;
                        regs[at + 2] = ((raw & 0xF) << 4) as u8;
                    };
                    put(&mut self.regs, REG_DATA, self.adc_p);
                    put(&mut self.regs, REG_DATA + 3, self.adc_t);
                }
                // a forced conversion is done at once: back to sleep mode
                self.regs[usize::from(REG_CTRL_MEAS)] = v & !0b11;
                self.regs[usize::from(REG_STATUS)] = 0;
            }
            REG_CONFIG => self.regs[usize::from(REG_CONFIG)] = v,
            REG_RESET if v == 0xB6 => {
                self.regs[usize::from(REG_CTRL_MEAS)] = 0;
                self.regs[usize::from(REG_CONFIG)] = 0;
            }
            _ => {}
        }
    }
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
                // register-address, value pairs after the first address (the datasheet's burst
                // write), or one register address before a read
                Operation::Write(bytes) => {
                    if let Some((&reg, data)) = bytes.split_first() {
                        self.pointer = reg;
                        let mut at = reg;
                        for (k, &v) in data.iter().enumerate() {
                            if k % 2 == 1 {
                                at = v;
                            } else {
                                self.write_register(at, v);
                            }
                        }
                    }
                }
                Operation::Read(buf) => {
                    for b in buf.iter_mut() {
                        *b = self.regs[usize::from(self.pointer)];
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

    /// The datasheet's example: adc_T 519888, adc_P 415148 → 25.08 °C, 100 653.27 Pa.
    #[test]
    fn the_datasheet_example() {
        let c = Calibration::DATASHEET;
        assert_eq!(c.t_fine(519_888), 128_422);
        assert_eq!(c.temperature_cdc(519_888), 2508);
        // (the datasheet's 100 653.27 is its double-precision path's; the 64-bit integer path
        // lands within a few 1/256 Pa of it)
        let q = c.pressure_q24_8(519_888, 415_148).unwrap_or(0);
        assert!((f64::from(q) / 256.0 - 100_653.27).abs() < 0.05, "{q}");
        let mut chip = ChipModel::new(c);
        chip.set_raw(519_888, 415_148);
        let mut bmp = Bmp280::new(chip, ADDRESS, 16).unwrap_or_else(|e| panic!("{e}"));
        let m = bmp.read(&mut NoDelay).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.temperature_c, 25.08);
        assert!((m.pressure_pa - 100_653.27).abs() < 0.05, "{m:?}");
    }

    #[test]
    fn the_model_reports_the_conditions_it_is_given() {
        let mut chip = ChipModel::new(Calibration::DATASHEET);
        chip.set_conditions(-5.3, 87_654.3);
        let mut bmp = Bmp280::new(chip, ADDRESS, 4).unwrap_or_else(|e| panic!("{e}"));
        let m = bmp.read(&mut NoDelay).unwrap_or_else(|e| panic!("{e}"));
        assert!((m.temperature_c + 5.3).abs() < 0.011 && (m.pressure_pa - 87_654.3).abs() < 0.05, "{m:?}");
        assert!(matches!(Bmp280::new(ChipModel::new(Calibration::DATASHEET), ADDRESS, 3), Err(Error::Compensation(_))));
        let mut gone = ChipModel::new(Calibration::DATASHEET);
        gone.unplugged = true;
        assert!(matches!(Bmp280::new(gone, ADDRESS, 1), Err(Error::Bus(_))));
    }
}

//! u-blox UBX binary protocol (u-blox 8 / M8 receiver description, UBX-13003221, §32): frame
//! = `0xB5 0x62`, class, id, little-endian payload length, payload, 8-bit Fletcher checksum
//! over class..payload. We read NAV-PVT (the navigation solution) and ACK-ACK/NAK, and write
//! the configuration messages a driver sends at start-up (CFG-RATE, CFG-MSG) and, for the
//! device emulator, NAV-PVT.

use crate::defects::{Defect, Defects};
use crate::gnss::GnssFix;

pub const SYNC: [u8; 2] = [0xB5, 0x62];
/// Payloads longer than this are taken for a false sync (NAV-PVT is 92 bytes; the longest
/// message a navigation receiver sends unasked, NAV-SAT with 100 satellites, is 1 208).
pub const MAX_PAYLOAD: usize = 1240;

pub const CLASS_NAV: u8 = 0x01;
pub const CLASS_ACK: u8 = 0x05;
pub const CLASS_CFG: u8 = 0x06;
pub const NAV_PVT: (u8, u8) = (CLASS_NAV, 0x07);
pub const ACK_ACK: (u8, u8) = (CLASS_ACK, 0x01);
pub const ACK_NAK: (u8, u8) = (CLASS_ACK, 0x00);
pub const CFG_MSG: (u8, u8) = (CLASS_CFG, 0x01);
pub const CFG_RATE: (u8, u8) = (CLASS_CFG, 0x08);
pub const NAV_PVT_LEN: usize = 92;

/// The 8-bit Fletcher checksum (CK_A, CK_B) of `bytes` (class, id, length, payload).
pub fn checksum(bytes: &[u8]) -> [u8; 2] {
    let (mut a, mut b) = (0u8, 0u8);
    for &x in bytes {
        a = a.wrapping_add(x);
        b = b.wrapping_add(a);
    }
    [a, b]
}

/// A whole frame: sync, header, `payload`, checksum.
pub fn frame(class: u8, id: u8, payload: &[u8]) -> Vec<u8> {
    let len = u16::try_from(payload.len()).unwrap_or(u16::MAX);
    let mut out = Vec::with_capacity(payload.len() + 8);
    out.extend_from_slice(&SYNC);
    out.extend_from_slice(&[class, id]);
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(&payload[..usize::from(len)]);
    let ck = checksum(&out[2..]);
    out.extend_from_slice(&ck);
    out
}

/// CFG-RATE: one measurement every `period_ms`, one navigation solution per measurement,
/// aligned to GPS time.
pub fn cfg_rate(period_ms: u16) -> Vec<u8> {
    let mut p = Vec::with_capacity(6);
    p.extend_from_slice(&period_ms.to_le_bytes());
    p.extend_from_slice(&1u16.to_le_bytes());
    p.extend_from_slice(&1u16.to_le_bytes());
    frame(CFG_RATE.0, CFG_RATE.1, &p)
}

/// CFG-MSG: send message (`class`, `id`) every `rate` solutions on the port this is sent to
/// (0: not at all).
pub fn cfg_msg(class: u8, id: u8, rate: u8) -> Vec<u8> {
    frame(CFG_MSG.0, CFG_MSG.1, &[class, id, rate])
}

/// One checksum-valid frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    pub class: u8,
    pub id: u8,
    pub payload: Vec<u8>,
}

/// What a UBX stream carries that a driver uses.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    NavPvt(NavPvt),
    /// The receiver accepted (true) or refused (false) the configuration message (class, id).
    Ack {
        class: u8,
        id: u8,
        accepted: bool,
    },
}

/// Splits a byte stream into UBX frames, resynchronising after anything else.
#[derive(Debug, Default)]
pub struct Framer {
    buf: Vec<u8>,
    defects: Defects,
}

/// A complete frame whose checksum holds starts at `buf[0]`: its length.
fn valid_frame_at(buf: &[u8]) -> Option<usize> {
    if buf.len() < 8 || buf[..2] != SYNC {
        return None;
    }
    let len = usize::from(u16::from_le_bytes([buf[4], buf[5]]));
    if len > MAX_PAYLOAD || buf.len() < len + 8 {
        return None;
    }
    (checksum(&buf[2..6 + len]) == [buf[6 + len], buf[7 + len]]).then_some(len + 8)
}

fn find_sync(buf: &[u8], from: usize) -> Option<usize> {
    buf.get(from..)?.windows(2).position(|w| w == SYNC).map(|p| p + from)
}

impl Framer {
    pub fn new() -> Self {
        Self::default()
    }

    /// The defects met so far.
    pub fn defects(&self) -> &Defects {
        &self.defects
    }

    /// Append bytes read from the device.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// The stream broke (device gone): a partial frame is counted as truncated, and dropped.
    pub fn reset(&mut self) {
        if self.buf.starts_with(&SYNC) {
            self.defects.count(Defect::Truncated, 1);
        } else if !self.buf.is_empty() {
            self.defects.count(Defect::Garbage, self.buf.len() as u64);
        }
        self.buf.clear();
    }

    fn skip(&mut self, n: usize, d: Defect) {
        let n = n.min(self.buf.len());
        if n > 0 {
            self.buf.drain(..n);
            self.defects.count(d, if d == Defect::Garbage { n as u64 } else { 1 });
        }
    }

    /// The next checksum-valid frame in what was pushed; `None`: more bytes needed.
    pub fn next_frame(&mut self) -> Option<Frame> {
        loop {
            match find_sync(&self.buf, 0) {
                Some(p) => self.skip(p, Defect::Garbage),
                None => {
                    // keep a trailing first sync byte: its second may be in the next read
                    let keep = usize::from(self.buf.last() == Some(&SYNC[0]));
                    self.skip(self.buf.len() - keep, Defect::Garbage);
                    return None;
                }
            }
            if self.buf.len() < 6 {
                return None;
            }
            let len = usize::from(u16::from_le_bytes([self.buf[4], self.buf[5]]));
            if len > MAX_PAYLOAD {
                self.skip(2, Defect::Garbage);
                continue;
            }
            let total = len + 8;
            if self.buf.len() < total {
                // a frame cut short is seen as soon as a whole valid frame follows its start
                let inner = (2..self.buf.len()).find(|&q| valid_frame_at(&self.buf[q..]).is_some());
                match inner {
                    Some(q) => {
                        self.skip(q, Defect::Truncated);
                        continue;
                    }
                    None => return None,
                }
            }
            if checksum(&self.buf[2..6 + len]) == [self.buf[6 + len], self.buf[7 + len]] {
                let f = Frame { class: self.buf[2], id: self.buf[3], payload: self.buf[6..6 + len].to_vec() };
                self.buf.drain(..total);
                self.defects.frames += 1;
                return Some(f);
            }
            match find_sync(&self.buf[..total], 2) {
                Some(q) => self.skip(q, Defect::Truncated),
                None => self.skip(total, Defect::BadChecksum),
            }
        }
    }

    /// The next message a driver uses; frames of other messages and unreadable ones are
    /// counted and skipped.
    pub fn next_message(&mut self) -> Option<Message> {
        while let Some(f) = self.next_frame() {
            match decode(&f) {
                Ok(Some(m)) => return Some(m),
                Ok(None) => self.defects.count(Defect::Unknown, 1),
                Err(_) => self.defects.count(Defect::Malformed, 1),
            }
        }
        None
    }
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum DecodeError {
    #[error("UBX {class:#04x} {id:#04x}: payload of {got} bytes, {want} expected")]
    Length { class: u8, id: u8, got: usize, want: usize },
}

/// The message a frame carries; `None` for a message this crate does not read.
pub fn decode(f: &Frame) -> Result<Option<Message>, DecodeError> {
    let want = |n: usize| {
        if f.payload.len() == n {
            Ok(())
        } else {
            Err(DecodeError::Length { class: f.class, id: f.id, got: f.payload.len(), want: n })
        }
    };
    match (f.class, f.id) {
        NAV_PVT => {
            want(NAV_PVT_LEN)?;
            Ok(Some(Message::NavPvt(NavPvt::from_payload(&f.payload))))
        }
        (CLASS_ACK, ack @ (0x00 | 0x01)) => {
            want(2)?;
            Ok(Some(Message::Ack { class: f.payload[0], id: f.payload[1], accepted: ack == 0x01 }))
        }
        _ => Ok(None),
    }
}

/// UBX-NAV-PVT as on the wire (integer units of the protocol).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NavPvt {
    /// GPS time of week of the navigation epoch (ms)
    pub itow_ms: u32,
    pub year: u16,
    pub month: u8,
    pub day: u8,
    pub hour: u8,
    pub min: u8,
    pub sec: u8,
    /// bit 0 validDate, 1 validTime, 2 fullyResolved
    pub valid: u8,
    /// time accuracy (ns)
    pub t_acc_ns: u32,
    /// fraction of the second, −1e9..1e9 (ns)
    pub nano_ns: i32,
    /// 0 no fix, 1 dead reckoning, 2 2-D, 3 3-D, 4 GNSS + dead reckoning, 5 time only
    pub fix_type: u8,
    /// bit 0 gnssFixOK
    pub flags: u8,
    pub flags2: u8,
    pub num_sv: u8,
    /// 1e-7 deg
    pub lon: i32,
    pub lat: i32,
    /// above the ellipsoid, above mean sea level (mm)
    pub height_mm: i32,
    pub h_msl_mm: i32,
    pub h_acc_mm: u32,
    pub v_acc_mm: u32,
    /// NED velocity (mm/s)
    pub vel_ned_mm_s: [i32; 3],
    pub g_speed_mm_s: i32,
    /// 1e-5 deg
    pub head_mot: i32,
    pub s_acc_mm_s: u32,
    pub head_acc: u32,
    /// 0.01
    pub p_dop: u16,
    /// bit 0 invalidLlh
    pub flags3: u8,
}

fn u16_at(p: &[u8], k: usize) -> u16 {
    u16::from_le_bytes([p[k], p[k + 1]])
}
fn u32_at(p: &[u8], k: usize) -> u32 {
    u32::from_le_bytes([p[k], p[k + 1], p[k + 2], p[k + 3]])
}
fn i32_at(p: &[u8], k: usize) -> i32 {
    i32::from_le_bytes([p[k], p[k + 1], p[k + 2], p[k + 3]])
}

impl NavPvt {
    /// From a 92-byte payload (the caller checks the length).
    fn from_payload(p: &[u8]) -> Self {
        Self {
            itow_ms: u32_at(p, 0),
            year: u16_at(p, 4),
            month: p[6],
            day: p[7],
            hour: p[8],
            min: p[9],
            sec: p[10],
            valid: p[11],
            t_acc_ns: u32_at(p, 12),
            nano_ns: i32_at(p, 16),
            fix_type: p[20],
            flags: p[21],
            flags2: p[22],
            num_sv: p[23],
            lon: i32_at(p, 24),
            lat: i32_at(p, 28),
            height_mm: i32_at(p, 32),
            h_msl_mm: i32_at(p, 36),
            h_acc_mm: u32_at(p, 40),
            v_acc_mm: u32_at(p, 44),
            vel_ned_mm_s: [i32_at(p, 48), i32_at(p, 52), i32_at(p, 56)],
            g_speed_mm_s: i32_at(p, 60),
            head_mot: i32_at(p, 64),
            s_acc_mm_s: u32_at(p, 68),
            head_acc: u32_at(p, 72),
            p_dop: u16_at(p, 76),
            flags3: p[78],
        }
    }

    /// The 92-byte payload (reserved and vehicle-heading fields zero).
    pub fn payload(&self) -> Vec<u8> {
        let mut p = Vec::with_capacity(NAV_PVT_LEN);
        p.extend_from_slice(&self.itow_ms.to_le_bytes());
        p.extend_from_slice(&self.year.to_le_bytes());
        p.extend_from_slice(&[self.month, self.day, self.hour, self.min, self.sec, self.valid]);
        p.extend_from_slice(&self.t_acc_ns.to_le_bytes());
        p.extend_from_slice(&self.nano_ns.to_le_bytes());
        p.extend_from_slice(&[self.fix_type, self.flags, self.flags2, self.num_sv]);
        for v in [self.lon, self.lat, self.height_mm, self.h_msl_mm] {
            p.extend_from_slice(&v.to_le_bytes());
        }
        p.extend_from_slice(&self.h_acc_mm.to_le_bytes());
        p.extend_from_slice(&self.v_acc_mm.to_le_bytes());
        for v in self.vel_ned_mm_s.into_iter().chain([self.g_speed_mm_s, self.head_mot]) {
            p.extend_from_slice(&v.to_le_bytes());
        }
        p.extend_from_slice(&self.s_acc_mm_s.to_le_bytes());
        p.extend_from_slice(&self.head_acc.to_le_bytes());
        p.extend_from_slice(&self.p_dop.to_le_bytes());
        p.push(self.flags3);
        p.resize(NAV_PVT_LEN, 0);
        p
    }

    /// The whole frame.
    pub fn frame(&self) -> Vec<u8> {
        frame(NAV_PVT.0, NAV_PVT.1, &self.payload())
    }

    /// The epoch in the driver's units. A fix is valid when it is 3-D (or GNSS + dead
    /// reckoning), the receiver sets gnssFixOK and does not mark the position invalid.
    pub fn to_fix(&self) -> GnssFix {
        let valid = matches!(self.fix_type, 3 | 4) && self.flags & 1 == 1 && self.flags3 & 1 == 0;
        let utc = (self.valid & 0b10 != 0).then(|| {
            f64::from(self.hour) * 3600.0
                + f64::from(self.min) * 60.0
                + f64::from(self.sec)
                + f64::from(self.nano_ns) * 1e-9
        });
        GnssFix {
            time_of_week_s: Some(f64::from(self.itow_ms) * 1e-3),
            utc_day_s: utc,
            valid,
            fix_type: self.fix_type,
            num_sv: self.num_sv,
            lat_deg: f64::from(self.lat) * 1e-7,
            lon_deg: f64::from(self.lon) * 1e-7,
            h_m: f64::from(self.height_mm) * 1e-3,
            vel_ned_m_s: self.vel_ned_mm_s.map(|v| f64::from(v) * 1e-3),
            hacc_m: f64::from(self.h_acc_mm) * 1e-3,
            vacc_m: f64::from(self.v_acc_mm) * 1e-3,
            sacc_m_s: f64::from(self.s_acc_mm_s) * 1e-3,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CFG-RATE for 200 ms (5 Hz), as u-center writes it and the protocol's checksum gives.
    #[test]
    fn known_configuration_frames() {
        assert_eq!(cfg_rate(200), [0xB5, 0x62, 0x06, 0x08, 0x06, 0x00, 0xC8, 0x00, 0x01, 0x00, 0x01, 0x00, 0xDE, 0x6A]);
        assert_eq!(
            cfg_rate(1000),
            [0xB5, 0x62, 0x06, 0x08, 0x06, 0x00, 0xE8, 0x03, 0x01, 0x00, 0x01, 0x00, 0x01, 0x39]
        );
        // NAV-PVT on at every solution
        assert_eq!(cfg_msg(0x01, 0x07, 1), [0xB5, 0x62, 0x06, 0x01, 0x03, 0x00, 0x01, 0x07, 0x01, 0x13, 0x51]);
    }

    /// A NAV-PVT frame written by pyubx2 (an independent implementation of the protocol
    /// specification), with its checksum.
    #[test]
    fn a_known_nav_pvt_frame() {
        let bytes = [
            0xB5, 0x62, 0x01, 0x07, 0x5C, 0x00, 0x40, 0x41, 0x17, 0x17, 0xEA, 0x07, 0x0C, 0x16, 0x0B, 0x24, 0x16, 0x07,
            0x19, 0x00, 0x00, 0x00, 0xC0, 0x1D, 0xFE, 0xFF, 0x03, 0x01, 0x00, 0x0E, 0x1B, 0xD1, 0x20, 0x5A, 0x58, 0xD7,
            0xCF, 0xEB, 0xBB, 0x9C, 0x00, 0x00, 0xCB, 0x46, 0x00, 0x00, 0xF0, 0x05, 0x00, 0x00, 0x32, 0x0A, 0x00, 0x00,
            0xD2, 0x04, 0x00, 0x00, 0xD2, 0xE9, 0xFF, 0xFF, 0x5A, 0x00, 0x00, 0x00, 0xB2, 0x16, 0x00, 0x00, 0x4D, 0xB1,
            0xAE, 0x01, 0x46, 0x00, 0x00, 0x00, 0xF0, 0x49, 0x02, 0x00, 0x89, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
            0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xC7, 0xD1,
        ];
        let mut fr = Framer::new();
        fr.push(&bytes);
        let Some(Message::NavPvt(p)) = fr.next_message() else { panic!("not read: {}", fr.defects()) };
        assert_eq!((p.itow_ms, p.year, p.month, p.day, p.hour, p.min, p.sec), (387_400_000, 2026, 12, 22, 11, 36, 22));
        assert_eq!((p.valid, p.t_acc_ns, p.nano_ns, p.fix_type, p.flags, p.num_sv), (0b111, 25, -123_456, 3, 1, 14));
        assert_eq!((p.lon, p.lat, p.height_mm, p.h_msl_mm), (1_512_100_123, -338_700_456, 40_123, 18_123));
        assert_eq!((p.h_acc_mm, p.v_acc_mm, p.vel_ned_mm_s, p.g_speed_mm_s), (1520, 2610, [1234, -5678, 90], 5810));
        assert_eq!((p.head_mot, p.s_acc_mm_s, p.head_acc, p.p_dop), (28_225_869, 70, 150_000, 137));
        // and written back byte for byte
        assert_eq!(p.frame(), bytes);
    }

    #[test]
    fn nav_pvt_round_trips() {
        let pvt = NavPvt {
            itow_ms: 123_456_789,
            fix_type: 3,
            flags: 1,
            valid: 0b111,
            hour: 10,
            min: 20,
            sec: 30,
            nano_ns: -250_000,
            lat: -338_700_000,
            lon: 1_512_100_000,
            height_mm: 40_123,
            h_acc_mm: 1500,
            v_acc_mm: 2500,
            vel_ned_mm_s: [1234, -5678, 90],
            s_acc_mm_s: 70,
            ..NavPvt::default()
        };
        let mut fr = Framer::new();
        fr.push(&pvt.frame());
        assert_eq!(fr.next_message(), Some(Message::NavPvt(pvt)));
        let fix = pvt.to_fix();
        assert!(fix.valid);
        assert!((fix.lat_deg + 33.87).abs() < 1e-9 && (fix.lon_deg - 151.21).abs() < 1e-9);
        assert!((fix.h_m - 40.123).abs() < 1e-9);
        assert_eq!(fix.vel_ned_m_s, [1.234, -5.678, 0.09]);
        assert!((fix.utc_day_s.unwrap_or(0.0) - (37230.0 - 250e-6)).abs() < 1e-9);
        assert_eq!(fr.defects().frames, 1);
        assert!(!fr.defects().any());
    }

    #[test]
    fn defects_are_counted_by_kind_and_the_stream_resynchronises() {
        let good = NavPvt { fix_type: 3, flags: 1, itow_ms: 1000, ..NavPvt::default() }.frame();
        let mut bad = good.clone();
        bad[20] ^= 0x55;
        let mut bytes = b"junk".to_vec();
        bytes.extend_from_slice(&good[..40]); // cut short
        bytes.extend_from_slice(&good);
        bytes.extend_from_slice(&bad);
        bytes.extend_from_slice(&frame(0x0A, 0x04, &[1, 2, 3])); // MON-VER-like: unknown here
        bytes.extend_from_slice(&frame(NAV_PVT.0, NAV_PVT.1, &[0; 10])); // wrong length
        bytes.extend_from_slice(&good);
        let mut fr = Framer::new();
        let mut n = 0;
        // byte by byte, as a slow serial line gives them
        for b in &bytes {
            fr.push(std::slice::from_ref(b));
            while fr.next_message().is_some() {
                n += 1;
            }
        }
        let d = fr.defects();
        assert_eq!(n, 2, "{d}");
        assert_eq!((d.garbage_bytes, d.truncated, d.bad_checksums, d.unknown, d.malformed), (4, 1, 1, 1, 1), "{d}");
        assert_eq!(d.frames, 4);
    }

    #[test]
    fn a_false_sync_with_a_huge_length_does_not_stall_the_stream() {
        let good = NavPvt { fix_type: 3, flags: 1, ..NavPvt::default() }.frame();
        let mut bytes = vec![0xB5, 0x62, 0x01, 0x07, 0xFF, 0x03]; // 1023 bytes announced
        bytes.extend_from_slice(&good);
        let mut fr = Framer::new();
        fr.push(&bytes);
        assert!(matches!(fr.next_message(), Some(Message::NavPvt(_))), "{}", fr.defects());
    }
}

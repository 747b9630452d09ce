//! Any bytes into any decoder: no panic, and the valid frames among the garbage all come out,
//! the garbage counted.

use proptest::prelude::*;
use strapnav_devices::{bmp180, bmp280, iio, nmea, tcm2, ubx};

fn pvt(k: u32) -> ubx::NavPvt {
    ubx::NavPvt { itow_ms: k * 1000, fix_type: 3, flags: 1, lat: k as i32, ..ubx::NavPvt::default() }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn ubx_takes_any_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..600), chunk in 1usize..64) {
        let mut f = ubx::Framer::new();
        for c in bytes.chunks(chunk) {
            f.push(c);
            while f.next_message().is_some() {}
        }
        f.reset();
    }

    #[test]
    fn ubx_frames_survive_garbage(
        garbage in proptest::collection::vec(proptest::collection::vec(any::<u8>().prop_filter("no sync", |b| *b != 0xB5), 0..40), 1..8),
        chunk in 1usize..50,
    ) {
        let mut bytes = Vec::new();
        for (k, g) in garbage.iter().enumerate() {
            bytes.extend_from_slice(g);
            bytes.extend_from_slice(&pvt(k as u32).frame());
        }
        let mut f = ubx::Framer::new();
        let mut got = Vec::new();
        for c in bytes.chunks(chunk) {
            f.push(c);
            while let Some(m) = f.next_message() {
                got.push(m);
            }
        }
        let want: Vec<_> = (0..garbage.len() as u32).map(|k| ubx::Message::NavPvt(pvt(k))).collect();
        prop_assert_eq!(got, want);
        prop_assert_eq!(f.defects().garbage_bytes, garbage.iter().map(|g| g.len() as u64).sum::<u64>());
    }

    #[test]
    fn nmea_and_tcm2_take_any_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..600), chunk in 1usize..64) {
        let mut n = nmea::Decoder::new();
        let mut t = tcm2::Decoder::new();
        for c in bytes.chunks(chunk) {
            n.push(c);
            t.push(c);
            while n.next_fix().is_some() {}
            while t.next_reading().is_some() {}
        }
    }

    /// Printable text (what a line carries) with the framing characters sprinkled in.
    #[test]
    fn nmea_and_tcm2_take_any_text(text in "[$!*,.0-9A-Za-z\r\n-]{0,400}") {
        let mut n = nmea::Decoder::new();
        let mut t = tcm2::Decoder::new();
        n.push(text.as_bytes());
        t.push(text.as_bytes());
        while n.next_fix().is_some() {}
        while t.next_reading().is_some() {}
    }

    #[test]
    fn tcm2_parses_any_string(s in "[CPRXYZTE]\\PC{0,40}") {
        let _ = tcm2::parse(&s);
    }

    #[test]
    fn tcm2_words_survive_garbage(
        garbage in proptest::collection::vec("[^$!\r\n]{0,30}", 1..8),
        x in -100.0f64..100.0,
    ) {
        let word = tcm2::Reading { flux: Some([x, -x, 2.0 * x]), temperature: Some(20.0), ..Default::default() };
        let mut bytes = Vec::new();
        for g in &garbage {
            bytes.extend_from_slice(g.as_bytes());
            bytes.extend_from_slice(tcm2::sentence(&word.body()).as_bytes());
        }
        let mut d = tcm2::Decoder::new();
        d.push(&bytes);
        let mut n = 0;
        while let Some(r) = d.next_reading() {
            let f = r.flux.unwrap_or_default();
            prop_assert!((f[0] - x).abs() <= 0.005 + 1e-9);
            n += 1;
        }
        prop_assert_eq!(n, garbage.len());
    }

    #[test]
    fn bmp180_compensation_takes_any_calibration(words in proptest::array::uniform11(any::<u16>()), ut in any::<u16>(), up in 0i32..(1 << 19), oss in 0u8..4) {
        let mut eeprom = [0u8; 22];
        for (k, w) in words.iter().enumerate() {
            eeprom[2 * k..2 * k + 2].copy_from_slice(&w.to_be_bytes());
        }
        if let Ok(c) = bmp180::Calibration::from_eeprom(&eeprom) {
            let _ = c.temperature_dc(i32::from(ut));
            let _ = c.pressure_pa(i32::from(ut), up >> (3 - oss), oss);
        }
    }

    #[test]
    fn bmp280_compensation_takes_any_calibration(bytes in proptest::array::uniform24(any::<u8>()), t in 0i32..(1 << 20), p in 0i32..(1 << 20)) {
        let c = bmp280::Calibration::from_bytes(&bytes);
        let _ = c.temperature_cdc(t);
        let _ = c.pressure_q24_8(t, p);
    }

    #[test]
    fn iio_scan_types_take_any_text(s in "[a-z:0-9/>X]{0,20}", bytes in proptest::collection::vec(any::<u8>(), 8)) {
        if let Ok(t) = iio::ScanType::parse(&s) {
            let raw = t.raw(&bytes[..t.storage_bytes()]);
            let mut out = vec![0u8; t.storage_bytes()];
            t.store(raw, &mut out);
            prop_assert_eq!(t.raw(&out), raw);
        }
    }
}

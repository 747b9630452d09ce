//! The event-time merge of a dataset's sensor files: one streaming reader per file, always
//! yielding the earliest pending input (ties: IMU, GPS, baro, mag).

use crate::convert::ToInput;
use strapnav_io::{BadRowSummary, BaroRow, CsvError, CsvReader, Dataset, DatasetError, GpsRow, ImuRow, MagRow, Record};
use strapnav_nav::pipeline::Input;

struct Stream<R: Record + ToInput> {
    reader: CsvReader<R>,
    head: Option<Input>,
    /// subtracted from every stamp (the sensor's configured latency, ns)
    latency_ns: i64,
    /// rows whose time cannot be represented in nanoseconds
    unrepresentable: u64,
}

impl<R: Record + ToInput> Stream<R> {
    fn new(reader: CsvReader<R>) -> Result<Self, CsvError> {
        let mut s = Self { reader, head: None, latency_ns: 0, unrepresentable: 0 };
        s.advance()?;
        Ok(s)
    }

    fn advance(&mut self) -> Result<(), CsvError> {
        self.head = None;
        for row in self.reader.by_ref() {
            match row?.to_input() {
                Some(i) => {
                    self.head = Some(i.earlier_by(self.latency_ns));
                    break;
                }
                None => self.unrepresentable += 1,
            }
        }
        Ok(())
    }
}

/// All of a dataset's sensor inputs in event-time order.
pub struct DatasetInputs {
    imu: Stream<ImuRow>,
    gps: Stream<GpsRow>,
    baro: Option<Stream<BaroRow>>,
    mag: Option<Stream<MagRow>>,
}

impl DatasetInputs {
    pub fn open(ds: &Dataset) -> Result<Self, DatasetError> {
        Ok(Self {
            imu: Stream::new(ds.imu()?)?,
            gps: Stream::new(ds.gps()?)?,
            baro: ds.baro()?.map(Stream::new).transpose()?,
            mag: ds.mag()?.map(Stream::new).transpose()?,
        })
    }

    /// Subtract each sensor's time-stamp latency (ns; IMU, GPS, baro, mag) from its stamps, so
    /// the inputs merge at their measurements' times.
    pub fn with_latencies(mut self, latency_ns: [i64; 4]) -> Self {
        fn shift<R: Record + ToInput>(s: &mut Stream<R>, l: i64) {
            s.latency_ns = l;
            s.head = s.head.map(|i| i.earlier_by(l));
        }
        shift(&mut self.imu, latency_ns[0]);
        shift(&mut self.gps, latency_ns[1]);
        if let Some(s) = &mut self.baro {
            shift(s, latency_ns[2]);
        }
        if let Some(s) = &mut self.mag {
            shift(s, latency_ns[3]);
        }
        self
    }

    /// The next input, `Ok(None)` at the end of every file.
    pub fn next_input(&mut self) -> Result<Option<Input>, CsvError> {
        let heads = [
            self.imu.head,
            self.gps.head,
            self.baro.as_ref().and_then(|s| s.head),
            self.mag.as_ref().and_then(|s| s.head),
        ];
        let best =
            heads.iter().enumerate().filter_map(|(k, h)| h.map(|i| (i.t_ns(), k, i))).min_by_key(|&(t, k, _)| (t, k));
        let Some((_, k, input)) = best else { return Ok(None) };
        match k {
            0 => self.imu.advance()?,
            1 => self.gps.advance()?,
            2 => {
                if let Some(s) = &mut self.baro {
                    s.advance()?
                }
            }
            _ => {
                if let Some(s) = &mut self.mag {
                    s.advance()?
                }
            }
        }
        Ok(Some(input))
    }

    /// Bad-row summaries of every file read.
    pub fn summaries(&self) -> Vec<BadRowSummary> {
        let mut v = vec![self.imu.reader.summary().clone(), self.gps.reader.summary().clone()];
        if let Some(s) = &self.baro {
            v.push(s.reader.summary().clone());
        }
        if let Some(s) = &self.mag {
            v.push(s.reader.summary().clone());
        }
        v
    }

    /// Rows skipped because their time does not fit in nanoseconds.
    pub fn unrepresentable(&self) -> u64 {
        self.imu.unrepresentable
            + self.gps.unrepresentable
            + self.baro.as_ref().map_or(0, |s| s.unrepresentable)
            + self.mag.as_ref().map_or(0, |s| s.unrepresentable)
    }
}

//! The event-time merge of a dataset's sensor files: one streaming reader per file, always
//! yielding the earliest pending input (ties: IMU, GPS, baro, mag).

use crate::convert::ToInput;
use strapnav_io::{BadRowSummary, BaroRow, CsvError, CsvReader, Dataset, DatasetError, GpsRow, ImuRow, MagRow, Record};
use strapnav_nav::pipeline::Input;

struct Stream<R: Record + ToInput> {
    reader: CsvReader<R>,
    head: Option<Input>,
    /// rows whose time cannot be represented in nanoseconds
    unrepresentable: u64,
}

impl<R: Record + ToInput> Stream<R> {
    fn new(reader: CsvReader<R>) -> Result<Self, CsvError> {
        let mut s = Self { reader, head: None, unrepresentable: 0 };
        s.advance()?;
        Ok(s)
    }

    fn advance(&mut self) -> Result<(), CsvError> {
        self.head = None;
        for row in self.reader.by_ref() {
            match row?.to_input() {
                Some(i) => {
                    self.head = Some(i);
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

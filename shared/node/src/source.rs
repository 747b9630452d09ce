//! Driver sources: where a driver's samples come from. A source yields messages in time order;
//! the driver publishes them. Replay of a dataset file and simulation are here; device sources
//! (NMEA/UBX, TCM2, BMP180, the IMU's serial frame) plug in the same way.

use crate::convert;
use crate::run::{Sensor, SourceSpec};
use std::path::Path;
use strapnav_io::{BadRowSummary, BaroRow, CsvReader, Dataset, GpsRow, ImuRow, MagRow, Record};
use strapnav_nav::pipeline::Input;
use strapnav_replay::convert::ToInput;
use strapnav_sim::{Scenario, SensorSet, Simulation};

/// One sample of some sensor, as a message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sample {
    Imu(strapnav_msgs::ImuSample),
    Gps(strapnav_msgs::GpsFix),
    Baro(strapnav_msgs::BaroSample),
    Mag(strapnav_msgs::MagSample),
}

impl Sample {
    pub fn t_ns(&self) -> i64 {
        match self {
            Sample::Imu(m) => m.t_ns,
            Sample::Gps(m) => m.t_ns,
            Sample::Baro(m) => m.t_ns,
            Sample::Mag(m) => m.t_ns,
        }
    }

    fn of(input: Input) -> Sample {
        match input {
            Input::Imu(s) => Sample::Imu(convert::imu_to_msg(&s)),
            Input::Gps(f) => Sample::Gps(convert::gps_to_msg(&f)),
            Input::Baro(b) => Sample::Baro(convert::baro_to_msg(&b)),
            Input::Mag(m) => Sample::Mag(convert::mag_to_msg(&m)),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    #[error(transparent)]
    Dataset(#[from] strapnav_io::DatasetError),
    #[error(transparent)]
    Csv(#[from] strapnav_io::CsvError),
    #[error(transparent)]
    Sim(#[from] strapnav_sim::SimError),
    #[error(transparent)]
    Scenario(#[from] strapnav_sim::ScenarioError),
    #[error("the dataset has no {0}.csv")]
    NoFile(&'static str),
    #[error("the {0} source is a device: it is read live (strapnav run without --fast)")]
    Device(&'static str),
}

/// A stream of samples in time order.
pub trait Source {
    /// The next sample, `None` at the end.
    fn next_sample(&mut self) -> Result<Option<Sample>, SourceError>;
    /// Bad rows met so far (replay sources).
    fn bad_rows(&self) -> Option<BadRowSummary> {
        None
    }
}

struct FileSource<R: Record + ToInput> {
    reader: CsvReader<R>,
    /// the sensor's time-stamp latency, subtracted from every stamp (ns)
    latency_ns: i64,
}

impl<R: Record + ToInput> Source for FileSource<R> {
    fn next_sample(&mut self) -> Result<Option<Sample>, SourceError> {
        for row in self.reader.by_ref() {
            if let Some(i) = row?.to_input() {
                return Ok(Some(Sample::of(i.earlier_by(self.latency_ns))));
            }
        }
        Ok(None)
    }
    fn bad_rows(&self) -> Option<BadRowSummary> {
        Some(self.reader.summary().clone())
    }
}

struct SimSource {
    sim: Simulation,
    sensor: Sensor,
}

impl Source for SimSource {
    fn next_sample(&mut self) -> Result<Option<Sample>, SourceError> {
        while let Some(e) = self.sim.next_epoch()? {
            let input = match self.sensor {
                Sensor::Imu => e.imu.as_ref().and_then(ToInput::to_input),
                Sensor::Gps => e.gps.as_ref().and_then(ToInput::to_input),
                Sensor::Baro => e.baro.as_ref().and_then(ToInput::to_input),
                Sensor::Mag => e.mag.as_ref().and_then(ToInput::to_input),
            };
            if let Some(i) = input {
                return Ok(Some(Sample::of(i)));
            }
        }
        Ok(None)
    }
}

fn file<R: Record + ToInput + 'static>(ds: &Dataset, latency_ns: i64) -> Result<Box<dyn Source>, SourceError> {
    match ds.optional_reader::<R>()? {
        Some(reader) => Ok(Box::new(FileSource { reader, latency_ns })),
        None => Err(SourceError::NoFile(R::FILE_NAME.trim_end_matches(".csv"))),
    }
}

/// Open the source of `sensor`; a recording's stamps are taken `latency_ns` earlier (the
/// sensor's configured latency; a simulation's stamps are its event times).
pub fn open(sensor: Sensor, spec: &SourceSpec, latency_ns: i64) -> Result<Box<dyn Source>, SourceError> {
    match spec {
        SourceSpec::Dataset { dir } => {
            let ds = Dataset::open(Path::new(dir))?;
            match sensor {
                Sensor::Imu => file::<ImuRow>(&ds, latency_ns),
                Sensor::Gps => file::<GpsRow>(&ds, latency_ns),
                Sensor::Baro => file::<BaroRow>(&ds, latency_ns),
                Sensor::Mag => file::<MagRow>(&ds, latency_ns),
            }
        }
        SourceSpec::Sim { scenario, seed } => {
            let s = Scenario::load(scenario)?;
            let only = SensorSet {
                imu: sensor == Sensor::Imu,
                gps: sensor == Sensor::Gps,
                baro: sensor == Sensor::Baro,
                mag: sensor == Sensor::Mag,
            };
            Ok(Box::new(SimSource { sim: Simulation::new(&s, *seed, only)?, sensor }))
        }
        SourceSpec::Serial { .. } | SourceSpec::Iio { .. } | SourceSpec::Bmp180 { .. } | SourceSpec::Bmp280 { .. } => {
            Err(SourceError::Device(sensor.name()))
        }
    }
}

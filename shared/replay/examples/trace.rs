//! Print the strapdown's state flags over a time window of a dataset (diagnostics):
//! `cargo run --release -p strapnav-replay --example trace -- DATASET FROM_S TO_S EVERY [KEY=VALUE...]`.

use strapnav_io::Dataset;
use strapnav_nav::NavConfig;
use strapnav_nav::pipeline::{Input, Pipeline};
use strapnav_replay::DatasetInputs;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let ds = Dataset::open(std::path::Path::new(args.get(1).ok_or("DATASET")?))?;
    let from: f64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(0.0);
    let to: f64 = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(f64::MAX);
    let every: u64 = args.get(4).map(|s| s.parse()).transpose()?.unwrap_or(10);
    let date = ds.meta.date.ok_or("dataset date")?;
    let sets: Vec<String> = args.iter().skip(5).cloned().collect();
    let mut p = Pipeline::new(&NavConfig::default().with_overrides(&sets)?, date)?;
    let mut inputs = DatasetInputs::open(&ds)?;
    let mut k = 0u64;
    while let Some(i) = inputs.next_input()? {
        p.push(&i);
        if let (Input::Imu(s), Some(st)) = (i, p.last_state()) {
            let t = s.t_ns as f64 / 1e9;
            k += 1;
            if t >= from && t <= to && k.is_multiple_of(every) {
                let (gm, mag, baro) = p.ekf().auxiliary_estimates();
                println!(
                    "{t:8.2} {:?} still={} h={:.2} v=({:.3},{:.3},{:.3}) bg=({:.2e},{:.2e},{:.2e}) ba=({:.3},{:.3},{:.3}) sg=({:.3},{:.3},{:.3}) gm=({:.2},{:.2},{:.2}) mag=({:.2},{:.2},{:.2}) baro={:.2}",
                    st.phase,
                    st.stationary,
                    st.pos.h_m,
                    st.vel_ned.x,
                    st.vel_ned.y,
                    st.vel_ned.z,
                    st.gyro_bias.x,
                    st.gyro_bias.y,
                    st.gyro_bias.z,
                    st.accel_bias.x,
                    st.accel_bias.y,
                    st.accel_bias.z,
                    st.gyro_scale.x,
                    st.gyro_scale.y,
                    st.gyro_scale.z,
                    gm.x,
                    gm.y,
                    gm.z,
                    mag.x,
                    mag.y,
                    mag.z,
                    baro.unwrap_or(f64::NAN)
                );
            }
        }
    }
    Ok(())
}

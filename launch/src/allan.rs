//! `strapnav allan DATASET`: the IMU's noise from a stationary recording (Allan deviation per
//! axis), printed, plotted, and written as the configuration snippet that sets it.

use crate::say::{say, say_raw};
use anyhow::{Context, Result, bail};
use std::fmt::Write as _;
use std::path::Path;
use strapnav_eval::allan::{self, AllanCurve, NoiseFit};
use strapnav_eval::plots::allan::{Panel, draw};
use strapnav_io::Dataset;

/// The rows of `imu.csv` in a span: six channels (gyro x y z in °/s, accelerometer x y z in
/// m/s²), the median sample interval (s) and the span's first and last time (s).
struct Span {
    channels: [Vec<f64>; 6],
    dt_s: f64,
    t0: f64,
    t1: f64,
}

/// The rows of `imu.csv` with `from ≤ t ≤ to`.
fn channels(dataset: &Path, from: f64, to: f64) -> Result<Span> {
    let ds = Dataset::open(dataset).with_context(|| format!("opening {}", dataset.display()))?;
    let mut ch: [Vec<f64>; 6] = Default::default();
    let mut times = Vec::new();
    for row in ds.imu()? {
        let r = row?;
        if r.t < from || r.t > to {
            continue;
        }
        times.push(r.t);
        for k in 0..3 {
            ch[k].push(r.gyro_rad_s[k].to_degrees());
            ch[3 + k].push(r.accel_m_s2[k]);
        }
    }
    let mut steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let Some(dt) = steps.get(steps.len() / 2).copied() else {
        bail!("{}: fewer than two IMU rows between t = {from} and {to} s", dataset.display());
    };
    let (t0, t1) = (times.first().copied().unwrap_or(0.0), times.last().copied().unwrap_or(0.0));
    Ok(Span { channels: ch, dt_s: dt, t0, t1 })
}

fn fmt3(v: [f64; 3]) -> String {
    format!("[{:.3e}, {:.3e}, {:.3e}]", v[0], v[1], v[2])
}

/// Run the command: `from`/`to` bound the stationary part of the recording (s).
pub fn allan(dataset: &Path, from: Option<f64>, to: Option<f64>, out: &Path) -> Result<()> {
    let Span { channels: ch, dt_s: dt, t0, t1 } =
        channels(dataset, from.unwrap_or(f64::NEG_INFINITY), to.unwrap_or(f64::INFINITY))?;
    let n = ch[0].len();
    if n < 2 * allan::MIN_CLUSTERS * 100 {
        bail!(
            "{}: {n} IMU rows between t = {t0:.1} and {t1:.1} s: too few for an Allan deviation (at least {} \
             rows; an hour of a stationary IMU shows the random walks)",
            dataset.display(),
            2 * allan::MIN_CLUSTERS * 100
        );
    }
    let curves: Vec<AllanCurve> = ch.iter().map(|c| allan::overlapping(c, dt)).collect();
    let fits: Vec<Option<NoiseFit>> = curves.iter().map(allan::fit).collect();
    let f = |k: usize| {
        fits[k].map_or([f64::NAN; 4], |f| [f.white, f.bias_instability, f.bias_instability_tau_s, f.random_walk])
    };
    let bound = |k: usize| if fits[k].is_some_and(|f| f.random_walk_resolved) { " " } else { "~" };
    say!(
        "{}/imu.csv: t = {t0:.1}–{t1:.1} s, {n} samples at {:.0} Hz (the vehicle must be still throughout)",
        dataset.display(),
        1.0 / dt
    );
    let mut table = String::from(
        "axis  white noise                  bias instability           random walk (~: not resolved, a rough value)\n",
    );
    for (k, name) in ["gx", "gy", "gz"].iter().enumerate() {
        let [w, b, bt, r] = f(k);
        let _ = writeln!(
            table,
            "{name}    {w:.3e} °/√s ({:.3} °/√h)   {:.2} °/h at τ = {bt:.2} s   {}{r:.3e} °/s/√s",
            w * 60.0,
            b * 3600.0,
            bound(k)
        );
    }
    for (k, name) in ["ax", "ay", "az"].iter().enumerate() {
        let [w, b, bt, r] = f(3 + k);
        let _ = writeln!(
            table,
            "{name}    {w:.3e} m/s/√s ({:.3} m/s/√h) {:.3} mg at τ = {bt:.2} s  {}{r:.3e} m/s²/√s",
            w * 60.0,
            b / 9.80665e-3,
            bound(3 + k)
        );
    }
    say_raw!("{table}");
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let pick = |k0: usize, i: usize| [0, 1, 2].map(|k| f(k0 + k)[i]);
    let snippet = format!(
        "# The IMU's noise from `strapnav allan` on {} (t = {t0:.1}–{t1:.1} s, stationary).\n\
         # In a launch profile as it is; for `strapnav solve --config`, without the `nav.` prefix.\n\
         # A random walk the record is too short to resolve (~ in the table) is a rough value.\n\
         [nav.imu]\n\
         gyro_white_deg_sqrt_s = {}\n\
         gyro_bias_walk_deg_s_sqrt_s = {}\n\
         accel_white_m_s_sqrt_s = {}\n\
         accel_bias_walk_m_s2_sqrt_s = {}\n",
        dataset.display(),
        fmt3(pick(0, 0)),
        fmt3(pick(0, 3)),
        fmt3(pick(3, 0)),
        fmt3(pick(3, 3)),
    );
    let toml_path = out.join("allan.toml");
    std::fs::write(&toml_path, snippet).with_context(|| format!("writing {}", toml_path.display()))?;
    let panel = |title, unit, k0: usize| Panel {
        title,
        unit,
        curves: ["x", "y", "z"].iter().enumerate().map(|(k, a)| (*a, &curves[k0 + k], fits[k0 + k])).collect(),
    };
    let svg = out.join("allan.svg");
    draw(&panel("gyro", "°/s", 0), &panel("accelerometer", "m/s²", 3), &svg)?;
    say!("configuration snippet: {}", toml_path.display());
    say!("plot: {}", svg.display());
    Ok(())
}

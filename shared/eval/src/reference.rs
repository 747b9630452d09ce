//! The reference trajectory at any solution time: truth rows, interpolated between samples
//! (exactly the row when the times match).

use strapnav_earth::geodesy::wrap_pi;
use strapnav_io::TruthRow;

/// Interpolates truth rows (sorted by `t`).
pub struct Reference<'a> {
    rows: &'a [TruthRow],
}

fn lerp(a: f64, b: f64, w: f64) -> f64 {
    a + (b - a) * w
}

fn lerp_deg(a: f64, b: f64, w: f64) -> f64 {
    a + wrap_pi((b - a).to_radians()).to_degrees() * w
}

impl<'a> Reference<'a> {
    pub fn new(rows: &'a [TruthRow]) -> Self {
        Self { rows }
    }

    /// The truth at `t`, or `None` outside the truth's time span.
    pub fn at(&self, t: f64) -> Option<TruthRow> {
        let rows = self.rows;
        let i = rows.partition_point(|r| r.t < t);
        if i < rows.len() && (rows[i].t - t).abs() <= 1e-9 {
            return Some(rows[i]);
        }
        if i == 0 || i >= rows.len() {
            return None;
        }
        let (a, b) = (&rows[i - 1], &rows[i]);
        let w = (t - a.t) / (b.t - a.t);
        Some(TruthRow {
            t,
            lat_deg: lerp(a.lat_deg, b.lat_deg, w),
            lon_deg: lerp(a.lon_deg, b.lon_deg, w),
            h_m: lerp(a.h_m, b.h_m, w),
            vel_ned_m_s: std::array::from_fn(|k| lerp(a.vel_ned_m_s[k], b.vel_ned_m_s[k], w)),
            roll_deg: lerp_deg(a.roll_deg, b.roll_deg, w),
            pitch_deg: lerp(a.pitch_deg, b.pitch_deg, w),
            yaw_deg: lerp_deg(a.yaw_deg, b.yaw_deg, w),
        })
    }
}

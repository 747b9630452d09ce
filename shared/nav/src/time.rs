//! Sensor time: integer nanoseconds on the dataset's clock (`t_ns`), so ordering and the
//! pipeline's schedule are exact; seconds (f64) only for arithmetic on intervals.

/// Nanoseconds per second.
pub const NS_PER_S: i64 = 1_000_000_000;

/// Seconds (a file's `t`) to nanoseconds, rounded; `None` if not representable.
pub fn s_to_ns(t_s: f64) -> Option<i64> {
    let ns = (t_s * 1e9).round();
    (ns.is_finite() && ns.abs() < 9.0e18).then_some(ns as i64)
}

/// Nanoseconds to seconds.
pub fn ns_to_s(t_ns: i64) -> f64 {
    t_ns as f64 / 1e9
}

/// Interval between two times in seconds.
pub fn dt_s(from_ns: i64, to_ns: i64) -> f64 {
    (to_ns - from_ns) as f64 / 1e9
}

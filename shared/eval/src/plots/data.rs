//! What is drawn, prepared: lines broken at data gaps, thinned to the pixels they cover,
//! and axis ranges that show the errors without letting an outlier flatten them.

use std::ops::Range;

/// The median of the positive steps of `t` (s); `None` with fewer than two samples.
pub fn median_step(t: &[f64]) -> Option<f64> {
    let mut dt: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).collect();
    if dt.is_empty() {
        return None;
    }
    dt.sort_by(f64::total_cmp);
    Some(dt[dt.len() / 2])
}

/// The runs of consecutive samples with finite values and no step longer than 1.5 median steps:
/// a line drawn per run does not bridge a data gap (a GPS outage, a missing stretch).
pub fn split_at_gaps(t: &[f64], y: &[f64]) -> Vec<Range<usize>> {
    let max_step = median_step(t).map_or(f64::INFINITY, |m| 1.5 * m);
    let mut runs = Vec::new();
    let mut start: Option<usize> = None;
    for i in 0..t.len().min(y.len()) {
        let ok = y[i].is_finite() && t[i].is_finite();
        let joins = i > 0 && t[i] - t[i - 1] <= max_step;
        match start {
            Some(s) if !ok || !joins => {
                runs.push(s..i);
                start = ok.then_some(i);
            }
            None if ok => start = Some(i),
            _ => {}
        }
    }
    if let Some(s) = start {
        runs.push(s..t.len().min(y.len()));
    }
    runs
}

/// A line with more points than pixel columns, thinned to the first, lowest, highest and last
/// point of each column (in time order): the drawn shape and its spikes stay as they were.
pub fn decimate(points: &[(f64, f64)], x: &Range<f64>, columns: usize) -> Vec<(f64, f64)> {
    if points.len() <= 4 * columns.max(1) {
        return points.to_vec();
    }
    let width = (x.end - x.start).max(f64::MIN_POSITIVE);
    let column = |px: f64| (((px - x.start) / width) * columns as f64).floor() as i64;
    let mut out = Vec::with_capacity(4 * columns);
    let mut i = 0;
    while i < points.len() {
        let c = column(points[i].0);
        let mut j = i;
        let (mut lo, mut hi) = (i, i);
        while j < points.len() && column(points[j].0) == c {
            if points[j].1 < points[lo].1 {
                lo = j;
            }
            if points[j].1 > points[hi].1 {
                hi = j;
            }
            j += 1;
        }
        let mut keep = [i, lo, hi, j - 1];
        keep.sort_unstable();
        let mut last = usize::MAX;
        for k in keep {
            if k != last {
                out.push(points[k]);
                last = k;
            }
        }
        i = j;
    }
    out
}

/// An envelope's outer edge for drawing: the widest half-width of each pixel column, at the
/// column's middle (one point per column; a band drawn from it never looks narrower than it is).
pub fn outer_edge(points: &[(f64, f64)], x: &Range<f64>, columns: usize) -> Vec<(f64, f64)> {
    if points.len() <= columns.max(1) {
        return points.to_vec();
    }
    let width = (x.end - x.start).max(f64::MIN_POSITIVE);
    let per = width / columns as f64;
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(columns + 2);
    let mut current: Option<(i64, f64)> = None;
    for &(t, h) in points {
        let c = ((t - x.start) / per).floor() as i64;
        match current {
            Some((cc, hh)) if cc == c => current = Some((c, hh.max(h))),
            Some((cc, hh)) => {
                out.push((x.start + (cc as f64 + 0.5) * per, hh));
                current = Some((c, h));
            }
            None => current = Some((c, h)),
        }
    }
    if let Some((cc, hh)) = current {
        out.push((x.start + (cc as f64 + 0.5) * per, hh));
    }
    // keep the run's true ends, so a band starts and stops where its data does
    if let (Some(first), Some(last), Some(o0)) = (points.first(), points.last(), out.first_mut()) {
        o0.0 = first.0;
        if let Some(on) = out.last_mut() {
            on.0 = on.0.min(last.0).max(first.0);
        }
    }
    out
}

/// A path (x, y in the same unit) thinned to points at least `step` apart, its last point kept:
/// a map line with no more vertices than it has pixels.
pub fn thin_path(points: &[(f64, f64)], step: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for &p in points {
        if out.last().is_none_or(|q| (p.0 - q.0).hypot(p.1 - q.1) >= step) {
            out.push(p);
        }
    }
    if let (Some(&last), Some(kept)) = (points.last(), out.last())
        && *kept != last
    {
        out.push(last);
    }
    out
}

/// A y axis range, and what falls outside it.
#[derive(Debug, Clone, PartialEq)]
pub struct YRange {
    pub range: Range<f64>,
    /// Samples beyond the range: drawn at its edge and marked, never off the canvas.
    pub clipped: usize,
    /// The largest excursion beyond the range: (x, y).
    pub extreme: Option<(f64, f64)>,
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// The y range for errors `values` ((x, y) samples) beside an envelope of half-widths
/// `envelope` (the ±2σ, drawn about zero). Its core holds the bulk of the errors (1 %–99 %)
/// and the envelope's usual width (its 90 % quantile); it stretches to the errors and the
/// envelope beyond that as long as they lie within one core span of it. An error further out
/// is an outlier: clipped and reported (an envelope further out just meets the frame).
pub fn robust_range(values: &[(f64, f64)], envelope: &[f64]) -> YRange {
    let mut v: Vec<f64> = values.iter().map(|p| p.1).filter(|y| y.is_finite()).collect();
    let mut env: Vec<f64> = envelope.iter().copied().filter(|e| e.is_finite()).map(f64::abs).collect();
    if v.is_empty() && env.is_empty() {
        return YRange { range: -1.0..1.0, clipped: 0, extreme: None };
    }
    v.sort_by(f64::total_cmp);
    env.sort_by(f64::total_cmp);
    let (mut lo, mut hi) = if v.is_empty() { (0.0, 0.0) } else { (quantile(&v, 0.01), quantile(&v, 0.99)) };
    if !env.is_empty() {
        let e = quantile(&env, 0.9);
        (lo, hi) = (lo.min(-e), hi.max(e));
    }
    let span = (hi - lo).max(1e-6 * (1.0 + hi.abs().max(lo.abs())));
    // stretch to the furthest values within one span: further errors are outliers
    let (reach_lo, reach_hi) = (lo - span, hi + span);
    let within = |x: f64| x >= reach_lo && x <= reach_hi;
    for x in v.iter().copied().chain(env.iter().flat_map(|e| [-e, *e])).filter(|x| within(*x)) {
        (lo, hi) = (lo.min(x), hi.max(x));
    }
    let pad = 0.05 * (hi - lo).max(1e-9);
    let range = (lo - pad)..(hi + pad);
    let mut clipped = 0;
    let mut extreme: Option<(f64, f64)> = None;
    for &(x, y) in values.iter().filter(|p| p.1.is_finite()) {
        if !range.contains(&y) {
            clipped += 1;
            let beyond = |y: f64| if y > range.end { y - range.end } else { range.start - y };
            if extreme.is_none_or(|(_, ey)| beyond(y) > beyond(ey)) {
                extreme = Some((x, y));
            }
        }
    }
    YRange { range, clipped, extreme }
}

/// `y` held inside `range`.
pub fn clamp(y: f64, range: &Range<f64>) -> f64 {
    y.clamp(range.start, range.end)
}

/// The span of finite values, padded by 5 % (a unit span around a constant).
pub fn span(values: impl Iterator<Item = f64>) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return -1.0..1.0;
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
    (lo - pad)..(hi + pad)
}

/// The `q` quantile (0..1) of the finite values; `None` without any.
pub fn percentile(values: impl Iterator<Item = f64>, q: f64) -> Option<f64> {
    let mut v: Vec<f64> = values.filter(|v| v.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(quantile(&v, q))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gap_splits_a_line_in_two() {
        // 10 Hz for 1 s, nothing for 4 s (an outage), 10 Hz again
        let t: Vec<f64> = (0..=10).map(|i| i as f64 * 0.1).chain((0..=10).map(|i| 5.0 + i as f64 * 0.1)).collect();
        let y = vec![0.0; t.len()];
        assert_eq!(split_at_gaps(&t, &y), vec![0..11, 11..22]);
        // a step within 1.5 median steps is no gap
        let t2: Vec<f64> = vec![0.0, 1.0, 2.0, 3.4, 4.4];
        assert_eq!(split_at_gaps(&t2, &[0.0; 5]), vec![0..5]);
    }

    #[test]
    fn an_absent_value_splits_a_line_and_is_not_drawn() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, f64::NAN, 2.0, 3.0, f64::NAN];
        assert_eq!(split_at_gaps(&t, &y), vec![0..1, 2..4]);
    }

    #[test]
    fn decimation_keeps_a_one_sample_spike_and_the_ends() {
        let mut p: Vec<(f64, f64)> = (0..100_000).map(|i| (i as f64 * 0.01, (i as f64 * 0.001).sin())).collect();
        p[54_321].1 = 25.0;
        let d = decimate(&p, &(0.0..1000.0), 1000);
        assert!(d.len() <= 4000 && d.len() > 1000, "{}", d.len());
        assert!(d.contains(&p[54_321]), "the spike is kept");
        assert_eq!((d[0], d[d.len() - 1]), (p[0], p[p.len() - 1]));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "in time order");
    }

    #[test]
    fn a_path_is_thinned_to_its_pixels_and_keeps_its_ends() {
        let p: Vec<(f64, f64)> = (0..=1000).map(|i| (i as f64 * 0.01, 0.0)).collect();
        let t = thin_path(&p, 1.0);
        assert_eq!(t.len(), 11);
        assert_eq!((t[0], t[10]), (p[0], p[1000]));
    }

    #[test]
    fn an_envelope_is_thinned_to_its_widest_per_column() {
        // a sawtooth σ at 100 Hz: 0.1 to 0.2 every second
        let p: Vec<(f64, f64)> =
            (0..54_000).map(|i| (i as f64 * 0.01, 0.1 + 0.1 * ((i % 100) as f64 / 99.0))).collect();
        let e = outer_edge(&p, &(0.0..540.0), 270);
        assert!(e.len() <= 271, "{}", e.len());
        assert!(e.iter().all(|q| (q.1 - 0.2).abs() < 1e-12), "each 2 s column holds a peak");
        assert_eq!(e[0].0, 0.0);
    }

    #[test]
    fn an_outlier_beyond_the_envelope_is_reported_not_drawn_off_canvas() {
        // errors of ±0.1 inside a ±1 envelope, and one 100 (a blunder)
        let mut v: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, 0.1 * (i as f64).sin())).collect();
        v[7000].1 = 100.0;
        let r = robust_range(&v, &vec![1.0; v.len()]);
        assert!(r.range.start <= -1.0 && r.range.end >= 1.0, "the envelope is shown: {:?}", r.range);
        assert!(r.range.end < 1.2, "the blunder does not stretch the plot: {:?}", r.range);
        assert_eq!(r.clipped, 1);
        assert_eq!(r.extreme, Some((7000.0, 100.0)));
        assert_eq!(clamp(100.0, &r.range), r.range.end, "drawn at the edge");
    }

    #[test]
    fn a_real_excursion_past_the_envelope_is_shown_whole() {
        // a 2.5 excursion over a 200-sample stretch beside a ±1 envelope: a real one, in range
        let v: Vec<(f64, f64)> =
            (0..10_000).map(|i| (i as f64, if (5000..5200).contains(&i) { 2.5 } else { 0.0 })).collect();
        let r = robust_range(&v, &vec![1.0; v.len()]);
        assert!(r.range.end >= 2.5 && r.clipped == 0, "{r:?}");
    }

    #[test]
    fn a_brief_wide_envelope_does_not_flatten_the_errors() {
        // ±0.3 errors in a ±0.4 envelope, but ±7 for the first 2 % (a heading σ just after alignment)
        let v: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, 0.3 * (i as f64 * 0.01).sin())).collect();
        let env: Vec<f64> = (0..10_000).map(|i| if i < 200 { 7.0 } else { 0.4 }).collect();
        let r = robust_range(&v, &env);
        assert!(r.range.end < 1.5 && r.range.start > -1.5 && r.clipped == 0, "{r:?}");
        // an envelope growing within reach (an outage's σ) is shown whole
        let env: Vec<f64> = (0..10_000).map(|i| if i > 9800 { 1.0 } else { 0.4 }).collect();
        assert!(robust_range(&v, &env).range.end >= 1.0);
    }

    #[test]
    fn without_an_envelope_the_range_fits_the_errors() {
        let v: Vec<(f64, f64)> = (0..1000).map(|i| (i as f64, 3.0 + 0.001 * i as f64)).collect();
        let r = robust_range(&v, &[]);
        assert!(r.range.start > 2.9 && r.range.end < 4.1 && r.clipped == 0, "{r:?}");
    }
}

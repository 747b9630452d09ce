//! Allan deviation of a stationary sensor recording (IEEE Std 952, the overlapping estimator),
//! and the three noise terms a filter is configured with, read off the curve:
//!
//! - **white noise** N (angle / velocity random walk), the −½ slope: σ(τ) = N / √τ, so N is
//!   σ on that line at τ = 1 s, in the signal's unit × √s (= unit/√Hz);
//! - **bias instability** B, the flat bottom: σ_min = 0.664 B (at the τ where it is reached);
//! - **random walk** K (rate / acceleration random walk), the +½ slope: σ(τ) = K √(τ/3), in
//!   the signal's unit / √s.
//!
//! A random walk the recording is too short to resolve (no +½ slope on the curve) is said so:
//! the value is then the +½ line through the longest τ, a rough figure (the curve's last points
//! rest on a few clusters).

/// σ(τ) of one signal.
#[derive(Debug, Clone, PartialEq)]
pub struct AllanCurve {
    /// Cluster times τ (s).
    pub tau_s: Vec<f64>,
    /// Allan deviation at each τ (the signal's unit).
    pub adev: Vec<f64>,
    /// Independent clusters at each τ (samples / cluster size): the estimate's relative
    /// 1-σ error is about 1 / √(2 (clusters − 1)).
    pub clusters: Vec<usize>,
}

/// The fewest independent clusters a τ needs to be on the curve at all.
pub const MIN_CLUSTERS: usize = 9;
/// The fewest a τ needs to estimate the white noise from (its estimate within a few %).
pub const WHITE_CLUSTERS: usize = 100;
/// Cluster sizes per decade of τ.
const PER_DECADE: f64 = 10.0;

/// The overlapping Allan deviation of samples `x` taken every `dt_s`, at log-spaced τ from one
/// sample to a ninth of the record. Fewer than 2 × [`MIN_CLUSTERS`] samples give an empty curve.
pub fn overlapping(x: &[f64], dt_s: f64) -> AllanCurve {
    let n = x.len();
    let mut c = AllanCurve { tau_s: Vec::new(), adev: Vec::new(), clusters: Vec::new() };
    if n < 2 * MIN_CLUSTERS || dt_s <= 0.0 || !dt_s.is_finite() {
        return c;
    }
    // θ_k: the integral up to sample k (the signal's unit × s)
    let mut theta = Vec::with_capacity(n + 1);
    theta.push(0.0);
    let mut acc = 0.0;
    for v in x {
        acc += v * dt_s;
        theta.push(acc);
    }
    let mut m_prev = 0usize;
    let mut k = 0.0;
    loop {
        let m = (10f64.powf(k / PER_DECADE)).round() as usize;
        k += 1.0;
        if m == m_prev {
            continue;
        }
        m_prev = m;
        if n / m < MIN_CLUSTERS || 2 * m >= n {
            break;
        }
        let tau = m as f64 * dt_s;
        let terms = n + 1 - 2 * m;
        let sum: f64 = (0..terms)
            .map(|i| {
                let d = theta[i + 2 * m] - 2.0 * theta[i + m] + theta[i];
                d * d
            })
            .sum();
        let avar = sum / (2.0 * tau * tau * terms as f64);
        c.tau_s.push(tau);
        c.adev.push(avar.sqrt());
        c.clusters.push(n / m);
    }
    c
}

/// The noise terms of one signal (units: see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseFit {
    /// White noise N (unit × √s): σ(τ) √τ where that is smallest over the well-estimated τ.
    pub white: f64,
    /// Bias instability B (unit): the curve's minimum / 0.664, and the τ (s) of it.
    pub bias_instability: f64,
    pub bias_instability_tau_s: f64,
    /// Random walk K (unit / √s).
    pub random_walk: f64,
    /// Whether the +½ slope is on the curve (else `random_walk` is the +½ line through the
    /// longest τ, a rough figure: the recording is too short to resolve it).
    pub random_walk_resolved: bool,
}

/// Read the three terms off `c`; `None` for an empty curve.
pub fn fit(c: &AllanCurve) -> Option<NoiseFit> {
    if c.tau_s.is_empty() {
        return None;
    }
    let pts: Vec<(f64, f64, usize)> = (0..c.tau_s.len()).map(|i| (c.tau_s[i], c.adev[i], c.clusters[i])).collect();
    // white: every other term lifts σ above the −½ line, so the line is the curve's lower
    // envelope in σ √τ (over τ estimated well enough not to dip by chance)
    let white = pts.iter().filter(|p| p.2 >= WHITE_CLUSTERS).map(|p| p.1 * p.0.sqrt()).fold(f64::INFINITY, f64::min);
    let white = if white.is_finite() { white } else { pts[0].1 * pts[0].0.sqrt() };
    let (bias_tau, bias_min) =
        pts.iter().map(|p| (p.0, p.1)).fold((f64::NAN, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    // random walk: where the curve rises at close to +½ (the local slope over a half decade
    // above 0.35), K from each such point, their median; otherwise the +½ line through the
    // last point bounds it
    let slope = |i: usize, j: usize| (pts[j].1 / pts[i].1).ln() / (pts[j].0 / pts[i].0).ln();
    let half = (PER_DECADE / 2.0) as usize;
    let mut ks: Vec<f64> =
        (half..pts.len()).filter(|&j| slope(j - half, j) > 0.35).map(|j| pts[j].1 * (3.0 / pts[j].0).sqrt()).collect();
    ks.sort_by(f64::total_cmp);
    let (random_walk, resolved) = match ks.len() {
        0 => {
            let last = pts[pts.len() - 1];
            (last.1 * (3.0 / last.0).sqrt(), false)
        }
        n => (ks[n / 2], true),
    };
    Some(NoiseFit {
        white,
        bias_instability: bias_min / 0.664,
        bias_instability_tau_s: bias_tau,
        random_walk,
        random_walk_resolved: resolved,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproducible standard normal sequence (xorshift, Box–Muller).
    struct Normal(u64);
    impl Normal {
        fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn next(&mut self) -> f64 {
            let (u, v) = (self.uniform(), self.uniform());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
    }

    /// `hours` at 100 Hz of white noise N (unit √s) plus a random walk K (unit / √s).
    fn signal(n_white: f64, k_walk: f64, hours: f64, seed: u64) -> (Vec<f64>, f64) {
        let dt = 0.01;
        let mut g = Normal(seed);
        let mut walk = 0.0;
        let samples = (hours * 3600.0 / dt) as usize;
        let x = (0..samples)
            .map(|_| {
                walk += k_walk * dt.sqrt() * g.next();
                n_white / dt.sqrt() * g.next() + walk
            })
            .collect();
        (x, dt)
    }

    #[test]
    fn white_noise_and_a_random_walk_are_recovered() {
        // K chosen so the +½ slope takes over well inside the 4 h record (τ* = √3 N / K ≈ 17 s)
        let (n_white, k_walk) = (1e-3, 1e-4);
        let (x, dt) = signal(n_white, k_walk, 4.0, 7);
        let c = overlapping(&x, dt);
        assert!(c.tau_s.len() > 30, "{} τ", c.tau_s.len());
        let f = fit(&c).expect("a curve");
        println!(
            "white {:.4e} (put in {n_white:.1e}), walk {:.4e} (put in {k_walk:.1e}), bottom at {:.1} s",
            f.white, f.random_walk, f.bias_instability_tau_s
        );
        // white: estimated from τ with ≥ 100 clusters, a few % at most
        assert!((f.white / n_white - 1.0).abs() < 0.05, "white {} vs {n_white}", f.white);
        // random walk: from τ of hundreds of seconds (tens of clusters): within 25 %
        assert!(f.random_walk_resolved);
        assert!((f.random_walk / k_walk - 1.0).abs() < 0.25, "walk {} vs {k_walk}", f.random_walk);
        // no flicker noise was put in: the "bias instability" is then the curve's bottom, near
        // where the two lines cross
        let tau_cross = 3f64.sqrt() * n_white / k_walk;
        assert!(f.bias_instability_tau_s > tau_cross / 4.0 && f.bias_instability_tau_s < tau_cross * 4.0);
    }

    #[test]
    fn white_noise_alone_gives_the_minus_half_slope_and_bounds_the_walk() {
        let (x, dt) = signal(2e-3, 0.0, 0.5, 11);
        let c = overlapping(&x, dt);
        let f = fit(&c).expect("a curve");
        assert!((f.white / 2e-3 - 1.0).abs() < 0.05, "white {}", f.white);
        // the slope is −½ throughout
        let s = (c.adev[c.adev.len() - 1] / c.adev[0]).ln() / (c.tau_s[c.tau_s.len() - 1] / c.tau_s[0]).ln();
        assert!((s + 0.5).abs() < 0.1, "slope {s}");
        assert!(!f.random_walk_resolved, "no walk to see: said so");
    }

    #[test]
    fn too_few_samples_give_no_curve() {
        assert!(overlapping(&[1.0; 10], 0.01).tau_s.is_empty());
        assert!(fit(&overlapping(&[1.0; 10], 0.01)).is_none());
        assert!(overlapping(&[1.0; 1000], 0.0).tau_s.is_empty());
    }
}

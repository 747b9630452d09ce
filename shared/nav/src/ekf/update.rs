//! Sequential scalar measurement update in Joseph form, with an innovation gate in σ.

use super::state::{Cov, N, StateVec};

/// Why an update could not be made.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FilterError {
    #[error("innovation variance {0} is not positive")]
    NotPositive(f64),
    #[error("the covariance has a non-finite or non-positive diagonal entry at state {0}")]
    BadCovariance(usize),
}

/// One scalar observation: innovation ν = z − Hx̂ is formed inside from `residual` = measured
/// minus predicted-from-nominal.
#[derive(Debug, Clone)]
pub struct ScalarObs {
    /// Non-zero entries of the row H: (state index, value).
    pub h: Vec<(usize, f64)>,
    /// Measured minus predicted from the nominal state.
    pub residual: f64,
    /// Measurement noise variance R.
    pub r: f64,
}

/// The result of one observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// Fused; normalised innovation squared ν²/S.
    Fused { nis: f64 },
    /// Outside the gate; not fused.
    Rejected { nis: f64 },
}

impl Outcome {
    pub fn fused(&self) -> bool {
        matches!(self, Outcome::Fused { .. })
    }
}

fn h_dot(h: &[(usize, f64)], v: &StateVec) -> f64 {
    h.iter().map(|&(i, a)| a * v[i]).sum()
}

/// Test an observation against the gate without fusing it: (ν, S).
pub fn innovation(x: &StateVec, p: &Cov, obs: &ScalarObs) -> (f64, f64) {
    let mut ph = StateVec::zeros();
    for &(j, a) in &obs.h {
        ph += p.column(j) * a;
    }
    (obs.residual - h_dot(&obs.h, x), h_dot(&obs.h, &ph) + obs.r)
}

/// Fuse one scalar observation if its normalised innovation is inside `gate_sigma`.
/// P ← (I − KH) P (I − KH)ᵀ + K R Kᵀ, in O(n²) for a sparse row H.
pub fn scalar_update(x: &mut StateVec, p: &mut Cov, obs: &ScalarObs, gate_sigma: f64) -> Result<Outcome, FilterError> {
    let mut ph = StateVec::zeros();
    for &(j, a) in &obs.h {
        ph += p.column(j) * a;
    }
    let s = h_dot(&obs.h, &ph) + obs.r;
    if !(s > 0.0 && s.is_finite()) {
        return Err(FilterError::NotPositive(s));
    }
    let nu = obs.residual - h_dot(&obs.h, x);
    let nis = nu * nu / s;
    // (a residual that is not a number is no measurement: refused as outside any gate)
    if nis.is_nan() || nis > gate_sigma * gate_sigma {
        return Ok(Outcome::Rejected { nis });
    }
    let k = ph / s;
    *x += k * nu;
    // Joseph form P' = (I − K H) P (I − K H)ᵀ + K R Kᵀ, expanded for a scalar observation:
    // with M = P − K phᵀ and mh = M Hᵀ = ph − K (H ph),
    // P' = P − K phᵀ − mh Kᵀ + R K Kᵀ, evaluated in place on the upper triangle and mirrored
    let hph = s - obs.r;
    let mh = ph - k * hph;
    for j in 0..N {
        for i in 0..=j {
            let v = p[(i, j)] - k[i] * ph[j] - mh[i] * k[j] + obs.r * k[i] * k[j];
            p[(i, j)] = v;
            p[(j, i)] = v;
        }
    }
    Ok(Outcome::Fused { nis })
}

/// Check that P can still be a covariance: finite, positive diagonal.
pub fn check_covariance(p: &Cov) -> Result<(), FilterError> {
    for i in 0..N {
        let d = p[(i, i)];
        if !(d.is_finite() && d >= 0.0) {
            return Err(FilterError::BadCovariance(i));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joseph_update_matches_the_textbook_form_and_stays_symmetric() {
        let mut p = Cov::identity() * 4.0;
        p[(0, 3)] = 1.0;
        p[(3, 0)] = 1.0;
        let mut x = StateVec::zeros();
        let obs = ScalarObs { h: vec![(0, 1.0), (3, 0.5)], residual: 2.0, r: 1.0 };
        let (p0, x0) = (p, x);
        scalar_update(&mut x, &mut p, &obs, 10.0).unwrap();
        // textbook: K = P Hᵀ / S, P' = (I − K H) P
        let mut h = StateVec::zeros();
        h[0] = 1.0;
        h[3] = 0.5;
        let s = (h.transpose() * p0 * h)[(0, 0)] + 1.0;
        let k = p0 * h / s;
        let p_ref = (Cov::identity() - k * h.transpose()) * p0;
        assert!((p - p_ref).amax() < 1e-12);
        assert!((x - (x0 + k * 2.0)).amax() < 1e-12);
        assert!((p - p.transpose()).amax() == 0.0);
    }

    #[test]
    fn an_outlier_is_rejected_by_the_gate() {
        let mut p = Cov::identity();
        let mut x = StateVec::zeros();
        let obs = ScalarObs { h: vec![(0, 1.0)], residual: 100.0, r: 1.0 };
        let out = scalar_update(&mut x, &mut p, &obs, 5.0).unwrap();
        assert!(matches!(out, Outcome::Rejected { .. }));
        assert_eq!(x, StateVec::zeros());
    }
}

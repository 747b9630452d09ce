//! The backward pass (Rauch–Tung–Striebel) over the forward filter's epochs.
//!
//! With T the total state (nominal + estimate), the smoother is
//!   Tˢₖ = T⁺ₖ + Cₖ (Tˢₖ₊₁ − T⁻ₖ₊₁),  Cₖ = P⁺ₖ Φₖᵀ (P⁻ₖ₊₁)⁻¹,
//!   Pˢₖ = P⁺ₖ + Cₖ (Pˢₖ₊₁ − P⁻ₖ₊₁) Cₖᵀ.
//! The closed-loop filter keeps moving its estimate into the nominal, which leaves T alone, so
//! in the error state it reads: eₖ = Tˢₖ − T⁺ₖ = Cₖ (eₖ₊₁ + uₖ₊₁), where uₖ₊₁ is what the
//! measurements of epoch k+1 changed (its updated estimate minus its predicted one, less the
//! changes that left T alone). A jump no linear model follows (a new start, a heading set
//! from the course) breaks the chain: the pass starts afresh before it.
//!
//! Only the closed-loop filter's model is complete enough to run backwards: the `paper`
//! filter's magnetometer PI aiding steers the strapdown's attitude from outside the filter,
//! and a backward pass through a model that does not know it turns every later correction
//! into a growing error (measured: 8 m instead of 1 m).

use super::log::{Epoch, Nav9, SmootherLog, nav9_of_state};
use crate::ekf::state::{ATT, Cov, N, POS, StateVec, TOFF, VEL};

/// The smoothed correction at one epoch.
#[derive(Debug, Clone)]
pub(crate) struct SmoothedEpoch {
    pub t_ns: i64,
    /// The total correction to the strapdown's nominal at this epoch: the forward estimate
    /// plus the smoother's (position m, velocity m/s, attitude rad, NED).
    pub correction: Nav9,
    /// The smoothed 1-σ of the same nine.
    pub sigma: Nav9,
    /// Corrections the strapdown applied within the epoch (see [`Epoch::applied`]).
    pub applied: Vec<(i64, Nav9)>,
    /// The smoother's change to the GPS time offset (s), and its smoothed variance (s²) and
    /// covariance with the position (m·s, NED): a led row's lead and σ take them in.
    pub d_toff: f64,
    pub toff_var: f64,
    pub pos_toff_cov: [f64; 3],
}

/// What the backward pass did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SmootherStats {
    pub epochs: u64,
    /// memory the forward filter's record took (bytes)
    pub bytes: u64,
    /// stretches smoothed on their own (the forward filter was reset between them)
    pub segments: u64,
    /// epochs where the smoother's algebra failed (a covariance not positive definite): the
    /// forward solution is kept there and the pass starts afresh
    pub failures: u64,
}

/// One backward step; None when the algebra fails.
fn step(p_plus: &Cov, epoch: &Epoch, next: &Epoch, e_next: &StateVec, ps_next: &Cov) -> Option<(StateVec, Cov)> {
    let phi = Cov::identity() + epoch.phi_minus_identity.as_ref()?.to_dense();
    let p_minus = next.p_minus.unpack();
    let b = phi * p_plus;
    // C = P⁺ Φᵀ (P⁻)⁻¹, i.e. Cᵀ = (P⁻)⁻¹ Φ P⁺, solved on P⁻ scaled to unit diagonal; a state
    // the filter does not estimate (zero variance) has a zero row in Φ P⁺ and takes none
    let scale = StateVec::from_fn(|i, _| {
        let v = p_minus[(i, i)];
        if v > 0.0 && v.is_finite() { 1.0 / v.sqrt() } else { 0.0 }
    });
    let mut s = Cov::from_fn(|i, j| p_minus[(i, j)] * scale[i] * scale[j]);
    for i in 0..N {
        if scale[i] == 0.0 {
            s[(i, i)] = 1.0;
        }
    }
    let rhs = Cov::from_fn(|i, j| b[(i, j)] * scale[i]);
    let y = s.cholesky()?.solve(&rhs);
    let ct = Cov::from_fn(|i, j| y[(i, j)] * scale[i]);
    let c = ct.transpose();
    let x_plus = next.x_plus.unwrap_or(next.x_minus);
    let u = x_plus - next.x_minus - next.neutral;
    let e = c * (e_next + u);
    let ps = p_plus + c * (ps_next - p_minus) * ct;
    let ps = (ps + ps.transpose()) * 0.5;
    let ok = e.iter().all(|v| v.is_finite()) && (0..N).all(|i| ps[(i, i)].is_finite() && ps[(i, i)] >= 0.0);
    ok.then_some((e, ps))
}

fn sigma9(p: &Cov) -> Nav9 {
    let mut v = [0.0; 9];
    for k in 0..3 {
        v[k] = p[(POS.at(k), POS.at(k))].max(0.0).sqrt();
        v[3 + k] = p[(VEL.at(k), VEL.at(k))].max(0.0).sqrt();
        v[6 + k] = p[(ATT.at(k), ATT.at(k))].max(0.0).sqrt();
    }
    v
}

/// Smooth the log's epochs, newest first (each epoch's applied corrections move to the result).
pub(crate) fn backward(log: &mut SmootherLog) -> (Vec<SmoothedEpoch>, SmootherStats) {
    let n = log.epochs.len();
    let mut stats = SmootherStats { epochs: n as u64, ..Default::default() };
    let mut out = Vec::with_capacity(n);
    let mut e = StateVec::zeros();
    let mut ps = Cov::zeros();
    for k in (0..n).rev() {
        let epoch = &log.epochs[k];
        let p_plus = epoch.p_plus.as_ref().unwrap_or(&epoch.p_minus).unpack();
        let x_plus = epoch.x_plus.unwrap_or(epoch.x_minus);
        let next = log.epochs.get(k + 1).filter(|next| !next.reset);
        let stepped = next.and_then(|next| step(&p_plus, epoch, next, &e, &ps));
        match stepped {
            Some((ek, psk)) => (e, ps) = (ek, psk),
            None => {
                if next.is_some() {
                    stats.failures += 1;
                }
                stats.segments += u64::from(next.is_none());
                (e, ps) = (StateVec::zeros(), p_plus);
            }
        }
        let (t_ns, correction, sigma) = (epoch.t_ns, nav9_of_state(&(x_plus + e)), sigma9(&ps));
        let d_toff = x_plus[TOFF.start] + e[TOFF.start];
        let (toff_var, pos_toff_cov) =
            (ps[(TOFF.start, TOFF.start)], std::array::from_fn(|k| ps[(POS.at(k), TOFF.start)]));
        let applied = std::mem::take(&mut log.epochs[k].applied);
        out.push(SmoothedEpoch { t_ns, correction, sigma, applied, d_toff, toff_var, pos_toff_cov });
    }
    out.reverse();
    (out, stats)
}

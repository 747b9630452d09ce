//! What the forward filter records for the smoother: per prediction epoch, the predicted and
//! the updated error state and covariance and the transition to the next epoch, plus the
//! corrections the strapdown applied in between (they move the nominal, not the estimate) and
//! the offsets the published solution carried.

use crate::ekf::sparse::Sparse;
use crate::ekf::state::{Cov, N, StateVec};
use crate::ekf::{correction_of, subtract};
use crate::messages::{InsCorrection, OutputLead};

/// The navigation part of a correction: position (m), velocity (m/s), attitude (rad), NED.
pub type Nav9 = [f64; 9];

/// Number of distinct entries of a symmetric N×N matrix.
const PACKED: usize = N * (N + 1) / 2;

/// A symmetric matrix by its upper triangle, column by column (half the memory of a full one).
#[derive(Debug, Clone)]
pub(crate) struct Packed(Box<[f64]>);

impl Packed {
    pub(crate) fn of(p: &Cov) -> Self {
        let mut v = Vec::with_capacity(PACKED);
        for j in 0..N {
            for i in 0..=j {
                v.push(p[(i, j)]);
            }
        }
        Self(v.into_boxed_slice())
    }

    pub(crate) fn unpack(&self) -> Cov {
        let mut p = Cov::zeros();
        let mut k = 0;
        for j in 0..N {
            for i in 0..=j {
                p[(i, j)] = self.0[k];
                p[(j, i)] = self.0[k];
                k += 1;
            }
        }
        p
    }
}

/// The navigation part of a correction as nine numbers.
pub(crate) fn nav9(c: &InsCorrection) -> Nav9 {
    let mut v = [0.0; 9];
    v[..3].copy_from_slice(c.d_pos_ned.as_slice());
    v[3..6].copy_from_slice(c.d_vel_ned.as_slice());
    v[6..].copy_from_slice(c.d_att.as_slice());
    v
}

/// The navigation part of an error state as nine numbers.
pub(crate) fn nav9_of_state(x: &StateVec) -> Nav9 {
    nav9(&correction_of(x))
}

/// One prediction epoch of the forward filter.
#[derive(Debug, Clone)]
pub(crate) struct Epoch {
    pub t_ns: i64,
    /// The estimate and covariance just after the prediction to `t_ns` (or the initialisation).
    pub x_minus: StateVec,
    pub p_minus: Packed,
    /// The sum of the changes to the estimate that left the total (nominal + estimate) alone:
    /// corrections the strapdown applied, filter-owned states moved into their nominals.
    pub neutral: StateVec,
    /// The estimate jumped in this epoch where no linear model follows it (a new start, a
    /// heading set afresh): the smoother does not carry information across it.
    pub reset: bool,
    /// Corrections the strapdown applied in this epoch: (event time, navigation part).
    pub applied: Vec<(i64, Nav9)>,
    /// Filled when the epoch ends: the updated estimate and covariance, and the transition
    /// Φ − I to the next epoch (none before a restart or at the end).
    pub x_plus: Option<StateVec>,
    pub p_plus: Option<Packed>,
    pub phi_minus_identity: Option<Sparse>,
}

/// The forward filter's record, epoch by epoch.
#[derive(Debug, Clone, Default)]
pub struct SmootherLog {
    pub(crate) epochs: Vec<Epoch>,
    /// Offsets the published solution carried from each time on (the `paper` filter's
    /// output offsets; zero for the closed-loop filter): (from, navigation part).
    pub(crate) offsets: Vec<(i64, Nav9)>,
    /// The lead the published solution carried from each time on (s, see
    /// [`OutputLead`](crate::messages::OutputLead)).
    pub(crate) leads: Vec<(i64, OutputLead)>,
}

impl SmootherLog {
    /// Bytes held (about): what recording cost.
    pub fn bytes(&self) -> usize {
        let entry = std::mem::size_of::<(usize, usize, f64)>();
        let phi: usize =
            self.epochs.iter().filter_map(|e| e.phi_minus_identity.as_ref()).map(|s| s.entries.len()).sum();
        self.epochs.len() * (std::mem::size_of::<Epoch>() + 2 * PACKED * 8) + phi * entry
    }

    fn open_epoch(&mut self) -> Option<&mut Epoch> {
        self.epochs.last_mut().filter(|e| e.x_plus.is_none())
    }

    /// The epoch under way ends (before a prediction or a restart).
    pub(crate) fn close(&mut self, x: &StateVec, p: &Cov, phi_minus_identity: Option<&Sparse>) {
        if let Some(e) = self.open_epoch() {
            e.x_plus = Some(*x);
            e.p_plus = Some(Packed::of(p));
            e.phi_minus_identity = phi_minus_identity.cloned();
        }
    }

    /// A new epoch starts at `t_ns` with this prediction; `reset` when it starts the filter
    /// afresh.
    pub(crate) fn open(&mut self, t_ns: i64, x: &StateVec, p: &Cov, reset: bool) {
        self.epochs.push(Epoch {
            t_ns,
            x_minus: *x,
            p_minus: Packed::of(p),
            neutral: StateVec::zeros(),
            reset,
            applied: Vec::new(),
            x_plus: None,
            p_plus: None,
            phi_minus_identity: None,
        });
    }

    /// The estimate changed by `dx` without changing the total.
    pub(crate) fn neutral(&mut self, dx: &StateVec) {
        if let Some(e) = self.open_epoch() {
            e.neutral += dx;
        }
    }

    /// The strapdown applied `c` at `t_ns` (the estimate lost it, the nominal gained it).
    pub(crate) fn applied(&mut self, t_ns: i64, c: &InsCorrection) {
        if let Some(e) = self.open_epoch() {
            // all of it leaves the total alone: the strapdown takes the sensor-error part too
            subtract(&mut e.neutral, c);
            e.applied.push((t_ns, nav9(c)));
        }
    }

    /// The estimate jumped where no linear model follows it.
    pub(crate) fn reset(&mut self) {
        if let Some(e) = self.open_epoch() {
            e.reset = true;
        }
    }

    /// From `t_ns` on, the published solution carries `offset`.
    pub(crate) fn offset(&mut self, t_ns: i64, offset: &InsCorrection) {
        let v = nav9(offset);
        if self.offsets.last().is_some_and(|(_, o)| *o == v) {
            return;
        }
        self.offsets.push((t_ns, v));
    }

    /// The published solution is led by `lead` from `t_ns` on.
    pub(crate) fn lead(&mut self, t_ns: i64, lead: &OutputLead) {
        if self.leads.last().map_or(lead.s != 0.0, |(_, l)| l != lead) {
            self.leads.push((t_ns, *lead));
        }
    }

    /// The log ends with the filter's current estimate.
    pub(crate) fn finish(&mut self, x: &StateVec, p: &Cov) {
        self.close(x, p, None);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_keeps_a_symmetric_matrix() {
        let a = Cov::from_fn(|i, j| (i * 31 + j) as f64);
        let p = a * a.transpose();
        assert_eq!(Packed::of(&p).unpack(), p);
    }
}

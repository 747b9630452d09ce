//! A small sparse matrix (coordinate list) for the error-state model: F has about 80 non-zeros
//! of 625, so Φ = I + FΔt + F²Δt²/2 and ΦPΦᵀ are computed from its entries.

use super::state::{Cov, N, StateVec};

/// Entries (row, column, value); duplicates add up.
#[derive(Debug, Clone, Default)]
pub struct Sparse {
    pub entries: Vec<(usize, usize, f64)>,
}

impl Sparse {
    pub fn with_capacity(n: usize) -> Self {
        Self { entries: Vec::with_capacity(n) }
    }

    pub fn push(&mut self, r: usize, c: usize, v: f64) {
        if v != 0.0 {
            self.entries.push((r, c, v));
        }
    }

    /// Dense form (tests and debugging).
    pub fn to_dense(&self) -> Cov {
        let mut m = Cov::zeros();
        for &(r, c, v) in &self.entries {
            m[(r, c)] += v;
        }
        m
    }

    /// Φ − I = FΔt + F²Δt²/2, as a sparse matrix.
    pub fn transition_minus_identity(&self, dt: f64) -> Sparse {
        let mut dense = Cov::zeros();
        for &(r, c, v) in &self.entries {
            dense[(r, c)] += v * dt;
        }
        // F²: for each (i, k) in F and (k, j) in F
        let half = 0.5 * dt * dt;
        let mut by_row: Vec<Vec<(usize, f64)>> = vec![Vec::new(); N];
        for &(r, c, v) in &self.entries {
            by_row[r].push((c, v));
        }
        for &(i, k, a) in &self.entries {
            for &(j, b) in &by_row[k] {
                dense[(i, j)] += half * a * b;
            }
        }
        let mut out = Sparse::with_capacity(self.entries.len() * 2);
        for c in 0..N {
            for r in 0..N {
                out.push(r, c, dense[(r, c)]);
            }
        }
        out
    }

    /// (I + A) x for A = self.
    pub fn apply_plus_identity(&self, x: &StateVec) -> StateVec {
        let mut y = *x;
        for &(r, c, v) in &self.entries {
            y[r] += v * x[c];
        }
        y
    }

    /// (I + A) P (I + A)ᵀ for A = self.
    pub fn congruence_plus_identity(&self, p: &Cov) -> Cov {
        // B = (I + A) P: row r of B += v · row c of P
        let mut b = *p;
        for &(r, c, v) in &self.entries {
            for j in 0..N {
                b[(r, j)] += v * p[(c, j)];
            }
        }
        // C = B (I + A)ᵀ: column r of C += v · column c of B
        let mut out = b;
        for &(r, c, v) in &self.entries {
            for i in 0..N {
                out[(i, r)] += v * b[(i, c)];
            }
        }
        out
    }
}

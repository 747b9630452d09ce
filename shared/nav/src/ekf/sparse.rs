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

    /// (I + A) P (I + A)ᵀ for A = self and a symmetric P, by column operations only (nalgebra
    /// stores columns contiguously).
    pub fn congruence_plus_identity(&self, p: &Cov) -> Cov {
        // Bᵀ = ((I + A) P)ᵀ = P + P Aᵀ: column r of Bᵀ += v · column c of P
        let mut bt = *p;
        add_columns(bt.as_mut_slice(), p.as_slice(), &self.entries);
        // out = B (I + A)ᵀ = B + B Aᵀ: column r of out += v · column c of B
        let b = bt.transpose();
        let mut out = b;
        add_columns(out.as_mut_slice(), b.as_slice(), &self.entries);
        out
    }
}

/// For each (r, c, v): column r of `dst` += v · column c of `src` (column-major N×N).
fn add_columns(dst: &mut [f64], src: &[f64], entries: &[(usize, usize, f64)]) {
    for &(r, c, v) in entries {
        let from = &src[c * N..(c + 1) * N];
        let to = &mut dst[r * N..(r + 1) * N];
        for (t, f) in to.iter_mut().zip(from) {
            *t += v * f;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparse_congruence_equals_the_dense_product() {
        let mut a = Sparse::default();
        a.push(0, 3, 0.5);
        a.push(3, 6, -1.2);
        a.push(7, 7, 0.01);
        a.push(24, 1, 2.0);
        let mut p = Cov::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 * 0.1);
        p = p * p.transpose() + Cov::identity();
        let phi = Cov::identity() + a.to_dense();
        let dense = phi * p * phi.transpose();
        assert!((a.congruence_plus_identity(&p) - dense).amax() < 1e-12);
        let x = StateVec::from_fn(|i, _| i as f64);
        assert!((a.apply_plus_identity(&x) - phi * x).amax() < 1e-12);
    }
}

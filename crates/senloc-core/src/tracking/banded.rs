//! A symmetric positive definite banded matrix: accumulation, Cholesky, solves.
//!
//! The tracker's normal equations couple only parameters within `BAND` of each other
//! (a report touches four knots of two coordinates), so storage and factoring are linear
//! in the number of knots: no dense `n^2`.

/// Half-bandwidth: parameters `i` and `j` interact only when `|i - j| <= BAND`.
pub const BAND: usize = 7;

/// The lower band, row by row: `a[i][d] = A[i][i - d]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Banded {
    a: Vec<[f64; BAND + 1]>,
}

impl Banded {
    pub fn zeros(n: usize) -> Self {
        Banded {
            a: vec![[0.0; BAND + 1]; n],
        }
    }

    pub fn n(&self) -> usize {
        self.a.len()
    }

    /// `A[i][j]` for `|i - j| <= BAND` (zero outside the band).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        if i - j > BAND { 0.0 } else { self.a[i][i - j] }
    }

    /// Adds `w` to `A[i][j]` and `A[j][i]` (once on the diagonal); out of band is ignored
    /// (the callers never reach it: they index four consecutive knots).
    pub fn add(&mut self, i: usize, j: usize, w: f64) {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        if i - j <= BAND && i < self.a.len() {
            self.a[i][i - j] += w;
        }
    }

    /// Adds `w g g'` where `g` is nonzero on `idx` only.
    pub fn add_outer(&mut self, idx: &[usize], g: &[f64], w: f64) {
        for (a, &i) in idx.iter().enumerate() {
            for (b, &j) in idx.iter().enumerate().take(a + 1) {
                self.add(i, j, w * g[a] * g[b]);
            }
        }
    }

    /// `y = A x`.
    pub fn mul(&self, x: &[f64]) -> Vec<f64> {
        let n = self.n();
        let mut y = vec![0.0; n];
        for i in 0..n {
            for d in 0..=BAND.min(i) {
                let v = self.a[i][d];
                y[i] += v * x[i - d];
                if d > 0 {
                    y[i - d] += v * x[i];
                }
            }
        }
        y
    }

    /// The Cholesky factor `L` (`A = L L'`), in the same band; `None` when `A` is not
    /// positive definite to working precision.
    pub fn cholesky(&self) -> Option<Banded> {
        let n = self.n();
        let mut l = Banded::zeros(n);
        for i in 0..n {
            for d in (0..=BAND.min(i)).rev() {
                let j = i - d;
                let mut s = self.a[i][d];
                // sum over k < j within both rows' bands
                let kmin = i.saturating_sub(BAND);
                for k in kmin..j {
                    s -= l.a[i][i - k] * l.a[j][j - k];
                }
                if d == 0 {
                    // Against the row's own diagonal: a path that passes a sensor within
                    // metres has entries there 10^15 times those of its quiet spans.
                    if s.is_nan() || s <= 1e-14 * self.a[i][0].abs() || !s.is_finite() {
                        return None;
                    }
                    l.a[i][0] = s.sqrt();
                } else {
                    l.a[i][d] = s / l.a[j][0];
                }
            }
        }
        Some(l)
    }

    /// Solves `L L' x = b` with `self` the factor from [`Banded::cholesky`].
    pub fn solve_factored(&self, b: &[f64]) -> Vec<f64> {
        let n = self.n();
        let mut y = b.to_vec();
        for i in 0..n {
            let mut s = y[i];
            for d in 1..=BAND.min(i) {
                s -= self.a[i][d] * y[i - d];
            }
            y[i] = s / self.a[i][0];
        }
        for i in (0..n).rev() {
            let mut s = y[i];
            for d in 1..=BAND.min(n - 1 - i) {
                s -= self.a[i + d][d] * y[i + d];
            }
            y[i] = s / self.a[i][0];
        }
        y
    }
}

impl Banded {
    /// The band of `A^-1` from the factor `L` (`self`), by the Takahashi recurrence
    /// `l_ii Z_ij = delta_ij / l_ii - sum_{k > i} l_ki Z_kj` (j >= i), which never
    /// leaves the band: `O(n BAND^2)`, where the whole inverse would be `O(n^2)`.
    pub fn inverse_band(&self) -> Banded {
        let n = self.n();
        let mut z = Banded::zeros(n);
        for i in (0..n).rev() {
            let kmax = (i + BAND).min(n - 1);
            for j in (i..=kmax).rev() {
                let mut s = if i == j { 1.0 / self.a[i][0] } else { 0.0 };
                for k in i + 1..=kmax {
                    // l_ki = L[k][i], Z_kj within the band since |k - j| <= BAND.
                    let lki = self.a[k][k - i];
                    let zkj = if k >= j { z.a[k][k - j] } else { z.a[j][j - k] };
                    s -= lki * zkj;
                }
                z.a[j][j - i] = s / self.a[i][0];
            }
        }
        z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_banded_system() {
        let n = 30;
        let mut a = Banded::zeros(n);
        for i in 0..n {
            a.add(i, i, 10.0 + i as f64 * 0.1);
            for d in 1..=BAND {
                if i >= d {
                    a.add(i, i - d, 1.0 / (1.0 + d as f64 + (i % 3) as f64));
                }
            }
        }
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let b = a.mul(&x);
        let l = a.cholesky().unwrap();
        let back = l.solve_factored(&b);
        for i in 0..n {
            assert!((back[i] - x[i]).abs() < 1e-12);
        }
        // The band of the inverse: columns of A^-1 by solves.
        let z = l.inverse_band();
        for j in 0..n {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            let col = l.solve_factored(&e);
            for i in j..(j + BAND + 1).min(n) {
                assert!((z.get(i, j) - col[i]).abs() < 1e-13, "{i} {j}");
            }
        }
        // Not positive definite: refused.
        let mut z = Banded::zeros(3);
        z.add(0, 0, 1.0);
        assert!(z.cholesky().is_none());
    }
}

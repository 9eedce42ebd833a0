//! A dense symmetric positive definite system: the sensors' block of the calibration's
//! normal equations once the paths are eliminated (three unknowns a sensor, every pair
//! of sensors that heard one vehicle coupled). Cholesky, solves, and the diagonal 3x3
//! blocks of the inverse (each sensor's covariance).
//!
//! Hand-written because the project carries no dense linear algebra crate and this is
//! the one dense factorisation it needs: row-major storage, each entry of the factor a
//! dot product of two contiguous rows (which the compiler vectorises). Up to a few thousand unknowns (a field of a thousand
//! sensors) it takes seconds; a sparse factorisation would pay only for fields whose
//! vehicles each reach a small part of them.

/// A square matrix, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    pub n: usize,
    pub a: Vec<f64>,
}

impl Dense {
    pub fn zeros(n: usize) -> Dense {
        Dense {
            n,
            a: vec![0.0; n * n],
        }
    }

    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.a[i * self.n + j]
    }

    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        self.a[i * self.n + j] += v;
    }

    /// `x' A x`.
    pub fn quad(&self, x: &[f64]) -> f64 {
        (0..self.n)
            .map(|i| {
                let row = &self.a[i * self.n..(i + 1) * self.n];
                x[i] * row.iter().zip(x).map(|(a, b)| a * b).sum::<f64>()
            })
            .sum()
    }

    /// The lower Cholesky factor (`A = L L'`, the upper triangle left zero); `None` when a
    /// pivot is not positive beyond rounding (`1e-13` of its diagonal entry): the system
    /// does not fix every unknown.
    pub fn cholesky(&self) -> Option<Dense> {
        let n = self.n;
        let mut l = Dense::zeros(n);
        for j in 0..n {
            // The diagonal first, from the finished rows' columns < j.
            let rj: Vec<f64> = l.a[j * n..j * n + j].to_vec();
            let d = self.get(j, j) - rj.iter().map(|v| v * v).sum::<f64>();
            if !d.is_finite() || d <= 1e-13 * self.get(j, j).abs() {
                return None;
            }
            let djj = d.sqrt();
            l.a[j * n + j] = djj;
            // Column j below the diagonal: rows j+1.. each a dot product with row j.
            let (done, rest) = l.a.split_at_mut((j + 1) * n);
            let rowj = &done[j * n..j * n + j];
            for (k, ri) in rest.chunks_mut(n).enumerate() {
                let i = j + 1 + k;
                let s =
                    self.a[i * n + j] - ri[..j].iter().zip(rowj).map(|(a, b)| a * b).sum::<f64>();
                ri[j] = s / djj;
            }
        }
        Some(l)
    }

    /// Solves `L L' x = b`, `self` the factor from [`Dense::cholesky`].
    pub fn solve_factored(&self, b: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut y = b.to_vec();
        for i in 0..n {
            let row = &self.a[i * n..i * n + i];
            let s = y[i] - row.iter().zip(&y[..i]).map(|(a, b)| a * b).sum::<f64>();
            y[i] = s / self.a[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = y[i];
            for k in i + 1..n {
                s -= self.a[k * n + i] * y[k];
            }
            y[i] = s / self.a[i * n + i];
        }
        y
    }

    /// The diagonal `m` x `m` blocks of `A^-1` (`n` a multiple of `m`), `self` the factor:
    /// `A^-1 = L^-T L^-1`, so block `b` is the sum over rows `k` of `L^-1` of the outer
    /// products of its columns `m b ..`; `L^-1` is found column by column.
    pub fn inverse_blocks<const M: usize>(&self) -> Vec<[[f64; M]; M]> {
        let n = self.n;
        // Column c of L^-1 (zero above c), by forward substitution of the unit vector.
        let cols: Vec<Vec<f64>> = (0..n)
            .map(|c| {
                let mut z = vec![0.0; n];
                z[c] = 1.0 / self.a[c * n + c];
                for i in c + 1..n {
                    let row = &self.a[i * n + c..i * n + i];
                    let s: f64 = row.iter().zip(&z[c..i]).map(|(a, b)| a * b).sum();
                    z[i] = -s / self.a[i * n + i];
                }
                z
            })
            .collect();
        (0..n / M)
            .map(|b| {
                std::array::from_fn(|p| {
                    std::array::from_fn(|q| {
                        let (u, v) = (&cols[M * b + p], &cols[M * b + q]);
                        u.iter().zip(v).map(|(a, b)| a * b).sum()
                    })
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_and_inverts_a_known_system() {
        // A = B B' + I for a fixed B: symmetric positive definite.
        let n = 9;
        let mut a = Dense::zeros(n);
        for i in 0..n {
            for j in 0..n {
                let s: f64 = (0..n)
                    .map(|k| ((i * 7 + k * 3) % 5) as f64 * ((j * 7 + k * 3) % 5) as f64)
                    .sum();
                a.add(i, j, s * 0.1 + if i == j { 1.0 } else { 0.0 });
            }
        }
        let l = a.cholesky().unwrap();
        let x: Vec<f64> = (0..n).map(|i| i as f64 - 3.0).collect();
        let b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| a.get(i, j) * x[j]).sum())
            .collect();
        let got = l.solve_factored(&b);
        for (g, w) in got.iter().zip(&x) {
            assert!((g - w).abs() < 1e-10, "{g} {w}");
        }
        // Each diagonal block of the inverse against solves of unit vectors.
        let blocks = l.inverse_blocks::<3>();
        for (bi, blk) in blocks.iter().enumerate() {
            for q in 0..3 {
                let mut e = vec![0.0; n];
                e[3 * bi + q] = 1.0;
                let col = l.solve_factored(&e);
                for p in 0..3 {
                    assert!((blk[p][q] - col[3 * bi + p]).abs() < 1e-12);
                }
            }
        }
        assert!((a.quad(&x) - x.iter().zip(&b).map(|(u, v)| u * v).sum::<f64>()).abs() < 1e-9);
        // A singular matrix has no factor.
        let mut s = Dense::zeros(2);
        for (i, j) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            s.add(i, j, 1.0);
        }
        assert!(s.cholesky().is_none());
    }
}

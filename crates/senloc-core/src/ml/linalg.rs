//! Tiny dense linear algebra for 2x2 and 3x3 symmetric systems, the sizes the locator needs.

/// A symmetric matrix of size 2 or 3, stored full, row-major.
pub(super) type Sym = [[f64; 3]; 3];

/// Inverse of the leading `n` x `n` block of a symmetric positive (semi)definite matrix;
/// `None` when it is singular to working precision.
pub(crate) fn inv_sym(a: &Sym, n: usize) -> Option<Sym> {
    let mut out = [[0.0; 3]; 3];
    match n {
        1 => {
            if a[0][0].is_nan() || a[0][0] <= 0.0 {
                return None;
            }
            out[0][0] = 1.0 / a[0][0];
        }
        2 => {
            let d = a[0][0] * a[1][1] - a[0][1] * a[1][0];
            let scale = a[0][0] * a[1][1];
            if !d.is_finite() || d <= 1e-14 * scale {
                return None;
            }
            out[0][0] = a[1][1] / d;
            out[1][1] = a[0][0] / d;
            out[0][1] = -a[0][1] / d;
            out[1][0] = out[0][1];
        }
        3 => {
            let c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1];
            let c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2];
            let c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
            let d = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;
            let scale = a[0][0] * a[1][1] * a[2][2];
            if !d.is_finite() || d <= 1e-14 * scale {
                return None;
            }
            out[0][0] = c00 / d;
            out[0][1] = c01 / d;
            out[0][2] = c02 / d;
            out[1][1] = (a[0][0] * a[2][2] - a[0][2] * a[2][0]) / d;
            out[1][2] = (a[0][2] * a[1][0] - a[0][0] * a[1][2]) / d;
            out[2][2] = (a[0][0] * a[1][1] - a[0][1] * a[1][0]) / d;
            out[1][0] = out[0][1];
            out[2][0] = out[0][2];
            out[2][1] = out[1][2];
        }
        _ => return None,
    }
    Some(out)
}

/// `a * v` on the leading `n` block.
pub(super) fn mul_vec(a: &Sym, v: &[f64; 3], n: usize) -> [f64; 3] {
    let mut out = [0.0; 3];
    for i in 0..n {
        for j in 0..n {
            out[i] += a[i][j] * v[j];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn inverse_times_matrix_is_identity() {
        let a: Sym = [[4.0, 1.0, 0.5], [1.0, 3.0, -0.2], [0.5, -0.2, 2.0]];
        for n in 1..=3 {
            let inv = inv_sym(&a, n).unwrap();
            for i in 0..n {
                for j in 0..n {
                    let s: f64 = (0..n).map(|k| a[i][k] * inv[k][j]).sum();
                    assert_abs_diff_eq!(s, if i == j { 1.0 } else { 0.0 }, epsilon = 1e-12);
                }
            }
        }
        let singular: Sym = [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(inv_sym(&singular, 2).is_none());
        assert!(inv_sym(&singular, 3).is_none());
    }
}

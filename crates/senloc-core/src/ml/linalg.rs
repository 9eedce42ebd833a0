//! Tiny dense linear algebra for the small symmetric systems the locator needs (up to
//! four unknowns: x, y, the bias, a clock offset), by Cholesky: they are positive
//! (semi)definite information matrices, and a pivot that vanishes beside its diagonal
//! is the honest test of an unknown the data do not fix.

/// A symmetric 4x4 matrix, stored full, row-major; the leading `n` x `n` block is used.
pub(crate) type Sym = [[f64; 4]; 4];

/// A 2x2 matrix: the information or covariance of a two-component nuisance (a wind).
pub(crate) type Pair = [[f64; 2]; 2];

/// Inverse of the leading `n` x `n` block of a symmetric positive (semi)definite matrix;
/// `None` when it is singular to working precision (a pivot below 1e-14 of its diagonal
/// entry, or not finite).
pub(crate) fn inv_sym<const M: usize>(a: &[[f64; M]; M], n: usize) -> Option<[[f64; M]; M]> {
    if n == 0 || n > M {
        return None;
    }
    // Cholesky: a = L L^T.
    let mut l = [[0.0; M]; M];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if !s.is_finite() || s <= 1e-14 * a[i][i].abs() {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    // L^-1, then a^-1 = L^-T L^-1.
    let mut li = [[0.0; M]; M];
    for i in 0..n {
        li[i][i] = 1.0 / l[i][i];
        for j in 0..i {
            let mut s = 0.0;
            for k in j..i {
                s -= l[i][k] * li[k][j];
            }
            li[i][j] = s / l[i][i];
        }
    }
    let mut out = [[0.0; M]; M];
    for i in 0..n {
        for j in 0..=i {
            let mut s = 0.0;
            for k in i..n {
                s += li[k][i] * li[k][j];
            }
            out[i][j] = s;
            out[j][i] = s;
        }
    }
    Some(out)
}

/// `a v` on the leading `n` entries.
pub(super) fn mul_vec(a: &Sym, v: &[f64; 4], n: usize) -> [f64; 4] {
    let mut out = [0.0; 4];
    for i in 0..n {
        for j in 0..n {
            out[i] += a[i][j] * v[j];
        }
    }
    out
}

/// Eliminates the leading `n` unknowns from a joint information `[[F, C], [C^T, W]]`
/// (`F` the leading `n` x `n` of `own`, `C` its `n` x 2 cross terms with two nuisance
/// unknowns, `W` theirs): the information left on the nuisance, `W - C^T F^-1 C` (the
/// Schur complement), and how the eliminated unknowns move per unit of it, `-F^-1 C`.
/// The one elimination of the wind, in a field's estimate and in its bound. `None` when
/// `F` is singular.
pub(crate) fn eliminate(
    own: &Sym,
    cross: &[[f64; 2]; 4],
    w: &Pair,
    n: usize,
) -> Option<(Pair, [[f64; 2]; 4])> {
    let inv = inv_sym(own, n)?;
    let mut moves = [[0.0; 2]; 4];
    for a in 0..n {
        for c in 0..2 {
            moves[a][c] = -(0..n).map(|b| inv[a][b] * cross[b][c]).sum::<f64>();
        }
    }
    let mut schur = *w;
    for c in 0..2 {
        for e in 0..2 {
            schur[c][e] += (0..n).map(|b| cross[b][c] * moves[b][e]).sum::<f64>();
        }
    }
    Some((schur, moves))
}

/// The information of the other unknowns with unknown `k` eliminated: the one-slot Schur
/// complement `I - I[.,k] I[k,.] / I[k,k]`, what they are known to with `k` unknown; the
/// slots keep their places (and `k`'s row and column become 0). [`eliminate`] is the same
/// rule for a block of unknowns onto a two-component nuisance. Where `k` carries no
/// information, nothing is taken from the others.
pub(crate) fn eliminate_slot(info: &Sym, n: usize, k: usize) -> Sym {
    let mut out = *info;
    let d = info[k][k];
    if d > 0.0 {
        for i in 0..n {
            for j in 0..n {
                out[i][j] -= info[i][k] * info[k][j] / d;
            }
        }
    }
    out
}

/// Adds `S Sigma S^T` to the leading `n` x `n` of `cov`: the covariance that a nuisance
/// of covariance `sigma` (a field's wind, a track's GPS offset) gives the unknowns that
/// move with it by `S` (`n` x 2, rows of `s`). The one rule of that update, for the wind
/// in a field's answers and bound and for a track's offset in the fit and the bound.
pub fn add_spread<const M: usize>(
    cov: &mut [[f64; M]; M],
    s: &[[f64; 2]],
    sigma: &[[f64; 2]; 2],
    n: usize,
) {
    let n = n.min(M).min(s.len());
    for a in 0..n {
        for b in 0..n {
            let mut v = 0.0;
            for c in 0..2 {
                for d in 0..2 {
                    v += s[a][c] * sigma[c][d] * s[b][d];
                }
            }
            cov[a][b] += v;
        }
    }
}

/// Adds to `cov` (leading `n` x `n`) the covariance a common offset of standard
/// deviation `sd` per axis gives through the sensitivity `inv m` (`inv` symmetric, `m`
/// n x 2): `sd^2 (inv m)(inv m)^T` by [`add_spread`]. A pass's track error, in the fit
/// and in the bound.
pub(crate) fn add_offset_share(cov: &mut Sym, inv: &Sym, m: &[[f64; 2]; 4], sd: f64, n: usize) {
    let mut sens = [[0.0; 2]; 4];
    for a in 0..n {
        for c in 0..2 {
            sens[a][c] = (0..n).map(|b| inv[a][b] * m[b][c]).sum();
        }
    }
    let v = sd * sd;
    add_spread(cov, &sens, &[[v, 0.0], [0.0, v]], n);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_of_a_known_matrix() {
        let a: [[f64; 3]; 3] = [[4.0, 1.0, 0.5], [1.0, 3.0, -0.2], [0.5, -0.2, 2.0]];
        let inv = inv_sym(&a, 3).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let p: f64 = (0..3).map(|k| a[i][k] * inv[k][j]).sum();
                assert!((p - f64::from(u8::from(i == j))).abs() < 1e-12);
            }
        }
        let b: Sym = [
            [4.0, 1.0, 0.5, 0.1],
            [1.0, 3.0, -0.2, 0.3],
            [0.5, -0.2, 2.0, -0.4],
            [0.1, 0.3, -0.4, 1.5],
        ];
        let inv = inv_sym(&b, 4).unwrap();
        for i in 0..4 {
            for j in 0..4 {
                let p: f64 = (0..4).map(|k| b[i][k] * inv[k][j]).sum();
                assert!((p - f64::from(u8::from(i == j))).abs() < 1e-12);
            }
        }
        // The leading 2x2 block alone: its closed form.
        let inv2 = inv_sym(&b, 2).unwrap();
        let d = 4.0 * 3.0 - 1.0;
        assert!((inv2[0][0] - 3.0 / d).abs() < 1e-15 && (inv2[0][1] + 1.0 / d).abs() < 1e-15);
        let singular: [[f64; 3]; 3] = [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(inv_sym(&singular, 3).is_none());
        assert!(inv_sym(&singular, 1).is_some());
    }

    /// The elimination against the joint inverse: the nuisance's block of the inverse of
    /// `[[F, C], [C^T, W]]` is the inverse of the Schur complement, and its cross block is
    /// the moves times it (block inversion); the spread of that covariance through the
    /// moves is what the joint inverse adds to `F^-1`.
    /// The inverse of a slot-eliminated information over the kept slots is the joint
    /// inverse's block of them (block inversion).
    #[test]
    fn a_slot_eliminated_is_the_joint_inverse_without_it() {
        let joint: Sym = [
            [4.0, 1.0, 0.5, 0.1],
            [1.0, 3.0, -0.2, 0.3],
            [0.5, -0.2, 2.0, -0.4],
            [0.1, 0.3, -0.4, 1.5],
        ];
        let full = inv_sym(&joint, 4).unwrap();
        for k in 0..4 {
            let reduced = eliminate_slot(&joint, 4, k);
            let keep: Vec<usize> = (0..4).filter(|&i| i != k).collect();
            let mut sub: Sym = [[0.0; 4]; 4];
            for (a, &i) in keep.iter().enumerate() {
                assert!(reduced[i][k].abs() < 1e-12 && reduced[k][i].abs() < 1e-12);
                for (b, &j) in keep.iter().enumerate() {
                    sub[a][b] = reduced[i][j];
                }
            }
            let inv = inv_sym(&sub, 3).unwrap();
            for (a, &i) in keep.iter().enumerate() {
                for (b, &j) in keep.iter().enumerate() {
                    assert!((inv[a][b] - full[i][j]).abs() < 1e-12, "{k}: {i} {j}");
                }
            }
        }
    }

    #[test]
    fn elimination_matches_the_joint_inverse() {
        let joint: Sym = [
            [4.0, 1.0, 0.5, 0.1],
            [1.0, 3.0, -0.2, 0.3],
            [0.5, -0.2, 2.0, -0.4],
            [0.1, 0.3, -0.4, 1.5],
        ];
        let mut own: Sym = [[0.0; 4]; 4];
        let mut cross = [[0.0; 2]; 4];
        for a in 0..2 {
            for b in 0..2 {
                own[a][b] = joint[a][b];
            }
            cross[a] = [joint[a][2], joint[a][3]];
        }
        let w = [[joint[2][2], joint[2][3]], [joint[3][2], joint[3][3]]];
        let (schur, moves) = eliminate(&own, &cross, &w, 2).unwrap();
        let full = inv_sym(&joint, 4).unwrap();
        let cw = inv_sym(&schur, 2).unwrap();
        for c in 0..2 {
            for e in 0..2 {
                assert!((cw[c][e] - full[2 + c][2 + e]).abs() < 1e-12);
            }
        }
        for a in 0..2 {
            for c in 0..2 {
                let want: f64 = (0..2).map(|e| moves[a][e] * cw[e][c]).sum();
                assert!((full[a][2 + c] - want).abs() < 1e-12);
            }
        }
        let mut cov = inv_sym(&own, 2).unwrap();
        add_spread(&mut cov, &moves, &cw, 2);
        for a in 0..2 {
            for b in 0..2 {
                assert!((cov[a][b] - full[a][b]).abs() < 1e-12, "{a}{b}");
            }
        }
        assert!(eliminate(&[[0.0; 4]; 4], &cross, &w, 2).is_none());
    }
}

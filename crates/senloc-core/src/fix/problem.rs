//! A group's bearings as a least-squares problem: moved to a local origin, with each
//! bearing's residual, the objective `sum w (2 sin(r/2))^2` and its Gauss-Newton model.

use super::StationBearing;
use crate::angle::wrap_pi;

/// `(2 sin(r/2))^2 = 2 (1 - cos r)`.
pub(super) fn pseudo_sq(r: f64) -> f64 {
    let h = 2.0 * (0.5 * r).sin();
    h * h
}

/// The bearings of a group moved to a local origin (the stations' bounding-box centre), so
/// that far-off coordinates (UTM northings of 4e6 m) cost no precision.
pub(super) struct Problem<'a> {
    pub(super) obs: &'a [StationBearing],
    pub(super) ox: f64,
    pub(super) oy: f64,
    /// Station coordinates about the origin.
    pub(super) pts: Vec<[f64; 2]>,
    /// The stations' spread: the diagonal of their bounding box (m).
    pub(super) spread: f64,
}

impl<'a> Problem<'a> {
    pub(super) fn new(obs: &'a [StationBearing]) -> Self {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for o in obs {
            x0 = x0.min(o.x);
            x1 = x1.max(o.x);
            y0 = y0.min(o.y);
            y1 = y1.max(o.y);
        }
        let (ox, oy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        Problem {
            obs,
            ox,
            oy,
            pts: obs.iter().map(|o| [o.x - ox, o.y - oy]).collect(),
            spread: (x1 - x0).hypot(y1 - y0),
        }
    }

    pub(super) fn n(&self) -> usize {
        self.obs.len()
    }

    /// The bearing toward `s` from station `i`, and its gradient.
    pub(super) fn mu(&self, i: usize, s: [f64; 2]) -> (f64, [f64; 2]) {
        let (e, n) = (s[0] - self.pts[i][0], s[1] - self.pts[i][1]);
        let r2 = (e * e + n * n).max(1e-300);
        (e.atan2(n), [n / r2, -e / r2])
    }

    pub(super) fn residual(&self, i: usize, s: [f64; 2]) -> f64 {
        wrap_pi(self.obs[i].bearing - self.mu(i, s).0)
    }

    /// The objective `sum w (2 sin(r/2))^2 = sum 2 w (1 - cos r)`, in the first form,
    /// which keeps its relative precision where `1 - cos r` would cancel.
    pub(super) fn objective(&self, w: &[f64], s: [f64; 2]) -> f64 {
        (0..self.n())
            .map(|i| w[i] * pseudo_sq(self.residual(i, s)))
            .sum()
    }

    /// The objective, the Gauss-Newton half-gradient `g = J^T W pr` and `H = J^T W J`.
    pub(super) fn linearise(&self, w: &[f64], s: [f64; 2]) -> (f64, [f64; 2], [[f64; 2]; 2]) {
        let (mut f, mut g, mut h) = (0.0, [0.0; 2], [[0.0; 2]; 2]);
        for i in 0..self.n() {
            if w[i] == 0.0 {
                continue;
            }
            let (mu, gr) = self.mu(i, s);
            let r = wrap_pi(self.obs[i].bearing - mu);
            let half = 0.5 * r;
            let pr = 2.0 * half.sin();
            let j = [-half.cos() * gr[0], -half.cos() * gr[1]];
            f += w[i] * pr * pr;
            for a in 0..2 {
                g[a] += w[i] * j[a] * pr;
                for b in 0..2 {
                    h[a][b] += w[i] * j[a] * j[b];
                }
            }
        }
        (f, g, h)
    }

    /// Distance from `s` to the nearest station, and its index.
    pub(super) fn nearest(&self, s: [f64; 2]) -> (f64, usize) {
        let mut best = (f64::INFINITY, 0);
        for (i, p) in self.pts.iter().enumerate() {
            let d = (s[0] - p[0]).hypot(s[1] - p[1]);
            if d < best.0 {
                best = (d, i);
            }
        }
        best
    }

    /// How close two stations are to count as one place.
    pub(super) fn colocated_tol(&self) -> f64 {
        1e-9 * self.spread
    }
}

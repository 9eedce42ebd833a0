//! Where the solver starts: the least-squares intersection of the bearing lines (the
//! closed-form fix, `Lsq`) and the crossings of pairs of bearing rays ahead of both
//! stations, since the likelihood has more than one peak.

use super::problem::Problem;

impl Problem<'_> {
    /// The least-squares intersection of the bearing lines (local coordinates).
    pub(super) fn lsq(&self) -> Option<[f64; 2]> {
        // Minimise sum ((x - x_i) cos th - (y - y_i) sin th)^2: linear in (x, y).
        let (mut a, mut bm, mut d, mut g0, mut g1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (o, p) in self.obs.iter().zip(&self.pts) {
            let (s, c) = o.bearing.sin_cos();
            let rhs = p[0] * c - p[1] * s;
            a += c * c;
            bm += -c * s;
            d += s * s;
            g0 += c * rhs;
            g1 += -s * rhs;
        }
        let det = a * d - bm * bm;
        if det.is_nan() || det <= 1e-12 * (a + d).powi(2) {
            return None;
        }
        Some([(d * g0 - bm * g1) / det, (a * g1 - bm * g0) / det])
    }

    /// Where the rays of bearings `i` and `j` cross ahead of both stations.
    fn ray_crossing(&self, i: usize, j: usize) -> Option<[f64; 2]> {
        let (p, q) = (self.pts[i], self.pts[j]);
        let u = [self.obs[i].bearing.sin(), self.obs[i].bearing.cos()];
        let v = [self.obs[j].bearing.sin(), self.obs[j].bearing.cos()];
        let cross = u[0] * v[1] - u[1] * v[0];
        if cross.abs() < 1e-6 {
            return None;
        }
        let d = [q[0] - p[0], q[1] - p[1]];
        let t = (d[0] * v[1] - d[1] * v[0]) / cross;
        let s = (d[0] * u[1] - d[1] * u[0]) / cross;
        (t > 0.0 && s > 0.0).then(|| [p[0] + t * u[0], p[1] + t * u[1]])
    }

    /// The starts of the maximum likelihood: the least-squares intersection, then the
    /// forward crossings of pairs of a sample of bearings spread through the group.
    pub(super) fn starts(&self) -> Vec<[f64; 2]> {
        let n = self.n();
        let mut out: Vec<[f64; 2]> = self.lsq().into_iter().collect();
        let m = match n {
            0..=64 => 8,
            65..=10_000 => 4,
            _ => 2,
        }
        .min(n);
        let sample: Vec<usize> = (0..m).map(|k| k * n / m).collect();
        for (a, &i) in sample.iter().enumerate() {
            for &j in &sample[a + 1..] {
                if let Some(c) = self.ray_crossing(i, j) {
                    out.push(c);
                }
            }
        }
        out
    }
}

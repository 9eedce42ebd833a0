//! A peak on a station: approaching a station along its own bearing makes that residual
//! vanish, so where the other bearings point at a station the likelihood rises toward it
//! and the fix is the station itself, from the other bearings.

use super::Termination;
use super::problem::{Problem, pseudo_sq};
use super::trust::Run;

/// Whether the likelihood peaks on a station rather than at `best`: the station (its
/// bearing's index) and how many bearings were taken there, with the lower of the two
/// objectives. The closed form is no peak and is never moved.
pub(super) fn peak_on_station(p: &Problem<'_>, best: &Run) -> (Option<(usize, usize)>, f64) {
    let mut best_f = best.f;
    let mut on_station = None;
    if best.termination == Termination::ClosedForm {
        return (on_station, best_f);
    }
    let tol = p.colocated_tol();
    // The limits at the stations nearest to the fix, and the one the run ended on.
    let mut cands = nearest_stations(p, best.s, 8, tol);
    if let Some(k) = best.station {
        cands.insert(0, k);
    }
    let mut best_limit: Option<(f64, usize, usize)> = None;
    for k in cands {
        let (lim, count) = station_limit(p, &best.weights, k, tol);
        // A station holding every bearing leaves none to place a source there.
        if count < p.n() && best_limit.is_none_or(|b| lim < b.0) {
            best_limit = Some((lim, k, count));
        }
    }
    if let Some((lim, k, count)) = best_limit {
        let at_station = best.termination == Termination::OnStation;
        if at_station || lim < best.f - 1e-12 * (1.0 + best.f) {
            on_station = Some((k, count));
            best_f = best_f.min(lim);
        }
    }
    (on_station, best_f)
}

/// The limit of the objective approaching station `k` along the best direction: the
/// bearings taken elsewhere as at the station, those taken at the station (within `tol`)
/// at their weighted mean direction.
fn station_limit(p: &Problem<'_>, w: &[f64], k: usize, tol: f64) -> (f64, usize) {
    let at = p.pts[k];
    let (mut f, mut ws, mut sx, mut cx, mut count) = (0.0, 0.0, 0.0, 0.0, 0);
    for i in 0..p.n() {
        let q = p.pts[i];
        if (q[0] - at[0]).hypot(q[1] - at[1]) <= tol {
            ws += w[i];
            sx += w[i] * p.obs[i].bearing.sin();
            cx += w[i] * p.obs[i].bearing.cos();
            count += 1;
        } else {
            f += w[i] * pseudo_sq(p.residual(i, at));
        }
    }
    (f + 2.0 * (ws - sx.hypot(cx)), count)
}

/// Up to `m` stations nearest to `s`, distinct in position, in order of distance.
fn nearest_stations(p: &Problem<'_>, s: [f64; 2], m: usize, tol: f64) -> Vec<usize> {
    let mut d: Vec<(f64, usize)> = p
        .pts
        .iter()
        .enumerate()
        .map(|(i, q)| ((s[0] - q[0]).hypot(s[1] - q[1]), i))
        .collect();
    // Enough candidates to find m distinct positions among repeated stations, in linear
    // time.
    let keep = (4 * m).min(d.len());
    if keep < d.len() {
        d.select_nth_unstable_by(keep, |a, b| a.0.total_cmp(&b.0));
        d.truncate(keep);
    }
    d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut out: Vec<usize> = Vec::new();
    for (_, i) in d {
        let q = p.pts[i];
        if out
            .iter()
            .all(|&j| (p.pts[j][0] - q[0]).hypot(p.pts[j][1] - q[1]) > tol)
        {
            out.push(i);
            if out.len() == m {
                break;
            }
        }
    }
    out
}

//! Helpers the io tests share.

use std::path::Path;

/// The reports of a text whose times are seconds, as rows.
pub(crate) fn parse_reports(
    text: &str,
    p: &Path,
) -> Result<Vec<senloc_io::ReportRow>, senloc_io::InputError> {
    Ok(senloc_io::parse_reports_timed(text, p)?
        .into_iter()
        .map(|r| r.row)
        .collect())
}

/// Twice the signed area of a ring (positive: counter-clockwise).
pub(crate) fn signed_area(ring: &[[f64; 2]]) -> f64 {
    let [x0, y0] = ring[0];
    ring.windows(2)
        .map(|w| (w[0][0] - x0) * (w[1][1] - y0) - (w[1][0] - x0) * (w[0][1] - y0))
        .sum()
}

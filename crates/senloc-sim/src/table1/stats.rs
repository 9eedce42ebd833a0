//! The statistics of Table 1's Monte Carlo cells: each locator's mean and spread, and the
//! paired comparison of ml with classic (one-sided Wilcoxon signed-rank tests, settled
//! together by Holm's step-down procedure).

/// The level of the one-sided paired tests of ml against classic.
pub const TEST_LEVEL: f64 = 0.05;

/// Fewest non-tied pairs for which the signed-rank test's normal approximation is used;
/// below it a cell's comparison says "too few".
pub const MIN_PAIRS: usize = 10;

/// Mean and spread of one locator's radial errors in a cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stat {
    /// Mean radial error (m) over the trials that gave an answer; NaN if none did.
    pub mean: f64,
    /// Sample standard deviation of the radial errors (m); 0 for a single trial.
    pub sd: f64,
    pub ok: usize,
    /// Trials where the locator gave no answer (a degenerate fit); left out of the mean.
    pub failed: usize,
}

impl Stat {
    pub(crate) fn of(errors: &[Option<f64>]) -> Stat {
        let ok: Vec<f64> = errors.iter().flatten().copied().collect();
        let n = ok.len();
        let mean = if n == 0 {
            f64::NAN
        } else {
            ok.iter().sum::<f64>() / n as f64
        };
        let sd = if n < 2 {
            0.0
        } else {
            (ok.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        };
        Stat {
            mean,
            sd,
            ok: n,
            failed: errors.len() - n,
        }
    }
}

/// What the paired test says about ml against classic in one cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// ml's radial errors are significantly smaller.
    Better,
    /// No significant difference either way.
    NoDifference,
    /// ml's radial errors are significantly larger.
    Worse,
    /// Fewer than [`MIN_PAIRS`] trials in which the two differ.
    TooFew,
}

impl Verdict {
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Better => "better",
            Verdict::NoDifference => "no difference",
            Verdict::Worse => "WORSE",
            Verdict::TooFew => "too few",
        }
    }
}

/// Wilcoxon signed-rank test on the per-trial differences `ml - classic` of the radial
/// errors (a failed fit counts as an infinite error), one-sided both ways, by the normal
/// approximation with the tie and continuity corrections. In a [`Table1Result`](super::Table1Result) the
/// verdicts are Holm-corrected over all the table's tests at [`TEST_LEVEL`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairedTest {
    /// Pairs that differ (ties dropped).
    pub n: usize,
    /// Pairs where ml's error is smaller.
    pub ml_smaller: usize,
    /// P(as large a signed-rank sum if ml were no worse): small means ml is worse.
    pub p_ml_worse: f64,
    /// P(as small a signed-rank sum if ml were no better): small means ml is better.
    pub p_ml_better: f64,
    pub verdict: Verdict,
}

/// Settles the verdicts of one family of paired tests together: each direction (ml
/// better, ml worse) is a family of one-sided tests, one per Monte Carlo cell, and Holm's
/// step-down procedure keeps the chance of any false verdict in a family below
/// [`TEST_LEVEL`]. Per-cell tests at that level would call about one cell in twenty
/// different where the two locators are alike.
pub(crate) fn holm<'a>(tests: impl Iterator<Item = &'a mut PairedTest>) {
    let mut tests: Vec<&mut PairedTest> = tests.filter(|t| t.verdict != Verdict::TooFew).collect();
    let better = holm_rejects(&tests.iter().map(|t| t.p_ml_better).collect::<Vec<_>>());
    let worse = holm_rejects(&tests.iter().map(|t| t.p_ml_worse).collect::<Vec<_>>());
    for (i, t) in tests.iter_mut().enumerate() {
        t.verdict = if better[i] {
            Verdict::Better
        } else if worse[i] {
            Verdict::Worse
        } else {
            Verdict::NoDifference
        };
    }
}

/// Which of the hypotheses with p-values `p` Holm's step-down procedure rejects at
/// [`TEST_LEVEL`]: the k-th smallest (from 0) while it is at most `level / (m - k)`.
fn holm_rejects(p: &[f64]) -> Vec<bool> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut out = vec![false; m];
    for (k, &i) in order.iter().enumerate() {
        if p[i] > TEST_LEVEL / (m - k) as f64 {
            break;
        }
        out[i] = true;
    }
    out
}

/// The one-sided Wilcoxon signed-rank tests of [`PairedTest`].
pub fn paired_test(classic: &[Option<f64>], ml: &[Option<f64>]) -> PairedTest {
    let inf = f64::INFINITY;
    let mut d: Vec<f64> = classic
        .iter()
        .zip(ml)
        .filter_map(|(c, m)| {
            let (c, m) = (c.unwrap_or(inf), m.unwrap_or(inf));
            if c == m {
                return None;
            }
            // Both failed is a tie; one failed is the largest difference of its sign.
            Some(if c == inf {
                -inf
            } else if m == inf {
                inf
            } else {
                m - c
            })
        })
        .collect();
    d.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let n = d.len();
    let ml_smaller = d.iter().filter(|&&x| x < 0.0).count();
    if n < MIN_PAIRS {
        return PairedTest {
            n,
            ml_smaller,
            p_ml_worse: f64::NAN,
            p_ml_better: f64::NAN,
            verdict: Verdict::TooFew,
        };
    }
    // Average ranks over ties of |d|.
    let (mut w_plus, mut tie_term) = (0.0, 0.0);
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && d[j].abs() == d[i].abs() {
            j += 1;
        }
        let rank = (i + 1 + j) as f64 / 2.0;
        let t = (j - i) as f64;
        tie_term += t * t * t - t;
        w_plus += rank * d[i..j].iter().filter(|&&x| x > 0.0).count() as f64;
        i = j;
    }
    let nf = n as f64;
    let mean = nf * (nf + 1.0) / 4.0;
    let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - tie_term / 48.0;
    let sd = var.max(f64::MIN_POSITIVE).sqrt();
    let p_ml_worse = normal_cdf(-(w_plus - mean - 0.5) / sd);
    let p_ml_better = normal_cdf((w_plus - mean + 0.5) / sd);
    // A single test's verdict; `run_table1` settles the table's together (see `holm`).
    let verdict = if p_ml_better < TEST_LEVEL {
        Verdict::Better
    } else if p_ml_worse < TEST_LEVEL {
        Verdict::Worse
    } else {
        Verdict::NoDifference
    };
    PairedTest {
        n,
        ml_smaller,
        p_ml_worse,
        p_ml_better,
        verdict,
    }
}

/// The standard normal distribution function ([`senloc_core::normal::cdf`]).
pub fn normal_cdf(z: f64) -> f64 {
    senloc_core::normal::cdf(z)
}

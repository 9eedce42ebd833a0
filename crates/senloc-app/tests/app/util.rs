//! What the test modules share: a loaded data set built in memory (no file read), as
//! `senloc_io::load` hands it to the pipeline; the growth ratio of a path's time.

use senloc_io::{Dataset, Loaded};

/// A planar data set (no frame, no epoch) as the loader gives it.
pub(crate) fn loaded(dataset: Dataset) -> Loaded {
    Loaded {
        dataset,
        frame: None,
        epoch: None,
        epoch_source: None,
        origin_source: None,
        geodetic: false,
        origin_given: false,
        notes: Vec::new(),
        bad_rows: Vec::new(),
    }
}

/// The least of three timings (s) of `f` run `times` times.
fn best(f: &dyn Fn(), times: usize) -> f64 {
    (0..3)
        .map(|_| {
            let t = std::time::Instant::now();
            for _ in 0..times {
                f();
            }
            t.elapsed().as_secs_f64() / times as f64
        })
        .fold(f64::INFINITY, f64::min)
        .max(1e-9)
}

/// How many times as long `large` (ten times `small`) takes: no time is asserted, only the
/// growth. The small one is timed ten times over, so that both timings are as long and a
/// machine shared with other work slows both alike; the least ratio of a few tries, so
/// that a moment of it does not fail a linear path, while a quadratic one (a ratio near
/// 100) fails every try.
pub(crate) fn growth(small: &dyn Fn(), large: &dyn Fn()) -> f64 {
    let mut least = f64::INFINITY;
    for _ in 0..10 {
        least = least.min(best(large, 1) / best(small, 10));
        if least < 20.0 {
            break;
        }
    }
    least
}

//! Monte Carlo checks of the modern locator against the Cramér–Rao bound and of its
//! ellipses' coverage; tolerances come from the Monte Carlo error of the trial counts.

use senloc_core::ml::Loss;
use senloc_sim::montecarlo::{McField, McMethod, run};

#[test]
fn ml_reaches_the_bound_and_classic_does_not_beat_it() {
    // 400 trials: the RMSE of a 2-D error is known to about 100/sqrt(2 * 400) = 3.5%, so
    // a locator at the bound reads within 0.88-1.12 at 3.5 standard errors.
    for &(off, sig) in &[(100.0, 0.5), (500.0, 2.0), (1000.0, 0.5)] {
        let f = McField::appendix_a(off, sig, 3.0);
        let b = f.bound(false).unwrap().rmse;
        let ml = run(&f, McMethod::Ml(Loss::L2), false, 400, 11, &|| {});
        let cl = run(&f, McMethod::Classic, false, 400, 11, &|| {});
        let (rm, rc) = (ml.rmse / b, cl.rmse / b);
        eprintln!(
            "off {off} sigma {sig}: crlb {b:.3} ml {rm:.3} classic {rc:.3} cover {:?}",
            ml.coverage
        );
        assert_eq!(ml.failures, 0);
        assert!((0.88..1.12).contains(&rm), "ml/crlb {rm}");
        assert!(rc > 0.88, "classic/crlb {rc}");
    }
}

#[test]
fn ellipses_cover_the_truth_95_percent() {
    // 2000 trials in all: the binomial standard error at 95% is 0.5%, so 93-97% is four of them.
    let mut hit = 0.0;
    let mut n = 0.0;
    for &(off, sig) in &[(100.0, 2.0), (500.0, 0.5), (1000.0, 2.0), (500.0, 2.0)] {
        let f = McField::appendix_a(off, sig, -4.0);
        let s = run(&f, McMethod::Ml(Loss::L2), false, 500, 5, &|| {});
        let c = s.coverage.unwrap();
        eprintln!("off {off} sigma {sig}: coverage {c}");
        hit += c * 500.0;
        n += 500.0;
    }
    let cov = hit / n;
    assert!((0.93..=0.97).contains(&cov), "coverage {cov}");
}

#[test]
fn robust_loss_keeps_within_1_2_of_the_clean_bound_at_5_percent_wild() {
    for &(off, sig) in &[(500.0, 0.5), (1000.0, 2.0)] {
        let mut f = McField::appendix_a(off, sig, 0.0);
        let b = f.bound(false).unwrap().rmse;
        f.contamination = 0.05;
        for loss in [Loss::HUBER, Loss::ANDREWS] {
            let s = run(&f, McMethod::Ml(loss), false, 300, 9, &|| {});
            eprintln!("off {off} sigma {sig} {loss:?}: {:.3}", s.rmse / b);
            assert!(s.rmse / b < 1.2, "{loss:?}: {}", s.rmse / b);
        }
        let l2 = run(&f, McMethod::Ml(Loss::L2), false, 300, 9, &|| {});
        eprintln!("off {off} sigma {sig} L2: {:.3}", l2.rmse / b);
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let f = McField::appendix_a(500.0, 2.0, 1.0);
    let go = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(&f, McMethod::Ml(Loss::L2), false, 64, 3, &|| {}))
    };
    assert_eq!(go(1), go(2));
}

#[test]
fn range_noise_model_reaches_the_heteroscedastic_bound() {
    // The report's sensor: sigma = K sqrt(D + 1) (eq. 37). The bound uses each report's
    // true sigma; ml told the model reaches it, ml assuming constant noise does not.
    use senloc_core::ml::NoiseModel;
    let mut f = McField::appendix_a(500.0, 0.001f64.to_degrees(), 2.0);
    f.range_noise = true;
    let b = f.bound(false).unwrap().rmse;
    f.ml_noise = NoiseModel::SqrtRange;
    let ranged = run(&f, McMethod::Ml(Loss::L2), false, 400, 21, &|| {});
    f.ml_noise = NoiseModel::Constant;
    let flat = run(&f, McMethod::Ml(Loss::L2), false, 400, 21, &|| {});
    eprintln!(
        "crlb {b:.3}: range model {:.3}, constant {:.3}, cover {:?}",
        ranged.rmse / b,
        flat.rmse / b,
        ranged.coverage
    );
    assert!(
        (0.88..1.12).contains(&(ranged.rmse / b)),
        "{}",
        ranged.rmse / b
    );
    assert!(ranged.rmse < flat.rmse);
    let c = ranged.coverage.unwrap();
    assert!((0.92..=0.98).contains(&c), "coverage {c}");
}

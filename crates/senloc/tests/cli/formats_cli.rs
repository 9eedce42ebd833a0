//! Formats, messages and limits where a user meets them: every count of bench, simulate,
//! locate refused in words (no panic, no huge allocation), simulate refusing what locate
//! would refuse, CSV text escaped against formulas yet read back, control characters in
//! ids escaped in KML, JSON and the terminal table, time zones by RFC 3339, bad HDOPs named.

use crate::util::{root, s, senloc, stderr};

/// Each run must end in a usage or data error (exit 2) in words, never a panic (101), an
/// abort (134) or an allocation it cannot make.
fn refused(args: &[&str]) -> String {
    let o = senloc(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    assert!(!e.contains("panicked") && !e.contains("memory allocation"), "{args:?}: {e}");
    e
}

#[test]
fn every_count_of_bench_is_capped_in_words() {
    const HUGE: &str = "18446744073709551615";
    for (args, says) in [
        (vec!["bench", "accuracy", "--trials", "10000000000"], "1..=1000000"),
        (vec!["bench", "accuracy", "--trials", HUGE], "1..=1000000"),
        (vec!["bench", "accuracy", "--trials", "0"], "1..=1000000"),
        (vec!["bench", "table1", "--trials", HUGE], "at most 100000"),
        (vec!["bench", "plan", "--repeat", HUGE], "1 to 1000 runs"),
        (vec!["bench", "plan", "--points", HUGE], "1 to 10000000 points"),
        (vec!["bench", "locate", "--sensors", HUGE], "1 to 1,000,000 sensors"),
        (vec!["bench", "locate", "--reports", HUGE], "3 to 10,000"),
    ] {
        let e = refused(&args);
        assert!(e.contains(says), "{args:?}: {e}");
    }
}

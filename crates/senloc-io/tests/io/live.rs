//! A data set grown report by report (`LiveData::extend`) against a load of all its reports
//! at once (`load_parts`): the same passes in the same order and the same skipped reports,
//! wherever the reports are cut and in whatever order the cuts come; and a reload asked
//! for exactly where a load of all of them would join or time them differently.

use std::path::Path;

use senloc_io::{
    Dataset, LiveData, LoadOptions, Reload, TimedReport, TrackFile, load_parts,
    parse_reports_timed, parse_track_file,
};

const REPORTS: &str = "station reports";

fn reports(text: &str) -> Vec<TimedReport> {
    parse_reports_timed(text, Path::new(REPORTS)).unwrap()
}

fn track(text: &str) -> Vec<TrackFile> {
    vec![parse_track_file(text, Path::new("track.csv"), None).unwrap()]
}

/// Two targets whose spans overlap from 50 to 100 s.
const TWO: &str = "target,time,x,y\na,0,0,0\na,100,5000,0\nb,50,0,1000\nb,150,0,6000\n";

/// Asserts that two data sets hold the same sensors with the same passes and skips (the
/// order of the sensors may differ: a sensor first heard late comes last).
fn same(live: &Dataset, all: &Dataset) {
    assert_eq!(live.tracks, all.tracks);
    assert_eq!(live.sensors.len(), all.sensors.len());
    for s in &all.sensors {
        let l = live
            .sensors
            .iter()
            .find(|x| x.id == s.id)
            .unwrap_or_else(|| panic!("sensor {} missing", s.id));
        assert_eq!(l, s, "sensor {}", s.id);
    }
}

/// A small xorshift: the cuts and the reports are seeded, never the clock's.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// `n` report lines over several sensors and targets: named, unnamed (matched by time,
/// some ambiguous, some outside every track), of an unknown target, of weight 0, with
/// many reports at one time.
fn report_lines(rng: &mut Rng, n: usize) -> Vec<String> {
    (0..n)
        .map(|_| {
            let sensor = format!("s{}", rng.below(7));
            let target = match rng.below(8) {
                0..=2 => "a",
                3..=4 => "b",
                5 => "zz",
                // No target named (set so after parsing: a CSV cell cannot be empty).
                _ => "-",
            };
            // Whole seconds, so that reports at one time are common.
            let time = rng.below(200) as f64 - 20.0;
            let bearing = rng.below(36000) as f64 / 100.0;
            let weight = if rng.below(10) == 0 { 0.0 } else { 1.0 };
            format!("{sensor},{target},{time},{bearing},{weight}")
        })
        .collect()
}

const HEADER: &str = "sensor,target,time,bearing,weight\n";

#[test]
fn growing_matches_a_load_of_every_report_whatever_the_cuts() {
    for seed in 1..=40u64 {
        let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
        let n = 30 + rng.below(120) as usize;
        let lines = report_lines(&mut rng, n);
        let mut all = reports(&format!("{HEADER}{}\n", lines.join("\n")));
        for r in &mut all {
            if r.row.target.as_deref() == Some("-") {
                r.row.target = None;
            }
        }
        let o = LoadOptions::default();
        let whole = load_parts(Path::new(REPORTS), all.clone(), Vec::new(), track(TWO), &o)
            .unwrap()
            .dataset;
        // The reports in pieces, in an order that is not the lines' (as reports that
        // waited for a track come after later ones): the first piece loads, the rest
        // extend.
        let mut order: Vec<usize> = (0..all.len()).collect();
        for k in 0..order.len() {
            if rng.below(4) == 0 {
                let j = k + rng.below((order.len() - k) as u64) as usize;
                order.swap(k, j);
            }
        }
        let first = 1 + rng.below(order.len() as u64 / 2) as usize;
        let mut head: Vec<usize> = order[..first].to_vec();
        // A load takes its reports in line order, as the station gives them.
        head.sort_unstable();
        let mut live = LiveData::load(
            Path::new(REPORTS),
            head.iter().map(|&i| all[i].clone()).collect(),
            track(TWO),
            &o,
        )
        .unwrap();
        let mut at = first;
        while at < order.len() {
            let len = 1 + rng.below(20) as usize;
            let piece: Vec<TimedReport> = order[at..(at + len).min(order.len())]
                .iter()
                .map(|&i| all[i].clone())
                .collect();
            at += len;
            let touched = live.extend(piece.clone(), &o).unwrap();
            // The sensors touched are those of the piece, by index.
            let mut want: Vec<usize> = piece
                .iter()
                .map(|r| live.sensor_index(&r.row.sensor).unwrap())
                .collect();
            want.sort_unstable();
            want.dedup();
            assert_eq!(touched, want, "seed {seed}");
        }
        same(&live.loaded().dataset, &whole);
    }
}

#[test]
fn utc_times_grow_in_place_until_one_would_move_the_epoch() {
    let track_text = "time,x,y\n2024-05-14T09:30:00Z,0,0\n2024-05-14T09:31:40Z,5000,0\n";
    let o = LoadOptions::default();
    let head =
        reports("sensor,time,bearing\nS,2024-05-14T09:30:10Z,10\nS,2024-05-14T09:30:20Z,20\n");
    let mut live = LiveData::load(Path::new(REPORTS), head.clone(), track(track_text), &o).unwrap();
    // Inside the epoch's second: the epoch stays, and the report goes where a load puts it.
    let mut later =
        reports("sensor,time,bearing\nS,2024-05-14T09:30:00.5Z,30\nT,2024-05-14T09:31:00Z,40\n");
    // Lines after the first reports', as the station numbers them.
    for (k, r) in later.iter_mut().enumerate() {
        r.row.line = k + 4;
    }
    assert_eq!(live.extend(later.clone(), &o), Ok(vec![0, 1]));
    let mut every = head.clone();
    every.extend(later);
    let whole = load_parts(Path::new(REPORTS), every, Vec::new(), track(track_text), &o).unwrap();
    assert_eq!(live.loaded().epoch, whole.epoch);
    same(&live.loaded().dataset, &whole.dataset);
    // Before the epoch, or in seconds beside UTC times: load them all again.
    let before = reports("sensor,time,bearing\nS,2024-05-14T09:29:59Z,30\n");
    assert_eq!(live.extend(before, &o), Err(Reload::TimeBase));
    let seconds = reports("sensor,time,bearing\nS,12,30\n");
    assert_eq!(live.extend(seconds, &o), Err(Reload::TimeBase));
    // The refused reports left the data set as it was.
    same(&live.loaded().dataset, &whole.dataset);
    // With the epoch given, any time is placed by it.
    let pinned = LoadOptions {
        time_epoch: whole.epoch,
        ..LoadOptions::default()
    };
    let mut live = LiveData::load(Path::new(REPORTS), head, track(track_text), &pinned).unwrap();
    let before = reports("sensor,time,bearing\nS,2024-05-14T09:29:59Z,30\n");
    assert_eq!(live.extend(before, &pinned), Ok(vec![0]));
    assert_eq!(live.extend(Vec::new(), &o), Err(Reload::Options));
}

#[test]
fn a_new_target_beside_the_only_track_asks_for_a_reload() {
    // One named track, and reports of one other target: that target is the track's.
    let one = "target,time,x,y\nT1,0,0,0\nT1,100,5000,0\n";
    let o = LoadOptions::default();
    let head = reports("sensor,target,time,bearing\nS,X,10,10\nS,X,20,20\n");
    let mut live = LiveData::load(Path::new(REPORTS), head, track(one), &o).unwrap();
    assert_eq!(live.loaded().dataset.sensors[0].n_reports(), 2);
    let same_target = reports("sensor,target,time,bearing\nS,X,30,30\n");
    assert_eq!(live.extend(same_target, &o), Ok(vec![0]));
    assert_eq!(live.loaded().dataset.sensors[0].n_reports(), 3);
    // A second target makes the first a stranger: every report is joined again.
    let other = reports("sensor,target,time,bearing\nS,Y,40,40\n");
    assert_eq!(live.extend(other, &o), Err(Reload::Targets));
    // With two tracks, a new name is only an unknown target, skipped in place.
    let head = reports("sensor,target,time,bearing\nS,a,10,10\n");
    let mut live = LiveData::load(Path::new(REPORTS), head, track(TWO), &o).unwrap();
    let unknown = reports("sensor,target,time,bearing\nS,zz,20,20\n");
    assert_eq!(live.extend(unknown, &o), Ok(vec![0]));
    let s = &live.loaded().dataset.sensors[0];
    assert_eq!(s.skipped.len(), 1);
    assert_eq!(s.skipped[0].reason.code(), "unknown_target");
}

// --- Tracks grown in place (`LiveData::extend_track`) against a load of all of it. ---

use proptest::prelude::*;
use senloc_core::{Track, Trajectory};
use senloc_io::time::{TimeValue, add_seconds, parse_rfc3339};
use senloc_io::track::{RawSample, RawTrack, SamplePos, TrackFormat};
use senloc_io::{Loaded, ReportRow, TrackGrowth};

/// How the times of a case are given.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Times {
    Seconds,
    /// UTC, the epoch taken from the data.
    Utc,
    /// UTC, the epoch given (as the station pins it).
    UtcPinned,
}

/// One case: the tracks' points (target, time in s, sample without its line), the
/// reports (target, time, ...), and the options.
struct Case {
    targets: Vec<&'static str>,
    /// Each target's points in time order: (time s, position, hdop).
    points: Vec<Vec<(f64, SamplePos, Option<f64>)>>,
    /// Reports: sensor, target, time (s), bearing, weight.
    reports: Vec<(String, Option<&'static str>, f64, f64, f64)>,
    times: Times,
    options: LoadOptions,
}

const ORIGIN: (f64, f64) = (45.07, 7.68);

fn utc(secs: f64) -> TimeValue {
    let base = parse_rfc3339("2024-05-14T09:30:00.25Z").unwrap();
    TimeValue::Utc(add_seconds(base, secs).unwrap())
}

impl Case {
    fn time(&self, s: f64) -> TimeValue {
        match self.times {
            Times::Seconds => TimeValue::Seconds(s),
            Times::Utc | Times::UtcPinned => utc(s),
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn case(
    seed: u64,
    geodetic: bool,
    origin: bool,
    hdop: bool,
    two: bool,
    ground_given: bool,
    times: u8,
    untargeted: bool,
) -> Case {
    let mut rng = Rng(seed | 1);
    let targets = if two { vec!["a", "b"] } else { vec!["a"] };
    let mut points = Vec::new();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in &targets {
        let n = 4 + rng.below(30) as usize;
        let mut t = rng.below(20) as f64 * 0.5 - 5.0;
        let (mut x, mut y) = (rng.below(2000) as f64 - 1000.0, rng.below(2000) as f64);
        let with_alt = rng.below(3) != 0;
        let mut v = Vec::new();
        for i in 0..n {
            // Most fixes 0.25-2 s apart, some gaps past the 10 s a GPS track allows.
            t += if rng.below(8) == 0 {
                12.0 + rng.below(20) as f64
            } else {
                0.25 * (1 + rng.below(8)) as f64
            };
            x += rng.below(100) as f64 - 50.0;
            y += rng.below(100) as f64 - 50.0;
            // Now and then a fix beyond the 50 km the flat frame is noted for.
            let far = if rng.below(15) == 0 {
                55_000.0 + rng.below(50) as f64 * 1000.0
            } else {
                0.0
            };
            let pos = if geodetic {
                SamplePos::Geodetic {
                    lat: ORIGIN.0 + y / 111_000.0,
                    lon: ORIGIN.1 + (x + far) / 78_600.0,
                    // Few altitudes, so that the lowest is often shared.
                    alt: with_alt.then(|| 250.0 + rng.below(6) as f64),
                }
            } else {
                SamplePos::Local {
                    x: x + far,
                    y,
                    z: rng.below(100) as f64,
                }
            };
            // The first fix always gives an HDOP: a track without one is refused.
            let h =
                (hdop && (i == 0 || rng.below(5) != 0)).then(|| 0.8 + rng.below(30) as f64 * 0.1);
            v.push((t, pos, h));
        }
        lo = lo.min(v[0].0);
        hi = hi.max(t);
        points.push(v);
    }
    let m = 20 + rng.below(60) as usize;
    let reports = (0..m)
        .map(|_| {
            let sensor = format!("s{}", rng.below(5));
            let target = if untargeted && rng.below(5) == 0 {
                None
            } else {
                Some(targets[rng.below(targets.len() as u64) as usize])
            };
            let time = lo - 5.0 + rng.below(((hi - lo + 10.0) * 4.0) as u64 + 1) as f64 * 0.25;
            let bearing = rng.below(3600) as f64 / 10.0;
            let weight = if rng.below(10) == 0 { 0.0 } else { 1.0 };
            (sensor, target, time, bearing, weight)
        })
        .collect();
    let times = [Times::Seconds, Times::Utc, Times::UtcPinned][usize::from(times % 3)];
    let options = LoadOptions {
        origin: origin.then_some(ORIGIN),
        ground_alt: ground_given.then_some(240.0),
        track_sigma_from_hdop: hdop.then_some(5.0),
        time_epoch: (times == Times::UtcPinned)
            .then(|| parse_rfc3339("2024-05-14T09:29:00Z").unwrap()),
        ..LoadOptions::default()
    };
    Case {
        targets,
        points,
        reports,
        times,
        options,
    }
}

/// The station's track files: one a target, its points (line, target index, point
/// index) sorted by time.
fn files_of(c: &Case, fed: &[(usize, usize, usize)]) -> Vec<TrackFile> {
    c.targets
        .iter()
        .enumerate()
        .filter_map(|(ti, name)| {
            let mut mine: Vec<&(usize, usize, usize)> = fed.iter().filter(|p| p.1 == ti).collect();
            mine.sort_by(|a, b| c.points[a.1][a.2].0.total_cmp(&c.points[b.1][b.2].0));
            let samples: Vec<RawSample> = mine.iter().map(|&&p| sample(c, p)).collect();
            (samples.len() >= 2).then(|| TrackFile {
                path: format!("station track {name}").into(),
                format: TrackFormat::Csv,
                tracks: vec![RawTrack {
                    id: Some(name.to_string()),
                    first_line: samples[0].line,
                    samples,
                }],
                notes: (ti == 1)
                    .then(|| "a reader's note".to_string())
                    .into_iter()
                    .collect(),
            })
        })
        .collect()
}

fn sample(c: &Case, (line, ti, pi): (usize, usize, usize)) -> RawSample {
    let (t, pos, hdop) = c.points[ti][pi];
    RawSample {
        line,
        time: c.time(t),
        pos,
        hdop,
    }
}

fn report(c: &Case, i: usize) -> TimedReport {
    let (sensor, target, time, bearing, weight) = &c.reports[i];
    TimedReport {
        row: ReportRow {
            sensor: sensor.clone(),
            target: target.map(str::to_string),
            time: match c.times {
                Times::Seconds => *time,
                _ => 0.0,
            },
            bearing_deg: *bearing,
            weight: *weight,
            sigma_deg: None,
            snr: None,
            line: 10_000 + i,
        },
        time: c.time(*time),
    }
}

/// A data set with its sensors in the order of their names (one grown in place lists a
/// sensor first heard late last), in full, to the bit.
fn canon(l: &Loaded) -> String {
    let mut c = l.clone();
    c.dataset.sensors.sort_by(|a, b| a.id.cmp(&b.id));
    format!("{c:?}")
}

fn load_all(
    c: &Case,
    reports: &[usize],
    points: &[(usize, usize, usize)],
) -> Result<LiveData, senloc_io::LoadError> {
    let mut rs = reports.to_vec();
    rs.sort_unstable();
    LiveData::load(
        Path::new(REPORTS),
        rs.iter().map(|&i| report(c, i)).collect(),
        files_of(c, points),
        &c.options,
    )
}

/// Whether the track knows the same of every time a report of `p` may have been
/// emitted at (received up to a minute after): position, velocity, coverage.
fn same_for(before: &Track, after: &Track, times: &[f64]) -> bool {
    times.iter().all(|&t| {
        [0.0, 0.25, 0.5, 1.0, 1.5, 3.0, 10.0, 30.0, 59.0]
            .iter()
            .all(|off| {
                let e = t - off;
                before.position(e) == after.position(e)
                    && before.velocity(e) == after.velocity(e)
                    && before.uncovered(e) == after.uncovered(e)
            })
    }) && before.position_sigma() == after.position_sigma()
}

/// What became of a case's batches of points.
#[derive(Debug, Default)]
struct Outcome {
    in_place: usize,
    reloads: usize,
}

/// Grows a data set as the station does (track points in batches, and after each the
/// reports the tracks now reach), loading it whole again where it says so; then checks
/// it against a load of all of it.
fn grow_and_compare(c: &Case, seed: u64) -> Result<Outcome, TestCaseError> {
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut line = 1usize;
    let mut first: Vec<(usize, usize, usize)> = Vec::new();
    let mut later: Vec<(usize, usize)> = Vec::new();
    for (ti, v) in c.points.iter().enumerate() {
        let cut = 2 + rng.below(v.len() as u64 - 1) as usize;
        for pi in 0..v.len() {
            if pi < cut || rng.below(6) == 0 {
                first.push((line, ti, pi));
                line += 1;
            } else {
                later.push((ti, pi));
            }
        }
    }
    // Points come mostly in order, some late.
    for k in 0..later.len() {
        if rng.below(5) == 0 {
            let j = k + rng.below((later.len() - k) as u64) as usize;
            later.swap(k, j);
        }
    }
    let mut fed_points = first.clone();
    let report_cut = 1 + rng.below(c.reports.len() as u64) as usize;
    // The reports the points fed reach, not fed yet, in line order.
    let reach = |points: &[(usize, usize, usize)], fed: &[usize], upto: usize| -> Vec<usize> {
        let end = |ti: usize| {
            points
                .iter()
                .filter(|p| p.1 == ti)
                .map(|p| c.points[ti][p.2].0)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        (0..upto)
            .filter(|i| !fed.contains(i))
            .filter(|&i| {
                let (_, target, time, _, _) = &c.reports[i];
                match target {
                    Some(t) => time <= &end(c.targets.iter().position(|x| x == t).unwrap_or(0)),
                    None => (0..c.targets.len()).all(|ti| *time <= end(ti)),
                }
            })
            .collect()
    };
    let mut fed_reports = reach(&fed_points, &[], report_cut);
    let Ok(mut live) = load_all(c, &fed_reports, &fed_points) else {
        // A first part a load refuses (no report the tracks reach) is no case.
        return Ok(Outcome::default());
    };
    let mut out = Outcome::default();
    let mut at = 0;
    while at < later.len() {
        let len = 1 + rng.below(5) as usize;
        let batch: Vec<(usize, usize, usize)> = later[at..(at + len).min(later.len())]
            .iter()
            .map(|&(ti, pi)| {
                line += 1;
                (line, ti, pi)
            })
            .collect();
        at += len;
        // One target a batch, as a post gives them.
        for ti in 0..c.targets.len() {
            let mine: Vec<(usize, usize, usize)> =
                batch.iter().copied().filter(|p| p.1 == ti).collect();
            if mine.is_empty() {
                continue;
            }
            let before = live.loaded().clone();
            let target = c.targets[ti];
            let got = live.extend_track(
                target,
                mine.iter().map(|&p| sample(c, p)).collect(),
                &c.options,
            );
            fed_points.extend(mine.iter().copied());
            match got {
                Ok(TrackGrowth { sensors, end }) => {
                    out.in_place += 1;
                    let k = live
                        .loaded()
                        .dataset
                        .tracks
                        .iter()
                        .position(|(n, _)| n == target)
                        .unwrap();
                    let (old, new) = (
                        &before.dataset.tracks[k].1,
                        &live.loaded().dataset.tracks[k].1,
                    );
                    prop_assert_eq!(Some(end), live.track_end(target));
                    prop_assert_eq!(end, new.span().1);
                    // Every sensor left out knows the same of the track at its reports.
                    for (si, s) in live.loaded().dataset.sensors.iter().enumerate() {
                        if sensors.contains(&si) {
                            continue;
                        }
                        for p in s.passes.iter().filter(|p| p.track_index == k) {
                            let times: Vec<f64> = p.reports.iter().map(|o| o.time).collect();
                            prop_assert!(
                                same_for(old, new, &times),
                                "sensor {} left out of {:?}",
                                s.id,
                                sensors
                            );
                        }
                    }
                }
                Err(why) => {
                    out.reloads += 1;
                    prop_assert_eq!(canon(live.loaded()), canon(&before), "{} changed it", why);
                    let whole = load_all(c, &fed_reports, &fed_points);
                    if why == Reload::Refused {
                        prop_assert!(whole.is_err(), "refused, and a load takes it");
                        return Ok(out);
                    }
                    // Kept to the cases the station meets: these reasons only.
                    let expected = match why {
                        Reload::Origin => c.options.origin.is_none(),
                        Reload::Ground => c.options.ground_alt.is_none(),
                        Reload::TimeBase => c.times == Times::Utc,
                        Reload::Spans => c.targets.len() == 2,
                        _ => false,
                    };
                    prop_assert!(expected, "{:?} in {:?}", why, c.options);
                    match whole {
                        Ok(w) => live = w,
                        Err(_) => return Ok(out),
                    }
                }
            }
        }
        let upto = report_cut + (c.reports.len() - report_cut) * at.min(later.len()) / later.len();
        let new = reach(&fed_points, &fed_reports, upto);
        if !new.is_empty() {
            fed_reports.extend(new.iter().copied());
            let got = live.extend(new.iter().map(|&i| report(c, i)).collect(), &c.options);
            if got.is_err() {
                match load_all(c, &fed_reports, &fed_points) {
                    Ok(w) => live = w,
                    Err(_) => return Ok(out),
                }
            }
        }
    }
    let whole = load_all(c, &fed_reports, &fed_points);
    let whole = match whole {
        Ok(w) => w,
        Err(e) => {
            return Err(TestCaseError::fail(format!(
                "grown in place, and a load refuses it: {e}"
            )));
        }
    };
    prop_assert_eq!(canon(live.loaded()), canon(whole.loaded()));
    Ok(out)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 1000,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20),
        ..ProptestConfig::default()
    })]

    #[test]
    fn a_track_grown_in_place_is_the_track_loaded_whole(
        seed in any::<u64>(),
        geodetic in any::<bool>(),
        origin in proptest::bool::weighted(0.75),
        hdop in any::<bool>(),
        two in any::<bool>(),
        ground_given in any::<bool>(),
        times in 0u8..3,
        untargeted in proptest::bool::weighted(0.2),
    ) {
        let c = case(seed, geodetic, origin, hdop, two, ground_given, times, untargeted);
        let out = grow_and_compare(&c, seed)?;
        // Where the station pins what moves (the origin, the ground, the epoch), every
        // batch grows in place.
        let pinned = !geodetic || (origin && ground_given);
        if pinned && !untargeted && c.times != Times::Utc {
            prop_assert_eq!(out.reloads, 0);
        }
    }
}

/// Two local tracks, 'a' and 'b', from 0 to 10 s; one report of sensor S on 'a' at 5 s.
fn two_tracks(o: &LoadOptions, untargeted: bool) -> LiveData {
    let mut r = reports("sensor,target,time,bearing\nS,a,5,10\nT,a,9,20\n");
    if untargeted {
        r[1].row.target = None;
    }
    let t = "target,time,x,y\na,0,0,0\na,10,100,0\nb,0,0,0\nb,10,0,100\n";
    LiveData::load(Path::new(REPORTS), r, track(t), o).unwrap()
}

fn local(line: usize, t: f64, x: f64) -> RawSample {
    RawSample {
        line,
        time: TimeValue::Seconds(t),
        pos: SamplePos::Local { x, y: 0.0, z: 0.0 },
        hdop: None,
    }
}

#[test]
fn each_reason_for_a_reload_leaves_the_data_set_as_it_was() {
    let o = LoadOptions {
        origin: Some(ORIGIN),
        ..LoadOptions::default()
    };
    let mut live = two_tracks(&o, false);
    let was = canon(live.loaded());
    let geo = RawSample {
        line: 9,
        time: TimeValue::Seconds(20.0),
        pos: SamplePos::Geodetic {
            lat: ORIGIN.0,
            lon: ORIGIN.1,
            alt: None,
        },
        hdop: None,
    };
    let cases: Vec<(&str, Vec<RawSample>, LoadOptions, Reload)> = vec![
        (
            "a",
            vec![local(9, 20.0, 5.0)],
            LoadOptions::default(),
            Reload::Options,
        ),
        ("zz", vec![local(9, 20.0, 5.0)], o.clone(), Reload::NewTrack),
        ("a", vec![geo], o.clone(), Reload::Kind),
        // The second repeats a time of the track: the first is not kept either.
        (
            "a",
            vec![local(9, 20.0, 5.0), local(10, 10.0, 5.0)],
            o.clone(),
            Reload::Refused,
        ),
        (
            "a",
            vec![local(9, 20.0, 5.0), local(10, 20.0, 6.0)],
            o.clone(),
            Reload::Refused,
        ),
        (
            "a",
            vec![local(9, 20.0, f64::NAN)],
            o.clone(),
            Reload::Refused,
        ),
        (
            "a",
            vec![RawSample {
                time: utc(20.0),
                ..local(9, 20.0, 5.0)
            }],
            o.clone(),
            Reload::TimeBase,
        ),
    ];
    for (target, points, opts, why) in cases {
        assert_eq!(live.extend_track(target, points, &opts), Err(why));
        assert_eq!(canon(live.loaded()), was, "{why}");
    }
    // A repeated time is refused by a load of all of it too.
    let t = "target,time,x,y\na,0,0,0\na,10,100,0\na,10,5,0\n";
    assert!(parse_track_file(t, Path::new("track.csv"), None).is_err());
    // A report naming no target, beside two tracks: their spans match it.
    let mut live = two_tracks(&o, true);
    assert_eq!(
        live.extend_track("a", vec![local(9, 20.0, 5.0)], &o),
        Err(Reload::Spans)
    );
    // Within the span the spans stay.
    assert!(
        live.extend_track("a", vec![local(9, 5.0, 60.0)], &o)
            .is_ok()
    );
}

#[test]
fn wgs84_points_need_the_origin_and_the_ground_pinned() {
    let gpx = |alt: &str| {
        format!(
            r#"<gpx version="1.1" creator="t"><trk><name>a</name><trkseg>
<trkpt lat="45.070" lon="7.680"><ele>{alt}</ele><time>2024-05-14T09:30:00Z</time></trkpt>
<trkpt lat="45.070" lon="7.681"><ele>300</ele><time>2024-05-14T09:30:05Z</time></trkpt>
</trkseg></trk></gpx>"#
        )
    };
    let files = |alt: &str| vec![parse_track_file(&gpx(alt), Path::new("a.gpx"), None).unwrap()];
    let r = reports("sensor,target,time,bearing\nS,a,2024-05-14T09:30:02Z,10\n");
    let fix = |alt: f64| RawSample {
        line: 20,
        time: utc(10.0),
        pos: SamplePos::Geodetic {
            lat: 45.07,
            lon: 7.682,
            alt: Some(alt),
        },
        hdop: None,
    };
    let free = LoadOptions::default();
    let mut live = LiveData::load(Path::new(REPORTS), r.clone(), files("290"), &free).unwrap();
    assert_eq!(
        live.extend_track("a", vec![fix(295.0)], &free),
        Err(Reload::Origin)
    );
    let pinned = LoadOptions {
        origin: Some((45.07, 7.68)),
        ..LoadOptions::default()
    };
    let mut live = LiveData::load(Path::new(REPORTS), r.clone(), files("290"), &pinned).unwrap();
    // Below the lowest fix the sensors' ground moves; above it nothing does.
    assert_eq!(
        live.extend_track("a", vec![fix(280.0)], &pinned),
        Err(Reload::Ground)
    );
    let grown = live.extend_track("a", vec![fix(295.0)], &pinned).unwrap();
    assert_eq!(grown.end, live.track_end("a").unwrap());
    // The report at 2 s is before the old last fix at 5 s: the new one does not reach it.
    assert_eq!(grown.sensors, Vec::<usize>::new());
    let mut all = files("290");
    all[0].tracks[0].samples.push(fix(295.0));
    let whole = load_parts(Path::new(REPORTS), r, Vec::new(), all, &pinned).unwrap();
    assert_eq!(canon(live.loaded()), canon(&whole));
}

#[test]
fn the_sensors_named_are_those_the_new_points_may_move() {
    let o = LoadOptions::default();
    let mut live = two_tracks(&o, false);
    // After the end (10 s): S's report at 5 s and T's at 9 s were emitted before it.
    let g = live
        .extend_track("a", vec![local(9, 20.0, 200.0)], &o)
        .unwrap();
    assert_eq!((g.sensors, g.end), (vec![], 20.0));
    // Between 10 and 20 s: neither report (5 and 9 s) was received after 10 s.
    let g = live
        .extend_track("a", vec![local(10, 15.0, 150.0)], &o)
        .unwrap();
    assert_eq!(g.sensors, Vec::<usize>::new());
    // Between 0 and 10 s: both.
    let g = live
        .extend_track("a", vec![local(11, 7.0, 70.0)], &o)
        .unwrap();
    assert_eq!(g.sensors, vec![0, 1]);
    // Before the start: every report up to a minute after the old first fix.
    let g = live
        .extend_track("a", vec![local(12, -3.0, -30.0)], &o)
        .unwrap();
    assert_eq!((g.sensors, g.end), (vec![0, 1], 20.0));
    // The other track: no sensor reports on it.
    let g = live
        .extend_track("b", vec![local(13, 4.0, 0.0)], &o)
        .unwrap();
    assert_eq!(g.sensors, Vec::<usize>::new());
    // With the GPS error from HDOP, a fix that moves it moves every sensor of the track.
    let hdop = "target,time,x,y,hdop\na,0,0,0,1.5\na,10,100,0,1.5\n";
    let o = LoadOptions {
        track_sigma_from_hdop: Some(5.0),
        ..LoadOptions::default()
    };
    let r = reports("sensor,target,time,bearing\nS,a,5,10\n");
    let mut live = LiveData::load(Path::new(REPORTS), r, track(hdop), &o).unwrap();
    let same_hdop = RawSample {
        hdop: Some(1.5),
        ..local(9, 20.0, 200.0)
    };
    let g = live.extend_track("a", vec![same_hdop], &o).unwrap();
    assert_eq!(g.sensors, Vec::<usize>::new());
    let other = RawSample {
        hdop: Some(3.0),
        ..local(10, 30.0, 300.0)
    };
    let g = live.extend_track("a", vec![other], &o).unwrap();
    assert_eq!(g.sensors, vec![0]);
}

#[test]
fn a_point_added_costs_the_same_whatever_the_track_length() {
    // A GPS log with its notes' rules on (origin given, gaps, HDOP): points appended one
    // by one, as a logger posts them, to a track 10 times as long, 10 times as many: 10
    // times the work, not 100.
    let o = LoadOptions {
        origin: Some(ORIGIN),
        ground_alt: Some(0.0),
        track_sigma_from_hdop: Some(5.0),
        ..LoadOptions::default()
    };
    let fix = |i: usize| RawSample {
        line: i + 1,
        time: TimeValue::Seconds(i as f64),
        pos: SamplePos::Geodetic {
            lat: ORIGIN.0 + (i as f64 * 0.37).sin() * 0.01,
            lon: ORIGIN.1 + i as f64 * 1e-5,
            alt: Some(300.0),
        },
        hdop: Some(1.0 + (i % 7) as f64 * 0.1),
    };
    let grown = |n: usize, added: usize| {
        let file = TrackFile {
            path: "log.gpx".into(),
            format: TrackFormat::Gpx,
            tracks: vec![RawTrack {
                id: Some("a".into()),
                first_line: 1,
                samples: (0..n).map(fix).collect(),
            }],
            notes: Vec::new(),
        };
        let r = reports("sensor,target,time,bearing\nS,a,5,10\nT,a,50,20\n");
        let live = LiveData::load(Path::new(REPORTS), r, vec![file], &o).unwrap();
        let points: Vec<RawSample> = (n..n + added).map(fix).collect();
        (live, points)
    };
    // Ten times as many points as the track has, so that the clone of the data set (and
    // the vectors' doublings, amortised) weigh little beside the points' own work: were
    // a point's work the track's length, the large one would take 100 times as long.
    let (small, small_points) = grown(1_000, 10_000);
    let (large, large_points) = grown(10_000, 100_000);
    let run = |base: &LiveData, points: &[RawSample]| {
        let mut l = base.clone();
        for p in points {
            l.extend_track("a", vec![*p], &o).unwrap();
        }
    };
    let ratio = senloc_testkit::growth(&|| run(&small, &small_points), &|| {
        run(&large, &large_points)
    });
    assert!(
        ratio < 20.0,
        "10 times the points on a track 10 times as long took {ratio:.1} times as long"
    );
}

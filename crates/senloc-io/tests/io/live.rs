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

//! Reading a reports file into a data set (`cargo bench -p senloc-io --bench parse`): a
//! field like `senloc bench locate`'s (10,000 sensors x 60 reports, 23 MB of CSV, times
//! with 16 to 17 digits), read, checked, joined to its track and grouped by `load`, and
//! read alone by the whole-text reader (`read_reports_all`) beside it.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::fmt::Write as _;
use std::hint::black_box;
use std::path::{Path, PathBuf};

const SENSORS: usize = 10_000;
const PER: usize = 60;

/// The reports and the track of the field, written into `dir`.
fn field(dir: &Path) -> (PathBuf, PathBuf) {
    let mut track = String::from("target,time,x,y,z\n");
    for i in 0..=400 {
        let t = f64::from(i) * 0.5 - 20.0;
        writeln!(track, "T1,{t},{},0,200", 50.0 * t).unwrap_or_default();
    }
    let mut reports = String::from("sensor,target,time,bearing,weight\n");
    for s in 0..SENSORS {
        for k in 0..PER {
            // Times and bearings as a simulation prints them: full-precision doubles.
            let t = 1.0 + k as f64 * 2.7182818284590455 + s as f64 * 1e-7;
            let b = (s * 37 + k * 11) as f64 % 360.0 + 0.1234;
            writeln!(reports, "S{s:05},T1,{t},{b},1").unwrap_or_default();
        }
    }
    let (r, p) = (dir.join("reports.csv"), dir.join("track.csv"));
    std::fs::write(&r, reports).unwrap_or_default();
    std::fs::write(&p, track).unwrap_or_default();
    (r, p)
}

fn bench(c: &mut Criterion) {
    let Ok(dir) = tempfile::tempdir() else {
        return;
    };
    let (reports, track) = field(dir.path());
    let bytes = std::fs::metadata(&reports).map_or(0, |m| m.len());
    let mut g = c.benchmark_group("reports");
    g.throughput(Throughput::Bytes(bytes));
    g.sample_size(20);
    let tracks = [track];
    let options = senloc_io::LoadOptions::default();
    g.bench_function("load (read, check, join, group)", |b| {
        b.iter(|| black_box(senloc_io::load(&reports, &tracks, &options).ok()))
    });
    g.bench_function("read_reports_all (whole text, rows)", |b| {
        b.iter(|| black_box(senloc_io::read_reports_all(&reports).ok()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

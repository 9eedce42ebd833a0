//! Hostile input to every reader: files that never end or are too big, values beyond
//! physical sense, values megabytes long, an unterminated quote, markup that made the old
//! XML reader quadratic, and arbitrary or mutated bytes (proptest), which must give an
//! error or a value, never a panic.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::util::parse_reports;
use proptest::prelude::*;
use senloc_io::text::read_text_with_limit;
use senloc_io::{InputError, LoadOptions, TrackFormat};

/// The seed files, shared with the fuzz targets' corpus: what `senloc simulate` writes for
/// `examples/appendix-a.toml` (cut to a few rows), with `--geodetic` for the GPS files.
const SEEDS: &[(&str, &str)] = &[
    (
        "reports",
        include_str!("../../../../fuzz/seeds/reports/reports.csv"),
    ),
    (
        "reports",
        include_str!("../../../../fuzz/seeds/reports/reports-utc.csv"),
    ),
    (
        "track_csv",
        include_str!("../../../../fuzz/seeds/track_csv/track.csv"),
    ),
    (
        "track_csv",
        include_str!("../../../../fuzz/seeds/track_csv/track-latlon.csv"),
    ),
    ("gpx", include_str!("../../../../fuzz/seeds/gpx/track.gpx")),
    (
        "nmea",
        include_str!("../../../../fuzz/seeds/nmea/track.nmea"),
    ),
    (
        "truth",
        include_str!("../../../../fuzz/seeds/truth/truth.csv"),
    ),
    (
        "observations",
        include_str!("../../../../fuzz/seeds/observations/observations.csv"),
    ),
];

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// A local track CSV, through the reader of every track format.
fn parse_track(text: &str, p: &Path) -> Result<senloc_io::TrackFile, InputError> {
    senloc_io::parse_track_file(text, p, Some(TrackFormat::Csv))
}

/// Every reader of senloc-io on one text; each gives a value or an error.
fn every_reader(text: &str) {
    let p = Path::new("x");
    let _ = senloc_io::parse_reports_timed(text, p);
    let _ = senloc_io::parse_reports_all(text, p);
    for format in [
        None,
        Some(TrackFormat::Csv),
        Some(TrackFormat::Gpx),
        Some(TrackFormat::Nmea),
    ] {
        let _ = senloc_io::parse_track_file(text, p, format);
    }
    let _ = senloc_io::truth::parse_truth(text, p);
    let _ = senloc_io::observations::parse_observations(text, p);
}

#[cfg(unix)]
#[test]
fn dev_zero_is_refused_by_every_reader_at_its_first_bytes() {
    let zero = Path::new("/dev/zero");
    let check = |e: InputError| {
        assert_eq!(e.file, zero, "{e}");
        assert!(e.message.contains("NUL byte"), "{e}");
        assert!(
            e.to_string()
                .starts_with("/dev/zero:1: byte 1 is a NUL byte"),
            "{e}"
        );
    };
    check(senloc_io::read_text(zero).unwrap_err());
    check(senloc_io::read_reports_all(zero).unwrap_err());
    check(senloc_io::read_reports_timed(zero).unwrap_err());
    check(senloc_io::read_track_file(zero, None).unwrap_err());
    check(senloc_io::read_truth(zero).unwrap_err());
    match senloc_io::read_observations(zero) {
        Err(senloc_io::LoadError::Input(e)) => check(e),
        other => panic!("expected a file error, got {other:?}"),
    }
    let dir = tempfile::tempdir().unwrap();
    let track = write(dir.path(), "t.csv", b"time,x,y\n0,0,0\n1,1,0\n");
    match senloc_io::load(zero, &[track], &LoadOptions::default()) {
        Err(senloc_io::LoadError::Input(e)) => check(e),
        other => panic!("expected a file error, got {other:?}"),
    }
}

/// A pipe whose writer never stops is read to the cap and one byte more, then refused.
#[cfg(unix)]
#[test]
fn a_pipe_that_never_ends_is_read_to_the_cap_only() {
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("endless");
    match std::process::Command::new("mkfifo").arg(&fifo).status() {
        Ok(s) if s.success() => {}
        _ => {
            eprintln!("no mkfifo here: the endless pipe is not tried");
            return;
        }
    }
    let writer_path = fifo.clone();
    let writer = std::thread::spawn(move || {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .open(writer_path)
            .unwrap();
        let line = b"a,1,90\n".repeat(1000);
        let mut written = 0usize;
        // Ends when the reader closes its end (EPIPE; the test harness ignores SIGPIPE).
        while f.write_all(&line).is_ok() {
            written += line.len();
        }
        written
    });
    let cap = 1u64 << 20;
    let e = read_text_with_limit(&fifo, cap).unwrap_err();
    assert_eq!(e.file, fifo);
    assert!(
        e.message
            .starts_with("the input goes on past 1 MiB, the most senloc reads from one input"),
        "{e}"
    );
    let written = writer.join().unwrap();
    // What the writer got rid of: what was read plus what the pipe still held.
    assert!(written < 3 << 20, "{written} bytes written");
}

#[test]
fn a_file_over_the_cap_is_refused_by_its_size() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "big.csv", &vec![b'x'; 2000]);
    let e = read_text_with_limit(&p, 1000).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}: the file has 2000 bytes, more than the 1000 bytes senloc reads from one \
             input; split it",
            p.display()
        )
    );
    assert_eq!(read_text_with_limit(&p, 2000).unwrap().len(), 2000);
    let e = senloc_io::read_text(dir.path()).unwrap_err();
    assert!(e.message.contains("folder"), "{e}");
    let e = senloc_io::read_text(&dir.path().join("absent.csv")).unwrap_err();
    assert!(e.message.starts_with("cannot read the file"), "{e}");
}

/// The old XML reader looked for a '[' through the rest of the file at every `<!` that was
/// not a comment: 4 MB of declarations took 109 s. 9 MB of them would take minutes on a
/// quadratic path; a linear one reads them in well under a second, far inside the bound.
#[test]
fn markup_declarations_are_read_in_linear_time() {
    let n = 600_000;
    let mut text = String::from("<?xml version=\"1.0\"?>\n");
    text.push_str(&"<!DOCTYPE gpx>\n".repeat(n));
    text.push_str("<gpx version=\"1.1\">\n<trk><trkseg>\n");
    for k in 0..1000 {
        text.push_str(&format!(
            "<trkpt lat=\"45\" lon=\"{}\"><time>2024-05-14T09:{:02}:{:02}Z</time></trkpt>\n",
            7.0 + k as f64 * 1e-4,
            30 + k / 60,
            k % 60
        ));
    }
    text.push_str("</trkseg></trk></gpx>\n");
    assert!(text.len() > 9_000_000);
    let start = Instant::now();
    let f = senloc_io::parse_track_file(&text, Path::new("t.gpx"), None).unwrap();
    let took = start.elapsed();
    assert_eq!(f.tracks[0].samples.len(), 1000);
    assert_eq!(f.tracks[0].samples[0].line, n + 4);
    assert!(took < Duration::from_secs(30), "{took:?}");
}

#[test]
fn track_values_beyond_sense_name_file_line_and_field() {
    let p = Path::new("t.csv");
    let cases = [
        (
            "time,x,y\n0,0,0\n1e308,1,0\n",
            3,
            "time",
            "time 1e308 s is more than 10^10 s",
        ),
        (
            "time,x,y\n0,0,0\n1,2e7,0\n",
            3,
            "x",
            "x = 20000000 m is more than 10^7 m",
        ),
        (
            "time,x,y,z\n0,0,0,0\n1,0,0,-2e5\n",
            3,
            "z",
            "z = -200000 m is more than 10^5 m",
        ),
        (
            "time,lat,lon,alt\n2024-05-14T09:30:00Z,45,7,300\n2024-05-14T09:30:01Z,45,7,1e9\n",
            3,
            "alt",
            "altitude 1000000000 m is outside -1000 to 100000 m",
        ),
        (
            "time,lat,lon\n2024-05-14T09:30:00Z,45,7\n2024-05-14T09:30:01Z,1e308,7\n",
            3,
            "lat",
            "latitude 1e308 is outside [-90, 90] degrees",
        ),
        // One sample 10^7 median intervals after the one before it.
        (
            "Time,x,y\n0,0,0\n1,1,0\n2,2,0\n1e7,3,0\n",
            5,
            "Time",
            "time 10000000 is 9999998 s after the sample before it (line 4), 9999998 times the \
             track's median interval of 1 s",
        ),
    ];
    for (text, line, field, what) in cases {
        let e = senloc_io::parse_track_file(text, p, None).unwrap_err();
        assert_eq!(e.file, p);
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(line), Some(field)),
            "{e}"
        );
        assert!(e.message.starts_with(what), "{e}");
    }
    // The same through the reader of local tracks.
    let e = parse_track("time,x,y\n0,0,0\n1e308,1,0\n", p).unwrap_err();
    assert_eq!(e.line, Some(3));
}

#[test]
fn long_values_are_cut_in_messages() {
    let p = Path::new("r.csv");
    let cell = "7".repeat(10_000_000) + "x";
    let text = format!("sensor,time,bearing\na,0,{cell}\n");
    let e = parse_reports(&text, p).unwrap_err();
    assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("bearing")));
    assert!(e.message.len() < 200, "{} bytes", e.message.len());
    assert_eq!(
        e.message,
        format!(
            "'{}…' (10000001 characters) is not a number",
            "7".repeat(60)
        )
    );
    let text = format!("time,x,y\n0,0,0\n{cell},1,0\n");
    let e = parse_track(&text, Path::new("t.csv")).unwrap_err();
    assert_eq!((e.line, e.field.as_deref()), (Some(3), Some("time")));
    assert!(e.message.len() < 300, "{} bytes", e.message.len());
    assert!(e.message.contains("(10000001 characters)"), "{e}");
    // 400 nines read as a number, infinite: said readably and briefly too.
    let text = format!("time,x,y\n0,0,0\n1,{},0\n", "9".repeat(400));
    let e = parse_track(&text, Path::new("t.csv")).unwrap_err();
    assert!(
        e.message
            .ends_with("(400 characters) is not a finite number"),
        "{e}"
    );
}

#[test]
fn an_unterminated_quote_is_named_as_such() {
    let p = Path::new("r.csv");
    let text = "sensor,time,bearing\na,0,90\nb,1,\"45\nc,2,30\nd,3,10\n";
    let e = parse_reports(text, p).unwrap_err();
    assert_eq!(
        (e.line, e.field.as_deref()),
        (Some(3), Some("bearing")),
        "{e}"
    );
    assert!(
        e.message
            .starts_with("unterminated quote starting at line 3"),
        "{e}"
    );
    // In the header, and after CRLF line ends and blank lines.
    let e = parse_reports("sensor,\"time,bearing\r\n\r\na,0,90\r\n", p).unwrap_err();
    assert_eq!((e.line, e.field.as_deref()), (Some(1), None), "{e}");
    let e = parse_reports("sensor,time,bearing\r\n\r\na,0,90\r\n\"b,1,2\r\n", p).unwrap_err();
    assert_eq!(
        (e.line, e.field.as_deref()),
        (Some(4), Some("sensor")),
        "{e}"
    );
    // Closed quotes, doubled quotes inside them, and quotes inside a value are no error.
    let ok = "sensor,time,bearing\n\"a \"\"x\"\"\",0,90\nb\"c,1,\"45\"\n";
    let rows = parse_reports(ok, p).unwrap();
    assert_eq!(rows[0].sensor, "a \"x\"");
    assert_eq!(rows[1].sensor, "b\"c");
}

#[test]
fn every_seed_reads() {
    for (name, text) in SEEDS {
        let p = Path::new("seed");
        let ok = match *name {
            "reports" => senloc_io::parse_reports_timed(text, p).is_ok(),
            "track_csv" => senloc_io::parse_track_file(text, p, Some(TrackFormat::Csv)).is_ok(),
            "gpx" => senloc_io::parse_track_file(text, p, Some(TrackFormat::Gpx)).is_ok(),
            "nmea" => senloc_io::parse_track_file(text, p, Some(TrackFormat::Nmea)).is_ok(),
            "truth" => senloc_io::truth::parse_truth(text, p).is_ok(),
            _ => senloc_io::observations::parse_observations(text, p).is_ok(),
        };
        assert!(ok, "seed {name} does not read:\n{text}");
    }
}

/// A mutation of a seed: at a position (a fraction of the length), replace, insert or
/// delete a run of characters, some of them the characters the formats care about.
#[derive(Debug, Clone)]
enum Edit {
    Replace(f64, String),
    Insert(f64, String),
    Delete(f64, usize),
    Cut(f64),
}

fn edit_strategy() -> impl Strategy<Value = Edit> {
    let piece = prop_oneof![
        proptest::sample::select(vec![
            "<",
            ">",
            "\"",
            "&",
            ",",
            "*",
            "$",
            ".",
            "\n",
            "é",
            "-",
            "e308",
            "NaN",
            "inf",
            "<!",
            "]]>",
            "&#0;",
            "&#x110000;",
            "\r",
            "'",
            "#",
            "<a>",
            "</trk>",
            "0",
            "99999999",
        ])
        .prop_map(str::to_string),
        "\\PC{0,8}",
    ];
    let at = 0.0..1.0f64;
    prop_oneof![
        (at.clone(), piece.clone()).prop_map(|(a, s)| Edit::Replace(a, s)),
        (at.clone(), piece).prop_map(|(a, s)| Edit::Insert(a, s)),
        (at.clone(), 1..16usize).prop_map(|(a, n)| Edit::Delete(a, n)),
        at.prop_map(Edit::Cut),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for e in edits {
        let n = chars.len();
        let at = |f: f64| ((f * n as f64) as usize).min(n);
        match e {
            Edit::Replace(f, s) => {
                let i = at(*f);
                let end = (i + s.chars().count()).min(n);
                chars.splice(i..end, s.chars());
            }
            Edit::Insert(f, s) => {
                let i = at(*f);
                chars.splice(i..i, s.chars());
            }
            Edit::Delete(f, k) => {
                let i = at(*f);
                chars.drain(i..(i + k).min(n));
            }
            Edit::Cut(f) => chars.truncate(at(*f)),
        }
    }
    chars.into_iter().collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_give_an_error_or_a_value(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        every_reader(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn arbitrary_text_gives_an_error_or_a_value(text in "\\PC{0,300}") {
        every_reader(&text);
    }

    #[test]
    fn mutated_seeds_give_an_error_or_a_value(
        seed in 0..SEEDS.len(),
        edits in proptest::collection::vec(edit_strategy(), 1..6),
    ) {
        every_reader(&apply(SEEDS[seed].1, &edits));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// The files themselves, bytes and all, through the bounded reading and `load`.
    #[test]
    fn mutated_files_load_or_fail_cleanly(
        reports in 0..2usize,
        track in 2..6usize,
        edits in proptest::collection::vec(edit_strategy(), 0..4),
        raw in proptest::collection::vec(any::<u8>(), 0..8),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let mut r = apply(SEEDS[reports].1, &edits).into_bytes();
        r.extend_from_slice(&raw);
        let rp = write(dir.path(), "r.csv", &r);
        let tp = write(dir.path(), "t", SEEDS[track].1.as_bytes());
        let _ = senloc_io::load(&rp, &[tp], &LoadOptions::default());
    }
}

/// One cell of a generated observations row: a good value, one that is no finite number,
/// or a number beyond sense.
#[derive(Debug, Clone)]
enum Cell {
    Good(String),
    Bad(String),
    Beyond(String),
}

fn number_cell(good: std::ops::RangeInclusive<f64>, beyond: f64) -> impl Strategy<Value = Cell> {
    prop_oneof![
        4 => good.prop_map(|v| Cell::Good(format!("{v}"))),
        1 => prop_oneof![
            Just(String::new()),
            Just("north".to_string()),
            Just("1e999".to_string()),
            Just("NaN".to_string()),
        ]
        .prop_map(Cell::Bad),
        1 => prop_oneof![Just(format!("{beyond}")), Just(format!("-{beyond}"))]
            .prop_map(Cell::Beyond),
    ]
}

/// A row (group, x, y, bearing) of an observations file with local stations.
fn observation_row() -> impl Strategy<Value = [Cell; 4]> {
    let group = prop_oneof![
        6 => "[a-z][a-z0-9]{0,3}".prop_map(Cell::Good),
        1 => prop_oneof![Just(String::new()), Just("  ".to_string())].prop_map(Cell::Bad),
    ];
    (
        group,
        number_cell(-1e6..=1e6, 2e8),
        number_cell(-1e6..=1e6, 2e8),
        number_cell(-720.0..=720.0, 800.0),
    )
        .prop_map(|(g, x, y, b)| [g, x, y, b])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// fix's observations reader never panics, names every bad row at once (its line and
    /// the first field the reader checks that is bad: group, bearing, x, y), and groups the
    /// good rows of a file without any.
    #[test]
    fn the_observations_reader_names_every_bad_row_by_line_and_field(
        rows in proptest::collection::vec(observation_row(), 1..40),
    ) {
        let p = Path::new("obs.csv");
        let mut text = String::from("group,x,y,bearing\n");
        let mut expected: Vec<(usize, &str)> = Vec::new();
        let mut good = 0usize;
        let mut names = std::collections::BTreeSet::new();
        for (k, [g, x, y, b]) in rows.iter().enumerate() {
            let cell = |c: &Cell| match c {
                Cell::Good(v) | Cell::Bad(v) | Cell::Beyond(v) => v.clone(),
            };
            text.push_str(&format!("{},{},{},{}\n", cell(g), cell(x), cell(y), cell(b)));
            // The order the reader checks a row's fields in: the group, the bearing (read,
            // then its range), then both coordinates read, then their ranges.
            let bad = |c: &Cell| matches!(c, Cell::Bad(_));
            let any = |c: &Cell| !matches!(c, Cell::Good(_));
            let first_bad = [
                ("group", any(g)),
                ("bearing", any(b)),
                ("x", bad(x)),
                ("y", bad(y)),
                ("x", any(x)),
                ("y", any(y)),
            ]
            .into_iter()
            .find(|(_, is_bad)| *is_bad);
            match first_bad {
                Some((field, _)) => expected.push((k + 2, field)),
                None => {
                    good += 1;
                    names.insert(cell(g));
                }
            }
        }
        match senloc_io::observations::parse_observations(&text, p) {
            Ok(o) => {
                prop_assert!(expected.is_empty(), "{expected:?} not found in\n{text}");
                prop_assert_eq!(o.groups.len(), names.len());
                let n: usize = o.groups.iter().map(|g| g.bearings.len()).sum();
                prop_assert_eq!(n, good);
                for g in &o.groups {
                    prop_assert!(g.bearings.iter().all(|b| b.bearing.is_finite()));
                    prop_assert_eq!(g.lines.len(), g.bearings.len());
                }
            }
            Err(senloc_io::LoadError::BadRows(b)) => {
                let found: Vec<(usize, &str)> = b
                    .rows
                    .iter()
                    .map(|r| (r.line, r.error.field.as_deref().unwrap_or("")))
                    .collect();
                prop_assert_eq!(found, expected, "{}", text);
                prop_assert_eq!(b.good, good);
                prop_assert!(b.rows.iter().all(|r| r.error.file == p));
                prop_assert!(b.rows.iter().all(|r| r.error.line == Some(r.line)));
            }
            Err(senloc_io::LoadError::Input(e)) => {
                prop_assert!(false, "a file error for rows: {e}\n{text}");
            }
        }
    }
}

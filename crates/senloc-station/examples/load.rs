//! The station's load benchmark, over loopback and bounded: 1,000 sensors along a track,
//! batches of reports posted at a paced rate by a few clients for a fixed time; it says
//! the sustained ingest (reports/s), the p50 and p99 acknowledgement latency, and the lag
//! from a report's arrival to the estimate that uses it (the solver's own measure, from
//! `/healthz`, and the time after the last batch until every report is in an estimate).
//!
//! `cargo run --release -p senloc-station --example load -- [SECONDS] [RATE] [SENSORS]
//! [MODE]` (defaults 10 s, 20000 reports/s, 1000 sensors). MODE `ingest-only` posts no
//! track (every report waits: ingest's figures alone); `live` grows the target's track
//! twice a second past its end while a second GPS logger (target T2) posts 20 points a
//! second, as a live field does. The output gives the whole-reload count, the
//! acknowledgement and lag percentiles, and the station's resident memory (VmRSS, VmHWM of
//! its process: the program runs the station in a child process of its own, `serve DB`).
//!
//! Measured on the 2-core development machine, otherwise idle, release build,
//! `RUST_LOG=warn ./target/release/examples/load 20 20000 1000 live`: 20,004 reports/s
//! sustained, acknowledgement p99 30 ms, the solver's lag p99 665 ms, 2 whole loads in
//! 222 passes (the first, and the second logger's new track), the GeoJSON of 1,000 sensors
//! received in 17.7 ms at the first request after a pass and 4.0 ms after, the station's
//! memory 144 MiB. `... load 50 20000 1000 live` (10^6 reports): 207.6 MiB resident,
//! acknowledgement p99 35 ms, lag p99 1.0 s, the GeoJSON made in 9.3 ms by the station and
//! received in 22-25 ms here; without `live` 159 MiB (157 bytes a report), p99 45 ms, lag
//! p99 0.65 s. A pass solves the sensors that waited longest from all their reports, so
//! the lag grows with what the reporting sensors hold.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

const BATCH: usize = 200;
const CLIENTS: usize = 4;

fn post(addr: SocketAddr, path: &str, body: &str) -> (u16, String) {
    request(addr, "POST", path, body)
}

fn request(addr: SocketAddr, method: &str, path: &str, body: &str) -> (u16, String) {
    let mut s = TcpStream::connect(addr).expect("connect");
    s.set_nodelay(true).ok();
    let req = format!(
        "{method} {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Type: \
         application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).expect("write");
    let mut buf = String::new();
    let _ = s.read_to_string(&mut buf);
    let status = buf
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = buf.split_once("\r\n\r\n").map_or("", |x| x.1).to_string();
    (status, body)
}

fn get(addr: SocketAddr, path: &str) -> serde_json::Value {
    let mut s = TcpStream::connect(addr).expect("connect");
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
    )
    .expect("write");
    let mut buf = String::new();
    let _ = s.read_to_string(&mut buf);
    let body = buf.split_once("\r\n\r\n").map_or("", |x| x.1);
    serde_json::from_str(body).unwrap_or(serde_json::Value::Null)
}

/// Batch `b` of the run: row k is sensor (b * BATCH + k) mod n's next report, 0.2 s after
/// its last, from 20 s before the target's closest approach, with a little noise (a
/// xorshift seeded by the batch's number).
fn batch(sensors: &[(f64, f64)], b: usize) -> String {
    let n_sensors = sensors.len();
    let mut seed: u64 = (42 ^ (b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)) | 1;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let rows: Vec<String> = (0..BATCH)
        .map(|k| {
            let n = b * BATCH + k;
            let i = n % n_sensors;
            let counter = n / n_sensors + 1;
            let (sx, sy) = sensors[i];
            let t = sx / 50.0 - 20.0 + counter as f64 * 0.2 + rnd() * 0.01;
            let tx = 50.0 * t;
            let b = (tx - sx).atan2(-sy).to_degrees() + 0.3 * (rnd() - 0.5);
            format!("{{\"sensor\":\"S{i}\",\"target\":\"T1\",\"time\":{t},\"bearing\":{b}}}")
        })
        .collect();
    format!("{{\"reports\":[{}]}}", rows.join(","))
}

/// A process's resident memory and its peak (MiB), from /proc/PID/status (Linux).
fn rss(pid: u32) -> (f64, f64) {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    let field = |name: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
            .map_or(f64::NAN, |kb| kb / 1024.0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

/// The station of the run, in a process of its own (this program with `serve DB`), so
/// that its memory is the station's alone, not the clients' too.
struct Served {
    child: std::process::Child,
    addr: SocketAddr,
}

impl Served {
    fn start(db: &std::path::Path) -> Served {
        use std::io::BufRead;
        let mut child = std::process::Command::new(std::env::current_exe().expect("this program"))
            .arg("serve")
            .arg(db)
            // As `senloc station` runs itself (crates/senloc's bound_malloc_arenas).
            .env("MALLOC_ARENA_MAX", "2")
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("the station's process starts");
        let mut line = String::new();
        std::io::BufReader::new(child.stdout.take().expect("its output"))
            .read_line(&mut line)
            .expect("its address");
        let addr = line.trim().parse().expect("an address");
        Served { child, addr }
    }

    /// Stops the station (its input closed) and waits for it.
    fn stop(mut self) {
        drop(self.child.stdin.take());
        let status = self.child.wait().expect("the station's process ends");
        assert!(status.success(), "the station stopped with {status}");
    }
}

/// `serve DB`: runs a station on DB at a free loopback port, says its address, and stops
/// when its input closes.
fn serve(db: &str) {
    senloc_station::init_logging();
    let o = senloc_station::StationOptions {
        db: db.into(),
        listen: "127.0.0.1:0".parse().expect("loopback"),
        ..senloc_station::StationOptions::new()
    };
    let station = senloc_station::Station::start(&o).expect("the station starts");
    println!("{}", station.addr());
    let _ = std::io::stdout().flush();
    let mut rest = Vec::new();
    let _ = std::io::stdin().read_to_end(&mut rest);
    station.shutdown();
    station.wait().expect("a clean stop");
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let (Some("serve"), Some(db)) = (args.get(1).map(String::as_str), args.get(2)) {
        serve(db);
        return;
    }
    let seconds: f64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(10.0);
    let rate: f64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(20_000.0);
    let n_sensors: usize = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(1000);
    // Bounded whatever is asked.
    let seconds = seconds.clamp(1.0, 120.0);
    let rate = rate.clamp(100.0, 200_000.0);
    // The fourth argument: `ingest-only` (no track: every report waits, the figures are
    // ingest's alone) or `live` (the tracks grow while the reports come).
    let mode = args.get(4).map(String::as_str);
    let dir = tempfile::tempdir().expect("a temporary folder");
    let station = Served::start(&dir.path().join("load.sqlite"));
    let (addr, pid) = (station.addr, station.child.id());
    // A straight track at 50 m/s, 200 m up, a fix a second over 2,400 s.
    let pts: Vec<serde_json::Value> = (-1200..=1200)
        .map(|t| serde_json::json!({"time": t, "x": 50.0 * f64::from(t), "y": 0.0, "z": 200.0}))
        .collect();
    // A live field's tracks are GPS logs: the field has an origin on the earth, so the
    // GIS documents have a place to put the sensors.
    if mode == Some("live") {
        let (s, _) = request(addr, "PUT", "/v1/config", r#"{"origin": [45.0, 7.0]}"#);
        assert_eq!(s, 200);
    }
    if mode != Some("ingest-only") {
        let (s, _) = post(
            addr,
            "/v1/tracks",
            &serde_json::json!({"target": "T1", "points": pts}).to_string(),
        );
        assert_eq!(s, 200);
    }
    // Sensors 100 to 2,000 m off the track, spread along it.
    let sensors: Vec<(f64, f64)> = (0..n_sensors)
        .map(|i| {
            let f = i as f64 / n_sensors as f64;
            (
                -40_000.0 + 80_000.0 * f,
                100.0 + 1900.0 * ((i * 7919) % 1000) as f64 / 1000.0,
            )
        })
        .collect();
    // The batches, each made by its client just before it is posted (a pure function of
    // its number, so the process holds no more of them than the station's own memory):
    // each report a sensor's bearing to the target at a time near it along the track,
    // with a little deterministic noise.
    let total = (rate * seconds) as usize;
    let n_batches = total.div_ceil(BATCH);
    let sensors = std::sync::Arc::new(sensors);
    let interval = Duration::from_secs_f64(BATCH as f64 * CLIENTS as f64 / rate);
    let rss_before = rss(pid);
    let t0 = Instant::now();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    // The live modes: the target's track grows twice a second past its end, and a second
    // GPS logger (target T2, no reports) posts 20 points a second.
    let loggers: Vec<std::thread::JoinHandle<usize>> = if mode == Some("live") {
        let s1 = stop.clone();
        let s2 = stop.clone();
        vec![
            std::thread::spawn(move || {
                let mut k = 0usize;
                while !s1.load(std::sync::atomic::Ordering::SeqCst) {
                    let t = 1200.0 + 0.5 * (k + 1) as f64;
                    let body = serde_json::json!({"target": "T1", "points": [
                        {"time": t, "x": 50.0 * t, "y": 0.0, "z": 200.0}]});
                    assert_eq!(post(addr, "/v1/tracks", &body.to_string()).0, 200);
                    k += 1;
                    std::thread::sleep(Duration::from_millis(500));
                }
                k
            }),
            std::thread::spawn(move || {
                let mut k = 0usize;
                let start = Instant::now();
                while !s2.load(std::sync::atomic::Ordering::SeqCst) {
                    let t = 0.05 * k as f64;
                    let body = serde_json::json!({"target": "T2", "points": [
                        {"time": t, "x": 3000.0 + 10.0 * t, "y": 5000.0 - 5.0 * t, "z": 100.0}]});
                    assert_eq!(post(addr, "/v1/tracks", &body.to_string()).0, 200);
                    k += 1;
                    let due = start + Duration::from_millis(50 * k as u64);
                    if let Some(w) = due.checked_duration_since(Instant::now()) {
                        std::thread::sleep(w);
                    }
                }
                k
            }),
        ]
    } else {
        Vec::new()
    };
    let handles: Vec<_> = (0..CLIENTS)
        .map(|c| {
            let sensors = sensors.clone();
            std::thread::spawn(move || {
                let mut lat = Vec::new();
                let start = t0 + interval.mul_f64(c as f64 / CLIENTS as f64);
                for (k, b) in (c..n_batches).step_by(CLIENTS).enumerate() {
                    let body = batch(&sensors, b);
                    let due = start + interval * k as u32;
                    if let Some(w) = due.checked_duration_since(Instant::now()) {
                        std::thread::sleep(w);
                    }
                    let s = Instant::now();
                    let (status, _) = post(addr, "/v1/reports", &body);
                    assert_eq!(status, 200);
                    lat.push(s.elapsed().as_secs_f64() * 1e3);
                }
                lat
            })
        })
        .collect();
    let mut lat: Vec<f64> = Vec::new();
    let mut max_lag = 0i64;
    let watcher = {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let s2 = stop.clone();
        let h = std::thread::spawn(move || {
            let mut lags = Vec::new();
            while !s2.load(std::sync::atomic::Ordering::SeqCst) {
                let h = get(addr, "/healthz");
                lags.push(h["last_lag_ms"].as_i64().unwrap_or(0));
                std::thread::sleep(Duration::from_millis(100));
            }
            lags
        });
        (stop, h)
    };
    for h in handles {
        lat.extend(h.join().expect("a client"));
    }
    let elapsed = t0.elapsed().as_secs_f64();
    let rss_at_last_ack = rss(pid);
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let track_posts: Vec<usize> = loggers
        .into_iter()
        .map(|h| h.join().expect("a logger"))
        .collect();
    // Until every report is in an estimate.
    let want = (n_batches * BATCH) as u64;
    let t_last = Instant::now();
    let mut caught_up = None;
    for _ in 0..600 {
        if mode == Some("ingest-only") {
            break;
        }
        let d = get(addr, "/v1/sensors");
        let used: u64 = d["sensors"]
            .as_array()
            .into_iter()
            .flatten()
            .chain(d["failed"].as_array().into_iter().flatten())
            .map(|s| s["n_reports"].as_u64().unwrap_or(0) + s["n_skipped"].as_u64().unwrap_or(0))
            .sum();
        if used >= want {
            caught_up = Some(t_last.elapsed().as_secs_f64());
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    watcher.0.store(true, std::sync::atomic::Ordering::SeqCst);
    let lags = watcher.1.join().expect("the watcher");
    let health = get(addr, "/healthz");
    max_lag = max_lag.max(health["max_lag_ms"].as_i64().unwrap_or(0));
    let mut sorted_lags: Vec<f64> = lags.iter().map(|&l| l as f64).collect();
    let n = lat.len() * BATCH;
    println!(
        "senloc station load: {n_sensors} sensors, {n} reports in {elapsed:.2} s over loopback ({CLIENTS} clients, batches of {BATCH})"
    );
    println!(
        "  sustained ingest   {:.0} reports/s (asked {rate:.0})",
        n as f64 / elapsed
    );
    println!(
        "  ack latency        p50 {:.2} ms, p99 {:.2} ms",
        pct(&mut lat.clone(), 0.5),
        pct(&mut lat, 0.99)
    );
    println!(
        "  report -> estimate lag (solver)  median {:.0} ms, p99 {:.0} ms, max {max_lag} ms over {} solves",
        pct(&mut sorted_lags, 0.5),
        pct(&mut sorted_lags, 0.99),
        health["solves"]
    );
    println!(
        "  passes that loaded the data whole  {} of {}",
        health["loads"], health["solves"]
    );
    if let [t1, t2] = track_posts[..] {
        println!("  track posts        T1 {t1} (a point each 0.5 s), T2 {t2} (20 points/s)");
    }
    // The GIS document of every sensor, served from the solver's current state.
    let mut gis_ms: Vec<f64> = Vec::new();
    let mut gis_status = 0;
    for _ in 0..5 {
        let s = Instant::now();
        gis_status = request(addr, "GET", "/v1/sensors.geojson", "").0;
        gis_ms.push(s.elapsed().as_secs_f64() * 1e3);
    }
    // The first request of a pass makes the document; the others are served it again.
    println!(
        "  GET /v1/sensors.geojson  {gis_status}: the first in {:.1} ms, the next 4 in median {:.1} ms",
        gis_ms[0],
        pct(&mut gis_ms[1..].to_vec(), 0.5)
    );
    let (rss_now, hwm) = rss(pid);
    println!(
        "  station's resident memory  {rss_now:.1} MiB (peak {hwm:.1} MiB), {:.1} MiB at the last ack, {:.1} MiB before the reports: {:.0} bytes a report",
        rss_at_last_ack.0,
        rss_before.0,
        (rss_now - rss_before.0) * 1024.0 * 1024.0 / n as f64
    );
    let size = |suffix: &str| {
        let p = dir.path().join(format!("load.sqlite{suffix}"));
        std::fs::metadata(p).map_or(0.0, |m| m.len() as f64 / 1e6)
    };
    println!(
        "  database file {:.1} MB, its log {:.1} MB",
        size(""),
        size("-wal")
    );
    match caught_up {
        Some(s) => println!(
            "  every report in an estimate {:.2} s after the last ack",
            s
        ),
        None => println!("  the estimates had not caught up 30 s after the last ack"),
    }
    station.stop();
}

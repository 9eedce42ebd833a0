//! The station facing a network, over real loopback sockets: stalled and slow clients
//! lock no one out (the header, body and idle timeouts, the connection cap and its
//! eviction), a stop ends within its deadline whatever the clients do with every
//! acknowledged batch stored, one station per database, and the token's rules.

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use senloc_station::lock::LockError;
use senloc_station::{Engine, Station, StationError, StationOptions};

use crate::common::{Running, in_memory, start};
use crate::http::{get, try_request};

/// A head that never ends.
const HALF_HEAD: &[u8] = b"POST /v1/reports HTTP/1.1\r\nHost: x\r\nContent-Le";

/// A batch of 5 reports of sensor `N{n}`.
fn batch(n: usize) -> String {
    let rows: Vec<String> = (0..5)
        .map(|k| {
            format!(
                "{{\"sensor\":\"N{n}\",\"target\":\"T1\",\"time\":{k},\"bearing\":{}}}",
                10 + k
            )
        })
        .collect();
    format!("{{\"reports\":[{}]}}", rows.join(","))
}

/// POSTs batch `n`; whether all of it was acknowledged, and how long the answer took.
fn post(addr: SocketAddr, n: usize) -> (bool, Duration) {
    let t0 = Instant::now();
    let r = try_request(
        addr,
        "POST",
        "/v1/reports",
        &[("Content-Type", "application/json")],
        batch(n).as_bytes(),
    );
    let ok = r.is_ok_and(|r| r.status == 200 && r.json()["received"] == 5);
    (ok, t0.elapsed())
}

/// The reports stored of sensor `N{n}`.
fn stored(db: &Path, n: usize) -> i64 {
    let c = rusqlite::Connection::open_with_flags(db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
        .expect("the database opens");
    c.query_row(
        "SELECT count(*) FROM reports WHERE sensor = ?1",
        [format!("N{n}")],
        |r| r.get(0),
    )
    .expect("a count")
}

/// Connects and sends `bytes`, leaving the connection open.
fn stalled(addr: SocketAddr, bytes: &[u8]) -> TcpStream {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).expect("a connection");
    s.write_all(bytes).expect("the bytes sent");
    s
}

/// Whether the station closed `s` by `deadline` (an end of file, or a reset: a socket
/// closed with bytes unread); what it sent before is kept in `got`.
fn closed_by(s: &mut TcpStream, deadline: Instant, got: &mut Vec<u8>) -> bool {
    let mut buf = [0u8; 1024];
    loop {
        // Past the deadline, a last look that waits a moment only.
        let left = deadline
            .saturating_duration_since(Instant::now())
            .max(Duration::from_millis(1));
        s.set_read_timeout(Some(left)).expect("a read timeout");
        match s.read(&mut buf) {
            Ok(0) => return true,
            Ok(n) => got.extend_from_slice(&buf[..n]),
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                return false;
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(_) => return true,
        }
    }
}

#[test]
fn stalled_and_slow_clients_lock_no_one_out() {
    // The test holds both ends of every connection.
    senloc_station::serve::raise_open_file_limit();
    let timeout = Duration::from_secs(2);
    let st = start(|o| {
        o.header_timeout = timeout;
        o.body_timeout = timeout;
        o.idle_timeout = timeout;
        // Well below the 1,100 stalled connections: the eviction runs even where opening
        // them takes most of the timeout (a loaded machine).
        o.max_connections = 300;
    });
    let addr = st.addr;
    let t0 = Instant::now();
    let mut stalls: Vec<TcpStream> = (0..1100).map(|_| stalled(addr, HALF_HEAD)).collect();
    let all_stalled = Instant::now();
    let slow_head = b"POST /v1/reports HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
                      Content-Length: 100000\r\n\r\n{\"reports\":[";
    let slow: Vec<TcpStream> = (0..100).map(|_| stalled(addr, slow_head)).collect();
    let slow_sent = Instant::now();
    let slow = Arc::new(Mutex::new(slow));
    let done = Arc::new(AtomicBool::new(false));
    // The slow bodies trickle a byte each every 100 ms, at most for 10 s.
    let trickle = {
        let (slow, done) = (slow.clone(), done.clone());
        std::thread::spawn(move || {
            for _ in 0..100 {
                if done.load(Ordering::Relaxed) {
                    return;
                }
                for s in slow.lock().unwrap().iter_mut() {
                    let _ = s.write_all(b" ");
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        })
    };
    let mut slowest = Duration::ZERO;
    for n in 0..20 {
        let (ok, took) = post(addr, n);
        assert!(ok, "batch {n} not acknowledged");
        assert!(took < Duration::from_secs(1), "batch {n} took {took:?}");
        slowest = slowest.max(took);
    }
    let h = get(addr, "/healthz");
    assert_eq!(h.status, 200);
    let h = h.json();
    assert_eq!(h["max_connections"], 300, "{h}");
    let open = h["connections"].as_u64().expect("connections open");
    // Those being closed for a new one count until they are gone: at most
    // `serve::CLOSING_AT_MOST` over.
    let most = 300 + senloc_station::serve::CLOSING_AT_MOST;
    assert!(
        open <= most as u64,
        "{open} open, over the cap of 300 and those closing"
    );
    let evicted = h["connections_evicted"]
        .as_u64()
        .expect("connections evicted");
    assert!(evicted > 0, "{h}");
    eprintln!(
        "1,100 stalled opened in {:?}; acknowledgement at most {slowest:?} among them and \
         100 slow bodies; {open} open, {evicted} evicted",
        all_stalled - t0
    );
    // Every stalled connection is closed within the timeout of its start (a margin for
    // the sweep and a loaded machine); the evicted ones long before.
    let deadline = all_stalled + timeout + Duration::from_millis(1500);
    let mut open_still = 0;
    for s in &mut stalls {
        let mut got = Vec::new();
        if !closed_by(s, deadline, &mut got) {
            open_still += 1;
        }
        // A stalled head is closed, or answered 408 as the document says.
        assert!(got.is_empty() || got.starts_with(b"HTTP/1.1 408"));
        if !got.is_empty() {
            crate::openapi::check_raw("POST", "/v1/reports", &got);
        }
    }
    assert_eq!(
        open_still, 0,
        "stalled connections still open after the timeout"
    );
    // The slow bodies are answered 408 (or closed) within the body timeout.
    let deadline = slow_sent + timeout + Duration::from_millis(1500);
    let mut answered_408 = 0;
    for s in slow.lock().unwrap().iter_mut() {
        let mut got = Vec::new();
        assert!(closed_by(s, deadline, &mut got), "a slow body still open");
        if got.starts_with(b"HTTP/1.1 408") {
            answered_408 += 1;
            let a = crate::openapi::check_raw("POST", "/v1/reports", &got).expect("a whole 408");
            assert_eq!(a.json()["code"], "timeout");
        }
    }
    done.store(true, Ordering::Relaxed);
    trickle.join().unwrap();
    eprintln!("{answered_408} of 100 slow bodies read their 408");
    // The station still serves.
    assert!(post(addr, 99).0);
    let db = st.db();
    let _dir = st.stop();
    for n in (0..20).chain([99]) {
        assert_eq!(stored(&db, n), 5, "batch {n}");
    }
}

/// Fills a station of cap 20 with 20 connections made by `open`, each with a request in
/// flight, then checks that POSTs are acknowledged within 1 s and `/healthz` answers.
fn busy_connections_lock_no_one_out(open: impl Fn(SocketAddr) -> TcpStream) {
    let st = start(|o| {
        // Only the cap may free a place: no timeout runs out during the test.
        o.header_timeout = Duration::from_secs(60);
        o.body_timeout = Duration::from_secs(60);
        o.idle_timeout = Duration::from_secs(60);
        o.max_connections = 20;
    });
    let addr = st.addr;
    let busy: Vec<TcpStream> = (0..20).map(|_| open(addr)).collect();
    // Time for the station to read their heads (a request of its own would take a place):
    // then each has a request in flight, and the cap is full.
    std::thread::sleep(Duration::from_millis(500));
    for n in 0..5 {
        let (ok, took) = post(addr, 500 + n);
        assert!(ok, "batch {n} not acknowledged");
        assert!(took < Duration::from_secs(1), "batch {n} took {took:?}");
    }
    let h = get(addr, "/healthz");
    assert_eq!(h.status, 200);
    assert!(
        h.json()["connections_evicted"].as_u64() > Some(0),
        "{}",
        h.json()
    );
    drop(busy);
    let db = st.db();
    let _dir = st.stop();
    for n in 0..5 {
        assert_eq!(stored(&db, 500 + n), 5, "batch {n}");
    }
}

#[test]
fn at_the_cap_event_streams_lock_no_one_out() {
    busy_connections_lock_no_one_out(|addr| {
        let mut s = stalled(addr, b"GET /v1/events HTTP/1.1\r\nHost: x\r\n\r\n");
        // The stream's head is out: its answer is in flight.
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let mut buf = [0u8; 256];
        let n = s.read(&mut buf).expect("the stream's head");
        assert!(n > 0);
        // The stream never ends: its status only.
        let status = String::from_utf8_lossy(&buf[..n])
            .split_whitespace()
            .nth(1)
            .and_then(|c| c.parse().ok())
            .expect("a status line");
        crate::openapi::check_status("GET", "/v1/events", status);
        s
    });
}

#[test]
fn at_the_cap_slow_bodies_lock_no_one_out() {
    busy_connections_lock_no_one_out(|addr| {
        stalled(
            addr,
            b"POST /v1/reports HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
              Content-Length: 100000\r\n\r\n{\"reports\":[",
        )
    });
}

/// The status a raw request gets, with a header `X-Pad` of `pad` bytes and `extra` more
/// header fields.
fn status_of_head(addr: SocketAddr, pad: usize, extra: usize) -> String {
    let mut head = format!(
        "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Pad: {}\r\n",
        "a".repeat(pad)
    );
    for k in 0..extra {
        head.push_str(&format!("X-F{k}: 1\r\n"));
    }
    head.push_str("Connection: close\r\n\r\n");
    let mut s = stalled(addr, head.as_bytes());
    let mut got = Vec::new();
    closed_by(&mut s, Instant::now() + Duration::from_secs(5), &mut got);
    // hyper's own 431 has an empty body, no station's answer (serve.rs says so): the
    // document holds the station's.
    if !got.starts_with(b"HTTP/1.1 431") {
        crate::openapi::check_raw("GET", "/healthz", &got);
    }
    String::from_utf8_lossy(&got)
        .lines()
        .next()
        .unwrap_or("")
        .to_string()
}

#[test]
fn the_head_is_held_to_its_stated_size_and_header_count() {
    use senloc_station::serve::MAX_HEAD_BYTES;
    // hyper's default count of header fields, which the station keeps.
    let max_headers = senloc_station::serve::MAX_HEADERS;
    let st = start(|_| {});
    let addr = st.addr;
    // Just under the limits, answered; just over either, 431.
    assert!(status_of_head(addr, MAX_HEAD_BYTES - 1024, 0).starts_with("HTTP/1.1 200"));
    assert!(status_of_head(addr, MAX_HEAD_BYTES + 1024, 0).starts_with("HTTP/1.1 431"));
    assert!(status_of_head(addr, 10, max_headers - 4).starts_with("HTTP/1.1 200"));
    assert!(status_of_head(addr, 10, max_headers).starts_with("HTTP/1.1 431"));
    st.stop();
}

#[test]
fn an_idle_keep_alive_closes_sooner_than_a_head_half_sent() {
    let st = start(|o| {
        o.header_timeout = Duration::from_millis(1500);
        o.idle_timeout = Duration::from_millis(300);
    });
    let addr = st.addr;
    // A request answered on a kept connection, then nothing.
    let mut idle = stalled(addr, b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
    let t0 = Instant::now();
    let mut half = stalled(addr, HALF_HEAD);
    let mut got = Vec::new();
    assert!(closed_by(
        &mut idle,
        t0 + Duration::from_millis(1200),
        &mut got
    ));
    assert!(got.starts_with(b"HTTP/1.1 200"), "the request was answered");
    crate::openapi::check_raw("GET", "/healthz", &got);
    // The half-sent head has its header timeout, not the idle one.
    let mut none = Vec::new();
    assert!(!closed_by(
        &mut half,
        t0 + Duration::from_millis(1000),
        &mut none
    ));
    assert!(closed_by(
        &mut half,
        t0 + Duration::from_millis(3000),
        &mut none
    ));
    // On a kept connection, a next request begun has its header timeout from its first
    // byte, not the idle one.
    let mut kept = stalled(addr, b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
    let answer = read_answer(&mut kept);
    assert!(answer.starts_with(b"HTTP/1.1 200"));
    crate::openapi::check_raw("GET", "/healthz", &answer);
    kept.write_all(b"GET /healthz HTTP/1.1\r\nHo").unwrap();
    let t1 = Instant::now();
    assert!(!closed_by(
        &mut kept,
        t1 + Duration::from_millis(1000),
        &mut none
    ));
    assert!(closed_by(
        &mut kept,
        t1 + Duration::from_millis(3000),
        &mut none
    ));
    st.stop();
}

/// Reads one answer with a Content-Length off a kept connection.
fn read_answer(s: &mut TcpStream) -> Vec<u8> {
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    for _ in 0..100 {
        if let Some(end) = got.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&got[..end]).to_ascii_lowercase();
            let n: usize = head
                .split("content-length:")
                .nth(1)
                .and_then(|r| r.split_whitespace().next())
                .and_then(|v| v.parse().ok())
                .expect("a content length");
            if got.len() >= end + 4 + n {
                return got;
            }
        }
        let k = s.read(&mut buf).expect("the answer");
        assert!(k > 0, "closed before the answer ended");
        got.extend_from_slice(&buf[..k]);
    }
    panic!("no whole answer")
}

#[test]
fn a_stop_ends_within_its_deadline_and_keeps_every_acknowledged_batch() {
    let deadline = Duration::from_secs(1);
    let st = start(|o| {
        // Clients that outlast the deadline: only the deadline stops them.
        o.header_timeout = Duration::from_secs(60);
        o.body_timeout = Duration::from_secs(60);
        o.shutdown_deadline = deadline;
    });
    let addr = st.addr;
    let db = st.db();
    let _half: Vec<TcpStream> = (0..50).map(|_| stalled(addr, HALF_HEAD)).collect();
    // Heads complete, bodies never: requests in flight that do not finish.
    let slow_head = b"POST /v1/reports HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
                      Content-Length: 1000\r\n\r\n{";
    let _slow: Vec<TcpStream> = (0..10).map(|_| stalled(addr, slow_head)).collect();
    // Writers go on posting through the stop; what they had acknowledged must be stored.
    // Some batches in before the stop.
    let (took, acked, _stopped) = stop_once_acked(st, (3, 2000), 10, move |n| post(addr, n).0);
    assert!(
        took < deadline + Duration::from_secs(2),
        "the stop took {took:?}"
    );
    for n in &acked {
        assert_eq!(stored(&db, *n), 5, "acknowledged batch {n}");
    }
}

/// Starts `n_writers` writers posting up to `batches` batches each through `post` (true:
/// acknowledged), waits (boundedly) for `at_least` batches acknowledged, stops the station
/// and times the stop, then waits for the writers: the stop's time, the batches acknowledged, and the
/// stopped station (its database lives as long as it).
fn stop_once_acked(
    st: Running,
    (n_writers, batches): (usize, usize),
    at_least: usize,
    post: impl Fn(usize) -> bool + Send + Sync + 'static,
) -> (Duration, Vec<usize>, Running) {
    // Each writer posts its batches (numbered 1000 (w + 1) + k) until one is refused.
    let post = Arc::new(post);
    let acked = Arc::new(Mutex::new(Vec::new()));
    let writers: Vec<_> = (0..n_writers)
        .map(|w| {
            let (acked, post) = (acked.clone(), post.clone());
            std::thread::spawn(move || {
                for k in 0..batches {
                    let n = 1000 * (w + 1) + k;
                    if !post(n) {
                        return;
                    }
                    acked.lock().unwrap().push(n);
                }
            })
        })
        .collect();
    for _ in 0..1000 {
        if acked.lock().unwrap().len() >= at_least {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let t0 = Instant::now();
    let mut running = st;
    let station = running.station.take().expect("the station");
    station.shutdown();
    station.wait().expect("a clean stop");
    let took = t0.elapsed();
    eprintln!("stopped in {took:?}");
    for w in writers {
        w.join().unwrap();
    }
    let acked = acked.lock().unwrap().clone();
    assert!(
        acked.len() >= at_least,
        "{} batches acknowledged",
        acked.len()
    );
    (took, acked, running)
}

/// A stop with nothing in flight ends at once, not at its deadline (the writer ends when its
/// queue is empty and its last handle goes; nothing waits for the deadline to halt it).
#[test]
fn a_stop_with_nothing_in_flight_does_not_wait_for_its_deadline() {
    let deadline = Duration::from_secs(30);
    let st = start(|o| o.shutdown_deadline = deadline);
    let db = st.db();
    assert!(post(st.addr, 7).0);
    let t0 = Instant::now();
    let mut running = st;
    let station = running.station.take().expect("the station");
    station.shutdown();
    station.wait().expect("a clean stop");
    let took = t0.elapsed();
    assert!(took < Duration::from_secs(5), "the stop took {took:?}");
    assert_eq!(stored(&db, 7), 5);
    drop(running);
}

/// A batch of the most rows a batch may hold: 100 sensors `B{n}-{s}`, 500 reports each
/// on the common track's times.
fn big_batch(n: usize) -> String {
    let mut rows = Vec::with_capacity(senloc_station::model::MAX_BATCH_ROWS);
    for s in 0..100 {
        for i in 0..500 {
            let t = -40.0 + 0.16 * f64::from(i);
            rows.push(format!(
                "{{\"sensor\":\"B{n}-{s}\",\"target\":\"T1\",\"time\":{t},\"bearing\":{}}}",
                (s * 7 + i) % 360
            ));
        }
    }
    format!("{{\"reports\":[{}]}}", rows.join(","))
}

/// The reports stored of big batch `n`.
fn stored_big(db: &Path, n: usize) -> i64 {
    let c = rusqlite::Connection::open_with_flags(db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
        .expect("the database opens");
    c.query_row(
        "SELECT count(*) FROM reports WHERE sensor LIKE ?1",
        [format!("B{n}-%")],
        |r| r.get(0),
    )
    .expect("a count")
}

#[test]
fn a_stop_bounds_the_writers_queue_and_the_solvers_pass_by_its_deadline() {
    let deadline = Duration::from_secs(1);
    let st = start(|o| {
        o.header_timeout = Duration::from_secs(60);
        o.body_timeout = Duration::from_secs(60);
        o.shutdown_deadline = deadline;
    });
    let addr = st.addr;
    let db = st.db();
    let t = crate::http::post_json(
        addr,
        "/v1/tracks",
        &crate::common::track_json(&crate::common::track()),
    );
    assert_eq!(t.status, 200);
    // Batches stored, a pass over them under way, and the writer's queue full of more.
    let (took, acked, _stopped) = stop_once_acked(st, (24, 100), 8, move |n| {
        let r = try_request(
            addr,
            "POST",
            "/v1/reports",
            &[("Content-Type", "application/json")],
            big_batch(n).as_bytes(),
        );
        r.is_ok_and(|r| r.status == 200 && r.json()["received"] == 50_000)
    });
    // The margin: the job the writer is on (one batch), the connections' and the
    // runtime's end. Without a bound on the writer's queue and the solver's pass, this
    // stop took 5.4 s (24 clients).
    assert!(
        took < deadline + Duration::from_millis(800),
        "the stop took {took:?}"
    );
    for n in &acked {
        assert_eq!(stored_big(&db, *n), 50_000, "acknowledged batch {n}");
    }
}

#[test]
fn a_second_station_on_one_database_is_refused_naming_the_first() {
    let st = start(|_| {});
    let db = st.db();
    let o = StationOptions {
        db: db.clone(),
        listen: "127.0.0.1:0".parse().unwrap(),
        ..StationOptions::new()
    };
    let Err(e) = Station::start(&o) else {
        panic!("a second station started on one database");
    };
    let text = e.to_string();
    match e {
        StationError::Lock(LockError::Held { db: d, pid, addr }) => {
            assert_eq!(d, db);
            assert_eq!(pid, std::process::id().to_string());
            assert_eq!(
                addr,
                st.addr.to_string(),
                "the bound address, its port chosen"
            );
        }
        other => panic!("not the lock's refusal: {other}"),
    }
    assert!(text.contains(&db.display().to_string()), "{text}");
    assert!(text.contains(&st.addr.to_string()), "{text}");
    // An engine without a socket is refused too.
    assert!(matches!(
        Engine::start(&o),
        Err(StationError::Lock(LockError::Held { .. }))
    ));
    // Export and backup read beside it.
    assert!(post(st.addr, 1).0);
    let out = tempfile::tempdir().unwrap();
    let e = senloc_station::export::export(&db, &out.path().join("export"), false)
        .expect("export beside a running station");
    assert_eq!(e.reports, 5);
    senloc_station::export::backup(&db, &out.path().join("copy.sqlite"))
        .expect("backup beside a running station");
    assert_eq!(stored(&out.path().join("copy.sqlite"), 1), 5);
    let dir = st.stop();
    // Once it stopped, the database is free.
    let again = Station::start(&o).expect("a start after the first stopped");
    again.shutdown();
    again.wait().unwrap();
    drop(dir);
}

#[test]
fn a_lock_file_that_is_not_the_stations_own_is_refused_not_followed() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.sqlite");
    let elsewhere = dir.path().join("elsewhere");
    std::fs::write(&elsewhere, "keep me").unwrap();
    let lock = senloc_station::lock::lock_path(&db);
    std::os::unix::fs::symlink(&elsewhere, &lock).unwrap();
    let o = StationOptions {
        db: db.clone(),
        ..StationOptions::new()
    };
    let r = Engine::start(&o);
    assert!(
        matches!(&r, Err(StationError::Lock(LockError::NotAFile { what, .. })) if *what == "a symbolic link"),
        "{:?}",
        r.err()
    );
    assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "keep me");
    assert!(!db.exists(), "the database was opened before the lock");
    std::fs::remove_file(&lock).unwrap();
    std::fs::create_dir(&lock).unwrap();
    assert!(matches!(
        Engine::start(&o),
        Err(StationError::Lock(LockError::NotAFile {
            what: "a folder",
            ..
        }))
    ));
    // A FIFO neither hangs the start nor is written.
    std::fs::remove_dir(&lock).unwrap();
    rustix::fs::mkfifoat(
        rustix::fs::CWD,
        &lock,
        rustix::fs::Mode::from_raw_mode(0o600),
    )
    .unwrap();
    assert!(matches!(
        Engine::start(&o),
        Err(StationError::Lock(LockError::NotAFile {
            what: "a FIFO",
            ..
        }))
    ));
    assert!(!db.exists());
}

#[test]
fn a_token_is_held_to_one_rule_and_read_in_any_case_and_encoding() {
    for bad in ["", "   ", "two words"] {
        let o = StationOptions {
            token: Some(bad.into()),
            db: tempfile::tempdir().unwrap().path().join("s.sqlite"),
            ..StationOptions::new()
        };
        assert!(
            matches!(Engine::start(&o), Err(StationError::Usage(_))),
            "the token {bad:?} taken"
        );
    }
    // A base64 token with the characters a query must encode.
    let t = "a+b/c=d==";
    let st = in_memory(|o| o.token = Some(t.into()));
    for scheme in ["Bearer", "bearer", "BEARER", "bEaReR"] {
        let auth = format!("{scheme} {t}");
        let r = st.request("GET", "/v1/sensors", &[("Authorization", &auth)], b"");
        assert_eq!(r.status, 200, "{scheme}");
    }
    assert_eq!(
        st.request("GET", "/v1/sensors", &[("Authorization", "Basic x")], b"")
            .status,
        401
    );
    // Another scheme's header leaves the query to say.
    assert_eq!(
        st.request(
            "GET",
            "/v1/sensors?token=a%2Bb%2Fc%3Dd%3D%3D",
            &[("Authorization", "Basic x")],
            b""
        )
        .status,
        200
    );
    // encodeURIComponent's form, as the map page sends it.
    assert_eq!(st.get("/v1/sensors?token=a%2Bb%2Fc%3Dd%3D%3D").status, 200);
    // The event stream never ends: its status only.
    assert_eq!(
        st.head("GET", "/v1/events?x=1&token=a%2Bb%2Fc%3Dd%3D%3D", &[]),
        200
    );
    // Undecoded, `+` is a space: not the token.
    assert_eq!(st.get("/v1/sensors?token=a+b/c=d==").status, 401);
    st.stop();
}

#[test]
fn an_address_other_than_loopback_needs_a_token_or_open() {
    let dir = tempfile::tempdir().unwrap();
    let o = StationOptions {
        db: dir.path().join("s.sqlite"),
        listen: "0.0.0.0:0".parse().unwrap(),
        ..StationOptions::new()
    };
    let Err(StationError::Usage(m)) = Station::start(&o) else {
        panic!("an open station on 0.0.0.0 started");
    };
    assert!(m.contains("--open") && m.contains("--token"), "{m}");
    assert!(!o.db.exists(), "nothing opened before the refusal");
    for o in [
        StationOptions {
            open: true,
            ..o.clone()
        },
        StationOptions {
            token: Some("t0k".into()),
            ..o.clone()
        },
    ] {
        let s = Station::start(&o).expect("starts");
        s.shutdown();
        s.wait().unwrap();
    }
}

#[test]
fn the_cap_is_the_least_of_the_option_the_constant_and_the_file_limit_less_a_reserve() {
    use senloc_station::serve::{FD_RESERVE, MAX_CONNECTIONS, connection_cap};
    assert_eq!(connection_cap(100_000, None), MAX_CONNECTIONS);
    assert_eq!(connection_cap(10, Some(1 << 20)), 10);
    // The common limit of 1,024 open files, when the hard one is no higher.
    assert_eq!(connection_cap(MAX_CONNECTIONS, Some(1024)), 1024 - 128);
    assert_eq!(FD_RESERVE, 128);
    // Too few files for any: one still, so the station answers at all.
    assert_eq!(connection_cap(MAX_CONNECTIONS, Some(50)), 1);
}

/// The timeouts and the cap have one rule, the library's: a start with one out of range
/// is refused naming it (the CLI's flags call the same rule), before anything opens.
#[test]
fn a_timeout_of_zero_or_a_cap_over_the_most_is_refused_at_start_naming_it() {
    use senloc_station::serve::{MAX_CONNECTIONS, MAX_TIMEOUT};
    let dir = tempfile::tempdir().unwrap();
    let base = StationOptions {
        db: dir.path().join("s.sqlite"),
        listen: "127.0.0.1:0".parse().unwrap(),
        ..StationOptions::new()
    };
    let refused = |o: StationOptions, says: &str| {
        let Err(StationError::Usage(m)) = Engine::start(&o) else {
            panic!("started with an option out of range ({says})");
        };
        assert!(m.contains(says), "{m}");
        assert!(!o.db.exists(), "the database opened before the refusal");
    };
    let day_and_a_bit = MAX_TIMEOUT + Duration::from_millis(1);
    refused(
        StationOptions {
            header_timeout: Duration::ZERO,
            ..base.clone()
        },
        "the header timeout",
    );
    refused(
        StationOptions {
            body_timeout: day_and_a_bit,
            ..base.clone()
        },
        "the body timeout",
    );
    refused(
        StationOptions {
            idle_timeout: Duration::ZERO,
            ..base.clone()
        },
        "the idle timeout",
    );
    refused(
        StationOptions {
            shutdown_deadline: Duration::ZERO,
            ..base.clone()
        },
        "the stop's deadline",
    );
    for cap in [0, MAX_CONNECTIONS + 1] {
        refused(
            StationOptions {
                max_connections: cap,
                ..base.clone()
            },
            &format!("{MAX_CONNECTIONS}"),
        );
    }
    // The edges of the ranges are taken.
    assert_eq!(
        StationOptions::timeout_rule("x", MAX_TIMEOUT),
        Ok(MAX_TIMEOUT)
    );
    assert_eq!(
        StationOptions::connections_rule(MAX_CONNECTIONS),
        Ok(MAX_CONNECTIONS)
    );
    assert_eq!(StationOptions::connections_rule(1), Ok(1));
    let tiny = Duration::from_nanos(1);
    assert_eq!(StationOptions::timeout_rule("x", tiny), Ok(tiny));
    assert!(base.check().is_ok(), "the defaults are in range");
}

//! Nothing acknowledged is lost: the real `senloc station` binary, fed by several writers
//! at once, is killed with SIGKILL at seeded random moments (20 times) and restarted.
//! After every kill the database holds every acknowledged batch, each report once, and no
//! batch in part; at the end SIGTERM stops it cleanly after the batches in flight.

use std::collections::HashSet;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

const WRITERS: usize = 3;
const BATCH: usize = 20;
const KILLS: usize = 20;

/// Starts `senloc station` on a free loopback port; its address.
fn spawn(db: &Path) -> (Child, SocketAddr) {
    crate::util::spawn_station(db, &[])
}

/// POSTs a batch; true when the station acknowledged all of it.
fn post(addr: SocketAddr, body: &str) -> bool {
    let Ok(mut s) = TcpStream::connect_timeout(&addr, Duration::from_secs(2)) else {
        return false;
    };
    let _ = s.set_read_timeout(Some(Duration::from_secs(5)));
    let req = format!(
        "POST /v1/reports HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Type: \
         application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    if s.write_all(req.as_bytes()).is_err() {
        return false;
    }
    let mut buf = Vec::new();
    let _ = s.read_to_end(&mut buf);
    // A station killed mid-answer leaves no whole answer: not acknowledged.
    crate::util::checked("POST", "/v1/reports", &buf)
        .is_some_and(|a| a.status == 200 && a.json()["received"] == BATCH)
}

fn batch_body(w: usize, b: usize) -> String {
    let rows: Vec<String> = (0..BATCH)
        .map(|i| {
            format!(
                "{{\"sensor\":\"W{w}S{}\",\"time\":{},\"bearing\":{}}}",
                b % 5,
                b * BATCH + i,
                (b * 7 + i) % 360
            )
        })
        .collect();
    format!("{{\"reports\":[{}]}}", rows.join(","))
}

/// Each (writer, batch) the database holds, with its number of reports; panics on a
/// report stored twice.
fn stored(db: &Path, out: &Path) -> std::collections::HashMap<(usize, usize), usize> {
    let st = Command::new(env!("CARGO_BIN_EXE_senloc"))
        .args(["station", "export", "--db"])
        .arg(db)
        .arg("--out")
        .arg(out)
        // Each check exports into the same folder, over the last export.
        .arg("--force")
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    let text = std::fs::read_to_string(out.join("reports.csv")).unwrap();
    let mut seen = HashSet::new();
    let mut per = std::collections::HashMap::new();
    for line in text.lines().skip(1) {
        let mut c = line.split(',');
        let sensor = c.next().unwrap();
        let time: usize = c.next().unwrap().parse().unwrap();
        assert!(seen.insert((sensor.to_string(), time)), "{line} twice");
        let w: usize = sensor[1..sensor.find('S').unwrap()].parse().unwrap();
        *per.entry((w, time / BATCH)).or_insert(0) += 1;
    }
    per
}

fn check(db: &Path, out: &Path, acked: &Mutex<Vec<HashSet<usize>>>) {
    let per = stored(db, out);
    for (k, n) in &per {
        assert_eq!(
            *n, BATCH,
            "batch {k:?} is torn: {n} of {BATCH} reports stored"
        );
    }
    for (w, set) in acked.lock().unwrap().iter().enumerate() {
        for b in set {
            assert!(
                per.contains_key(&(w, *b)),
                "acknowledged batch {w}/{b} lost"
            );
        }
    }
}

#[test]
fn killed_twenty_times_it_loses_no_acknowledged_report_and_tears_no_batch() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("kill.sqlite");
    let addr: Arc<Mutex<Option<SocketAddr>>> = Arc::new(Mutex::new(None));
    let stop = Arc::new(AtomicBool::new(false));
    let acked: Arc<Mutex<Vec<HashSet<usize>>>> =
        Arc::new(Mutex::new(vec![HashSet::new(); WRITERS]));
    let writers: Vec<_> = (0..WRITERS)
        .map(|w| {
            let (addr, stop, acked) = (addr.clone(), stop.clone(), acked.clone());
            std::thread::spawn(move || {
                // Bounded: a writer sends at most this many batches.
                for b in 0..100_000 {
                    if stop.load(Ordering::SeqCst) {
                        return;
                    }
                    let body = batch_body(w, b);
                    // The same batch again until it is acknowledged (a resend is harmless).
                    for _ in 0..10_000 {
                        let a = *addr.lock().unwrap();
                        if let Some(a) = a {
                            if post(a, &body) {
                                acked.lock().unwrap()[w].insert(b);
                                break;
                            }
                        }
                        std::thread::sleep(Duration::from_millis(5));
                    }
                }
            })
        })
        .collect();
    // A seeded xorshift: the kill moments are random but the same every run.
    let mut seed: u64 = 0x5eed_1975;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let out = dir.path().join("export");
    for _ in 0..KILLS {
        let (mut child, a) = spawn(&db);
        *addr.lock().unwrap() = Some(a);
        std::thread::sleep(Duration::from_millis(20 + next() % 150));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        *addr.lock().unwrap() = None;
        check(&db, &out, &acked);
    }
    // The last start: the writers finish, then SIGTERM stops the station cleanly.
    let (mut child, a) = spawn(&db);
    *addr.lock().unwrap() = Some(a);
    std::thread::sleep(Duration::from_millis(200));
    stop.store(true, Ordering::SeqCst);
    for w in writers {
        w.join().unwrap();
    }
    let st = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    assert!(child.wait().unwrap().success(), "SIGTERM stops it cleanly");
    check(&db, &out, &acked);
    let total: usize = acked.lock().unwrap().iter().map(HashSet::len).sum();
    assert!(total > KILLS, "the writers got through: {total} batches");
    let per = stored(&db, &out);
    assert_eq!(
        per.len(),
        total,
        "every batch stored was acknowledged at the end"
    );
}

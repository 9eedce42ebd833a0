//! `senloc station` facing a network, the real binary: a token empty or blank from the
//! flag, the file or the variable is refused at start naming where it came from (exit 2);
//! an address other than loopback without a token needs --open; a second station on one
//! database, or an import into it, is refused naming the first (exit 2), while export
//! and backup work beside it; SIGTERM
//! with half-sent requests open stops it within --shutdown-deadline, every acknowledged
//! batch stored; under the common limit of 1,024 open files, 1,100 stalled connections
//! lock out neither a POST nor `/healthz`.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::util::{s, senloc, spawn_station as spawn, stderr};

/// POSTs a batch of 4 reports of sensor `N{n}` with the token; whether it was
/// acknowledged.
fn post(addr: SocketAddr, token: &str, n: usize) -> bool {
    let rows: Vec<String> = (0..4)
        .map(|k| format!("{{\"sensor\":\"N{n}\",\"time\":{k},\"bearing\":{k}}}"))
        .collect();
    let body = format!("{{\"reports\":[{}]}}", rows.join(","));
    let Ok(mut s) = TcpStream::connect_timeout(&addr, Duration::from_secs(2)) else {
        return false;
    };
    let _ = s.set_read_timeout(Some(Duration::from_secs(5)));
    let req = format!(
        "POST /v1/reports HTTP/1.1\r\nHost: x\r\nConnection: close\r\nAuthorization: bearer \
         {token}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    if s.write_all(req.as_bytes()).is_err() {
        return false;
    }
    let mut buf = Vec::new();
    let _ = s.read_to_end(&mut buf);
    crate::util::checked("POST", "/v1/reports", &buf)
        .is_some_and(|a| a.status == 200 && a.json()["received"] == 4)
}

/// The sensors of the reports an export of `db` holds, with their counts.
fn exported(db: &Path, out: &Path) -> std::collections::HashMap<String, usize> {
    let o = senloc(&[
        "station",
        "export",
        "--db",
        s(db),
        "--out",
        s(out),
        "--force",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("reports.csv")).unwrap();
    let mut per = std::collections::HashMap::new();
    for line in text.lines().skip(1) {
        let sensor = line.split(',').next().unwrap_or("").to_string();
        *per.entry(sensor).or_insert(0) += 1;
    }
    per
}

/// Waits (bounded) for the child to end; how long it took, or `None` past `limit`.
fn ended_within(child: &mut Child, limit: Duration) -> Option<(Duration, bool)> {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if let Some(st) = child.try_wait().unwrap() {
            return Some((t0.elapsed(), st.success()));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    None
}

#[test]
fn an_empty_or_blank_token_is_refused_naming_where_it_came_from() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.sqlite");
    let empty = dir.path().join("empty-token");
    std::fs::write(&empty, "").unwrap();
    let blank = dir.path().join("blank-token");
    std::fs::write(&blank, "   \nsecond line\n").unwrap();
    let run = |args: &[&str], env: Option<&str>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_senloc"));
        c.args(["station", "--db", s(&db), "--listen", "127.0.0.1:0"])
            .args(args)
            .env_remove("SENLOC_TOKEN");
        if let Some(v) = env {
            c.env("SENLOC_TOKEN", v);
        }
        c.output().unwrap()
    };
    for (args, env, from) in [
        (&["--token", ""][..], None, "--token: the token is empty"),
        (&["--token", "  "][..], None, "--token: the token is blank"),
        (
            &["--token-file", s(&empty)][..],
            None,
            "empty-token (its first line): the token is empty",
        ),
        (
            &["--token-file", s(&blank)][..],
            None,
            "blank-token (its first line): the token is blank",
        ),
        (&[][..], Some(""), "SENLOC_TOKEN: the token is empty"),
        (&[][..], Some(" \t"), "SENLOC_TOKEN: the token is blank"),
    ] {
        let o = run(args, env);
        assert_eq!(o.status.code(), Some(2), "{args:?} {env:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(from),
            "{args:?} {env:?}: {}",
            stderr(&o)
        );
    }
    assert!(!db.exists(), "a refused start opened the database");
    // Off loopback without a token: refused, saying what to do.
    let o = senloc(&["station", "--db", s(&db), "--listen", "0.0.0.0:0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--open"), "{}", stderr(&o));
    assert!(!db.exists());
    // Bad timeouts and caps are usage errors too.
    for (flag, v) in [
        ("--header-timeout", "0"),
        ("--shutdown-deadline", "-1"),
        ("--max-connections", "0"),
        ("--max-connections", "5000"),
    ] {
        let o = senloc(&["station", "--db", s(&db), flag, v]);
        assert_eq!(o.status.code(), Some(2), "{flag} {v}: {}", stderr(&o));
    }
}

#[test]
fn sigterm_stops_within_the_deadline_and_keeps_every_acknowledged_batch() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.sqlite");
    // A file's token is its first line, trimmed.
    let tf = dir.path().join("token");
    std::fs::write(&tf, "  a+b/c=  \nnot this\n").unwrap();
    let (mut child, addr) = spawn(
        &db,
        &[
            "--token-file",
            s(&tf),
            "--shutdown-deadline",
            "1",
            "--header-timeout",
            "60",
            "--body-timeout",
            "60",
        ],
    );
    // A second station on the same database is refused, naming the first: a usage
    // problem the operator can fix, nothing written (exit 2).
    let o = senloc(&["station", "--db", s(&db), "--listen", "127.0.0.1:0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(s(&db)) && e.contains(&child.id().to_string()) && e.contains(&addr.to_string()),
        "{e}"
    );
    // So is an import beside it, which says to stop it or post the data (exit 2).
    let reports = dir.path().join("in.csv");
    std::fs::write(&reports, "sensor,time,bearing\nI,0,1\n").unwrap();
    let o = senloc(&[
        "station",
        "import",
        "--db",
        s(&db),
        "--reports",
        s(&reports),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(s(&db))
            && e.contains(&child.id().to_string())
            && e.contains(&addr.to_string())
            && e.contains("POST /v1/reports"),
        "{e}"
    );
    let mut acked = Vec::new();
    for n in 0..10 {
        assert!(post(addr, "a+b/c=", n), "batch {n}");
        acked.push(n);
    }
    // Export and backup beside the running station.
    let out = dir.path().join("out");
    assert_eq!(exported(&db, &out).get("N3"), Some(&4));
    let copy = dir.path().join("copy.sqlite");
    let o = senloc(&["station", "backup", "--db", s(&db), "--out", s(&copy)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        exported(&copy, &dir.path().join("copy-out")).get("N9"),
        Some(&4)
    );
    // Half-sent heads and a body that never comes hold the station's connections.
    let mut held: Vec<TcpStream> = Vec::new();
    for k in 0..20 {
        let mut c = TcpStream::connect(addr).unwrap();
        let bytes: &[u8] = if k % 2 == 0 {
            b"POST /v1/reports HTTP/1.1\r\nHost: x\r\nAuthoriz"
        } else {
            b"POST /v1/reports HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer a+b/c=\r\n\
              Content-Length: 500\r\n\r\n{\"repo"
        };
        c.write_all(bytes).unwrap();
        held.push(c);
    }
    // Let the station read them (their requests in flight) before the signal.
    std::thread::sleep(Duration::from_millis(200));
    let st = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let (took, clean) = ended_within(&mut child, Duration::from_secs(5)).unwrap_or_else(|| {
        let _ = child.kill();
        panic!("SIGTERM did not stop the station within 5 s (deadline 1 s)")
    });
    eprintln!("stopped {took:?} after SIGTERM (deadline 1 s)");
    assert!(clean, "a clean exit");
    assert!(took < Duration::from_secs(3), "{took:?}");
    drop(held);
    let per = exported(&db, &out);
    for n in acked {
        assert_eq!(
            per.get(&format!("N{n}")),
            Some(&4),
            "acknowledged batch {n}"
        );
    }
    // The lock went with it: the next start takes the database.
    let (mut again, _) = spawn(&db, &[]);
    let _ = Command::new("kill")
        .args(["-TERM", &again.id().to_string()])
        .status();
    assert!(ended_within(&mut again, Duration::from_secs(15)).is_some());
}

#[test]
fn at_the_common_file_limit_1100_stalled_connections_lock_no_one_out() {
    // The test holds its 1,100 ends.
    senloc_station::serve::raise_open_file_limit();
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.sqlite");
    // The station under the common limit of 1,024 open files, which it cannot raise.
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(
            "ulimit -n 1024 || exit 97; exec \"$0\" station --db \"$1\" --listen 127.0.0.1:0 \
             --token t0k --shutdown-deadline 1",
        )
        .arg(env!("CARGO_BIN_EXE_senloc"))
        .arg(&db)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr: SocketAddr = line
        .split("http://")
        .nth(1)
        .and_then(|r| r.split('/').next())
        .and_then(|a| a.parse().ok())
        .unwrap_or_else(|| panic!("no address in {line:?}"));
    let stalled: Vec<TcpStream> = (0..1100)
        .map(|_| {
            let mut c = TcpStream::connect(addr).unwrap();
            c.write_all(b"POST /v1/reports HTTP/1.1\r\nHost: x\r\nContent-Le")
                .unwrap();
            c
        })
        .collect();
    for n in 0..5 {
        let t0 = Instant::now();
        assert!(post(addr, "t0k", n), "batch {n}");
        assert!(t0.elapsed() < Duration::from_secs(1), "{:?}", t0.elapsed());
    }
    let mut c = TcpStream::connect(addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    c.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        .unwrap();
    let mut h = Vec::new();
    let _ = c.read_to_end(&mut h);
    let h = crate::util::checked("GET", "/healthz", &h).expect("an answer");
    assert_eq!(h.status, 200);
    // 1,024 files less the reserve of 128.
    assert_eq!(h.json()["max_connections"], 896, "{}", h.json());
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    assert!(
        ended_within(&mut child, Duration::from_secs(5)).is_some_and(|(_, ok)| ok),
        "SIGTERM with 1,100 stalled connections"
    );
    drop(stalled);
}

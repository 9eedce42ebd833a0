//! Helpers the CLI tests share: running the binary, the repository's folders, the
//! station's answers held to its OpenAPI document.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

/// Runs the `senloc` binary of this build with `args`.
pub(crate) fn senloc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_senloc"))
        .args(args)
        .output()
        .expect("run senloc")
}

pub(crate) fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub(crate) fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Standard output as JSON, or a panic that shows both streams.
pub(crate) fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}\n{}", stdout(o), stderr(o)))
}

/// The repository's root.
pub(crate) fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub(crate) fn examples() -> PathBuf {
    root().join("examples")
}

pub(crate) fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Writes `text` to `dir/name` and gives the path as a string.
pub(crate) fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// The names in a folder, sorted.
pub(crate) fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Simulates `examples/<scenario>` with `seed` (and any further `simulate` options) into a
/// fresh folder, or panics with its stderr.
pub(crate) fn simulated(scenario: &str, seed: u32, extra: &[&str]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let seed = seed.to_string();
    let scenario = examples().join(scenario);
    let mut args = vec![
        "simulate",
        s(&scenario),
        "--seed",
        &seed,
        "--out",
        s(dir.path()),
    ];
    args.extend_from_slice(extra);
    let o = senloc(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    dir
}

/// Starts `senloc station` on a free loopback port with `extra` flags; its address.
pub(crate) fn spawn_station(db: &Path, extra: &[&str]) -> (Child, SocketAddr) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_senloc"))
        .args(["station", "--db"])
        .arg(db)
        .args(["--listen", "127.0.0.1:0"])
        .args(extra)
        .env("RUST_LOG", "warn")
        .env_remove("SENLOC_TOKEN")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("senloc station starts");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .split("http://")
        .nth(1)
        .and_then(|r| r.split('/').next())
        .and_then(|a| a.parse().ok())
        .unwrap_or_else(|| panic!("no address in {line:?}"));
    (child, addr)
}

/// The station's OpenAPI document with the one checker the station's own suites use
/// (`senloc_testkit::oas`).
fn document() -> &'static senloc_testkit::oas::Document {
    static DOC: std::sync::OnceLock<senloc_testkit::oas::Document> = std::sync::OnceLock::new();
    DOC.get_or_init(|| {
        use utoipa::OpenApi;
        senloc_testkit::oas::Document::new(
            serde_json::to_value(senloc_station::api::ApiDoc::openapi()).expect("the document"),
        )
    })
}

/// An answer of the station read off a socket (`raw`, to `method path`), held to its
/// OpenAPI document: every answer a CLI suite receives goes through here. `None` where no
/// whole answer came (the connection closed, the station killed): nothing to check.
pub(crate) fn checked(method: &str, path: &str, raw: &[u8]) -> Option<senloc_testkit::oas::Answer> {
    document().check_raw(method, path, raw)
}

//! `senloc station`: the central station (the `senloc-station` crate) from the command
//! line: serve the API and the map, or export, import and back up its database.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::anyhow;

use crate::exit::Failure;

#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub(crate) struct StationArgs {
    #[command(subcommand)]
    pub op: Option<StationOp>,
    /// The database file (SQLite; created if missing, migrated if older).
    #[arg(long, default_value = "senloc.sqlite")]
    pub db: PathBuf,
    /// The address to listen on (loopback unless told; any other address needs a token,
    /// or --open).
    #[arg(long, default_value = "127.0.0.1:8642")]
    pub listen: SocketAddr,
    /// A bearer token every write needs, and every read unless --public-read (also from
    /// the SENLOC_TOKEN variable): printable ASCII without spaces; an empty or blank one
    /// is refused.
    #[arg(long, conflicts_with = "token_file")]
    pub token: Option<String>,
    /// Read the token from this file (its first line, trimmed).
    #[arg(long)]
    pub token_file: Option<PathBuf>,
    /// Listen on an address other than loopback without a token: anyone who reaches it
    /// may write.
    #[arg(long)]
    pub open: bool,
    /// Seconds a request's head (request line and headers) may take to arrive.
    #[arg(long, value_name = "SECONDS", default_value = "10", value_parser = seconds)]
    pub header_timeout: Duration,
    /// Seconds a request's whole body may take to arrive after its head (else 408).
    #[arg(long, value_name = "SECONDS", default_value = "60", value_parser = seconds)]
    pub body_timeout: Duration,
    /// Seconds a keep-alive connection may stay idle between requests.
    #[arg(long, value_name = "SECONDS", default_value = "60", value_parser = seconds)]
    pub idle_timeout: Duration,
    /// The most connections served at once (at most 4096, and lower where the open-file
    /// limit is); at the cap the connection that waited longest without a request closes.
    #[arg(long, value_name = "N", default_value_t = senloc_station::serve::MAX_CONNECTIONS,
          value_parser = connections)]
    pub max_connections: usize,
    /// Seconds after SIGTERM (or Ctrl-C) for the requests in flight to finish before the
    /// station drops them and stops.
    #[arg(long, value_name = "SECONDS", default_value = "10", value_parser = seconds)]
    pub shutdown_deadline: Duration,
    /// Reads (the map, GET requests, the event stream) go without the token.
    #[arg(long)]
    pub public_read: bool,
    /// A tile URL template (https://host/{z}/{x}/{y}.png) for the map's base layer.
    #[arg(long)]
    pub tiles: Option<String>,
    /// An MBTiles file (raster tiles) the station serves itself as the map's base layer,
    /// for a field without internet (wins over --tiles).
    #[arg(long, value_name = "FILE")]
    pub mbtiles: Option<PathBuf>,
    /// A quota on the database's size, in MiB: writes beyond it get 503, as on a full disk.
    #[arg(long)]
    pub max_db_mib: Option<u64>,
    /// Refine the field from its traffic every this many seconds (1 to 86400), in the
    /// background: the located sensors that heard targets with no GPS track, solved
    /// jointly with those targets' paths (as `senloc calibrate` does), drawn on the map
    /// beside their estimates and kept (GET /v1/refinements). Default: never.
    #[arg(long, value_name = "SECONDS", value_parser = refine_seconds)]
    pub refine_every: Option<Duration>,
}

#[derive(Debug, clap::Subcommand)]
pub(crate) enum StationOp {
    /// Write the reports, tracks and estimates as the files `senloc locate` reads (never
    /// over the database; over files already in the folder only with --force).
    Export {
        #[arg(long, default_value = "senloc.sqlite")]
        db: PathBuf,
        /// The folder to write into (made if missing).
        #[arg(long)]
        out: PathBuf,
        /// Replace the files of the export's names already in the folder (each is named).
        #[arg(long)]
        force: bool,
    },
    /// Load a reports CSV and track files (CSV, GPX, NMEA) into the database, in one
    /// transaction (at most 1,000 track files and 10,000,000 rows). Every bad row is named
    /// and nothing stored (exit 2); a report that contradicts one stored or earlier in the
    /// file (same sensor, target and time, another bearing) is kept out and listed (exit 3).
    Import {
        #[arg(long, default_value = "senloc.sqlite")]
        db: PathBuf,
        #[arg(long)]
        reports: Option<PathBuf>,
        /// Track files (`--track A B`, or `--track A --track B`).
        #[arg(long, num_args = 1.., value_name = "FILE")]
        track: Vec<PathBuf>,
    },
    /// Copy the database to a new file with SQLite's online backup (the station may run).
    Backup {
        #[arg(long, default_value = "senloc.sqlite")]
        db: PathBuf,
        /// The new file.
        #[arg(long)]
        out: PathBuf,
    },
}

/// A duration given in seconds (a fraction allowed), held to the station's rule
/// ([`senloc_station::StationOptions::timeout_rule`]).
fn seconds(s: &str) -> Result<Duration, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number of seconds"))?;
    // Beyond what a Duration holds (or negative): out of the rule's range, said by it.
    let d = Duration::try_from_secs_f64(v.max(0.0))
        .unwrap_or(senloc_station::serve::MAX_TIMEOUT + Duration::from_secs(1));
    senloc_station::StationOptions::timeout_rule("a timeout", d)
}

/// The time between refinements, held to the station's rule
/// ([`senloc_station::refine::every_rule`]).
fn refine_seconds(s: &str) -> Result<Duration, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number of seconds"))?;
    let rule = |d| senloc_station::refine::every_rule(d);
    match Duration::try_from_secs_f64(v) {
        Ok(d) => rule(d),
        // Negative, or beyond what a Duration holds: the rule's words, with what was typed.
        Err(_) => {
            rule(Duration::ZERO).map_err(|e| e.replacen("0 s", &format!("{} s", s.trim()), 1))
        }
    }
}

/// A connection cap, held to the station's rule
/// ([`senloc_station::StationOptions::connections_rule`]).
fn connections(s: &str) -> Result<usize, String> {
    let n = s
        .trim()
        .parse::<usize>()
        .map_err(|_| format!("{s:?} is not a count of connections"))?;
    senloc_station::StationOptions::connections_rule(n)
}

/// The token, from the flag, the file or the variable, held to the station's rule; an
/// error names where it came from.
fn token(a: &StationArgs) -> Result<Option<String>, Failure> {
    let (text, from) = match (&a.token, &a.token_file) {
        (Some(t), _) => (t.clone(), "--token".to_string()),
        (None, Some(p)) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| Failure::Data(anyhow!("--token-file {}: {e}", p.display())))?;
            (
                text.lines().next().unwrap_or("").to_string(),
                format!("--token-file {} (its first line)", p.display()),
            )
        }
        (None, None) => match std::env::var("SENLOC_TOKEN") {
            Ok(t) => (t, "SENLOC_TOKEN".to_string()),
            Err(std::env::VarError::NotPresent) => return Ok(None),
            Err(std::env::VarError::NotUnicode(_)) => {
                return Err(Failure::Data(anyhow!(
                    "SENLOC_TOKEN: not UTF-8 text: give a token of printable ASCII characters"
                )));
            }
        },
    };
    senloc_station::auth::token_rule(&text)
        .map(Some)
        .map_err(|e| {
            Failure::Data(anyhow!(
                "{from}: {e}: give a token of printable ASCII characters without spaces, or \
                 none at all for a station on loopback"
            ))
        })
}

fn op_failure(e: senloc_station::export::OpError) -> Failure {
    use senloc_station::export::OpError;
    match e {
        OpError::Input(m) => Failure::Data(anyhow!(m)),
        OpError::Bad(b) => {
            let text: Vec<String> =
                b.0.iter()
                    .map(|e| match e {
                        senloc_io::LoadError::BadRows(b) => super::input::bad_rows_text(b),
                        senloc_io::LoadError::Input(e) => super::input::render_input(e),
                    })
                    .collect();
            Failure::Data(anyhow!(
                "{}\nnothing was stored: correct the rows named and import again",
                text.join("\n")
            ))
        }
        other => Failure::Other(anyhow!(other)),
    }
}

/// A path as one word of a POSIX shell, so the command printed can be pasted whatever the
/// path holds: in single quotes, inside which only a quote itself needs care (`'\''`
/// closes the quoting, gives a quote, and opens it again).
fn shell_quoted(p: &std::path::Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}

pub(crate) fn run(a: &StationArgs) -> Result<(), Failure> {
    match &a.op {
        Some(StationOp::Export { db, out, force }) => {
            let e = senloc_station::export::export(db, out, *force).map_err(op_failure)?;
            for p in &e.replaced {
                eprintln!("senloc: replaced {}", p.display());
            }
            for p in &e.stale {
                eprintln!(
                    "senloc: warning: {} is not from this export (an earlier one's track?): \
                     leave it out of --track, or remove it",
                    p.display()
                );
            }
            eprintln!(
                "senloc: wrote {} reports, {} track file(s) and {} estimates to {}",
                e.reports,
                e.track_files.len(),
                e.estimates,
                out.display()
            );
            for l in &e.left_out {
                eprintln!("senloc: left out the track of {l}");
            }
            let tracks: Vec<String> = e.track_files.iter().map(|p| shell_quoted(p)).collect();
            if !tracks.is_empty() {
                eprintln!(
                    "senloc: derive the estimates again with: senloc locate --settings {} \
                     --reports {} --track {}",
                    shell_quoted(&out.join("config.json")),
                    shell_quoted(&out.join("reports.csv")),
                    tracks.join(" ")
                );
            }
            Ok(())
        }
        Some(StationOp::Import { db, reports, track }) => {
            let i = senloc_station::export::import(db, reports.as_deref(), track)
                .map_err(op_failure)?;
            eprintln!(
                "senloc: stored {} new reports ({} already stored) and {} new track points \
                 ({} already stored) in {}",
                i.reports_new,
                i.reports_duplicate,
                i.points_new,
                i.points_duplicate,
                db.display()
            );
            if i.conflicts == 0 {
                return Ok(());
            }
            let mut text = format!(
                "{} report{} kept out: the sensor, target and time of a report stored or \
                 earlier in the file, with another bearing (or weight, sigma, SNR); say which \
                 is right by removing the other",
                i.conflicts,
                if i.conflicts == 1 { "" } else { "s" }
            );
            for c in &i.conflicts_listed {
                text.push_str(&format!("\n  {c}"));
            }
            if i.conflicts > i.conflicts_listed.len() {
                text.push_str(&format!(
                    "\n  ... and {} more",
                    i.conflicts - i.conflicts_listed.len()
                ));
            }
            Err(Failure::Partial(anyhow!(text)))
        }
        Some(StationOp::Backup { db, out }) => {
            senloc_station::export::backup(db, out).map_err(op_failure)?;
            eprintln!("senloc: backed up {} to {}", db.display(), out.display());
            Ok(())
        }
        None => {
            bound_malloc_arenas();
            serve(a)
        }
    }
}

fn serve(a: &StationArgs) -> Result<(), Failure> {
    use senloc_station::lock::LockError;
    let token = token(a)?;
    senloc_station::init_logging();
    let o = senloc_station::StationOptions {
        db: a.db.clone(),
        listen: a.listen,
        token,
        public_read: a.public_read,
        open: a.open,
        header_timeout: a.header_timeout,
        body_timeout: a.body_timeout,
        idle_timeout: a.idle_timeout,
        max_connections: a.max_connections,
        shutdown_deadline: a.shutdown_deadline,
        tiles: a.tiles.clone(),
        mbtiles: a.mbtiles.clone(),
        max_db_pages: a.max_db_mib.map(|m| m.saturating_mul(256)),
        refine_every: a.refine_every,
        ..senloc_station::StationOptions::new()
    };
    if o.unguarded() && o.open {
        eprintln!(
            "senloc: warning: listening on {} (not loopback) without a token (--open): anyone \
             who can reach it can write reports and change the settings",
            a.listen
        );
    }
    let s = senloc_station::Station::start(&o).map_err(|e| match e {
        senloc_station::StationError::Usage(m) => Failure::Data(anyhow!(m)),
        // Another station (or an import) holds the database, or its path or note is not
        // a file: the operator can fix it, and nothing was written.
        senloc_station::StationError::Lock(l) if !matches!(l, LockError::Io { .. }) => {
            Failure::Data(anyhow!(l))
        }
        e => Failure::Other(anyhow!(e)),
    })?;
    println!(
        "senloc station: listening on http://{}/ (the map is at http://{}/), database {}",
        s.addr(),
        s.addr(),
        a.db.display()
    );
    s.wait().map_err(|e| Failure::Other(anyhow!(e)))
}

/// The glibc allocator keeps a heap (an arena) for each of up to 8 threads a core, each
/// holding on to its own peak: a station's many threads (HTTP, writer, solver and its pool)
/// held 280 MiB after 10^6 reports where the data take 150. Two arenas keep the station's
/// memory bounded (154 MiB then). The variable is read when the allocator starts, so the
/// station runs itself again with it (exec, the same process), unless it is set already.
fn bound_malloc_arenas() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        use std::os::unix::process::CommandExt;
        const VAR: &str = "MALLOC_ARENA_MAX";
        if std::env::var_os(VAR).is_some() {
            return;
        }
        let Ok(exe) = std::env::current_exe() else {
            return;
        };
        let err = std::process::Command::new(exe)
            .args(std::env::args_os().skip(1))
            .env(VAR, "2")
            .exec();
        // Only a failed exec returns: the station runs with the allocator as it is.
        eprintln!("senloc: warning: could not bound the allocator's arenas: {err}");
    }
}

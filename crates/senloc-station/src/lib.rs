//! The central station: takes bearing reports and target tracks as they arrive over HTTP,
//! keeps every one in an embedded SQLite database, keeps every sensor's estimate current
//! with the same library pipeline as `senloc locate` (`senloc_io::LiveData::load`, which
//! joins the stored reports to the tracks by `load_parts`' rules, grown in place by each
//! pass's new reports; then `senloc_app::locate_sensors` for the sensors they touched,
//! those that waited longest first), and shows the field on a live map.
//!
//! The invariant: a write is acknowledged only after its transaction committed (WAL,
//! `synchronous=FULL`), so an acknowledged report survives any crash; and an estimate is
//! what `senloc locate` gives on the same stored data. One station serves a database at
//! a time ([`lock`]); its socket is served with timeouts and a connection cap
//! ([`serve`]).

pub mod api;
pub mod auth;
pub mod config;
pub mod db;
pub mod export;
pub mod lock;
pub mod map;
pub mod mbtiles;
pub mod model;
pub mod paths;
pub mod refine;
pub mod serve;
pub mod solver;
pub mod state;
pub mod writer;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::config::StationConfig;
use crate::state::Shared;
use crate::writer::{Job, Writer};

/// How the station runs.
#[derive(Debug, Clone)]
pub struct StationOptions {
    /// The database file (created if missing, migrated if older).
    pub db: PathBuf,
    /// The address to listen on.
    pub listen: SocketAddr,
    /// The bearer token every write (and every read unless `public_read`) needs; held to
    /// [`auth::token_rule`] (as given: an empty or blank one is refused at start).
    pub token: Option<String>,
    pub public_read: bool,
    /// Listening on an address other than loopback without a token is refused unless this
    /// says the station is meant to be open.
    pub open: bool,
    /// A request's head must be complete within this (default 10 s).
    pub header_timeout: Duration,
    /// A request's whole body must arrive within this of its head, else 408 (default 60 s).
    pub body_timeout: Duration,
    /// A keep-alive connection idle this long after its last answer is closed (default
    /// 60 s).
    pub idle_timeout: Duration,
    /// The most connections served at once (default and most [`serve::MAX_CONNECTIONS`];
    /// lower where the open-file limit is).
    pub max_connections: usize,
    /// After a stop is asked, requests in flight have this long to finish (default 10 s).
    pub shutdown_deadline: Duration,
    /// A tile URL template (`https://host/{z}/{x}/{y}.png`) for the map's base layer.
    pub tiles: Option<String>,
    /// An MBTiles file of raster tiles the station serves itself as the map's base layer
    /// (`/v1/tiles/{z}/{x}/{y}`), for a field without internet; it wins over `tiles`.
    pub mbtiles: Option<PathBuf>,
    /// A quota on the database's size in pages of 4 KiB (writes beyond fail with 503,
    /// as on a full disk); `None`: the disk's size.
    pub max_db_pages: Option<u64>,
    /// The writer opens the database read-only (`SQLITE_OPEN_READ_ONLY`), as SQLite opens
    /// a file it may not write: every write then fails as on a read-only file, with 503.
    /// For tests, which run as root and so cannot make a file read-only with its mode.
    pub read_only_db: bool,
    /// Refine the field from its traffic this often, in the background ([`refine`]);
    /// `None` (the default): never. Held to [`refine::every_rule`].
    pub refine_every: Option<Duration>,
}

impl StationOptions {
    /// The defaults: `./senloc.sqlite`, `127.0.0.1:8642`, no token.
    pub fn new() -> StationOptions {
        StationOptions {
            db: PathBuf::from("senloc.sqlite"),
            listen: SocketAddr::from(([127, 0, 0, 1], DEFAULT_PORT)),
            token: None,
            public_read: false,
            open: false,
            header_timeout: Duration::from_secs(10),
            body_timeout: Duration::from_secs(60),
            idle_timeout: Duration::from_secs(60),
            max_connections: serve::MAX_CONNECTIONS,
            shutdown_deadline: Duration::from_secs(10),
            tiles: None,
            mbtiles: None,
            max_db_pages: None,
            read_only_db: false,
            refine_every: None,
        }
    }
}

impl StationOptions {
    /// Whether anyone beyond this machine could reach the station with no token: the one
    /// rule behind the refusal without `open` and the CLI's warning with it.
    pub fn unguarded(&self) -> bool {
        !self.listen.ip().is_loopback() && self.token.is_none()
    }

    /// The rule of a timeout or the stop's deadline (`what` names it in the message): more
    /// than 0 (a zero timeout would close every connection at once) and at most
    /// [`serve::MAX_TIMEOUT`]. The start and the CLI's flags hold the options to it.
    pub fn timeout_rule(what: &str, d: Duration) -> Result<Duration, String> {
        if d.is_zero() || d > serve::MAX_TIMEOUT {
            return Err(format!(
                "{what} of {} s: give more than 0 and at most {} seconds",
                d.as_secs_f64(),
                serve::MAX_TIMEOUT.as_secs()
            ));
        }
        Ok(d)
    }

    /// The rule of the connection cap: 1 to [`serve::MAX_CONNECTIONS`] (the cap served
    /// may be lower still where the open-file limit is: [`serve::connection_cap`]).
    pub fn connections_rule(n: usize) -> Result<usize, String> {
        let most = serve::MAX_CONNECTIONS;
        if !(1..=most).contains(&n) {
            return Err(format!(
                "a connection cap of {n}: give a count of 1 to {most}"
            ));
        }
        Ok(n)
    }

    /// The timeouts and the cap held to their rules ([`StationOptions::timeout_rule`],
    /// [`StationOptions::connections_rule`]): the first refused, as [`StationError::Usage`].
    /// [`Engine::start`] checks them before anything opens (and the token against
    /// [`auth::token_rule`]).
    pub fn check(&self) -> Result<(), StationError> {
        for (what, d) in [
            ("the header timeout", self.header_timeout),
            ("the body timeout", self.body_timeout),
            ("the idle timeout", self.idle_timeout),
            ("the stop's deadline", self.shutdown_deadline),
        ] {
            Self::timeout_rule(what, d).map_err(StationError::Usage)?;
        }
        Self::connections_rule(self.max_connections).map_err(StationError::Usage)?;
        if let Some(d) = self.refine_every {
            refine::every_rule(d).map_err(StationError::Usage)?;
        }
        Ok(())
    }
}

impl Default for StationOptions {
    fn default() -> Self {
        StationOptions::new()
    }
}

/// The port the station listens on unless told.
pub const DEFAULT_PORT: u16 = 8642;

/// Why the station could not start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum StationError {
    #[error(transparent)]
    Db(#[from] db::DbError),
    /// Another station serves the database, or its lock file is not the station's own.
    #[error(transparent)]
    Lock(#[from] lock::LockError),
    /// The options refused: a token against [`auth::token_rule`], an address other than
    /// loopback without a token or `open`. The caller's usage is at fault.
    #[error("{0}")]
    Usage(String),
    #[error("{0}")]
    Io(String),
}

/// The station without its socket: the database open, the writer and the solver running,
/// and the router that serves them. [`Station::start`] serves it on a socket; a test may
/// send its router requests in memory.
pub struct Engine {
    app: api::App,
    shared: Arc<Shared>,
    solver: Option<std::thread::JoinHandle<()>>,
    writer_thread: Option<std::thread::JoinHandle<()>>,
    connections: Arc<serve::Connections>,
    /// Held until the writer's last commit (dropped after it in [`Engine::stop`]).
    lock: Option<lock::StationLock>,
}

impl Engine {
    /// Opens the database and starts the writer and the solver (`o.listen` is not used).
    pub fn start(o: &StationOptions) -> Result<Engine, StationError> {
        o.check()?;
        let token = match &o.token {
            Some(t) => Some(
                auth::token_rule(t).map_err(|e| StationError::Usage(format!("the token: {e}")))?,
            ),
            None => None,
        };
        // A file that cannot serve tiles stops the start, before the database is touched.
        let mbtiles = match &o.mbtiles {
            Some(p) => Some(Arc::new(
                mbtiles::Mbtiles::open(p).map_err(StationError::Usage)?,
            )),
            None => None,
        };
        // Before the database opens: a second station must not even migrate it.
        let lock = lock::StationLock::take(&o.db, lock::Holder::Station)?;
        let conn = db::open(&o.db)?;
        let config: StationConfig = crate::config::stored(&conn)?;
        let version = crate::config::stored_version(&conn)?;
        let shared = Arc::new(Shared::new(config));
        shared
            .view
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .settings_version = version;
        let last_refinement = solver::load_refinement(&conn, &shared)?;
        shared
            .view
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .refine_every = o.refine_every;
        let woken_by_commits = shared.clone();
        let (writer, writer_thread) = Writer::start(
            &o.db,
            Box::new(move |jobs: &[&Job]| {
                if jobs
                    .iter()
                    .any(|j| matches!(j, Job::Reports(_) | Job::Points { .. }))
                {
                    woken_by_commits.poke(false);
                }
            }),
            o.max_db_pages,
            o.read_only_db,
        )?;
        let solver_shared = shared.clone();
        let solver_writer = writer.clone();
        let db_path = o.db.clone();
        let refine_every = o.refine_every;
        let solver = std::thread::Builder::new()
            .name("senloc-solver".into())
            .spawn(move || {
                solver::run(
                    &solver_shared,
                    &db_path,
                    &solver_writer,
                    refine_every,
                    last_refinement,
                );
            })
            .map_err(|e| StationError::Io(format!("starting the solver: {e}")))?;
        let connections = Arc::new(serve::Connections::default());
        let app = api::App {
            shared: shared.clone(),
            writer,
            reader: Arc::new(Mutex::new(conn)),
            token: token.as_deref().map(Arc::from),
            public_read: o.public_read,
            tiles: o.tiles.as_deref().map(Arc::from),
            mbtiles,
            received: Arc::default(),
            connections: connections.clone(),
        };
        Ok(Engine {
            app,
            shared,
            solver: Some(solver),
            writer_thread: Some(writer_thread),
            connections,
            lock: Some(lock),
        })
    }

    /// The router of the whole station, on this engine's state.
    pub fn router(&self) -> axum::Router {
        api::router(self.app.clone())
    }

    /// Stops the solver, then the writer once its queue is empty and every router this
    /// engine gave is gone (each holds a handle to the writer: drop them first, or this
    /// waits for them). The solver's pass in flight, and with `refine_every` the
    /// refinement in flight, end first: a refinement of a large field may take a while
    /// ([`Engine::stop_by`] waits only until its deadline).
    pub fn stop(self) {
        self.stop_by(None);
    }

    /// Stops as [`Engine::stop`] does, but waits for nothing past `deadline`: the solver
    /// is asked to stop and waited for until then only (past it, it is left to end with
    /// the process: it writes only through the writer); the writer drains its queue
    /// until then, and past it ends the transaction it is in after the job it is on and
    /// answers the jobs still queued with its stopping error, so nothing is acknowledged
    /// that was not stored. `None`: no deadline.
    pub fn stop_by(mut self, deadline: Option<Instant>) {
        self.shared.stop();
        let solver = self.solver.take();
        let writer_thread = self.writer_thread.take();
        let lock = self.lock.take();
        // Not a handle: one kept here would keep the writer from ending when its queue is
        // empty and every other handle is gone, so the stop would always wait for the
        // deadline.
        let halter = self.app.writer.halter();
        // The engine's own handle to the writer goes with it (its drop finds no solver to
        // wait for).
        drop(self);
        if let Some(h) = solver {
            if until_finished(&h, deadline) {
                let _ = h.join();
            } else {
                tracing::warn!("the stop's deadline passed: the solver's pass is left unfinished");
            }
        }
        if let Some(h) = writer_thread {
            if !until_finished(&h, deadline) {
                halter.halt();
            }
            let _ = h.join();
        }
        // Only now may another station open the database.
        drop(lock);
    }

    /// Asks the solver to stop and waits for its pass in flight to end.
    fn stop_solver(&mut self) {
        self.shared.stop();
        if let Some(h) = self.solver.take() {
            let _ = h.join();
        }
    }
}

/// Waits until the thread ended or the deadline passed; whether it ended (at once, with
/// no deadline: the caller joins it).
fn until_finished(h: &std::thread::JoinHandle<()>, deadline: Option<Instant>) -> bool {
    let Some(d) = deadline else {
        return true;
    };
    while !h.is_finished() {
        if Instant::now() >= d {
            return false;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    true
}

/// An engine dropped without [`Engine::stop`] still stops its solver; its writer ends by
/// itself once the last handle to it goes.
impl Drop for Engine {
    fn drop(&mut self) {
        self.stop_solver();
    }
}

/// A running station.
pub struct Station {
    addr: SocketAddr,
    rt: tokio::runtime::Runtime,
    server: tokio::task::JoinHandle<()>,
    stop: Arc<tokio::sync::Notify>,
    /// When the stop was asked: the deadline runs from it.
    stop_asked_at: Arc<Mutex<Option<Instant>>>,
    shutdown_deadline: Duration,
    engine: Engine,
}

impl Station {
    /// Opens the database, starts the writer, the solver and the HTTP server.
    pub fn start(o: &StationOptions) -> Result<Station, StationError> {
        if o.unguarded() && !o.open {
            return Err(StationError::Usage(format!(
                "{} is not a loopback address, and there is no token: anyone who reaches it \
                 could write reports and change the settings. Give a token (--token, \
                 --token-file or SENLOC_TOKEN), or say the station is meant to be open \
                 (--open)",
                o.listen
            )));
        }
        let engine = Engine::start(o)?;
        let rt = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .thread_name("senloc-http")
            .build()
            .map_err(|e| StationError::Io(format!("starting the runtime: {e}")))?;
        let listener = match rt.block_on(tokio::net::TcpListener::bind(o.listen)) {
            Ok(l) => l,
            Err(e) => {
                // Stopped, not dropped: the writer's connection closes before the lock
                // (and its note) goes.
                drop(rt);
                engine.stop();
                return Err(StationError::Io(format!("listening on {}: {e}", o.listen)));
            }
        };
        let addr = listener
            .local_addr()
            .map_err(|e| StationError::Io(e.to_string()))?;
        if let Some(l) = &engine.lock {
            l.name(addr)?;
        }
        let stop = Arc::new(tokio::sync::Notify::new());
        let stop_asked = stop.clone();
        let router = engine.router();
        let closing = engine.shared.clone();
        let stop_asked_at = Arc::new(Mutex::new(None));
        let asked_at = stop_asked_at.clone();
        let limits = serve::Limits {
            header_timeout: o.header_timeout,
            body_timeout: o.body_timeout,
            idle_timeout: o.idle_timeout,
            max_connections: o.max_connections,
            shutdown_deadline: o.shutdown_deadline,
        };
        let server = rt.spawn(serve::serve(
            listener,
            router,
            limits,
            engine.connections.clone(),
            async move {
                tokio::select! {
                    () = stop_asked.notified() => {}
                    () = terminated() => {}
                }
            },
            move || {
                *asked_at.lock().unwrap_or_else(|e| e.into_inner()) = Some(Instant::now());
                closing.closing.send_replace(true);
            },
        ));
        tracing::info!(
            %addr,
            db = %o.db.display(),
            refine_every_s = o.refine_every.map(|d| d.as_secs_f64()),
            "senloc station listening"
        );
        Ok(Station {
            addr,
            rt,
            server,
            stop,
            stop_asked_at,
            shutdown_deadline: o.shutdown_deadline,
            engine,
        })
    }

    /// The address it listens on (the port chosen when 0 was given).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Asks for a graceful stop (as SIGTERM does).
    pub fn shutdown(&self) {
        self.stop.notify_one();
    }

    /// Waits until the server stopped (SIGTERM, Ctrl-C or [`Station::shutdown`]): within
    /// the shutdown deadline of the stop (and the job the writer is on), every request in
    /// flight answered or dropped, every acknowledged write committed
    /// ([`Engine::stop_by`]).
    pub fn wait(self) -> Result<(), StationError> {
        let Station {
            rt,
            mut server,
            stop_asked_at,
            shutdown_deadline,
            engine,
            ..
        } = self;
        let r = rt.block_on(&mut server);
        let asked = *stop_asked_at.lock().unwrap_or_else(|e| e.into_inner());
        let deadline = asked.unwrap_or_else(Instant::now) + shutdown_deadline;
        // The router (and its writer handles) went with the server task, and the runtime
        // with whatever else held one: the engine's stop then finds the writer's queue
        // the last of it. A request waiting on a blocking thread for room in the writer's
        // full queue is not waited for (it holds the writer open until the deadline's halt).
        drop(server);
        rt.shutdown_background();
        engine.stop_by(Some(deadline));
        r.map_err(|e| StationError::Io(e.to_string()))
    }
}

/// SIGTERM or Ctrl-C.
async fn terminated() {
    #[cfg(unix)]
    {
        let mut term =
            match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                Ok(s) => s,
                Err(_) => return std::future::pending().await,
            };
        tokio::select! {
            _ = term.recv() => {}
            _ = tokio::signal::ctrl_c() => {}
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

/// Sends the station's logs (one line per request at info) to standard error; `RUST_LOG`
/// overrides the level.
pub fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .try_init();
}

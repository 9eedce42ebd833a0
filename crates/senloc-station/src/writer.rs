//! The one thread that writes the database. Requests queue up while a transaction is on
//! the disk; the next transaction takes all of them (group commit), each batch inside its
//! own savepoint, so that a bad batch writes nothing while its neighbours commit, and one
//! fsync acknowledges many batches. Every caller is answered only after the COMMIT has
//! returned: an acknowledged batch is on the disk.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;

use rusqlite::{Connection, TransactionBehavior};
use tokio::sync::oneshot;

use crate::db::{self, DbError, EstimateRow, Report, TrackPoint, WriteError};

/// The most requests one transaction takes.
const GROUP_MAX: usize = 256;

/// A write to do.
#[derive(Debug)]
pub enum Job {
    Reports(Vec<Report>),
    Points {
        target: String,
        points: Vec<TrackPoint>,
    },
    /// A setting (key, value) of the settings table.
    Setting(String, String),
    /// The field's settings (JSON), replacing the stored ones; their version goes up by
    /// one in the same transaction, so a version always names one set of settings.
    Config(String),
    Estimates(Vec<EstimateRow>),
    /// A refinement from traffic, with its sensors ([`crate::refine`]).
    Refinement(db::RefinementRow),
}

/// What a write did: rows new and rows already stored.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Done {
    pub new: usize,
    pub duplicate: usize,
    /// The settings' version a [`Job::Config`] stored (0 for the other jobs).
    pub version: u64,
}

type Reply = oneshot::Sender<Result<Done, WriteError>>;

/// Called after each commit, with the jobs that committed (to wake the solver).
pub type OnCommit = Box<dyn Fn(&[&Job]) + Send>;

/// Halts a writer ([`Writer::halter`]) without holding it open.
#[derive(Debug, Clone)]
pub struct Halter(Arc<AtomicBool>);

impl Halter {
    /// As [`Writer::halt`].
    pub fn halt(&self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// The handle through which requests reach the writer thread.
#[derive(Clone)]
pub struct Writer {
    tx: mpsc::SyncSender<(Job, Reply)>,
    /// Set at a stop's deadline: the writer ends the transaction it is in after the job
    /// it is on, and answers every job still queued with its stopping error.
    halt: Arc<AtomicBool>,
}

impl Writer {
    /// Starts the writer thread on its own connection to `path`.
    pub fn start(
        path: &Path,
        on_commit: OnCommit,
        max_pages: Option<u64>,
        read_only: bool,
    ) -> Result<(Writer, std::thread::JoinHandle<()>), DbError> {
        let conn = if read_only {
            db::open_read_only(path)?
        } else {
            db::open(path)?
        };
        // The writer checkpoints itself, on a clock rather than at each commit past a size
        // (`CHECKPOINT_EVERY`): a checkpoint by another connection would seldom find the log
        // still, never reach its end, and the log would grow without bound (1.8 GB in 30 s
        // at 20,000 reports/s, seen). A log that once grew is cut back after a checkpoint.
        // The key index is read at every insert: the writer keeps up to 16 MiB of pages in
        // memory rather than SQLite's 2 MiB (the pages each sensor's inserts go to; the
        // rest are in the system's file cache, outside the station's bounded memory).
        conn.execute_batch(&format!(
            "PRAGMA wal_autocheckpoint=0; PRAGMA journal_size_limit={WAL_LIMIT_BYTES}; \
             PRAGMA cache_size=-16384;"
        ))
        .map_err(DbError::from)?;
        if let Some(n) = max_pages {
            // A quota on the file's size: past it, writes fail as on a full disk.
            let _: i64 = conn
                .query_row(&format!("PRAGMA max_page_count={n}"), [], |r| r.get(0))
                .map_err(DbError::from)?;
        }
        // A bounded queue: a flood of requests waits in the HTTP layer, not in memory here.
        let (tx, rx) = mpsc::sync_channel::<(Job, Reply)>(4096);
        let halt = Arc::new(AtomicBool::new(false));
        let halted = halt.clone();
        let h = std::thread::Builder::new()
            .name("senloc-writer".into())
            .spawn(move || run(conn, &rx, &on_commit, &halted))
            .map_err(|e| DbError::Other(format!("starting the writer: {e}")))?;
        Ok((Writer { tx, halt }, h))
    }

    /// Tells the writer to stop now, whoever still holds a handle: it commits the job it
    /// is on with those before it in its transaction, answers the rest with its stopping
    /// error (nothing is acknowledged that was not stored), and ends.
    pub fn halt(&self) {
        self.halt.store(true, Ordering::Relaxed);
    }

    /// A way to [`Writer::halt`] it later that is no handle: the writer ends by itself once
    /// the last handle goes, which one kept only to halt it would prevent.
    pub fn halter(&self) -> Halter {
        Halter(self.halt.clone())
    }

    /// Writes a job and waits for its commit.
    pub async fn write(&self, job: Job) -> Result<Done, WriteError> {
        let (reply, rx) = oneshot::channel();
        let tx = self.tx.clone();
        // The queue is bounded: a full one waits on a blocking thread, not the runtime.
        let sent = match tx.try_send((job, reply)) {
            Ok(()) => Ok(()),
            Err(mpsc::TrySendError::Full(item)) => {
                tokio::task::spawn_blocking(move || tx.send(item).map_err(|_| ()))
                    .await
                    .unwrap_or(Err(()))
            }
            Err(mpsc::TrySendError::Disconnected(_)) => Err(()),
        };
        if sent.is_err() {
            return Err(stopping());
        }
        rx.await.unwrap_or_else(|_| Err(stopping()))
    }
}

/// The answer to a write, once it is done.
pub type Pending = oneshot::Receiver<Result<Done, WriteError>>;

impl Writer {
    /// Queues a job from a thread outside the runtime (waiting while the queue is full);
    /// `None` when the writer has stopped.
    pub fn submit_blocking(&self, job: Job) -> Option<Pending> {
        let (reply, rx) = oneshot::channel();
        self.tx.send((job, reply)).ok()?;
        Some(rx)
    }
}

fn stopping() -> WriteError {
    WriteError::Db(DbError::Unavailable("the station is shutting down".into()))
}

fn apply(tx: &Connection, job: &Job) -> Result<Done, WriteError> {
    match job {
        Job::Reports(rows) => {
            let (new, duplicate) = db::insert_reports(tx, rows)?;
            Ok(Done {
                new,
                duplicate,
                version: 0,
            })
        }
        Job::Points { target, points } => {
            let (new, duplicate) = db::insert_points(tx, target, points)?;
            Ok(Done {
                new,
                duplicate,
                version: 0,
            })
        }
        Job::Setting(k, v) => {
            db::set_setting(tx, k, v)?;
            Ok(Done {
                new: 1,
                duplicate: 0,
                version: 0,
            })
        }
        Job::Config(text) => {
            let version = crate::config::stored_version(tx)?.saturating_add(1);
            db::set_setting(tx, crate::config::CONFIG_KEY, text)?;
            db::set_setting(tx, crate::config::VERSION_KEY, &version.to_string())?;
            Ok(Done {
                new: 1,
                duplicate: 0,
                version,
            })
        }
        Job::Estimates(rows) => {
            db::insert_estimates(tx, rows)?;
            Ok(Done {
                new: rows.len(),
                duplicate: 0,
                version: 0,
            })
        }
        Job::Refinement(r) => {
            db::insert_refinement(tx, r)?;
            Ok(Done {
                new: r.sensors.len(),
                duplicate: 0,
                version: 0,
            })
        }
    }
}

/// One transaction over a group of jobs: each job's result, or the error that stopped
/// the whole transaction (nothing of the group committed).
fn commit_group(
    conn: &mut Connection,
    jobs: &[(Job, Reply)],
    halt: &AtomicBool,
) -> Result<Vec<Result<Done, WriteError>>, DbError> {
    let mut tx = conn.transaction_with_behavior(TransactionBehavior::Immediate)?;
    let mut out = Vec::with_capacity(jobs.len());
    for (job, _) in jobs {
        // Past a stop's deadline the transaction ends with the jobs done so far; a big
        // group would otherwise hold the stop for seconds.
        if halt.load(Ordering::Relaxed) {
            out.push(Err(stopping()));
            continue;
        }
        let mut sp = tx.savepoint()?;
        match apply(&sp, job) {
            Ok(d) => {
                sp.commit()?;
                out.push(Ok(d));
            }
            Err(e @ (WriteError::Row(_) | WriteError::Conflict(_))) => {
                sp.rollback()?;
                drop(sp);
                out.push(Err(e));
            }
            Err(WriteError::Db(e)) => return Err(e),
        }
    }
    tx.commit()?;
    Ok(out)
}

/// How often the writer copies the log into the database file: often enough that each
/// checkpoint is short (a stall of 15 to 35 ms for the batches behind it at 20,000
/// reports/s, measured) and the log stays small.
const CHECKPOINT_EVERY: std::time::Duration = std::time::Duration::from_millis(100);

/// The size (bytes) the log is cut back to after a checkpoint.
const WAL_LIMIT_BYTES: u64 = 64 << 20;

/// Rows of the history one transaction writes: small enough that a batch of reports
/// arriving meanwhile waits only a few milliseconds for the writer.
const HISTORY_CHUNK: usize = 100;

/// History rows still to write, with the caller to answer once all are.
struct HistoryWork {
    rows: std::collections::VecDeque<EstimateRow>,
    reply: Reply,
    written: usize,
}

/// Writes one chunk of the history in its own transaction. The history is derived data
/// (any estimate can be solved again from the reports): its commits skip the fsync
/// (`synchronous=NORMAL` in WAL mode keeps the file consistent), and the next batch of
/// reports' FULL commit carries them to the disk with it.
fn history_chunk(conn: &mut Connection, rows: &[EstimateRow]) -> Result<(), DbError> {
    conn.execute_batch("PRAGMA synchronous=NORMAL;")?;
    let r = (|| {
        let tx = conn.transaction_with_behavior(TransactionBehavior::Immediate)?;
        db::insert_estimates(&tx, rows)?;
        tx.commit()?;
        Ok::<(), DbError>(())
    })();
    conn.execute_batch("PRAGMA synchronous=FULL;")?;
    r
}

fn run(
    mut conn: Connection,
    rx: &mpsc::Receiver<(Job, Reply)>,
    on_commit: &OnCommit,
    halt: &AtomicBool,
) {
    // The history is written a chunk at a time between groups of reports and tracks: a
    // batch waits for at most one chunk, and the history for at most a group per chunk,
    // however busy ingest is.
    let mut history: std::collections::VecDeque<HistoryWork> = std::collections::VecDeque::new();
    let mut open = true;
    let mut checkpointed = std::time::Instant::now();
    // Whether anything was written since the last checkpoint: an idle station copies
    // nothing.
    let mut written = false;
    while open || !history.is_empty() {
        if halt.load(Ordering::Relaxed) {
            answer_stopping(rx, history);
            return;
        }
        if written && checkpointed.elapsed() >= CHECKPOINT_EVERY {
            written = false;
            let t0 = std::time::Instant::now();
            match db::checkpoint(&conn) {
                Ok((log, copied)) => tracing::debug!(
                    log,
                    copied,
                    ms = t0.elapsed().as_secs_f64() * 1e3,
                    "checkpoint"
                ),
                Err(e) => tracing::warn!("the log could not be copied into the database: {e}"),
            }
            checkpointed = std::time::Instant::now();
        }
        let mut jobs = Vec::new();
        if open && history.is_empty() {
            // Waits for work, but not past the next checkpoint.
            match rx.recv_timeout(CHECKPOINT_EVERY) {
                Ok(j) => jobs.push(j),
                Err(mpsc::RecvTimeoutError::Timeout) => continue,
                Err(mpsc::RecvTimeoutError::Disconnected) => open = false,
            }
        }
        while open && jobs.len() < GROUP_MAX {
            match rx.try_recv() {
                Ok(j) => jobs.push(j),
                Err(mpsc::TryRecvError::Empty) => break,
                Err(mpsc::TryRecvError::Disconnected) => open = false,
            }
        }
        let (estimates, jobs): (Vec<_>, Vec<_>) = jobs
            .into_iter()
            .partition(|(j, _)| matches!(j, Job::Estimates(_)));
        for (job, reply) in estimates {
            if let Job::Estimates(rows) = job {
                history.push_back(HistoryWork {
                    rows: rows.into(),
                    reply,
                    written: 0,
                });
            }
        }
        if !jobs.is_empty() {
            written |= commit_jobs(&mut conn, jobs, on_commit, halt);
        }
        let Some(w) = history.front_mut() else {
            continue;
        };
        let n = w.rows.len().min(HISTORY_CHUNK);
        let chunk: Vec<EstimateRow> = w.rows.drain(..n).collect();
        match history_chunk(&mut conn, &chunk) {
            Ok(()) => {
                written = true;
                w.written += n;
                if w.rows.is_empty() {
                    if let Some(w) = history.pop_front() {
                        let _ = w.reply.send(Ok(Done {
                            new: w.written,
                            duplicate: 0,
                            version: 0,
                        }));
                    }
                }
            }
            Err(e) => {
                tracing::error!("the history of estimates could not be written: {e}");
                if let Some(w) = history.pop_front() {
                    let _ = w.reply.send(Err(WriteError::Db(e)));
                }
            }
        }
    }
}

/// Commits a group of jobs in one transaction and answers each; whether it committed.
fn commit_jobs(
    conn: &mut Connection,
    jobs: Vec<(Job, Reply)>,
    on_commit: &OnCommit,
    halt: &AtomicBool,
) -> bool {
    let t0 = std::time::Instant::now();
    let r = commit_group(conn, &jobs, halt);
    tracing::debug!(
        jobs = jobs.len(),
        ms = t0.elapsed().as_secs_f64() * 1e3,
        "commit"
    );
    match r {
        Ok(results) => {
            let committed: Vec<&Job> = jobs
                .iter()
                .zip(&results)
                .filter(|(_, r)| r.is_ok())
                .map(|((j, _), _)| j)
                .collect();
            on_commit(&committed);
            for ((_, reply), r) in jobs.into_iter().zip(results) {
                let _ = reply.send(r);
            }
            true
        }
        Err(e) => {
            tracing::error!("a write failed, nothing of it was stored: {e}");
            let text = e.to_string();
            let unavailable = matches!(e, DbError::Unavailable(_));
            for (_, reply) in jobs {
                let err = if unavailable {
                    DbError::Unavailable(text.clone())
                } else {
                    DbError::Other(text.clone())
                };
                let _ = reply.send(Err(WriteError::Db(err)));
            }
            false
        }
    }
}

/// At a halt: every job still queued, and the history not yet written, answered with the
/// stopping error. The queue is read until empty, not until every handle is gone (the
/// solver may still hold one, mid-pass).
fn answer_stopping(
    rx: &mpsc::Receiver<(Job, Reply)>,
    history: std::collections::VecDeque<HistoryWork>,
) {
    let mut refused = history.len();
    for w in history {
        let _ = w.reply.send(Err(stopping()));
    }
    while let Ok((_, reply)) = rx.try_recv() {
        refused += 1;
        let _ = reply.send(Err(stopping()));
    }
    tracing::warn!(
        refused,
        "the stop's deadline passed: the writes still queued were refused, none stored"
    );
}

//! The one thread that writes the database. Requests queue up while a transaction is on
//! the disk; the next transaction takes all of them (group commit), each batch inside its
//! own savepoint, so that a bad batch writes nothing while its neighbours commit, and one
//! fsync acknowledges many batches. Every caller is answered only after the COMMIT has
//! returned: an acknowledged batch is on the disk.

use std::path::Path;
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
    /// A setting (key, JSON value).
    Setting(String, String),
    Estimates(Vec<EstimateRow>),
}

/// What a write did: rows new and rows already stored.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Done {
    pub new: usize,
    pub duplicate: usize,
}

type Reply = oneshot::Sender<Result<Done, WriteError>>;

/// Called after each commit, with the jobs that committed (to wake the solver).
pub type OnCommit = Box<dyn Fn(&[&Job]) + Send>;

/// The handle through which requests reach the writer thread.
#[derive(Clone)]
pub struct Writer {
    tx: mpsc::SyncSender<(Job, Reply)>,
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
        // No checkpoint on the commit path: a checkpoint copies the log into the file and
        // syncs it, a long stall for the batches of that commit. The solver checkpoints
        // after each pass instead (`db::checkpoint`), from its own connection.
        conn.execute_batch("PRAGMA wal_autocheckpoint=0;")
            .map_err(DbError::from)?;
        if let Some(n) = max_pages {
            // A quota on the file's size: past it, writes fail as on a full disk.
            let _: i64 = conn
                .query_row(&format!("PRAGMA max_page_count={n}"), [], |r| r.get(0))
                .map_err(DbError::from)?;
        }
        // A bounded queue: a flood of requests waits in the HTTP layer, not in memory here.
        let (tx, rx) = mpsc::sync_channel::<(Job, Reply)>(4096);
        let h = std::thread::Builder::new()
            .name("senloc-writer".into())
            .spawn(move || run(conn, &rx, &on_commit))
            .map_err(|e| DbError::Other(format!("starting the writer: {e}")))?;
        Ok((Writer { tx }, h))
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

impl Writer {
    /// [`Writer::write`] from a thread outside the runtime.
    pub fn write_blocking(&self, job: Job) -> Result<Done, WriteError> {
        let (reply, rx) = oneshot::channel();
        if self.tx.send((job, reply)).is_err() {
            return Err(stopping());
        }
        rx.blocking_recv().unwrap_or_else(|_| Err(stopping()))
    }
}

fn stopping() -> WriteError {
    WriteError::Db(DbError::Unavailable("the station is shutting down".into()))
}

fn apply(tx: &Connection, job: &Job) -> Result<Done, WriteError> {
    match job {
        Job::Reports(rows) => {
            let (new, duplicate) = db::insert_reports(tx, rows)?;
            Ok(Done { new, duplicate })
        }
        Job::Points { target, points } => {
            let (new, duplicate) = db::insert_points(tx, target, points)?;
            Ok(Done { new, duplicate })
        }
        Job::Setting(k, v) => {
            db::set_setting(tx, k, v)?;
            Ok(Done {
                new: 1,
                duplicate: 0,
            })
        }
        Job::Estimates(rows) => {
            db::insert_estimates(tx, rows)?;
            Ok(Done {
                new: rows.len(),
                duplicate: 0,
            })
        }
    }
}

/// One transaction over a group of jobs: each job's result, or the error that stopped
/// the whole transaction (nothing of the group committed).
fn commit_group(
    conn: &mut Connection,
    jobs: &[(Job, Reply)],
) -> Result<Vec<Result<Done, WriteError>>, DbError> {
    let mut tx = conn.transaction_with_behavior(TransactionBehavior::Immediate)?;
    let mut out = Vec::with_capacity(jobs.len());
    for (job, _) in jobs {
        let mut sp = tx.savepoint()?;
        match apply(&sp, job) {
            Ok(d) => {
                sp.commit()?;
                out.push(Ok(d));
            }
            Err(WriteError::Row(e)) => {
                sp.rollback()?;
                drop(sp);
                out.push(Err(WriteError::Row(e)));
            }
            Err(WriteError::Db(e)) => return Err(e),
        }
    }
    tx.commit()?;
    Ok(out)
}

fn run(mut conn: Connection, rx: &mpsc::Receiver<(Job, Reply)>, on_commit: &OnCommit) {
    while let Ok(first) = rx.recv() {
        let mut jobs = vec![first];
        while jobs.len() < GROUP_MAX {
            match rx.try_recv() {
                Ok(j) => jobs.push(j),
                Err(_) => break,
            }
        }
        let t0 = std::time::Instant::now();
        let r = commit_group(&mut conn, &jobs);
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
            }
        }
    }
}

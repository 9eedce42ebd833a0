//! The background re-solver. New data wakes it; it waits a moment for more (debounce),
//! reads what was stored since its last pass, re-solves the sensors the new data touch
//! with the library pipeline, and publishes their estimates: in memory for the API, in the
//! history table, and as server-sent events. Ingest never waits for it: it runs on its own
//! threads, below ingest's priority, and reads through its own connection.
//!
//! A pass does not rebuild the data set: it keeps the `senloc_io::LiveData` that
//! `LiveData::load` made of the stored reports (by `load_parts`' rules) and grows it in
//! place by each pass's new track points (`LiveData::extend_track`), the waiting reports
//! they reach and the new reports (`LiveData::extend`; the same joining rules), then
//! solves the touched sensors that have waited longest, up to a share of reports
//! (`PASS_REPORTS`; `senloc_app::locate_sensors`, each answered as `senloc_app::locate`
//! answers it), and the next pass takes the rest with what came in meanwhile. New
//! settings, a restart, a new track, or data the library cannot add in place (a `Reload`)
//! load the data set whole again, from the database a part at a time. A pass's cost is the
//! solve of its sensors' reports; nothing of the others is copied. Where the settings
//! estimate the field's wind, a pass whose wind moved solves every other sensor again.
//!
//! In memory it keeps only what the solve needs: the data set (in `Shared::current`, where
//! the GIS documents read it), the track points, and the reports waiting for a track,
//! compactly (`state::Store`); the reports a track reaches are read from the database
//! again only by a whole load.
//!
//! A pass is four steps, a function each, with a small type between them: `read` (the new
//! rows into the store and the data set, `Read`), `choose` (the sensors that waited
//! longest, `Chosen`), `solve` (the pipeline and the field's median, `Solution`, put
//! into records, `Answers`) and `publish` (the history, the API's view, the events).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rusqlite::Connection;
use senloc_app::{LocateSettings, Located};
use senloc_io::gis::MadeFeatures;
use senloc_io::{LiveData, LoadOptions, ResidualRow, ResultsMeta, Status, WindMeta};
use serde_json::json;

use crate::config::StationConfig;
use crate::db::{self, EstimateRow, StoredReport};
use crate::refine::Job as RefineJob;
use crate::state::{Current, Inputs, Outcome, RAYS_KEPT, Ray, SensorState, Shared, Store};
use crate::writer::{Job, Writer};

/// How long the solver waits after new data for more to come before it solves.
pub const DEBOUNCE: Duration = Duration::from_millis(50);

/// The most rows one pass reads from each table; the rest are read by the next pass, which
/// starts at once. It bounds what a pass holds of the rows as read (2.5 s of reports at
/// 20,000 a second), as the station's memory is bounded.
const READ_LIMIT: usize = 50_000;

/// The most points of a track the map gets.
const MAP_POINTS: usize = 2000;

/// The station's words for what a user can do about a warning.
pub fn station_hint(h: senloc_core::warning::Hint) -> Option<String> {
    use senloc_core::warning::Hint;
    Some(
        match h {
            Hint::BiasPrior | Hint::GiveBias => "PUT /v1/config with bias_deg gives the bias",
            Hint::Residuals => "GET /v1/sensors/{id} lists each report's residual",
            Hint::TrustBias => return None,
            Hint::RobustLoss => "PUT /v1/config with loss huber or andrews",
            Hint::GiveSigma => "a sigma in each report gives the noise",
            Hint::EstimateSigma => "reports without a sigma let the noise be estimated",
            Hint::GiveClock => {
                "correct the sensor's report times by its measured clock offset before \
                 posting them"
            }
        }
        .to_string(),
    )
}

/// Runs the solver until asked to stop; with `refine_every`, refines the field from its
/// traffic that often, on a thread of its own ([`crate::refine`]), numbering its
/// refinements on from `last_refinement`.
pub fn run(
    shared: &Arc<Shared>,
    db_path: &Path,
    writer: &Writer,
    refine_every: Option<Duration>,
    last_refinement: u64,
) {
    let conn = match db::open(db_path) {
        Ok(c) => c,
        Err(e) => {
            tracing::error!("the solver cannot open the database: {e}");
            return;
        }
    };
    // The solve runs on every core, below ingest's priority: the HTTP threads and the
    // writer take a core first whenever they have work, so a large pass never delays an
    // acknowledgement, and the solver has every cycle they leave.
    lower_priority();
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .max(1);
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("senloc-solve-{i}"))
        .start_handler(|_| lower_priority())
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            tracing::error!("the solver cannot start its threads: {e}");
            return;
        }
    };
    let mut state = SolverState {
        started_ms: db::now_ms(),
        ..SolverState::default()
    };
    state.store.pinned = match db::pinned_origin(&conn) {
        Ok(p) => p,
        Err(e) => {
            tracing::error!("the solver cannot read the kept origin: {e}");
            return;
        }
    };
    std::thread::scope(|scope| {
        let mut refining = refine_every.and_then(|every| {
            // A rendezvous: the solver hands a refinement over only to an idle refiner.
            let (tx, rx) = std::sync::mpsc::sync_channel::<RefineJob>(0);
            let busy = Arc::new(AtomicBool::new(false));
            let flag = busy.clone();
            let started = std::thread::Builder::new()
                .name("senloc-refine".into())
                .spawn_scoped(scope, move || {
                    refiner(shared, writer, &rx, &flag, last_refinement);
                });
            match started {
                Ok(_) => Some(Refining {
                    every,
                    tx,
                    busy,
                    next: Instant::now() + every,
                    key: None,
                }),
                Err(e) => {
                    tracing::error!("the refiner cannot start: {e}");
                    None
                }
            }
        });
        solve_loop(shared, &conn, writer, &pool, &mut state, refining.as_mut());
        // Its channel closed, the refiner ends after the refinement in flight.
        drop(refining);
    });
}

/// The solver's passes until asked to stop, handing the refiner its work when due.
fn solve_loop(
    shared: &Shared,
    conn: &Connection,
    writer: &Writer,
    pool: &rayon::ThreadPool,
    state: &mut SolverState,
    mut refining: Option<&mut Refining>,
) {
    // A restart solves everything once.
    let mut all = true;
    // Whether the last pass left sensors to solve: the next starts at once.
    let mut more = false;
    loop {
        if !all && !more {
            let mut w = shared.wake.lock().unwrap_or_else(|e| e.into_inner());
            while !w.pending && !w.stop {
                let due = refining
                    .as_ref()
                    .map(|r| r.next.saturating_duration_since(Instant::now()));
                w = match due {
                    None => shared.wake_cv.wait(w).unwrap_or_else(|e| e.into_inner()),
                    Some(d) if d.is_zero() => break,
                    Some(d) => {
                        shared
                            .wake_cv
                            .wait_timeout(w, d)
                            .unwrap_or_else(|e| e.into_inner())
                            .0
                    }
                };
            }
            if w.stop {
                return;
            }
            if !w.pending {
                // Woken by the refinement's clock, not by data.
                drop(w);
                if let Some(r) = refining.as_deref_mut() {
                    r.offer(shared, state);
                }
                continue;
            }
            drop(w);
            std::thread::sleep(DEBOUNCE);
        }
        let mut w = shared.wake.lock().unwrap_or_else(|e| e.into_inner());
        if w.stop {
            return;
        }
        all |= w.all;
        w.pending = false;
        w.all = false;
        drop(w);
        let t0 = std::time::Instant::now();
        let r = pass(shared, conn, writer, pool, all, state);
        tracing::debug!(pass_ms = t0.elapsed().as_secs_f64() * 1e3, "pass");
        more = match r {
            Ok(m) => m,
            Err(e) => {
                tracing::error!("the solver could not read the database: {e}");
                std::thread::sleep(Duration::from_secs(1));
                shared.poke(false);
                false
            }
        };
        all = false;
        if !more {
            if let Some(r) = refining.as_deref_mut() {
                r.offer(shared, state);
            }
        }
    }
}

/// The refinement's side in the solver: when the next is due, and what the last was made
/// of (the store's generation, the passes published and the settings' version, as the
/// paths'), so that one is made only when its inputs changed.
struct Refining {
    every: Duration,
    tx: std::sync::mpsc::SyncSender<RefineJob>,
    /// Set by the refiner while it refines: the rendezvous alone would refuse a job to a
    /// busy refiner only after the job (up to 200,000 reports) was copied out for it.
    busy: Arc<AtomicBool>,
    next: Instant,
    key: Option<(u64, u64, u64)>,
}

impl Refining {
    /// Hands the refiner the field and the traffic as they stand, where a refinement is
    /// due, the refiner idle and the inputs changed since the last one.
    fn offer(&mut self, shared: &Shared, state: &SolverState) {
        let now = Instant::now();
        if now < self.next {
            return;
        }
        if self.busy.load(Ordering::Acquire) {
            // Asked again soon: the refinement in flight may end any moment.
            self.next = now + self.every.min(Duration::from_secs(1));
            return;
        }
        let (solves, version, sound_speed) = {
            let v = shared.view.read().unwrap_or_else(|e| e.into_inner());
            (v.solves, v.settings_version, v.config.sound_speed())
        };
        let key = (state.store.generation(), solves, version);
        self.next = now + self.every;
        if self.key == Some(key) {
            return;
        }
        let untracked = state.store.untracked(
            crate::refine::REFINE_WINDOW_S,
            crate::refine::MAX_REFINE_TARGETS,
            crate::refine::MAX_REFINE_REPORTS,
        );
        let (sensors, meta, frame) = lend(shared, &untracked);
        let job = RefineJob {
            sensors,
            meta,
            frame,
            sound_speed,
            untracked,
        };
        match self.tx.try_send(job) {
            Ok(()) => self.key = Some(key),
            Err(std::sync::mpsc::TrySendError::Full(_)) => {
                self.next = now + self.every.min(Duration::from_secs(1));
            }
            Err(std::sync::mpsc::TrySendError::Disconnected(_)) => {}
        }
    }
}

/// The refiner: each refinement handed over, made below ingest's priority on its own
/// thread, stored in the history, then shown, with a `refinement` event.
fn refiner(
    shared: &Shared,
    writer: &Writer,
    rx: &std::sync::mpsc::Receiver<RefineJob>,
    busy: &AtomicBool,
    mut seq: u64,
) {
    lower_priority();
    for job in rx {
        busy.store(true, Ordering::Release);
        let t0 = Instant::now();
        let made_ms = db::now_ms();
        // On this thread alone (the joint solve is serial): the solver's pool stays the
        // passes'. A fault of the solve is an answer with the reason, not a refiner gone.
        let mut answer = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            crate::refine::make(job, seq + 1, made_ms)
        }))
        .unwrap_or_else(|_| crate::model::RefinementAnswer {
            seq: seq + 1,
            made_ms,
            reason: Some("the refinement failed: an internal error of the station's".into()),
            ..crate::model::RefinementAnswer::default()
        });
        answer.took_ms = t0.elapsed().as_secs_f64() * 1e3;
        let (n, vehicles) = (answer.sensors.len(), answer.vehicles);
        let reason = if n == 0 {
            // An attempt: shown with its reason, neither numbered nor kept.
            let reason = answer
                .reason
                .clone()
                .unwrap_or_else(|| "the joint solve refined no sensor".into());
            tracing::info!(reason = %reason, "refinement from traffic: nothing refined");
            shared
                .view
                .write()
                .unwrap_or_else(|e| e.into_inner())
                .refine_attempt = Some(crate::model::RefineAttempt {
                made_ms,
                reason: reason.clone(),
            });
            Some(reason)
        } else if store_refinement(writer, &answer) {
            seq += 1;
            let summary = answer.summary();
            tracing::info!(
                seq,
                sensors = summary.n_refined,
                vehicles,
                median_moved_m = summary.median_moved_m,
                ms = answer.took_ms,
                "refinement from traffic"
            );
            let reason = answer.reason.clone();
            let mut v = shared.view.write().unwrap_or_else(|e| e.into_inner());
            v.refinement = Arc::new(answer);
            v.refine_attempt = None;
            reason
        } else {
            busy.store(false, Ordering::Release);
            continue;
        };
        // `seq`: the latest kept refinement's.
        let event = json!({
            "seq": seq,
            "n_refined": n,
            "vehicles": if n == 0 { 0 } else { vehicles },
            "reason": reason,
        });
        let _ = shared.events.send(("refinement", event.to_string()));
        busy.store(false, Ordering::Release);
    }
}

/// Stores a refinement in the history, waiting for its commit; whether it was stored. One
/// that cannot be kept is not shown (what the map draws is in the history, under the
/// number it shows), and its number is used again.
fn store_refinement(writer: &Writer, answer: &crate::model::RefinementAnswer) -> bool {
    match writer
        .submit_blocking(Job::Refinement(crate::refine::row(answer)))
        .map(tokio::sync::oneshot::Receiver::blocking_recv)
    {
        Some(Ok(Ok(_))) => true,
        Some(Ok(Err(e))) => {
            tracing::warn!("the refinement could not be stored, so is not shown: {e}");
            false
        }
        _ => {
            tracing::warn!("the refinement could not be stored: the writer stopped");
            false
        }
    }
}

/// Puts the latest refinement kept into the view (a restarted station shows it, whether
/// or not it refines); the number of the latest kept (0: none).
pub fn load_refinement(conn: &Connection, shared: &Shared) -> Result<u64, db::DbError> {
    let last = db::last_refinement(conn)?;
    if let Some((kept, sensors)) = db::refinement(conn, last)? {
        if let Some(a) = crate::refine::from_row(&kept, &sensors) {
            shared
                .view
                .write()
                .unwrap_or_else(|e| e.into_inner())
                .refinement = Arc::new(a);
        }
    }
    Ok(last)
}

/// How far below ingest the solver's threads run (nice values, added to the process's).
const SOLVER_NICE: i32 = 10;

/// Lowers the calling thread's priority by [`SOLVER_NICE`], where the system allows it.
fn lower_priority() {
    // On Linux the nice value belongs to each thread (setpriority(2)): this lowers only the
    // calling one. Elsewhere the solver runs at the station's priority.
    #[cfg(target_os = "linux")]
    {
        let tid = rustix::thread::gettid();
        let now = rustix::process::getpriority_process(Some(tid)).unwrap_or(0);
        if let Err(e) = rustix::process::setpriority_process(Some(tid), (now + SOLVER_NICE).min(19))
        {
            tracing::debug!("the solver runs at the station's priority: {e}");
        }
    }
}

/// The most reports the sensors of one pass hold between them (a pass takes at least one
/// sensor, however many its reports). A pass solves the sensors that have waited longest
/// first; the rest wait for the next pass, which starts at once, after reading what came
/// in meanwhile. So every sensor is solved once in each round through the waiting ones, a
/// report waits about one round (not the two of a pass over all of them, when it comes
/// just after that pass read), and the estimates reach the map a part at a time.
const PASS_REPORTS: usize = 50_000;

/// One sensor's answer of a pass, with its record as the history keeps it.
struct Solved {
    id: String,
    outcome: Outcome,
    record: String,
    status: Status,
    xy: Option<[f64; 2]>,
    /// Its GIS features, made with the estimate ([`SensorState::gis`]).
    gis: Option<Arc<MadeFeatures>>,
}

/// What the solver keeps from pass to pass: what it holds of the stored data (the data
/// set it solves is in [`Shared::current`], grown in place by each pass's new reports and
/// loaded again from the database only when the tracks, the time base or the settings
/// change), and what its estimates have yet to take in.
#[derive(Default)]
struct SolverState {
    store: Store,
    /// The answer to the last pass's history rows, until they are written.
    history: Option<crate::writer::Pending>,
    /// The sensors whose estimates do not yet take in all their data, with when the
    /// earliest of what they have not taken in arrived (ms).
    pending: HashMap<String, i64>,
    /// When the solver started (ms): data stored before it count as arriving then, so
    /// the lag after a restart is counted from the restart, not across the downtime.
    started_ms: i64,
    /// The field's wind of the latest pass, where it is estimated: when it moves, every
    /// sensor is solved again with it.
    wind: Option<WindMeta>,
    /// What the published paths were made of: the store's generation, the passes
    /// published and the settings' version; they are made again only when it moves.
    paths_key: Option<(u64, u64, u64)>,
    /// The number of the latest paths made.
    paths_seq: u64,
}

impl SolverState {
    /// Marks a sensor to solve, with data that arrived at `ms` (its name is copied only
    /// the first time: this runs for every report).
    fn mark(&mut self, sensor: &str, ms: i64) {
        let ms = ms.max(self.started_ms);
        match self.pending.get_mut(sensor) {
            Some(t) => *t = (*t).min(ms),
            None => {
                self.pending.insert(sensor.to_string(), ms);
            }
        }
    }
}

/// The rows a pass read from the database, and what they change.
struct NewRows {
    /// A table gave [`READ_LIMIT`] rows: the next pass reads on at once.
    unread: bool,
    /// The data set grows in place by the new reports: no new track points, no new
    /// settings, no restart, and a data set to grow.
    in_place: bool,
    /// The time base (the earliest UTC second stored) moved.
    epoch_moved: bool,
    /// Only reports are new: no track points, no new settings, no restart.
    reports_only: bool,
    /// The new reports, in row order (a whole load reads them from the database again).
    reports: Vec<StoredReport>,
    /// The new track points by target, as the track readers give them (in place, each
    /// target's track grows by them).
    points: BTreeMap<String, Vec<senloc_io::track::RawSample>>,
    /// The sensors of the new points' targets: a whole load solves them again.
    touched: BTreeSet<String>,
    /// When the rows were read (ms): the arrival given to the sensors that new points, a
    /// new time base or a moved origin touch as a whole.
    now_ms: i64,
}

/// The data set a pass solves from, as its read left it.
struct Ready {
    /// Loaded whole rather than grown in place.
    loaded_whole: bool,
    /// Loaded whole or a track grown: the map's tracks are drawn again.
    tracks_changed: bool,
    /// The load options it was made with, which the records' run metadata states.
    options: LoadOptions,
}

/// What a pass's read leaves: whether rows are left to read, and the data set to solve
/// from, unless nothing is to be solved.
struct Read {
    unread: bool,
    ready: Option<Ready>,
}

/// The sensors a pass solves.
struct Chosen {
    ids: BTreeSet<String>,
    /// Their indices in the data set (of those it has).
    indices: Vec<usize>,
    /// When the earliest of their data not yet in an estimate arrived (ms).
    earliest_ms: Option<i64>,
}

/// What the solve of a pass found, weighed against the whole field.
struct Solution {
    done: Located,
    /// The median rms residual over these answers and the other sensors' estimates.
    field_median: Option<f64>,
    /// When the solve started (ms), the time its estimates carry.
    solved_ms: i64,
}

/// A pass's answers as the history, the API and the events take them.
struct Answers {
    outcomes: Vec<Solved>,
    /// The history's row of each outcome.
    rows: Vec<EstimateRow>,
    residuals: Vec<ResidualRow>,
    rays: HashMap<String, Vec<Ray>>,
    meta: ResultsMeta,
    /// The map's tracks, exactly when the data set was loaded whole or a track grew (else
    /// they stand).
    tracks: Option<Vec<(String, Vec<[f64; 2]>)>>,
    /// The tracks' GIS features, made exactly when the map's tracks are.
    gis_tracks: Option<Vec<(String, Arc<MadeFeatures>)>>,
    /// Whether the data set was loaded whole (counted in the view's loads).
    loaded_whole: bool,
    field_median: Option<f64>,
    solved_ms: i64,
}

/// The settings a pass solves with, and their version ([`crate::state::View`]'s), read
/// together at its start: a `PUT /v1/config` that lands during the pass is the next
/// pass's, and this pass's estimates say they were solved with the older version.
struct PassSettings {
    config: StationConfig,
    version: u64,
}

/// One pass: read, choose the sensors that have waited longest, solve them, publish.
/// Returns whether sensors or rows are left for the next pass.
fn pass(
    shared: &Shared,
    conn: &Connection,
    writer: &Writer,
    pool: &rayon::ThreadPool,
    all: bool,
    state: &mut SolverState,
) -> Result<bool, db::DbError> {
    let ps = {
        let v = shared.view.read().unwrap_or_else(|e| e.into_inner());
        PassSettings {
            config: v.config.clone(),
            version: v.settings_version,
        }
    };
    let (more, solved) = solve_pass(shared, conn, pool, all, state, &ps)?;
    if let Some((chosen, answers)) = solved {
        publish(
            shared,
            writer,
            &mut state.history,
            state.store.n_waiting(),
            &ps,
            &chosen,
            answers,
        );
    }
    // The paths follow the estimates and the waiting reports; while rows are left to read
    // they wait for the last of them (a backlog is not tracked a part at a time).
    if !more {
        update_paths(shared, pool, state, &ps);
    }
    Ok(more)
}

/// The located sensors that `untracked`'s reports name, with the field's run metadata and
/// frame: copied out of the view, so that its lock is not held while the tracker or the
/// refinement runs (each keeps the usable ones, `paths::usable`).
fn lend(
    shared: &Shared,
    untracked: &crate::state::Untracked,
) -> (
    Vec<crate::refine::Lent>,
    Option<ResultsMeta>,
    Option<senloc_io::geo::LocalFrame>,
) {
    let heard: BTreeSet<&str> = untracked
        .reports
        .iter()
        .map(|r| r.row.sensor.as_str())
        .collect();
    let (lent, meta) = {
        let v = shared.view.read().unwrap_or_else(|e| e.into_inner());
        let lent = heard
            .iter()
            .filter_map(|id| v.sensors.get(*id))
            .filter_map(|st| match &st.outcome {
                Outcome::Located(r) => Some(crate::refine::Lent {
                    record: (**r).clone(),
                    settings_version: st.settings_version,
                    seq: st.seq,
                    solved_ms: st.solved_ms,
                }),
                Outcome::Failed(_) => None,
            })
            .collect();
        (lent, v.meta.clone())
    };
    let frame = shared
        .current
        .read()
        .unwrap_or_else(|e| e.into_inner())
        .as_ref()
        .and_then(|c| c.live.loaded().frame);
    (lent, meta, frame)
}

/// Makes the paths of the untracked targets again where the waiting reports, the tracks,
/// the estimates or the settings changed since they were made; publishes them, with a
/// `paths` event.
fn update_paths(
    shared: &Shared,
    pool: &rayon::ThreadPool,
    state: &mut SolverState,
    ps: &PassSettings,
) {
    let solves = shared.view.read().unwrap_or_else(|e| e.into_inner()).solves;
    let key = (state.store.generation(), solves, ps.version);
    if state.paths_key == Some(key) {
        return;
    }
    state.paths_key = Some(key);
    let t0 = std::time::Instant::now();
    let untracked = state.store.untracked(
        crate::paths::PATH_WINDOW_S,
        crate::paths::MAX_PATH_TARGETS,
        crate::paths::MAX_PATH_REPORTS,
    );
    let (lent, meta, frame) = lend(shared, &untracked);
    let field = crate::paths::Field {
        records: lent
            .iter()
            .map(|l| (&l.record, l.settings_version))
            .collect(),
        meta: meta.as_ref(),
        frame,
        sound_speed: ps.config.sound_speed(),
    };
    let seq = state.paths_seq + 1;
    let made = pool.install(|| crate::paths::make(&field, untracked, seq, db::now_ms()));
    let changed = {
        let mut v = shared.view.write().unwrap_or_else(|e| e.into_inner());
        // Nothing to say twice: an empty answer for the same reason is no change.
        let same = v.paths.answer.paths.is_empty()
            && made.answer.paths.is_empty()
            && v.paths.answer.reason == made.answer.reason
            && v.paths.answer.notes == made.answer.notes;
        if !same || v.paths.answer.seq == 0 {
            v.paths = Arc::new(made);
            state.paths_seq = seq;
            Some(json!({
                "seq": seq,
                "paths": v.paths.answer.paths.len(),
                "targets": v.paths.answer.paths.iter().map(|p| p.target.as_str()).collect::<Vec<_>>(),
                "reason": v.paths.answer.reason,
            }))
        } else {
            None
        }
    };
    tracing::debug!(ms = t0.elapsed().as_secs_f64() * 1e3, "paths");
    if let Some(e) = changed {
        let _ = shared.events.send(("paths", e.to_string()));
    }
}

/// A pass up to its publication, solved with the settings `ps` (a `PUT /v1/config` may land
/// meanwhile: the answers name `ps`'s version, not the one current when they are shown).
/// Whether sensors or rows are left, and the sensors solved with their answers (none
/// where nothing was to be solved).
fn solve_pass(
    shared: &Shared,
    conn: &Connection,
    pool: &rayon::ThreadPool,
    all: bool,
    state: &mut SolverState,
    ps: &PassSettings,
) -> Result<(bool, Option<(Chosen, Answers)>), db::DbError> {
    let config = &ps.config;
    let Read { unread, ready } = read(shared, conn, pool, all, config, state)?;
    let Some(ready) = ready else {
        return Ok((unread, None));
    };
    let current = shared.current.read().unwrap_or_else(|e| e.into_inner());
    let Some(live) = current.as_ref().map(|c| &c.live) else {
        return Ok((unread, None));
    };
    let chosen = choose(live, &mut state.pending);
    let settings = config.settings();
    let solution = solve(shared, pool, live.loaded(), &chosen, &settings);
    // The wind is the field's: estimated anew from every sensor in each pass. When it
    // moves, the answers of the sensors this pass left alone rest on the old one, so
    // they are solved again (as `senloc locate` would solve them all with the new one).
    if solution.done.wind != state.wind {
        let now = db::now_ms();
        for s in live.loaded().dataset.sensors.iter() {
            if !chosen.ids.contains(&s.id) {
                state.mark(&s.id, now);
            }
        }
        state.wind = solution.done.wind.clone();
    }
    let more = unread || !state.pending.is_empty();
    let answers = records(live.loaded(), solution, ps, &settings, &ready);
    Ok((more, Some((chosen, answers))))
}

/// Reads what was stored since the last pass, marks the sensors it touches, and brings
/// the data set up to it: grown in place, or loaded whole.
fn read(
    shared: &Shared,
    conn: &Connection,
    pool: &rayon::ThreadPool,
    all: bool,
    config: &StationConfig,
    state: &mut SolverState,
) -> Result<Read, db::DbError> {
    let t_read = std::time::Instant::now();
    let has_live = shared
        .current
        .read()
        .unwrap_or_else(|e| e.into_inner())
        .is_some();
    let rows = take_new_rows(conn, state, all, has_live)?;
    let unread = rows.unread;
    // Nothing to do: no sensor to solve, and no track to grow (new points with no sensor
    // of theirs still grow a track in place, and the map's track with it, or may reach
    // the waiting reports of a station with nothing loaded yet).
    let unmarked = state.pending.is_empty() && rows.touched.is_empty();
    if unmarked && rows.points.is_empty() && (rows.in_place || !has_live) {
        return Ok(Read {
            unread,
            ready: None,
        });
    }
    tracing::debug!(ms = t_read.elapsed().as_secs_f64() * 1e3, "read");
    let t_inputs = std::time::Instant::now();
    let ready = refresh(shared, conn, pool, state, config, rows)?;
    if let Some(r) = &ready {
        tracing::debug!(
            ms = t_inputs.elapsed().as_secs_f64() * 1e3,
            full = r.loaded_whole,
            "inputs"
        );
    }
    Ok(Read { unread, ready })
}

/// Reads the rows stored after the last ones read and marks the sensors they may change:
/// a report's sensor, a new point's target's sensors, and every sensor on a restart, new
/// settings or a moved time base.
fn take_new_rows(
    conn: &Connection,
    state: &mut SolverState,
    all: bool,
    has_live: bool,
) -> Result<NewRows, db::DbError> {
    let old_epoch = state.store.epoch_second();
    let reports = db::reports_after(conn, state.store.last_report, READ_LIMIT)?;
    let points = db::points_after(conn, state.store.last_point, READ_LIMIT)?;
    let unread = reports.len() == READ_LIMIT || points.len() == READ_LIMIT;
    let now_ms = db::now_ms();
    for r in &reports {
        state.mark(&r.report.sensor, r.received_ms);
    }
    let reports_only = !all && points.is_empty();
    // New reports and track points grow the data set in place; new settings or a restart
    // load it all again.
    let in_place = !all && has_live;
    state.store.note_reports(&reports);
    let mut by_target: BTreeMap<String, Vec<senloc_io::track::RawSample>> = BTreeMap::new();
    for p in &points {
        by_target
            .entry(p.target.clone())
            .or_default()
            .push(crate::state::raw_sample(p.id, &p.point));
    }
    // New points may change the answer of every sensor of their target when the data set
    // is loaded whole; grown in place, the growth says which.
    let touched = state.store.add_points(points);
    let epoch_moved = state.store.epoch_second() != old_epoch;
    if all || epoch_moved {
        for s in state.store.all_sensors() {
            state.mark(&s, now_ms);
        }
    }
    Ok(NewRows {
        unread,
        in_place,
        epoch_moved,
        reports_only,
        reports,
        points: by_target,
        touched,
        now_ms,
    })
}

/// Grows the data set by the new points and reports where it can, else loads it whole
/// from the database; `None` when it cannot be loaded (the error is shown, nothing is left to
/// solve).
fn refresh(
    shared: &Shared,
    conn: &Connection,
    pool: &rayon::ThreadPool,
    state: &mut SolverState,
    config: &StationConfig,
    rows: NewRows,
) -> Result<Option<Ready>, db::DbError> {
    let mut options = state.store.load_options(config);
    // With no track there is nothing to load: new reports only join the waiting ones (a
    // station fed before its track is posted does not read every report again a pass).
    if rows.reports_only && !state.store.has_track() {
        state.store.split(rows.reports);
        show_load_error(shared, state, &LoadFailure::NoTrack.to_string());
        return Ok(None);
    }
    let mut whole = !rows.in_place || rows.epoch_moved;
    let tracks_grown = !rows.points.is_empty();
    if !whole {
        let mut current = shared.current.write().unwrap_or_else(|e| e.into_inner());
        match current.as_mut() {
            Some(c) => {
                if let Err(why) =
                    grow_tracks(&mut c.live, state, &options, rows.points, rows.now_ms)
                {
                    tracing::debug!("the data set is loaded again: {why}");
                    whole = true;
                }
            }
            None => whole = true,
        }
        match current.as_mut() {
            Some(c) if !whole => {
                let reached = state.store.split(rows.reports);
                // The sensor indices it returns add nothing here: every new report marked
                // its sensor by name as it was read (those that wait for a track too),
                // and the solve looks each marked name up.
                if let Err(why) = c.live.extend(reached, &options) {
                    tracing::debug!("the data set is loaded again: {why}");
                    whole = true;
                }
            }
            _ => whole = true,
        }
    }
    if whole {
        for s in &rows.touched {
            state.mark(s, rows.now_ms);
        }
        match load_whole(shared, conn, pool, state, config, rows.now_ms) {
            // The options of the load: the origin may have been kept in it.
            Ok(()) => options = state.store.load_options(config),
            Err(LoadFailure::Db(e)) => return Err(e),
            Err(e) => {
                show_load_error(shared, state, &e.to_string());
                return Ok(None);
            }
        }
    }
    Ok(Some(Ready {
        loaded_whole: whole,
        tracks_changed: whole || tracks_grown,
        options,
    }))
}

/// Grows the data set's tracks by the new points in place (`LiveData::extend_track`),
/// marks the sensors whose answers they change, and adds the waiting reports the grown
/// tracks now reach (`LiveData::extend`), marking theirs; on a `Reload` nothing more is
/// tried (the caller loads whole, which reads every report again).
fn grow_tracks(
    live: &mut LiveData,
    state: &mut SolverState,
    options: &LoadOptions,
    points: BTreeMap<String, Vec<senloc_io::track::RawSample>>,
    now_ms: i64,
) -> Result<(), senloc_io::Reload> {
    if points.is_empty() {
        return Ok(());
    }
    for (target, samples) in points {
        // A target of one point has no track yet: its points wait in the store until a
        // second makes one (then the track is new, and the data set is loaded whole).
        if live.track_end(&target).is_none() && !state.store.is_solved_track(&target) {
            continue;
        }
        let grown = live.extend_track(&target, samples, options)?;
        for i in grown.sensors {
            if let Some(s) = live.loaded().dataset.sensors.get(i) {
                let id = s.id.clone();
                state.mark(&id, now_ms);
            }
        }
    }
    let reached = state.store.take_reached();
    let names: BTreeSet<String> = reached.iter().map(|r| r.row.sensor.clone()).collect();
    live.extend(reached, options)?;
    for s in names {
        state.mark(&s, now_ms);
    }
    Ok(())
}

/// How many stored reports a whole load reads at a time: the load holds a part's rows as
/// the pipeline takes them, never every report's at once.
const LOAD_CHUNK: usize = 50_000;

/// Why the stored data could not be loaded whole.
#[derive(Debug, thiserror::Error)]
enum LoadFailure {
    #[error("no track posted yet (POST /v1/tracks): each report waits for its target's track")]
    NoTrack,
    #[error(
        "no report yet that a track reaches: each waits until its target's track (POST \
         /v1/tracks) reaches its time"
    )]
    NoneReached,
    #[error(transparent)]
    Load(#[from] senloc_io::LoadError),
    #[error(transparent)]
    Db(#[from] db::DbError),
}

/// Loads the data set whole from the database, a part at a time: the first part the
/// tracks reach is loaded, the others are added to it in place by the rules of a load
/// of all of them (`LiveData::extend`); only where that cannot be (a target named later
/// beside the only track) are they loaded at once. A moved origin marks every sensor.
fn load_whole(
    shared: &Shared,
    conn: &Connection,
    pool: &rayon::ThreadPool,
    state: &mut SolverState,
    config: &StationConfig,
    now_ms: i64,
) -> Result<(), LoadFailure> {
    let old_frame = shared
        .current
        .read()
        .unwrap_or_else(|e| e.into_inner())
        .as_ref()
        .and_then(|c| c.live.loaded().frame);
    let mut loaded = load_parts_from_db(conn, pool, &mut state.store, config, LOAD_CHUNK);
    // The first load with a frame whose origin the settings do not give: its origin is
    // kept from now on (a GPS track that grows would move the centroid, and every sensor
    // with it), and the data set is loaded again about it.
    if let (Ok(c), None, None) = (&loaded, config.origin, state.store.pinned) {
        if let Some(f) = c.live.loaded().frame {
            let pin = [f.origin_lat, f.origin_lon, f.origin_h];
            match db::set_pinned_origin(conn, pin) {
                Ok(()) => {
                    state.store.pinned = Some(pin);
                    loaded = load_parts_from_db(conn, pool, &mut state.store, config, LOAD_CHUNK);
                }
                Err(e) => tracing::warn!("the frame's origin could not be kept: {e}"),
            }
        }
    }
    let mut current = shared.current.write().unwrap_or_else(|e| e.into_inner());
    match loaded {
        Ok(c) => {
            // A moved origin (the centroid of a GPS track that grew) moves every sensor,
            // not only those of the new points' target.
            if c.live.loaded().frame != old_frame {
                for s in state.store.all_sensors() {
                    state.mark(&s, now_ms);
                }
            }
            *current = Some(c);
            Ok(())
        }
        Err(e) => {
            *current = None;
            Err(e)
        }
    }
}

/// Hands `f` the stored reports up to row `upto`, in row order, `chunk` rows at a time: a
/// whole load holds one part of the rows read, not all of them.
fn each_part(
    conn: &Connection,
    upto: i64,
    chunk: usize,
    mut f: impl FnMut(Vec<StoredReport>) -> Result<(), LoadFailure>,
) -> Result<(), LoadFailure> {
    let mut after = 0;
    loop {
        let rows = db::reports_upto(conn, after, upto, chunk)?;
        let Some(last) = rows.last() else {
            return Ok(());
        };
        after = last.id;
        let n = rows.len();
        f(rows)?;
        if n < chunk {
            return Ok(());
        }
    }
}

/// The reading and loading of [`load_whole`]: the data set of every stored report up to
/// the store's last, the waiting ones kept in the store.
fn load_parts_from_db(
    conn: &Connection,
    pool: &rayon::ThreadPool,
    store: &mut Store,
    config: &StationConfig,
    chunk: usize,
) -> Result<Current, LoadFailure> {
    store.clear_waiting();
    let Inputs { files, options } = store.inputs(config);
    let path = Path::new(crate::state::REPORTS_NAME);
    let upto = store.last_report;
    let mut live: Option<LiveData> = None;
    let mut in_parts = true;
    each_part(conn, upto, chunk, |rows| {
        let reached = store.split(rows);
        if in_parts && !reached.is_empty() {
            match live.as_mut() {
                None => {
                    let files = files.clone();
                    live = Some(pool.install(|| LiveData::load(path, reached, files, &options))?);
                }
                Some(l) => {
                    if let Err(why) = l.extend(reached, &options) {
                        tracing::debug!("the stored reports are loaded at once: {why}");
                        in_parts = false;
                        live = None;
                    }
                }
            }
        }
        Ok(())
    })?;
    if files.is_empty() {
        return Err(LoadFailure::NoTrack);
    }
    if !in_parts {
        store.clear_waiting();
        let mut reached = Vec::new();
        each_part(conn, upto, chunk, |rows| {
            reached.extend(store.split(rows));
            Ok(())
        })?;
        live = Some(pool.install(|| LiveData::load(path, reached, files.clone(), &options))?);
    }
    // No report the tracks reach: nothing to solve, in the station's words (a load of no
    // reports would say "there are no reports").
    let live = live.ok_or(LoadFailure::NoneReached)?;
    Ok(Current { live, options })
}

/// Shows why the stored data cannot be loaded, and the sensors without an estimate as
/// waiting; nothing can be solved until new data come.
fn show_load_error(shared: &Shared, state: &mut SolverState, why: &str) {
    let mut v = shared.view.write().unwrap_or_else(|e| e.into_inner());
    v.solve_error = Some(why.to_string());
    let n_waiting = state.store.n_waiting();
    for s in state.pending.keys() {
        if !v.sensors.contains_key(s) {
            let n = n_waiting.get(s).copied().unwrap_or(0);
            v.waiting.insert(s.clone(), n);
        }
    }
    state.pending.clear();
}

/// Takes the sensors that have waited longest off the pending ones, up to the pass's
/// share of reports ([`PASS_REPORTS`], at least one sensor).
fn choose(live: &LiveData, pending: &mut HashMap<String, i64>) -> Chosen {
    let loaded = live.loaded();
    let mut oldest: Vec<(i64, &String)> = pending.iter().map(|(s, &t)| (t, s)).collect();
    oldest.sort_unstable();
    let mut ids: BTreeSet<String> = BTreeSet::new();
    let mut earliest_ms = None;
    let mut budget = 0usize;
    for (t, id) in oldest {
        let n = live
            .sensor_index(id)
            .map_or(0, |i| loaded.dataset.sensors[i].n_reports());
        if !ids.is_empty() && budget + n > PASS_REPORTS {
            break;
        }
        budget += n;
        earliest_ms = Some(earliest_ms.map_or(t, |e: i64| e.min(t)));
        ids.insert(id.clone());
    }
    for s in &ids {
        pending.remove(s);
    }
    let indices = ids.iter().filter_map(|id| live.sensor_index(id)).collect();
    Chosen {
        ids,
        indices,
        earliest_ms,
    }
}

/// Solves the chosen sensors with the library pipeline and weighs each against the
/// whole field's median fit.
fn solve(
    shared: &Shared,
    pool: &rayon::ThreadPool,
    loaded: &senloc_io::Loaded,
    chosen: &Chosen,
    settings: &LocateSettings,
) -> Solution {
    let solved_ms = db::now_ms();
    let t_solve = std::time::Instant::now();
    let mut done =
        pool.install(|| senloc_app::locate_sensors(loaded, &chosen.indices, settings, true));
    // The warning of a sensor that fits far worse than the field's median needs the whole
    // field: the median over this pass's sensors and the others' current estimates, as
    // `senloc locate` on all the data takes it.
    let field_median = {
        let v = shared.view.read().unwrap_or_else(|e| e.into_inner());
        let others = v
            .sensors
            .iter()
            .filter(|(id, _)| !chosen.ids.contains(*id))
            .filter_map(|(_, st)| match &st.outcome {
                Outcome::Located(r) => r.rms_residual_deg,
                Outcome::Failed(_) => None,
            });
        senloc_app::pipeline::median_rms(
            done.ok
                .iter()
                .filter_map(|r| r.rms_residual_deg)
                .chain(others),
        )
    };
    for r in &mut done.ok {
        senloc_app::pipeline::flag_noisy(r, field_median);
    }
    tracing::debug!(
        sensors = chosen.ids.len(),
        reports = loaded
            .dataset
            .sensors
            .iter()
            .map(|s| s.n_reports())
            .sum::<usize>(),
        locate_ms = t_solve.elapsed().as_secs_f64() * 1e3,
        "solved"
    );
    Solution {
        done,
        field_median,
        solved_ms,
    }
}

/// Turns a solve into what is published: each sensor's outcome and history record, its
/// residuals and rays, the run's metadata, and the map's tracks after a whole load.
fn records(
    loaded: &senloc_io::Loaded,
    solution: Solution,
    ps: &PassSettings,
    settings: &LocateSettings,
    ready: &Ready,
) -> Answers {
    let (config, version) = (&ps.config, ps.version);
    let t_rest = std::time::Instant::now();
    let Solution {
        done,
        field_median,
        solved_ms,
    } = solution;
    let rays = rays_by_sensor(loaded, &done, settings.sound_speed());
    let run = settings.run_meta(&ready.options);
    let mut meta = senloc_app::results_meta(loaded, Some(&run));
    // The field's wind, as locate's results state it.
    meta.wind = done.wind.clone();
    // An origin the settings do not give is the one kept from the first load with a frame.
    if let (None, Some(o)) = (config.origin, meta.origin.as_mut()) {
        o.source = "the centroid of the WGS84 track samples of the station's first load with \
                    them, kept since"
            .into();
    }
    // The time base was pinned to the earliest time stored: say so as locate would.
    if meta.time_epoch.is_some() {
        meta.time_epoch_source =
            Some("the earliest time of the inputs, down to the whole second".into());
    }
    let config_text = serde_json::to_string(config).unwrap_or_default();
    // Moved out of the answer, not cloned, and written straight to text: on a large field
    // these records are most of a pass's time after the solve itself.
    let Located {
        ok,
        failed,
        residuals,
        ..
    } = done;
    let outcomes: Vec<Solved> = ok
        .into_iter()
        .map(|r| {
            let shown = r.rendered(station_hint);
            Solved {
                record: serde_json::to_string(&shown).unwrap_or_default(),
                // Made here, a sensor at a time as it is solved, so that a GIS document of
                // the whole field copies them (`api::gis`).
                gis: loaded
                    .frame
                    .as_ref()
                    .and_then(|f| crate::state::gis_features(f, &shown, version)),
                id: r.id.clone(),
                status: r.status,
                xy: Some([r.x, r.y]),
                outcome: Outcome::Located(Box::new(r)),
            }
        })
        .chain(failed.into_iter().map(|f| Solved {
            record: serde_json::to_string(&f).unwrap_or_default(),
            id: f.id.clone(),
            status: f.status,
            xy: None,
            gis: None,
            outcome: Outcome::Failed(f),
        }))
        .collect();
    let rows = outcomes
        .iter()
        .map(|o| EstimateRow {
            sensor: o.id.clone(),
            solved_ms,
            config: config_text.clone(),
            settings_version: version,
            record: o.record.clone(),
        })
        .collect();
    let tracks = ready.tracks_changed.then(|| map_tracks(loaded));
    let gis_tracks = ready.tracks_changed.then(|| gis_tracks(loaded));
    tracing::debug!(ms = t_rest.elapsed().as_secs_f64() * 1e3, "records");
    Answers {
        outcomes,
        rows,
        residuals,
        rays,
        meta,
        tracks,
        gis_tracks,
        loaded_whole: ready.loaded_whole,
        field_median,
        solved_ms,
    }
}

/// Publishes a pass's answers: the history rows to the writer, the estimates to the
/// API's view, and an event for each.
fn publish(
    shared: &Shared,
    writer: &Writer,
    history: &mut Option<crate::writer::Pending>,
    waiting: &HashMap<String, usize>,
    ps: &PassSettings,
    chosen: &Chosen,
    mut answers: Answers,
) {
    store_history(writer, history, std::mem::take(&mut answers.rows));
    let events = show(shared, waiting, ps, chosen, answers);
    for e in events {
        // An error means no one listens now: an event is for the streams open at the time.
        let _ = shared.events.send(("estimate", e));
    }
}

/// Queues a pass's history rows once the last pass's are on the disk.
fn store_history(
    writer: &Writer,
    history: &mut Option<crate::writer::Pending>,
    rows: Vec<EstimateRow>,
) {
    // The history trails the estimates by at most one pass: the last pass's rows are on
    // the disk before this pass's are queued, so a pass does not wait for its own rows
    // (the writer puts them between batches of reports), the queue stays bounded, and a
    // slow disk slows the solver rather than filling memory.
    let t_history = std::time::Instant::now();
    if let Some(rx) = history.take() {
        if let Ok(Err(e)) = rx.blocking_recv() {
            tracing::warn!("the history of estimates could not be stored: {e}");
        }
    }
    if !rows.is_empty() {
        *history = writer.submit_blocking(Job::Estimates(rows));
    }
    tracing::debug!(ms = t_history.elapsed().as_secs_f64() * 1e3, "history");
}

/// Puts a pass's answers into the API's view; returns the event text of each estimate.
fn show(
    shared: &Shared,
    waiting: &HashMap<String, usize>,
    ps: &PassSettings,
    chosen: &Chosen,
    answers: Answers,
) -> Vec<String> {
    let Answers {
        outcomes,
        residuals,
        rays,
        meta,
        tracks,
        gis_tracks,
        loaded_whole,
        field_median,
        solved_ms,
        ..
    } = answers;

    let mut events = Vec::new();
    let mut v = shared.view.write().unwrap_or_else(|e| e.into_inner());
    v.solve_error = None;
    v.meta = Some(meta);
    if let Some(t) = tracks {
        v.tracks = t;
    }
    if let Some(t) = gis_tracks {
        v.gis_tracks = t;
    }
    let current_version = v.settings_version;
    let mut solved: BTreeSet<String> = BTreeSet::new();
    // Grouped once: a search per sensor would be quadratic in the field's size.
    let mut residuals_by: HashMap<String, Vec<ResidualRow>> = HashMap::new();
    for r in residuals {
        residuals_by.entry(r.sensor.clone()).or_default().push(r);
    }
    for Solved {
        id,
        outcome,
        status,
        xy,
        gis,
        ..
    } in outcomes
    {
        solved.insert(id.clone());
        let seq = v.next_seq;
        v.next_seq += 1;
        events.push(
            json!({
                "sensor": id,
                "seq": seq,
                "status": status,
                "x": xy.map(|p| p[0]),
                "y": xy.map(|p| p[1]),
                "settings_version": ps.version,
                // A PUT that landed during the pass already makes this estimate old.
                "resolving": ps.version < current_version,
            })
            .to_string(),
        );
        let residuals = residuals_by.remove(&id).unwrap_or_default();
        v.waiting.remove(&id);
        v.sensors.insert(
            id.clone(),
            SensorState {
                seq,
                solved_ms,
                config: ps.config.clone(),
                settings_version: ps.version,
                outcome,
                residuals: crate::state::Residuals::from_rows(residuals),
                rays: rays.get(&id).cloned().unwrap_or_default(),
                n_waiting: waiting.get(&id).copied().unwrap_or(0),
                gis,
            },
        );
    }
    // The median moved for the sensors this pass left alone too.
    for (id, st) in v.sensors.iter_mut() {
        if chosen.ids.contains(id) {
            continue;
        }
        if let Outcome::Located(r) = &mut st.outcome {
            let before = r.warnings.clone();
            senloc_app::pipeline::flag_noisy(r, field_median);
            // Its features show its warnings: made again when asked for.
            if r.warnings != before {
                st.gis = None;
            }
        }
    }
    // Sensors asked for that the pipeline did not see: all their reports wait.
    for s in chosen.ids.difference(&solved) {
        v.sensors.remove(s);
        v.waiting
            .insert(s.clone(), waiting.get(s).copied().unwrap_or(0));
    }
    if let Some(e) = chosen.earliest_ms {
        v.last_lag_ms = db::now_ms() - e;
        v.max_lag_ms = v.max_lag_ms.max(v.last_lag_ms);
    }
    v.solves += 1;
    v.loads += u64::from(loaded_whole);
    events
}

/// The latest reports of each located sensor as rays (the library's rays, the last few).
fn rays_by_sensor(
    loaded: &senloc_io::Loaded,
    done: &Located,
    sound_speed: f64,
) -> HashMap<String, Vec<Ray>> {
    let mut out: HashMap<String, Vec<Ray>> = HashMap::new();
    for r in senloc_app::latest_rays(&loaded.dataset, done, sound_speed, RAYS_KEPT) {
        out.entry(r.sensor.clone()).or_default().push(Ray {
            target: r.target,
            time: r.time,
            from: r.from,
            to: r.to,
        });
    }
    out
}

/// Each target's track in local metres, thinned to at most [`MAP_POINTS`] for the map.
fn gis_tracks(loaded: &senloc_io::Loaded) -> Vec<(String, Arc<MadeFeatures>)> {
    let Some(frame) = &loaded.frame else {
        return Vec::new();
    };
    loaded
        .dataset
        .tracks
        .iter()
        .filter_map(|(name, t)| match t {
            senloc_core::Track::Sampled(s) => {
                let points: Vec<[f64; 2]> = s.samples().iter().map(|p| [p.x, p.y]).collect();
                MadeFeatures::track(frame, name, &points)
                    .ok()
                    .map(|m| (name.clone(), Arc::new(m)))
            }
            senloc_core::Track::Leg(_) => None,
        })
        .collect()
}

fn map_tracks(loaded: &senloc_io::Loaded) -> Vec<(String, Vec<[f64; 2]>)> {
    loaded
        .dataset
        .tracks
        .iter()
        .filter_map(|(name, t)| match t {
            senloc_core::Track::Sampled(s) => {
                let p = s.samples();
                let step = p.len().div_ceil(MAP_POINTS).max(1);
                let mut line: Vec<[f64; 2]> = p.iter().step_by(step).map(|q| [q.x, q.y]).collect();
                if let Some(last) = p.last() {
                    if (p.len() - 1) % step != 0 {
                        line.push([last.x, last.y]);
                    }
                }
                Some((name.clone(), line))
            }
            senloc_core::Track::Leg(_) => None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::db::{Pos, Report, Time, TrackPoint};

    /// Points of a track along x at 50 m/s, 200 m up, at whole seconds.
    fn line_points(seconds: std::ops::RangeInclusive<i32>) -> Vec<TrackPoint> {
        seconds
            .map(|i| TrackPoint {
                time: Time::Seconds(f64::from(i)),
                pos: Pos::Local {
                    x: 50.0 * f64::from(i),
                    y: 0.0,
                    z: 200.0,
                },
                hdop: None,
            })
            .collect()
    }

    /// A database of a track from -40 s to 40 s and reports of three sensors interleaved
    /// from -38 s to 58 s (those after 40 s wait), and a fourth sensor first heard late.
    fn field(conn: &Connection) -> Vec<Report> {
        let points = line_points(-40..=40);
        db::insert_points(conn, "T1", &points).unwrap();
        let mut rows = Vec::new();
        for k in 0..49 {
            let t = -38.0 + 2.0 * f64::from(k);
            for (j, s) in ["A", "B", "C"].iter().enumerate() {
                rows.push(Report {
                    sensor: (*s).to_string(),
                    target: "T1".into(),
                    time: Time::Seconds(t),
                    bearing_deg: 10.0 * f64::from(j as u32) + 0.5 * t,
                    weight: 1.0,
                    sigma_deg: None,
                    snr: None,
                });
            }
        }
        for k in 0..5 {
            rows.push(Report {
                sensor: "D".into(),
                target: "T1".into(),
                time: Time::Seconds(f64::from(k)),
                bearing_deg: 100.0 + f64::from(k),
                weight: 1.0,
                sigma_deg: Some(0.5),
                snr: None,
            });
        }
        db::insert_reports(conn, &rows).unwrap();
        rows
    }

    /// A whole load read from the database a few rows at a time is the load of every
    /// report at once (the library's `load_parts`), and keeps the reports past the
    /// track's end waiting.
    #[test]
    fn a_whole_load_in_parts_is_the_load_of_all_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let conn = db::open(&dir.path().join("s.sqlite")).unwrap();
        let rows = field(&conn);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let config = StationConfig::default();
        let reached: Vec<senloc_io::reports::TimedReport> = rows
            .iter()
            .enumerate()
            .filter(|(_, r)| r.time.order() <= 40.0)
            .map(|(i, r)| senloc_io::reports::TimedReport {
                row: senloc_io::reports::ReportRow {
                    sensor: r.sensor.clone(),
                    target: Some(r.target.clone()),
                    time: r.time.order(),
                    bearing_deg: r.bearing_deg,
                    weight: r.weight,
                    sigma_deg: r.sigma_deg,
                    snr: r.snr,
                    line: i + 1,
                },
                time: senloc_io::time::TimeValue::Seconds(r.time.order()),
            })
            .collect();
        for chunk in [7, 100, 1_000_000] {
            let mut store = Store::default();
            store.note_reports(&db::reports_after(&conn, 0, 1_000_000).unwrap());
            store.add_points(db::points_after(&conn, 0, 1_000_000).unwrap());
            let got = load_parts_from_db(&conn, &pool, &mut store, &config, chunk).unwrap();
            let Inputs { files, options } = store.inputs(&config);
            let want = senloc_io::load_parts(
                Path::new(crate::state::REPORTS_NAME),
                reached.clone(),
                Vec::new(),
                files,
                &options,
            )
            .unwrap();
            assert_eq!(got.live.loaded().dataset, want.dataset, "parts of {chunk}");
            // 9 reports of each of A, B and C after 40 s.
            let mut waiting: Vec<(String, usize)> = store
                .n_waiting()
                .iter()
                .map(|(s, n)| (s.clone(), *n))
                .collect();
            waiting.sort();
            let three = |s: &str| (s.to_string(), 9);
            assert_eq!(waiting, vec![three("A"), three("B"), three("C")]);
        }
    }

    /// The waiting reports a grown track reaches come off the waiting ones in row order,
    /// as the pipeline takes them; the rest still wait.
    #[test]
    fn a_grown_track_takes_the_reports_it_reaches_off_the_waiting_ones() {
        let dir = tempfile::tempdir().unwrap();
        let conn = db::open(&dir.path().join("s.sqlite")).unwrap();
        field(&conn);
        let mut store = Store::default();
        let reports = db::reports_after(&conn, 0, 1_000_000).unwrap();
        store.note_reports(&reports);
        store.add_points(db::points_after(&conn, 0, 1_000_000).unwrap());
        let reached = store.split(reports);
        assert_eq!(reached.len(), 3 * 40 + 5);
        let more = line_points(41..=50);
        db::insert_points(&conn, "T1", &more).unwrap();
        let touched = store.add_points(db::points_after(&conn, store.last_point, 100).unwrap());
        assert_eq!(touched.len(), 4);
        let now = store.take_reached();
        // 42 s to 50 s: five times of three sensors.
        let times: Vec<f64> = now.iter().map(|r| r.row.time).collect();
        assert_eq!(now.len(), 15, "{times:?}");
        assert!(now.windows(2).all(|w| w[0].row.line < w[1].row.line));
        assert!(times.iter().all(|&t| (42.0..=50.0).contains(&t)));
        assert!(store.n_waiting().values().all(|&n| n == 4));
    }

    /// An estimate solved with settings a `PUT /v1/config` replaced while it was solved
    /// names the settings it was solved with (version 1) and says it is resolving, in the
    /// view, the history row and the event; the next pass's, solved with the new ones
    /// (version 2), is current. Stamping the answers with the version current when they
    /// are shown (2) would call the old estimate current: this fails then.
    #[test]
    fn an_estimate_solved_before_a_put_names_its_version_and_is_resolving() {
        let dir = tempfile::tempdir().unwrap();
        let conn = db::open(&dir.path().join("s.sqlite")).unwrap();
        field(&conn);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let shared = Shared::new(StationConfig::default());
        shared.view.write().unwrap().settings_version = 1;
        let mut state = SolverState::default();
        let settings = |version| PassSettings {
            config: StationConfig::default(),
            version,
        };
        let old = settings(1);
        let (_, solved) = solve_pass(&shared, &conn, &pool, true, &mut state, &old).unwrap();
        let (chosen, answers) = solved.expect("sensors to solve");
        assert!(!answers.rows.is_empty());
        assert!(answers.rows.iter().all(|r| r.settings_version == 1));
        // The PUT lands while the pass solved.
        shared.view.write().unwrap().settings_version = 2;
        let events = show(&shared, state.store.n_waiting(), &old, &chosen, answers);
        assert!(!events.is_empty());
        for e in &events {
            let e: serde_json::Value = serde_json::from_str(e).unwrap();
            assert_eq!(
                (e["settings_version"].as_u64(), e["resolving"].as_bool()),
                (Some(1), Some(true)),
                "{e}"
            );
        }
        let doc = crate::api::sensors_doc(&shared.view.read().unwrap());
        let located = doc["sensors"].as_array().unwrap();
        assert!(!located.is_empty(), "{doc}");
        for s in located {
            assert_eq!(
                (s["settings_version"].as_u64(), s["resolving"].as_bool()),
                (Some(1), Some(true)),
                "{s}"
            );
        }
        assert_eq!(doc["settings_version"], 2);
        // Solved again with the new settings: current, every one.
        let new = settings(2);
        for k in 0..10 {
            let (more, solved) =
                solve_pass(&shared, &conn, &pool, k == 0, &mut state, &new).unwrap();
            if let Some((chosen, answers)) = solved {
                assert!(answers.rows.iter().all(|r| r.settings_version == 2));
                show(&shared, state.store.n_waiting(), &new, &chosen, answers);
            }
            if !more {
                break;
            }
        }
        let doc = crate::api::sensors_doc(&shared.view.read().unwrap());
        for s in doc["sensors"].as_array().unwrap() {
            assert_eq!(
                (s["settings_version"].as_u64(), s["resolving"].as_bool()),
                (Some(2), Some(false)),
                "{s}"
            );
        }
    }
}

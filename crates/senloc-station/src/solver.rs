//! The background re-solver. New data wakes it; it waits a moment for more (debounce),
//! reads what was stored since its last pass, re-solves the sensors the new data touch
//! with the library pipeline, and publishes their estimates: in memory for the API, in the
//! history table, and as server-sent events. Ingest never waits for it: it runs on its own
//! threads, below ingest's priority, and reads through its own connection.
//!
//! A pass does not rebuild the data set: it keeps the `senloc_io::LiveData` that
//! `LiveData::load` made of the stored reports (by `load_parts`' rules) and adds each
//! pass's new reports to it in place (the same joining rules), then solves the touched sensors that have waited longest, up
//! to a share of reports (`PASS_REPORTS`; `senloc_app::locate_sensors`, each answered as
//! `senloc_app::locate` answers it), and the next pass takes the rest with what came in
//! meanwhile. New track points, new settings, a restart or reports that would move the
//! time base load the data set whole again. A pass's cost is the solve of its sensors'
//! reports; nothing of the others is copied.
//!
//! A pass is four steps, a function each, with a small type between them: `read` (the new
//! rows into the cache and the data set, `Read`), `choose` (the sensors that waited
//! longest, `Chosen`), `solve` (the pipeline and the field's median, `Solution`, put
//! into records, `Answers`) and `publish` (the history, the API's view, the events).

use std::collections::{BTreeSet, HashMap};
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use rusqlite::Connection;
use senloc_app::{LocateSettings, Located};
use senloc_io::reports::TimedReport;
use senloc_io::{LiveData, LoadOptions, ResidualRow, ResultsMeta, Status};
use serde_json::json;

use crate::config::StationConfig;
use crate::db::{self, EstimateRow};
use crate::state::{Cache, Outcome, RAYS_KEPT, Ray, SensorState, Shared};
use crate::writer::{Job, Writer};

/// How long the solver waits after new data for more to come before it solves.
pub const DEBOUNCE: Duration = Duration::from_millis(50);

/// The most rows one pass reads from each table; the rest are read by the next pass.
const READ_LIMIT: usize = 500_000;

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

/// Runs the solver until asked to stop.
pub fn run(shared: &Arc<Shared>, db_path: &Path, writer: &Writer) {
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
    // A restart solves everything once.
    let mut all = true;
    let mut state = SolverState::default();
    // Whether the last pass left sensors to solve: the next starts at once.
    let mut more = false;
    loop {
        if !all && !more {
            let mut w = shared.wake.lock().unwrap_or_else(|e| e.into_inner());
            while !w.pending && !w.stop {
                w = shared.wake_cv.wait(w).unwrap_or_else(|e| e.into_inner());
            }
            if w.stop {
                return;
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
        let r = pass(shared, &conn, writer, &pool, all, &mut state);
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
    }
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
}

/// What the solver keeps from pass to pass: the data set the pipeline solves, grown in
/// place by each pass's new reports and loaded again from the cache only when the tracks,
/// the time base or the settings change; and how many of each sensor's reports wait for
/// a track to reach their time.
#[derive(Default)]
struct SolverState {
    live: Option<LiveData>,
    waiting: HashMap<String, usize>,
    /// The answer to the last pass's history rows, until they are written.
    history: Option<crate::writer::Pending>,
    /// The sensors whose estimates do not yet take in all their data, with when the
    /// earliest of what they have not taken in arrived (ms).
    pending: HashMap<String, i64>,
}

impl SolverState {
    /// Marks a sensor to solve, with data that arrived at `ms` (its name is copied only
    /// the first time: this runs for every report).
    fn mark(&mut self, sensor: &str, ms: i64) {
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
    /// In place only: the new reports the tracks reach, as the pipeline takes them.
    reports: Vec<TimedReport>,
    /// In place only: the sensor of each new report that waits for its track.
    waiting: Vec<String>,
    /// When the rows were read (ms): the arrival given to the sensors that new points, a
    /// new time base or a moved origin touch as a whole.
    now_ms: i64,
}

/// The data set a pass solves from, as its read left it.
struct Ready {
    /// Loaded whole rather than grown in place: the map's tracks are drawn again.
    loaded_whole: bool,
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
    /// The map's tracks, exactly when the data set was loaded whole (else they stand).
    tracks: Option<Vec<(String, Vec<[f64; 2]>)>>,
    field_median: Option<f64>,
    solved_ms: i64,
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
    let config = shared
        .view
        .read()
        .unwrap_or_else(|e| e.into_inner())
        .config
        .clone();
    let Read { unread, ready } = read(shared, conn, pool, all, &config, state)?;
    let (Some(ready), Some(live)) = (ready, state.live.as_ref()) else {
        return Ok(unread);
    };
    let chosen = choose(live, &mut state.pending);
    let more = unread || !state.pending.is_empty();
    let settings = config.settings();
    let solution = solve(shared, pool, live.loaded(), &chosen, &settings);
    let answers = records(live.loaded(), solution, &config, &settings, &ready);
    publish(
        shared,
        writer,
        &mut state.history,
        &state.waiting,
        &config,
        &chosen,
        answers,
    );
    Ok(more)
}

/// Reads what was stored since the last pass into the cache, marks the sensors it
/// touches, and brings the data set up to it: grown in place, or loaded whole.
fn read(
    shared: &Shared,
    conn: &Connection,
    pool: &rayon::ThreadPool,
    all: bool,
    config: &StationConfig,
    state: &mut SolverState,
) -> Result<Read, db::DbError> {
    let t_read = std::time::Instant::now();
    let mut cache = shared.cache.lock().unwrap_or_else(|e| e.into_inner());
    let rows = take_new_rows(conn, &mut cache, state, all)?;
    let unread = rows.unread;
    // New points load the data set whole even with no sensor of their target: a GPS
    // track that grows moves the origin, and every sensor with it, and the map's track.
    if state.pending.is_empty() && (rows.in_place || state.live.is_none()) {
        return Ok(Read {
            unread,
            ready: None,
        });
    }
    tracing::debug!(ms = t_read.elapsed().as_secs_f64() * 1e3, "read");
    let t_inputs = std::time::Instant::now();
    let ready = refresh(shared, pool, &mut cache, state, config, rows);
    if let Some(r) = &ready {
        tracing::debug!(
            ms = t_inputs.elapsed().as_secs_f64() * 1e3,
            full = r.loaded_whole,
            "inputs"
        );
    }
    Ok(Read { unread, ready })
}

/// Reads the rows stored after the cache's last ones into it and marks the sensors they
/// may change: a report's sensor, a new point's target's sensors, and every sensor on a
/// restart, new settings or a moved time base.
fn take_new_rows(
    conn: &Connection,
    cache: &mut Cache,
    state: &mut SolverState,
    all: bool,
) -> Result<NewRows, db::DbError> {
    let old_epoch = cache.min_utc_ns.map(|n| n / 1_000_000_000);
    let reports = db::reports_after(conn, cache.last_report, READ_LIMIT)?;
    let points = db::points_after(conn, cache.last_point, READ_LIMIT)?;
    let unread = reports.len() == READ_LIMIT || points.len() == READ_LIMIT;
    let now_ms = db::now_ms();
    for r in &reports {
        state.mark(&r.report.sensor, r.received_ms);
    }
    // New reports alone grow the data set in place; new track points, new settings or
    // a restart load it all again.
    let in_place = !all && points.is_empty() && state.live.is_some();
    let (new_reports, new_waiting) = if in_place {
        cache.split_new(&reports)
    } else {
        (Vec::new(), Vec::new())
    };
    cache.add_reports(reports);
    // New points may change the answer of every sensor of their target.
    for s in cache.add_points(points) {
        state.mark(&s, now_ms);
    }
    let epoch_moved = cache.min_utc_ns.map(|n| n / 1_000_000_000) != old_epoch;
    if all || epoch_moved {
        for s in cache.all_sensors() {
            state.mark(&s, now_ms);
        }
    }
    Ok(NewRows {
        unread,
        in_place,
        epoch_moved,
        reports: new_reports,
        waiting: new_waiting,
        now_ms,
    })
}

/// Grows the data set by the new reports where it can, else loads it whole from the
/// cache; `None` when it cannot be loaded (the error is shown, nothing is left to solve).
fn refresh(
    shared: &Shared,
    pool: &rayon::ThreadPool,
    cache: &mut Cache,
    state: &mut SolverState,
    config: &StationConfig,
    rows: NewRows,
) -> Option<Ready> {
    let options = cache.load_options(config);
    let mut whole = !rows.in_place || rows.epoch_moved;
    if let (false, Some(live)) = (whole, state.live.as_mut()) {
        match live.extend(rows.reports, &options) {
            // The sensor indices it returns add nothing here: every new report marked its
            // sensor by name as it was read (those that wait for a track too), and the
            // solve looks each marked name up.
            Ok(_touched) => {
                for s in rows.waiting {
                    *state.waiting.entry(s).or_default() += 1;
                }
            }
            Err(why) => {
                tracing::debug!("the data set is loaded again: {why}");
                whole = true;
            }
        }
    }
    if whole {
        if let Err(e) = load_whole(pool, cache, state, config, rows.now_ms) {
            show_load_error(shared, state, &e);
            return None;
        }
    }
    Some(Ready {
        loaded_whole: whole,
        options,
    })
}

/// Loads the data set whole from the cache; a moved origin marks every sensor.
fn load_whole(
    pool: &rayon::ThreadPool,
    cache: &mut Cache,
    state: &mut SolverState,
    config: &StationConfig,
    now_ms: i64,
) -> Result<(), senloc_io::LoadError> {
    let old_frame = state.live.as_ref().and_then(|l| l.loaded().frame);
    let inputs = cache.inputs(config);
    state.waiting = inputs.waiting;
    let loaded = pool.install(|| {
        LiveData::load(
            Path::new(crate::state::REPORTS_NAME),
            inputs.reports,
            inputs.files,
            &inputs.options,
        )
    });
    match loaded {
        Ok(l) => {
            // A moved origin (the centroid of a GPS track that grew) moves every sensor,
            // not only those of the new points' target.
            if l.loaded().frame != old_frame {
                for s in cache.all_sensors() {
                    state.mark(&s, now_ms);
                }
            }
            state.live = Some(l);
            Ok(())
        }
        Err(e) => {
            state.live = None;
            Err(e)
        }
    }
}

/// Shows why the stored data cannot be loaded, and the sensors without an estimate as
/// waiting; nothing can be solved until new data come.
fn show_load_error(shared: &Shared, state: &mut SolverState, e: &senloc_io::LoadError) {
    let mut v = shared.view.write().unwrap_or_else(|e| e.into_inner());
    v.solve_error = Some(e.to_string());
    for s in state.pending.keys() {
        if !v.sensors.contains_key(s) {
            let n = state.waiting.get(s).copied().unwrap_or(0);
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
    config: &StationConfig,
    settings: &LocateSettings,
    ready: &Ready,
) -> Answers {
    let t_rest = std::time::Instant::now();
    let Solution {
        done,
        field_median,
        solved_ms,
    } = solution;
    let rays = rays_by_sensor(loaded, &done, settings.sound_speed());
    let run = settings.run_meta(&ready.options);
    let mut meta = senloc_app::results_meta(loaded, Some(&run));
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
        .map(|r| Solved {
            record: serde_json::to_string(&r.rendered(station_hint)).unwrap_or_default(),
            id: r.id.clone(),
            status: r.status,
            xy: Some([r.x, r.y]),
            outcome: Outcome::Located(Box::new(r)),
        })
        .chain(failed.into_iter().map(|f| Solved {
            record: serde_json::to_string(&f).unwrap_or_default(),
            id: f.id.clone(),
            status: f.status,
            xy: None,
            outcome: Outcome::Failed(f),
        }))
        .collect();
    let rows = outcomes
        .iter()
        .map(|o| EstimateRow {
            sensor: o.id.clone(),
            solved_ms,
            config: config_text.clone(),
            record: o.record.clone(),
        })
        .collect();
    let tracks = ready.loaded_whole.then(|| map_tracks(loaded));
    tracing::debug!(ms = t_rest.elapsed().as_secs_f64() * 1e3, "records");
    Answers {
        outcomes,
        rows,
        residuals,
        rays,
        meta,
        tracks,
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
    config: &StationConfig,
    chosen: &Chosen,
    mut answers: Answers,
) {
    store_history(writer, history, std::mem::take(&mut answers.rows));
    let events = show(shared, waiting, config, chosen, answers);
    for e in events {
        // An error means no one listens now: an event is for the streams open at the time.
        let _ = shared.events.send(e);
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
    config: &StationConfig,
    chosen: &Chosen,
    answers: Answers,
) -> Vec<String> {
    let Answers {
        outcomes,
        residuals,
        rays,
        meta,
        tracks,
        field_median,
        solved_ms,
        ..
    } = answers;
    let loaded_whole = tracks.is_some();
    let mut events = Vec::new();
    let mut v = shared.view.write().unwrap_or_else(|e| e.into_inner());
    // The version read with the settings is the one to stamp; mem stamps it (see the brief).
    let settings_version = v.settings_version;
    v.solve_error = None;
    v.meta = Some(meta);
    if let Some(t) = tracks {
        v.tracks = t;
    }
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
                "settings_version": settings_version,
                "resolving": false,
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
                config: config.clone(),
                settings_version,
                outcome,
                residuals: crate::state::Residuals::from_rows(residuals),
                rays: rays.get(&id).cloned().unwrap_or_default(),
                n_waiting: waiting.get(&id).copied().unwrap_or(0),
            },
        );
    }
    // The median moved for the sensors this pass left alone too.
    for (id, st) in v.sensors.iter_mut() {
        if chosen.ids.contains(id) {
            continue;
        }
        if let Outcome::Located(r) = &mut st.outcome {
            senloc_app::pipeline::flag_noisy(r, field_median);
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

//! The accept loop: hyper's HTTP/1 connections on the station's router, with the
//! timeouts and the connection cap a service facing a network needs, and a stop within a
//! deadline whatever the clients do.
//!
//! - **Header timeout**: a request's head must be complete within it, from the
//!   connection's start or from the first byte of a later request.
//! - **Idle timeout**: a keep-alive connection that sends no byte of a next request
//!   within it of its last answer is closed. (hyper's own `header_read_timeout` starts
//!   when it begins to wait for a head, which a keep-alive connection does right after its
//!   answer: it cannot tell the two apart, so both are kept here, on the connection's IO.)
//! - **Body timeout**: a request's whole body must arrive within it of its head; past it
//!   the request is answered 408 (`timeout`) and the connection closed.
//! - **Connection cap**: at start the soft limit on open files is raised to the hard one,
//!   and connections are capped at that limit less [`FD_RESERVE`] (the database's files,
//!   the writer's, the solver's, the logs), and at most [`MAX_CONNECTIONS`] and the
//!   option. At the cap a new connection is always served: the connection that has
//!   waited longest without a complete request (a slow loris, or an idle keep-alive) is
//!   closed for it; if every one has a request in flight, the oldest of those whose body
//!   is still coming or whose answer is being sent (an event stream, a slow reader), and
//!   only if there is none, the oldest request the router is working on. So neither
//!   stalled heads, slow bodies nor event streams can lock out the others. Those being
//!   closed hold their socket until their task ends: past the cap by
//!   [`CLOSING_AT_MOST`], the loop accepts nothing until one is gone. An `accept`
//!   error waits 50 ms rather than trying again at once; out of files (EMFILE, ENFILE),
//!   it closes such a waiting connection too.
//! - **Stop**: accepting stops at once (the socket closes), connections without a
//!   request in flight are closed, requests in flight have until the deadline to finish,
//!   then what is left is dropped. The deadline bounds the whole stop
//!   ([`crate::Engine::stop_by`]): the writer drains its queue until it, then ends its
//!   transaction after the job it is on and answers the jobs still queued with its
//!   stopping error; the solver is not waited for past it. A write is acknowledged only
//!   after its commit, so every acknowledged write is stored.
//! - **Errors of hyper's own** (a request line that does not parse, a bad
//!   `Content-Length`, a head over [`MAX_HEAD_BYTES`] or with over [`MAX_HEADERS`] fields, hyper's
//!   default) are answered by
//!   hyper before any service sees the request: 400 or 431 with an empty body, not the
//!   station's JSON error (hyper 1 offers no hook to write them), and the connection
//!   closed.

use std::collections::HashMap;
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use axum::body::Body;
use axum::http::{HeaderValue, Request, Response, StatusCode, header};
use hyper::body::Incoming;
use hyper_util::rt::TokioIo;
use hyper_util::service::TowerToHyperService;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};

/// The most connections a station serves at once, whatever the file limit: each holds
/// buffers of up to [`MAX_HEAD_BYTES`], so this bounds their memory too.
pub const MAX_CONNECTIONS: usize = 4096;

/// The longest a header, body or idle timeout or the stop's deadline may be (a day): a
/// longer one is no timeout ([`crate::StationOptions::timeout_rule`]).
pub const MAX_TIMEOUT: Duration = Duration::from_secs(86_400);

/// The largest request head (request line and headers) taken; a longer one is answered
/// 431 by hyper (its `max_header_size`: its read buffer's limit alone let heads of over
/// 100 KB through, read in one go).
pub const MAX_HEAD_BYTES: usize = 64 * 1024;

/// The most header fields a request may have; more are answered 431 by hyper.
pub const MAX_HEADERS: usize = 100;

/// Open files kept for the rest of the station when the cap is derived from the file
/// limit: the database and its log through three connections, the lock file, the
/// runtime's own, the logs, with room to spare.
pub const FD_RESERVE: u64 = 128;

/// Connections being closed (for new ones at the cap) that may still hold their socket
/// while new ones are accepted: the open count is at most the cap plus this, which the
/// reserve of files covers.
pub const CLOSING_AT_MOST: usize = 32;

/// How the accept loop serves.
#[derive(Debug, Clone)]
pub struct Limits {
    pub header_timeout: Duration,
    pub body_timeout: Duration,
    pub idle_timeout: Duration,
    /// The cap asked for (the effective one may be lower: [`connection_cap`]).
    pub max_connections: usize,
    pub shutdown_deadline: Duration,
}

/// The connections open and the cap, as `/healthz` shows them.
#[derive(Debug, Default)]
pub struct Connections {
    open: AtomicUsize,
    cap: AtomicUsize,
    evicted: AtomicU64,
}

impl Connections {
    /// Connections open now (those being closed included).
    pub fn open(&self) -> usize {
        self.open.load(Ordering::Relaxed)
    }
    /// The cap in force; 0 when not serving a socket (a router in memory).
    pub fn cap(&self) -> usize {
        self.cap.load(Ordering::Relaxed)
    }
    /// Connections closed, since the start, to make room for a new one at the cap.
    pub fn evicted(&self) -> u64 {
        self.evicted.load(Ordering::Relaxed)
    }
}

/// Raises the soft limit on open files to the hard one; the soft limit in force after
/// (`u64::MAX` for none), or `None` where it cannot be read.
pub fn raise_open_file_limit() -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        use rustix::process::{Resource, Rlimit, getrlimit, setrlimit};
        let l = getrlimit(Resource::Nofile);
        if l.current.is_some() && l.current != l.maximum {
            // Refused (a container's rule), the soft limit stays: the cap follows it.
            let _ = setrlimit(
                Resource::Nofile,
                Rlimit {
                    current: l.maximum,
                    maximum: l.maximum,
                },
            );
        }
        Some(getrlimit(Resource::Nofile).current.unwrap_or(u64::MAX))
    }
    #[cfg(not(target_os = "linux"))]
    {
        None
    }
}

/// The cap: the one asked, at most [`MAX_CONNECTIONS`], and the file limit `files` less
/// [`FD_RESERVE`] (at least 1).
pub fn connection_cap(asked: usize, files: Option<u64>) -> usize {
    let by_files = files.map_or(usize::MAX, |f| {
        usize::try_from(f.saturating_sub(FD_RESERVE)).unwrap_or(usize::MAX)
    });
    asked.min(MAX_CONNECTIONS).min(by_files).max(1)
}

/// One connection's state, as the sweeper and the eviction read it. Times are
/// milliseconds since the registry's start.
struct Conn {
    /// A request's head is complete and its answer not yet sent.
    in_flight: AtomicBool,
    /// What the request in flight is doing ([`BODY`], [`HANDLED`], [`ANSWERING`]), and
    /// since when: at the cap, a body still coming or an answer being sent is closed
    /// before a request the router is working on.
    phase: std::sync::atomic::AtomicU8,
    phase_since: AtomicU64,
    /// It has been answered before (the idle timeout applies between requests).
    served: AtomicBool,
    /// When it began to wait for a request (its start, or its last answer's end).
    waiting_since: AtomicU64,
    /// When the first byte of the request awaited came, plus 1; 0: none yet.
    first_byte: AtomicU64,
    closing: AtomicBool,
    close: tokio::sync::Notify,
}

/// A request's body is still coming.
const BODY: u8 = 1;
/// The body is complete and the router is working on the answer.
const HANDLED: u8 = 2;
/// The answer's head is out and its body being sent (an event stream's is endless).
const ANSWERING: u8 = 3;

impl Conn {
    fn enter(&self, phase: u8, now: u64) {
        self.phase_since.store(now, Ordering::Relaxed);
        self.phase.store(phase, Ordering::Relaxed);
    }

    fn close(&self) {
        self.closing.store(true, Ordering::Relaxed);
        self.close.notify_one();
    }
}

struct Registry {
    start: Instant,
    conns: Mutex<HashMap<u64, Arc<Conn>>>,
    gauge: Arc<Connections>,
    limits: Limits,
}

impl Registry {
    fn now(&self) -> u64 {
        u64::try_from(self.start.elapsed().as_millis()).unwrap_or(u64::MAX)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<u64, Arc<Conn>>> {
        self.conns.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// When a connection waiting for a request is to be closed; `None` while one is in
    /// flight.
    fn deadline(&self, c: &Conn) -> Option<u64> {
        if c.in_flight.load(Ordering::Relaxed) {
            return None;
        }
        let ms = |d: Duration| u64::try_from(d.as_millis()).unwrap_or(u64::MAX);
        let first = c.first_byte.load(Ordering::Relaxed);
        let since = c.waiting_since.load(Ordering::Relaxed);
        Some(if !c.served.load(Ordering::Relaxed) {
            // The first request's head is timed from the connection's start: a byte sent
            // late must not buy a second timeout.
            since.saturating_add(ms(self.limits.header_timeout))
        } else if first > 0 {
            (first - 1).saturating_add(ms(self.limits.header_timeout))
        } else {
            since.saturating_add(ms(self.limits.idle_timeout))
        })
    }

    /// Closes the connections past their timeout.
    fn sweep(&self) {
        let now = self.now();
        for c in self.lock().values() {
            if !c.closing.load(Ordering::Relaxed) && self.deadline(c).is_some_and(|d| d <= now) {
                c.close();
            }
        }
    }

    /// Closes a connection for a new one: the one that has waited longest without a
    /// complete request; if every one has a request in flight, the oldest whose body is
    /// still coming or whose answer is being sent (an event stream), else the oldest the
    /// router is working on. False only when every open one is already being closed.
    fn evict_oldest(&self) -> bool {
        let conns = self.lock();
        let rank = |c: &Conn| {
            if !c.in_flight.load(Ordering::Relaxed) {
                (0, c.waiting_since.load(Ordering::Relaxed))
            } else if c.phase.load(Ordering::Relaxed) == HANDLED {
                (2, c.phase_since.load(Ordering::Relaxed))
            } else {
                (1, c.phase_since.load(Ordering::Relaxed))
            }
        };
        let oldest = conns
            .values()
            .filter(|c| !c.closing.load(Ordering::Relaxed))
            .min_by_key(|c| rank(c));
        match oldest {
            Some(c) => {
                c.close();
                self.gauge.evicted.fetch_add(1, Ordering::Relaxed);
                true
            }
            None => false,
        }
    }

    /// Closes every connection without a request in flight (at a stop).
    fn close_waiting(&self) {
        for c in self.lock().values() {
            if !c.in_flight.load(Ordering::Relaxed) {
                c.close();
            }
        }
    }

    fn close_all(&self) {
        for c in self.lock().values() {
            c.close();
        }
    }

    fn add(&self, id: u64) -> Arc<Conn> {
        let c = Arc::new(Conn {
            in_flight: AtomicBool::new(false),
            phase: std::sync::atomic::AtomicU8::new(0),
            phase_since: AtomicU64::new(0),
            served: AtomicBool::new(false),
            waiting_since: AtomicU64::new(self.now()),
            first_byte: AtomicU64::new(0),
            closing: AtomicBool::new(false),
            close: tokio::sync::Notify::new(),
        });
        let mut conns = self.lock();
        conns.insert(id, c.clone());
        self.gauge.open.store(conns.len(), Ordering::Relaxed);
        c
    }

    fn remove(&self, id: u64) {
        let mut conns = self.lock();
        conns.remove(&id);
        self.gauge.open.store(conns.len(), Ordering::Relaxed);
    }
}

/// The socket's IO, noting the first byte of a request awaited.
struct Tracked {
    io: TcpStream,
    conn: Arc<Conn>,
    reg: Arc<Registry>,
}

impl AsyncRead for Tracked {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<std::io::Result<()>> {
        let this = self.get_mut();
        let before = buf.filled().len();
        let r = Pin::new(&mut this.io).poll_read(cx, buf);
        if buf.filled().len() > before
            && !this.conn.in_flight.load(Ordering::Relaxed)
            && this.conn.first_byte.load(Ordering::Relaxed) == 0
        {
            this.conn
                .first_byte
                .store(this.reg.now() + 1, Ordering::Relaxed);
        }
        r
    }
}

impl AsyncWrite for Tracked {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<std::io::Result<usize>> {
        Pin::new(&mut self.get_mut().io).poll_write(cx, buf)
    }
    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.get_mut().io).poll_flush(cx)
    }
    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.get_mut().io).poll_shutdown(cx)
    }
    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[std::io::IoSlice<'_>],
    ) -> Poll<std::io::Result<usize>> {
        Pin::new(&mut self.get_mut().io).poll_write_vectored(cx, bufs)
    }
    fn is_write_vectored(&self) -> bool {
        self.io.is_write_vectored()
    }
}

type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// A request's body that fails once its time is out, and says so.
struct TimedBody {
    inner: Incoming,
    conn: Arc<Conn>,
    reg: Arc<Registry>,
    timer: Pin<Box<tokio::time::Sleep>>,
    timed_out: Arc<AtomicBool>,
}

impl http_body::Body for TimedBody {
    type Data = axum::body::Bytes;
    type Error = BoxError;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<http_body::Frame<Self::Data>, Self::Error>>> {
        let this = self.get_mut();
        if let Poll::Ready(f) = Pin::new(&mut this.inner).poll_frame(cx) {
            if (f.is_none() || this.inner.is_end_stream())
                && this.conn.phase.load(Ordering::Relaxed) == BODY
            {
                this.conn.enter(HANDLED, this.reg.now());
            }
            return Poll::Ready(f.map(|r| r.map_err(BoxError::from)));
        }
        if this.timer.as_mut().poll(cx).is_ready() {
            this.timed_out.store(true, Ordering::Relaxed);
            return Poll::Ready(Some(
                Err("the request's body did not arrive in time".into()),
            ));
        }
        Poll::Pending
    }
    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }
    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
}

/// An answer's body that marks its connection waiting again once it is sent (or
/// dropped).
struct Answer {
    inner: Body,
    conn: Arc<Conn>,
    reg: Arc<Registry>,
}

impl Drop for Answer {
    fn drop(&mut self) {
        self.conn.first_byte.store(0, Ordering::Relaxed);
        self.conn
            .waiting_since
            .store(self.reg.now(), Ordering::Relaxed);
        self.conn.served.store(true, Ordering::Relaxed);
        self.conn.in_flight.store(false, Ordering::Relaxed);
    }
}

impl http_body::Body for Answer {
    type Data = axum::body::Bytes;
    type Error = axum::Error;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<http_body::Frame<Self::Data>, Self::Error>>> {
        Pin::new(&mut self.get_mut().inner).poll_frame(cx)
    }
    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }
    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
}

/// The answer to a request whose body came too slowly: the API's one error shape
/// ([`crate::api::ApiError`]), and the connection closed.
fn body_timeout_answer(limit: Duration) -> Response<Body> {
    use axum::response::IntoResponse;
    let mut r = crate::api::ApiError::new(
        StatusCode::REQUEST_TIMEOUT,
        "timeout",
        format!(
            "the request's body did not arrive within {} s: nothing of it was stored; send \
             it again, faster or in smaller parts",
            limit.as_secs_f64()
        ),
    )
    .into_response();
    r.headers_mut()
        .insert(header::CONNECTION, HeaderValue::from_static("close"));
    r
}

/// Serves `router` on `listener` until `stop` completes, then stops within the
/// deadline; `on_stop` runs once the stop is asked (before the connections close).
pub async fn serve(
    listener: TcpListener,
    router: axum::Router,
    limits: Limits,
    gauge: Arc<Connections>,
    stop: impl Future<Output = ()>,
    on_stop: impl FnOnce(),
) {
    let cap = connection_cap(limits.max_connections, raise_open_file_limit());
    gauge.cap.store(cap, Ordering::Relaxed);
    let reg = Arc::new(Registry {
        start: Instant::now(),
        conns: Mutex::new(HashMap::new()),
        gauge,
        limits: limits.clone(),
    });
    let (closing_tx, closing_rx) = tokio::sync::watch::channel(false);
    let sweeper = {
        let reg = reg.clone();
        let tick = (limits.header_timeout.min(limits.idle_timeout) / 8)
            .clamp(Duration::from_millis(10), Duration::from_millis(250));
        tokio::spawn(async move {
            let mut t = tokio::time::interval(tick);
            t.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            loop {
                t.tick().await;
                reg.sweep();
            }
        })
    };
    let mut tasks = tokio::task::JoinSet::new();
    let mut next_id: u64 = 0;
    let mut last_warned: Option<Instant> = None;
    tokio::pin!(stop);
    loop {
        tokio::select! {
            biased;
            () = &mut stop => break,
            Some(_) = tasks.join_next(), if !tasks.is_empty() => {}
            // Past the cap by as many being closed as it allows, no accept until one is
            // gone (the kernel's queue holds the new ones meanwhile).
            r = listener.accept(), if reg.gauge.open() < cap + CLOSING_AT_MOST => match r {
                Ok((stream, _)) => {
                    if reg.gauge.open() >= cap && !reg.evict_oldest() {
                        // Every open connection is being closed already: this one waits
                        // for none of them.
                        drop(stream);
                        continue;
                    }
                    next_id += 1;
                    // Counted here, not in its task: tasks not yet run must count
                    // against the cap too.
                    let conn = reg.add(next_id);
                    tasks.spawn(connection(
                        next_id,
                        conn,
                        stream,
                        router.clone(),
                        reg.clone(),
                        closing_rx.clone(),
                    ));
                }
                Err(e) => {
                    // EMFILE, ENFILE: out of files, which the waiting connection that
                    // waited longest gives back.
                    let out_of_files = matches!(e.raw_os_error(), Some(23 | 24));
                    if last_warned.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
                        tracing::warn!(out_of_files, "accept error: {e}; trying again in 50 ms");
                        last_warned = Some(Instant::now());
                    }
                    if out_of_files {
                        reg.evict_oldest();
                    }
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            }
        }
    }
    drop(listener);
    tracing::info!(
        deadline_s = limits.shutdown_deadline.as_secs_f64(),
        "shutting down: finishing the requests in flight"
    );
    on_stop();
    closing_tx.send_replace(true);
    reg.close_waiting();
    let finished = tokio::time::timeout(limits.shutdown_deadline, async {
        while tasks.join_next().await.is_some() {}
    })
    .await;
    if finished.is_err() {
        tracing::warn!(
            open = reg.gauge.open(),
            "the shutdown deadline passed: dropping the connections left"
        );
        reg.close_all();
        let _ = tokio::time::timeout(Duration::from_millis(200), async {
            while tasks.join_next().await.is_some() {}
        })
        .await;
        tasks.abort_all();
    }
    sweeper.abort();
}

/// One connection, until it ends, is closed (timeout, eviction, stop) or its stop
/// comes.
async fn connection(
    id: u64,
    conn: Arc<Conn>,
    stream: TcpStream,
    router: axum::Router,
    reg: Arc<Registry>,
    mut closing: tokio::sync::watch::Receiver<bool>,
) {
    let _ = stream.set_nodelay(true);
    let inner = TowerToHyperService::new(router);
    let body_timeout = reg.limits.body_timeout;
    let (svc_conn, svc_reg) = (conn.clone(), reg.clone());
    let svc = hyper::service::service_fn(move |req: Request<Incoming>| {
        let (conn, reg, inner) = (svc_conn.clone(), svc_reg.clone(), inner.clone());
        async move {
            let (parts, body) = req.into_parts();
            let phase = if http_body::Body::is_end_stream(&body) {
                HANDLED
            } else {
                BODY
            };
            conn.enter(phase, reg.now());
            conn.in_flight.store(true, Ordering::Relaxed);
            let timed_out = Arc::new(AtomicBool::new(false));
            let body = Body::new(TimedBody {
                inner: body,
                conn: conn.clone(),
                reg: reg.clone(),
                timer: Box::pin(tokio::time::sleep(body_timeout)),
                timed_out: timed_out.clone(),
            });
            let r = hyper::service::Service::call(&inner, Request::from_parts(parts, body)).await;
            let r = match r {
                Ok(r) if timed_out.load(Ordering::Relaxed) => {
                    // The router's log line gave the status it answered first.
                    tracing::info!(
                        status = 408,
                        limit_s = body_timeout.as_secs_f64(),
                        "a request's body came too slowly: answered 408 instead"
                    );
                    drop(r);
                    body_timeout_answer(body_timeout)
                }
                Ok(r) => r,
                Err(e) => match e {},
            };
            let (parts, body) = r.into_parts();
            conn.enter(ANSWERING, reg.now());
            Ok::<_, std::convert::Infallible>(Response::from_parts(
                parts,
                Answer {
                    inner: body,
                    conn,
                    reg,
                },
            ))
        }
    });
    let io = TokioIo::new(Tracked {
        io: stream,
        conn: conn.clone(),
        reg: reg.clone(),
    });
    let mut b = hyper::server::conn::http1::Builder::new();
    b.max_buf_size(MAX_HEAD_BYTES)
        .max_header_size(MAX_HEAD_BYTES)
        .max_headers(MAX_HEADERS)
        .keep_alive(true);
    let http = b.serve_connection(io, svc);
    tokio::pin!(http);
    let mut stopping = *closing.borrow();
    if stopping {
        http.as_mut().graceful_shutdown();
    }
    loop {
        tokio::select! {
            _ = http.as_mut() => break,
            () = conn.close.notified() => break,
            r = closing.changed(), if !stopping => {
                stopping = true;
                if r.is_ok() {
                    http.as_mut().graceful_shutdown();
                }
            }
        }
    }
    reg.remove(id);
}

//! Starting a station on a free loopback port in a temporary folder, and the data of a
//! small field whose answers are known.

use senloc_station::{Station, StationOptions};
use std::net::SocketAddr;

/// A running station and its folder.
pub(crate) struct Running {
    pub(crate) station: Option<Station>,
    pub(crate) dir: Option<tempfile::TempDir>,
    pub(crate) addr: SocketAddr,
}

impl Running {
    /// Stops the station gracefully; its folder stays until the value returned goes.
    pub(crate) fn stop(mut self) -> tempfile::TempDir {
        if let Some(s) = self.station.take() {
            s.shutdown();
            s.wait().expect("a clean stop");
        }
        self.dir.take().expect("the folder")
    }
    pub(crate) fn db(&self) -> std::path::PathBuf {
        self.dir
            .as_ref()
            .expect("the folder")
            .path()
            .join("station.sqlite")
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if let Some(s) = self.station.take() {
            s.shutdown();
            let _ = s.wait();
        }
    }
}

/// Starts a station; `f` adjusts the options.
pub(crate) fn start(f: impl FnOnce(&mut StationOptions)) -> Running {
    let dir = tempfile::tempdir().unwrap();
    let mut o = StationOptions {
        db: dir.path().join("station.sqlite"),
        listen: "127.0.0.1:0".parse().unwrap(),
        ..StationOptions::new()
    };
    f(&mut o);
    let station = Station::start(&o).expect("the station starts");
    let addr = station.addr();
    Running {
        station: Some(station),
        dir: Some(dir),
        addr,
    }
}

/// A straight track, (-2000, 0) to (2000, 0) at 50 m/s and 200 m up, one fix a second,
/// times from -40 s to 40 s: (t, x, y, z).
pub(crate) fn track() -> Vec<(f64, f64, f64, f64)> {
    (-40..=40)
        .map(|i| (f64::from(i), 50.0 * f64::from(i), 0.0, 200.0))
        .collect()
}

/// Three sensors' reports on that track, one every 2 s, with a bias of 2 degrees and a
/// small deterministic noise: (sensor, time, bearing degrees).
pub(crate) fn reports() -> Vec<(String, f64, f64)> {
    let sensors = [
        ("A", 500.0, 300.0),
        ("B", -300.0, -600.0),
        ("C", 1000.0, 800.0),
    ];
    let mut out = Vec::new();
    for k in 0..39 {
        let t = -38.0 + 2.0 * f64::from(k);
        for (j, (id, sx, sy)) in sensors.iter().enumerate() {
            let (x, y) = (50.0 * t, 0.0);
            let b = (x - sx).atan2(y - sy).to_degrees()
                + 2.0
                + 0.05 * (7.3 * f64::from(k) + f64::from(j as u32)).sin();
            out.push(((*id).to_string(), t, b));
        }
    }
    out
}

/// The track as the JSON `POST /v1/tracks` takes.
pub(crate) fn track_json(points: &[(f64, f64, f64, f64)]) -> serde_json::Value {
    serde_json::json!({
        "target": "T1",
        "points": points.iter().map(|(t, x, y, z)| serde_json::json!({"time": t, "x": x, "y": y, "z": z})).collect::<Vec<_>>(),
    })
}

/// Reports as the JSON `POST /v1/reports` takes.
pub(crate) fn reports_json(rows: &[(String, f64, f64)]) -> serde_json::Value {
    serde_json::json!({
        "reports": rows.iter().map(|(s, t, b)| serde_json::json!({"sensor": s, "target": "T1", "time": t, "bearing": b})).collect::<Vec<_>>(),
    })
}

/// Waits (bounded) until `ok` holds of `GET /v1/sensors`; returns the document.
pub(crate) fn wait_for(
    addr: SocketAddr,
    ok: impl Fn(&serde_json::Value) -> bool,
) -> serde_json::Value {
    let mut last = serde_json::Value::Null;
    for _ in 0..400 {
        let d = crate::http::get(addr, "/v1/sensors").json();
        if ok(&d) {
            return d;
        }
        last = d;
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
    panic!("the station did not reach the state asked for: {last:#}");
}

/// The number of located sensors in a sensors document.
pub(crate) fn n_located(d: &serde_json::Value) -> usize {
    d["sensors"].as_array().map_or(0, Vec::len)
}

/// A station served in memory: the router it serves, sent each request through tower's
/// `oneshot`, with no socket (the tests of answers; those of the server keep one).
pub(crate) struct InMemory {
    engine: Option<senloc_station::Engine>,
    rt: tokio::runtime::Runtime,
    dir: Option<tempfile::TempDir>,
}

/// Starts a station in memory; `f` adjusts the options (`listen` is not used).
pub(crate) fn in_memory(f: impl FnOnce(&mut StationOptions)) -> InMemory {
    in_memory_in(tempfile::tempdir().unwrap(), f)
}

/// [`in_memory`] on the database a stopped one left in `dir` (a restart).
pub(crate) fn in_memory_in(
    dir: tempfile::TempDir,
    f: impl FnOnce(&mut StationOptions),
) -> InMemory {
    let mut o = StationOptions {
        db: dir.path().join("station.sqlite"),
        ..StationOptions::new()
    };
    f(&mut o);
    let engine = senloc_station::Engine::start(&o).expect("the station starts");
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    InMemory {
        engine: Some(engine),
        rt,
        dir: Some(dir),
    }
}

impl InMemory {
    /// Sends one request to the router and reads the whole answer.
    pub(crate) fn request(
        &self,
        method: &str,
        path: &str,
        headers: &[(&str, &str)],
        body: &[u8],
    ) -> crate::http::Resp {
        use tower::ServiceExt;
        let mut req = axum::http::Request::builder().method(method).uri(path);
        for (k, v) in headers {
            req = req.header(*k, *v);
        }
        let req = req
            .body(axum::body::Body::from(body.to_vec()))
            .expect("a request");
        let router = self.engine.as_ref().expect("the engine").router();
        let (method, path) = (method.to_string(), path.to_string());
        self.rt.block_on(async move {
            let r = router.oneshot(req).await.expect("the router answers");
            let status = r.status().as_u16();
            let headers: String = r
                .headers()
                .iter()
                .map(|(k, v)| format!("{k}: {}\r\n", v.to_str().unwrap_or("")))
                .collect();
            let body = axum::body::to_bytes(r.into_body(), usize::MAX)
                .await
                .expect("the body")
                .to_vec();
            // Every answer a suite receives is held to the OpenAPI document.
            crate::openapi::check(&method, &path, status, &headers, &body);
            crate::http::Resp {
                status,
                headers,
                body,
            }
        })
    }

    /// The status and headers of a request, its body left unread (an event stream's
    /// never ends).
    pub(crate) fn head(&self, method: &str, path: &str, headers: &[(&str, &str)]) -> u16 {
        use tower::ServiceExt;
        let mut req = axum::http::Request::builder().method(method).uri(path);
        for (k, v) in headers {
            req = req.header(*k, *v);
        }
        let req = req.body(axum::body::Body::empty()).expect("a request");
        let router = self.engine.as_ref().expect("the engine").router();
        let status = self.rt.block_on(async move {
            router
                .oneshot(req)
                .await
                .expect("the router answers")
                .status()
                .as_u16()
        });
        crate::openapi::check_status(method, path, status);
        status
    }

    /// POSTs JSON.
    pub(crate) fn post_json(&self, path: &str, body: &serde_json::Value) -> crate::http::Resp {
        self.request(
            "POST",
            path,
            &[("Content-Type", "application/json")],
            body.to_string().as_bytes(),
        )
    }

    /// GETs a path.
    pub(crate) fn get(&self, path: &str) -> crate::http::Resp {
        self.request("GET", path, &[], b"")
    }

    /// Waits (bounded) until `ok` holds of `GET /v1/sensors`; returns the document.
    pub(crate) fn wait_for(&self, ok: impl Fn(&serde_json::Value) -> bool) -> serde_json::Value {
        let mut last = serde_json::Value::Null;
        for _ in 0..400 {
            let d = self.get("/v1/sensors").json();
            if ok(&d) {
                return d;
            }
            last = d;
            std::thread::sleep(std::time::Duration::from_millis(25));
        }
        panic!("the station did not reach the state asked for: {last:#}");
    }

    /// The database file.
    pub(crate) fn db(&self) -> std::path::PathBuf {
        self.dir
            .as_ref()
            .expect("the folder")
            .path()
            .join("station.sqlite")
    }

    /// Stops the station (every write committed); its folder stays until the value
    /// returned goes.
    pub(crate) fn stop(mut self) -> tempfile::TempDir {
        if let Some(e) = self.engine.take() {
            e.stop();
        }
        self.dir.take().expect("the folder")
    }
}

//! Access: with a token, writes need it, and reads too unless reads are public (the map
//! page and the event stream included); the health check is always open. Through the
//! router in memory: the rules are the router's, not the socket's.

use crate::common::{InMemory, in_memory};

const T: &str = "s3cret-token";

fn status(st: &InMemory, method: &str, path: &str, token: Option<&str>) -> u16 {
    let auth = token.map(|t| format!("Bearer {t}"));
    let mut h: Vec<(&str, &str)> = vec![("Content-Type", "application/json")];
    if let Some(a) = &auth {
        h.push(("Authorization", a.as_str()));
    }
    // The event stream never ends: its status only.
    if path.starts_with("/v1/events") {
        return st.head(method, path, &h);
    }
    let body: &[u8] = if method == "GET" {
        b""
    } else {
        b"{\"reports\": []}"
    };
    st.request(method, path, &h, body).status
}

#[test]
fn a_token_guards_writes_and_reads() {
    let st = in_memory(|o| o.token = Some(T.into()));
    let a = &st;
    for (m, p) in [
        ("POST", "/v1/reports"),
        ("GET", "/v1/sensors"),
        ("GET", "/v1/map"),
        ("GET", "/v1/events"),
        ("GET", "/v1/openapi.json"),
    ] {
        assert_eq!(status(a, m, p, None), 401, "{m} {p} without a token");
        assert_eq!(
            status(a, m, p, Some("wrong")),
            401,
            "{m} {p} with a wrong token"
        );
        assert_eq!(
            status(a, m, p, Some(&T[..T.len() - 1])),
            401,
            "{m} {p} with a prefix"
        );
        assert_eq!(status(a, m, p, Some(T)), 200, "{m} {p} with the token");
    }
    // The page and its files hold no data: open, so the page can ask for the token.
    for p in [
        "/",
        "/favicon.ico",
        "/assets/leaflet.js",
        "/assets/leaflet.css",
    ] {
        assert_eq!(status(a, "GET", p, None), 200, "{p} without a token");
    }
    // Only reads: a write to them still needs the token.
    assert_eq!(status(a, "POST", "/", None), 401);
    // The event stream and the data take it in the query too (a browser's links).
    assert_eq!(status(a, "GET", &format!("/v1/map?token={T}"), None), 200);
    assert_eq!(
        status(a, "GET", &format!("/v1/events?token={T}"), None),
        200
    );
    assert_eq!(status(a, "GET", "/v1/events?token=nope", None), 401);
    assert_eq!(status(a, "GET", "/healthz", None), 200);
    let r = st.get("/v1/sensors");
    assert_eq!(r.json()["code"], "unauthorized");
    assert!(
        r.headers
            .to_ascii_lowercase()
            .contains("www-authenticate: bearer")
    );
    st.stop();
}

#[test]
fn public_reads_leave_writes_guarded() {
    let st = in_memory(|o| {
        o.token = Some(T.into());
        o.public_read = true;
    });
    let a = &st;
    assert_eq!(status(a, "GET", "/v1/sensors", None), 200);
    assert_eq!(status(a, "GET", "/", None), 200);
    assert_eq!(status(a, "GET", "/v1/events", None), 200);
    assert_eq!(status(a, "POST", "/v1/reports", None), 401);
    assert_eq!(status(a, "PUT", "/v1/config", None), 401);
    assert_eq!(status(a, "POST", "/v1/reports", Some(T)), 200);
    st.stop();
}

#[test]
fn without_a_token_everything_is_open() {
    let st = in_memory(|_| {});
    assert_eq!(status(&st, "POST", "/v1/reports", None), 200);
    assert_eq!(status(&st, "GET", "/", None), 200);
    st.stop();
}

#[test]
fn the_comparison_is_exact() {
    use senloc_station::auth::constant_time_eq as eq;
    assert!(eq(b"abc", b"abc"));
    assert!(!eq(b"abc", b"abd"));
    assert!(!eq(b"abc", b"ab"));
    assert!(!eq(b"", b"a"));
    assert!(eq(b"", b""));
}

#[test]
fn the_page_asks_for_the_token_in_a_form_kept_for_the_tab() {
    // What the browser meets on a token station: a form, not 401 JSON (the e2e fills it).
    let page = senloc_station::map::PAGE;
    assert!(page.contains("<form id=\"login\""));
    assert!(page.contains("sessionStorage.setItem(\"senloc-token\""));
}

//! The OpenAPI document against what the station does: every answer the suites receive (the
//! request helpers of `common` and `http` call [`check`], the raw sockets of `network`
//! [`check_raw`]; the checker is `senloc_testkit::oas`'s, the one the CLI's suites use on
//! the binary's answers) is held to the document's
//! operation for its path and method, its status listed there and its JSON body valid
//! against that status's schema; and the document itself valid against the OpenAPI 3.1
//! schema (vendored in `oas/`, see its README).

use std::sync::{Arc, OnceLock};

use senloc_testkit::oas::Document;
use serde_json::{Value, json};
use utoipa::OpenApi;

/// The document, as the station serves it, with the checker of `senloc_testkit::oas` (the
/// one the CLI's suites use too).
fn document() -> &'static Document {
    static DOC: OnceLock<Document> = OnceLock::new();
    DOC.get_or_init(|| {
        Document::new(
            serde_json::to_value(senloc_station::api::ApiDoc::openapi()).expect("the document"),
        )
    })
}

fn doc() -> &'static Value {
    document().value()
}

fn validator(schema: &Value) -> Arc<jsonschema::Validator> {
    document().validator(schema)
}

/// Holds one answer to the document ([`Document::check`]).
pub(crate) fn check(method: &str, path: &str, status: u16, headers: &str, body: &[u8]) {
    document().check(method, path, status, headers, body);
}

/// [`check`] of an answer whose body was left unread (an event stream's): its status only.
pub(crate) fn check_status(method: &str, path: &str, status: u16) {
    document().check_status(method, path, status);
}

/// [`check`] of an answer's bytes as read off a raw socket (`None`: no whole head came).
pub(crate) fn check_raw(
    method: &str,
    path: &str,
    raw: &[u8],
) -> Option<senloc_testkit::oas::Answer> {
    document().check_raw(method, path, raw)
}

#[test]
fn the_document_is_valid_openapi_3_1() {
    let text = include_str!("oas/schema-3.1.json");
    let schema: Value = serde_json::from_str(text).unwrap();
    let v = jsonschema::options()
        .with_draft(jsonschema::Draft::Draft202012)
        .build(&schema)
        .expect("the OAS 3.1 schema compiles offline");
    let errors: Vec<String> = v
        .iter_errors(doc())
        .map(|e| format!("{} at {}", e, e.instance_path()))
        .collect();
    assert!(errors.is_empty(), "{errors:#?}");
    assert!(doc()["openapi"].as_str().unwrap().starts_with("3.1"));
    // The validator refuses what is not OpenAPI (it checks something).
    let mut broken = doc().clone();
    broken["paths"]["/v1/reports"]["post"]["responses"] = json!("none");
    assert!(!v.is_valid(&broken));
    // And every schema of the document compiles as JSON Schema 2020-12.
    for (name, _) in doc()["components"]["schemas"].as_object().unwrap() {
        validator(&json!({ "$ref": format!("#/components/schemas/{name}") }));
    }
}

/// The checker refuses an answer the document does not describe: it would pass anything
/// otherwise.
#[test]
fn the_checker_refuses_what_the_document_does_not_say() {
    let refused = |method: &'static str, path: &'static str, status, headers, body: &[u8]| {
        let body = body.to_vec();
        std::panic::catch_unwind(move || check(method, path, status, headers, &body)).is_err()
    };
    let json = "content-type: application/json\r\n";
    assert!(!refused(
        "POST",
        "/v1/reports",
        200,
        json,
        br#"{"received":1,"new":1,"duplicate":0}"#
    ));
    assert!(refused(
        "POST",
        "/v1/reports",
        200,
        json,
        br#"{"received":"one"}"#
    ));
    assert!(refused("POST", "/v1/reports", 418, json, b"{}"));
    assert!(refused(
        "GET",
        "/v1/sensors/A",
        404,
        json,
        br#"{"error":"x","code":"not_a_code"}"#
    ));
    assert!(!refused(
        "GET",
        "/v1/sensors/A",
        404,
        json,
        br#"{"error":"x","code":"not_found"}"#
    ));
    assert!(refused("GET", "/v1/nothing", 404, "", b"not json"));
    assert!(refused("GET", "/v1/nothing", 200, json, b"{}"));
}

#[test]
fn time_is_a_number_or_rfc_3339_text() {
    let t = &doc()["components"]["schemas"]["TimeIn"];
    let kinds: Vec<&str> = t["oneOf"]
        .as_array()
        .expect("oneOf")
        .iter()
        .map(|k| k["type"].as_str().unwrap())
        .collect();
    assert_eq!(kinds, ["number", "string"]);
    assert_eq!(t["oneOf"][1]["format"], "date-time");
    let v = validator(&json!({"$ref": "#/components/schemas/ReportIn"}));
    assert!(v.is_valid(&json!({"sensor": "A", "time": 1.5, "bearing": 3})));
    assert!(v.is_valid(&json!({"sensor": "A", "time": "2024-05-01T00:00:00Z", "bearing": 3})));
    assert!(!v.is_valid(&json!({"sensor": "A", "time": {"s": 1}, "bearing": 3})));
}

#[test]
fn every_guarded_route_has_the_bearer_scheme_and_401() {
    let d = doc();
    assert_eq!(
        d["components"]["securitySchemes"]["bearer"]["scheme"]
            .as_str()
            .map(str::to_ascii_lowercase),
        Some("bearer".into())
    );
    for (path, item) in d["paths"].as_object().unwrap() {
        for (method, op) in item.as_object().unwrap() {
            // The health check, and the page and its files (they hold no data: the page
            // asks for the token itself).
            if ["/healthz", "/", "/favicon.ico", "/assets/{name}"].contains(&path.as_str()) {
                assert!(op["responses"].get("401").is_none());
                continue;
            }
            let schemes: Vec<&str> = op["security"]
                .as_array()
                .unwrap_or_else(|| panic!("{method} {path}: no security"))
                .iter()
                .flat_map(|s| s.as_object().unwrap().keys().map(String::as_str))
                .collect();
            assert!(schemes.contains(&"bearer"), "{method} {path}");
            assert!(
                op["responses"].get("401").is_some(),
                "{method} {path} has no 401"
            );
        }
    }
    // The track upload takes JSON and the three kinds of file.
    let content = &d["paths"]["/v1/tracks"]["post"]["requestBody"]["content"];
    for t in [
        "application/json",
        "application/gpx+xml",
        "application/vnd.nmea.0183",
        "text/csv",
    ] {
        assert!(content.get(t).is_some(), "{t}");
    }
    // 409, 413 and 503 where they happen.
    for (path, method, statuses) in [
        ("/v1/reports", "post", &["409", "413", "503"][..]),
        ("/v1/tracks", "post", &["409", "413", "503"]),
        ("/v1/config", "put", &["413", "503"]),
        ("/v1/sensors.geojson", "get", &["409"]),
    ] {
        for s in statuses {
            assert!(
                d["paths"][path][method]["responses"].get(*s).is_some(),
                "{method} {path} {s}"
            );
        }
    }
}

/// Every error code the station's source sends (a literal after a status, or set as an
/// answer's code) is one of the document's `ErrorCode`s, and each of those is sent.
#[test]
fn every_error_code_sent_is_in_the_document() {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut sent = std::collections::BTreeSet::new();
    for e in std::fs::read_dir(&src).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "rs") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        // `StatusCode::NAME, "code"` (a constructor's arguments) and `StatusCode::NAME =>
        // "code"` (a match).
        for (i, _) in text.match_indices("StatusCode::") {
            let rest = &text[i + "StatusCode::".len()..];
            let rest = rest.trim_start_matches(|c: char| c.is_ascii_uppercase() || c == '_');
            let rest = rest.trim_start();
            let rest = rest
                .strip_prefix(',')
                .or_else(|| rest.strip_prefix("=>"))
                .map(str::trim_start);
            if let Some(lit) = rest.and_then(|r| r.strip_prefix('"')) {
                sent.insert(lit.split('"').next().unwrap().to_string());
            }
        }
        // `.code = "code"` and a JSON body built in place (`"code": "code"`).
        for pat in [".code = \"", "\"code\": \""] {
            for (i, _) in text.match_indices(pat) {
                let lit = &text[i + pat.len()..];
                sent.insert(lit.split('"').next().unwrap().to_string());
            }
        }
    }
    let listed: std::collections::BTreeSet<String> =
        doc()["components"]["schemas"]["ErrorCode"]["enum"]
            .as_array()
            .expect("ErrorCode is an enum")
            .iter()
            .map(|c| c.as_str().unwrap().to_string())
            .collect();
    assert!(sent.len() >= 10, "the scan found too few codes: {sent:?}");
    let missing: Vec<&String> = sent.difference(&listed).collect();
    assert!(missing.is_empty(), "sent but not in ErrorCode: {missing:?}");
    let unsent: Vec<&String> = listed.difference(&sent).collect();
    assert!(unsent.is_empty(), "in ErrorCode but never sent: {unsent:?}");
    // The code's field names the enum.
    assert_eq!(
        doc()["components"]["schemas"]["ErrorBody"]["properties"]["code"]["$ref"],
        "#/components/schemas/ErrorCode"
    );
}

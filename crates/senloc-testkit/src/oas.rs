//! HTTP answers held to an OpenAPI 3.1 document (feature `oas`): the one checker every
//! suite that talks to the station uses, whether it goes through the router in memory, a
//! socket of its own or the `senloc` binary, so that each answer a suite receives is held to
//! the document by one rule.
//!
//! An answer must be one of its operation's statuses, in one of that status's media types,
//! a JSON body valid against its schema; a path or method the document lacks may only
//! answer an error, and that the document's `ErrorBody`.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use serde_json::{Value, json};

/// An OpenAPI document and the validators of its schemas, compiled once each.
pub struct Document {
    doc: Value,
    cache: Mutex<HashMap<String, Arc<jsonschema::Validator>>>,
}

/// One HTTP/1.1 answer read off a socket: status, header text, body (de-chunked).
#[derive(Debug, Clone)]
pub struct Answer {
    pub status: u16,
    pub headers: String,
    pub body: Vec<u8>,
}

impl Answer {
    /// Parses an answer's bytes as read off the socket: `None` where no whole answer came
    /// (a connection closed before its head ended, or before its body's stated length or
    /// last chunk). A chunked body is joined.
    pub fn parse(raw: &[u8]) -> Option<Answer> {
        let split = raw.windows(4).position(|w| w == b"\r\n\r\n")?;
        let headers = String::from_utf8_lossy(&raw[..split]).to_string();
        let status = headers.split_whitespace().nth(1)?.parse().ok()?;
        let rest = &raw[split + 4..];
        let body = if header(&headers, "transfer-encoding")
            .is_some_and(|v| v.eq_ignore_ascii_case("chunked"))
        {
            dechunk(rest)?
        } else {
            match header(&headers, "content-length") {
                // Only this answer's bytes: a kept connection may hold the next one's too.
                Some(n) => rest.get(..n.parse::<usize>().ok()?)?.to_vec(),
                None => rest.to_vec(),
            }
        };
        Some(Answer {
            status,
            headers,
            body,
        })
    }

    /// The body as JSON, or a panic that shows it.
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body).unwrap_or_else(|e| {
            panic!(
                "not JSON ({e}), status {}: {}",
                self.status,
                String::from_utf8_lossy(&self.body)
            )
        })
    }
}

/// A header's value in an answer's header text (the first of that name).
fn header<'a>(headers: &'a str, name: &str) -> Option<&'a str> {
    headers.lines().skip(1).find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.trim().eq_ignore_ascii_case(name).then(|| v.trim())
    })
}

/// A chunked body's data, joined; `None` before its last chunk came.
pub fn dechunk(mut b: &[u8]) -> Option<Vec<u8>> {
    let mut out = Vec::new();
    loop {
        let i = b.windows(2).position(|w| w == b"\r\n")?;
        let size = std::str::from_utf8(&b[..i]).ok()?;
        let size = size.split(';').next().unwrap_or("").trim();
        let n = usize::from_str_radix(size, 16).ok()?;
        if n == 0 {
            return Some(out);
        }
        out.extend_from_slice(b.get(i + 2..i + 2 + n)?);
        b = b.get(i + 4 + n..)?;
    }
}

impl Document {
    /// The document (an OpenAPI 3.1 document as JSON).
    pub fn new(doc: Value) -> Document {
        Document {
            doc,
            cache: Mutex::new(HashMap::new()),
        }
    }

    /// The document's JSON.
    pub fn value(&self) -> &Value {
        &self.doc
    }

    /// A validator of one schema of the document, its `$ref`s resolved to the document's
    /// components (the schema is wrapped in a root that holds them).
    pub fn validator(&self, schema: &Value) -> Arc<jsonschema::Validator> {
        let key = schema.to_string();
        if let Some(v) = self.lock().get(&key) {
            return v.clone();
        }
        let root = json!({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "components": self.doc["components"],
            "allOf": [schema],
        });
        let v = Arc::new(
            jsonschema::options()
                .with_draft(jsonschema::Draft::Draft202012)
                .build(&root)
                .unwrap_or_else(|e| panic!("the document's schema {schema} does not compile: {e}")),
        );
        self.lock().insert(key, v.clone());
        v
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<jsonschema::Validator>>> {
        // A panic in another test's check leaves the cache as it was: still usable.
        self.cache.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The document's path that `path` (no query) is an instance of: the path itself,
    /// else a template whose `{name}` segments take any one segment.
    pub fn template_of(&self, path: &str) -> Option<&str> {
        let paths = self.doc["paths"].as_object()?;
        if let Some((k, _)) = paths.get_key_value(path) {
            return Some(k.as_str());
        }
        let segs: Vec<&str> = path.split('/').collect();
        paths.keys().map(String::as_str).find(|t| {
            let ts: Vec<&str> = t.split('/').collect();
            ts.len() == segs.len()
                && ts
                    .iter()
                    .zip(&segs)
                    .all(|(t, s)| (t.starts_with('{') && t.ends_with('}')) || t == s)
        })
    }

    /// Holds one answer (status, header text, body) to `method path` to the document.
    pub fn check(&self, method: &str, path: &str, status: u16, headers: &str, body: &[u8]) {
        self.check_answer(method, path, status, Some((headers, body)));
    }

    /// [`Document::check`] of an answer whose body was left unread (an event stream's):
    /// its status only.
    pub fn check_status(&self, method: &str, path: &str, status: u16) {
        self.check_answer(method, path, status, None);
    }

    /// [`Document::check`] of an answer's bytes as read off a socket; the answer, or
    /// `None` where no whole head came (nothing to check).
    pub fn check_raw(&self, method: &str, path: &str, raw: &[u8]) -> Option<Answer> {
        let a = Answer::parse(raw)?;
        self.check(method, path, a.status, &a.headers, &a.body);
        Some(a)
    }

    fn valid(&self, schema: &Value, body: &Value, what: &str) {
        let v = self.validator(schema);
        let errors: Vec<String> = v
            .iter_errors(body)
            .map(|e| format!("{} at {}", e, e.instance_path()))
            .collect();
        assert!(
            errors.is_empty(),
            "{what}: the body is not what the OpenAPI document says: {errors:#?}\nbody: {body:#}"
        );
    }

    fn check_answer(&self, method: &str, path: &str, status: u16, read: Option<(&str, &[u8])>) {
        let path = path.split('?').next().unwrap_or(path);
        let what = format!("{method} {path} answered {status}");
        let method = match method.to_ascii_lowercase() {
            m if m == "head" => "get".to_string(),
            m => m,
        };
        let op = self
            .template_of(path)
            .and_then(|t| self.doc["paths"][t].get(&method));
        let Some((headers, body)) = read else {
            if let Some(op) = op {
                assert!(
                    op["responses"].get(status.to_string()).is_some(),
                    "{what}, a status its operation in the OpenAPI document lacks"
                );
            }
            return;
        };
        let json: Option<Value> = serde_json::from_slice(body).ok();
        let Some(op) = op else {
            assert!(status >= 400, "{what}, a path or method the document lacks");
            let body = json.unwrap_or_else(|| panic!("{what}: an error that is not JSON"));
            self.valid(
                &json!({"$ref": "#/components/schemas/ErrorBody"}),
                &body,
                &what,
            );
            return;
        };
        let answer = op["responses"].get(status.to_string()).unwrap_or_else(|| {
            panic!("{what}, a status its operation in the OpenAPI document lacks")
        });
        // An answer with no body read (an event stream's head) has nothing more to check.
        if body.is_empty() && method == "get" && status == 200 && json.is_none() {
            return;
        }
        let media = media_type(headers).unwrap_or_else(|| panic!("{what} with no Content-Type"));
        let content = answer["content"]
            .get(&media)
            .unwrap_or_else(|| panic!("{what} in {media}, which the document does not list there"));
        if media.ends_with("json") {
            let body = json.unwrap_or_else(|| panic!("{what}: {media} that is not JSON"));
            self.valid(&content["schema"], &body, &what);
        }
    }
}

/// The `Content-Type` of an answer's header text, without its parameters.
fn media_type(headers: &str) -> Option<String> {
    headers.lines().find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.trim().eq_ignore_ascii_case("content-type").then(|| {
            v.split(';')
                .next()
                .unwrap_or("")
                .trim()
                .to_ascii_lowercase()
        })
    })
}

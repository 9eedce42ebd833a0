//! The access rules: the one rule a token is held to wherever it comes from (a flag, a
//! file, a variable, [`crate::StationOptions`]), the token a request carries (the
//! `Authorization` header, scheme in any case, or `?token=`, percent-decoded), and the
//! middleware that asks for it.

use axum::extract::{Query, Request, State};
use axum::http::{Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::api::{ApiError, App};

/// Why a token was refused. The caller names where it came from (the rule does not know).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TokenError {
    /// Nothing at all: an empty token would be no token, an open station.
    #[error("the token is empty")]
    Empty,
    /// Only white space, which a request's header loses (it is trimmed): no request could
    /// pass.
    #[error("the token is blank (only white space)")]
    Blank,
    /// A character a request's header cannot carry as it is.
    #[error(
        "the token's character {position} is not printable ASCII (a header carries letters, \
         digits and punctuation; no spaces)"
    )]
    BadChar { position: usize },
}

/// The token a station takes from `text`: trimmed, then at least one character, each of
/// them printable ASCII other than a space (what an `Authorization` header carries as it
/// is, and what a client can type). A file's token is its first line, given here.
pub fn token_rule(text: &str) -> Result<String, TokenError> {
    if text.is_empty() {
        return Err(TokenError::Empty);
    }
    let t = text.trim();
    if t.is_empty() {
        return Err(TokenError::Blank);
    }
    if let Some(i) = t.chars().position(|c| !c.is_ascii_graphic()) {
        return Err(TokenError::BadChar { position: i + 1 });
    }
    Ok(t.to_string())
}

/// Byte strings equal, in time that depends on their lengths only.
pub fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    let mut diff = a.len() ^ b.len();
    for i in 0..a.len().max(b.len()) {
        let x = a.get(i).copied().unwrap_or(0);
        let y = b.get(i).copied().unwrap_or(0);
        diff |= usize::from(x ^ y);
    }
    diff == 0
}

#[derive(serde::Deserialize)]
struct TokenQuery {
    token: Option<String>,
}

/// The token a request carries: `Authorization: Bearer T` (the scheme's case is free, as
/// RFC 9110 says), or `?token=T`, percent-decoded (for the map page's links and
/// EventSource, which cannot set headers, and which encode it).
pub fn token_of(req: &Request) -> Option<String> {
    if let Some(h) = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
    {
        // Another scheme (a proxy's Basic) leaves the query to say.
        let bearer = h
            .trim_start()
            .split_once([' ', '\t'])
            .filter(|(scheme, _)| scheme.eq_ignore_ascii_case("bearer"));
        if let Some((_, rest)) = bearer {
            return Some(rest.trim().to_string());
        }
    }
    Query::<TokenQuery>::try_from_uri(req.uri())
        .ok()
        .and_then(|q| q.0.token)
}

/// Asks for the token where the station has one: every write, and every read unless
/// reads are public; the health check, the map page and its files are always open.
pub(crate) async fn auth(State(app): State<App>, req: Request, next: Next) -> Response {
    let Some(token) = app.token.as_deref() else {
        return next.run(req).await;
    };
    let write = !matches!(*req.method(), Method::GET | Method::HEAD);
    // The page and its files hold no data: a browser gets them without the token, and
    // the page asks for it (the data it then fetches needs it).
    let path = req.uri().path();
    let open = path == "/healthz"
        || (!write && (path == "/" || path == "/favicon.ico" || path.starts_with("/assets/")));
    if open || (!write && app.public_read) {
        return next.run(req).await;
    }
    match token_of(&req) {
        Some(t) if constant_time_eq(t.as_bytes(), token.as_bytes()) => next.run(req).await,
        _ => ApiError(
            StatusCode::UNAUTHORIZED,
            crate::model::ErrorBody {
                error: if write {
                    "this station takes writes with its token only: send Authorization: \
                     Bearer TOKEN"
                } else {
                    "this station's reads need its token: send Authorization: Bearer TOKEN, \
                     or ?token=TOKEN"
                }
                .into(),
                code: "unauthorized".into(),
                field: None,
                row: None,
                line: None,
            },
        )
        .into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rule_refuses_empty_blank_and_unsendable_tokens() {
        assert_eq!(token_rule(""), Err(TokenError::Empty));
        assert_eq!(token_rule("  \t "), Err(TokenError::Blank));
        assert_eq!(
            token_rule("ab cd"),
            Err(TokenError::BadChar { position: 3 })
        );
        assert_eq!(token_rule("é"), Err(TokenError::BadChar { position: 1 }));
        assert_eq!(token_rule(" a+b/c= \n").as_deref(), Ok("a+b/c="));
    }
}

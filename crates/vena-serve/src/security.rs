//! Who may talk to the console. On loopback without a token, requests must name a loopback
//! host (`Host`): a page of another site whose name resolves to 127.0.0.1 (DNS rebinding) is
//! refused. With a token, every request carries it (`Authorization: Bearer T`, the
//! `vena_token` cookie, or `?token=T` on the page's address, which sets the cookie and
//! redirects to the address without it), compared in constant time, else 401 (for the page, a
//! page that says what to do). Every request but GET and HEAD with an `Origin` must come from
//! the console's own origin, else 403: another site's page cannot start or stop a trial. No
//! answer may be framed by another page (clickjacking).

use std::net::SocketAddr;

use axum::extract::{Request, State};
use axum::http::{HeaderMap, HeaderValue, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use subtle::ConstantTimeEq;

/// The cookie that carries the token.
pub const TOKEN_COOKIE: &str = "vena_token";

/// The shortest token accepted.
pub const MIN_TOKEN_LEN: usize = 16;

/// Why an address and token were refused (the user's flags: bad input).
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum SecurityError {
    /// Off loopback without a token.
    #[error(
        "--addr {0} is not a loopback address: anyone on that network could start a trial; \
         give a token (--token-file, VENA_TOKEN or --token; at least {MIN_TOKEN_LEN} \
         characters), or bind 127.0.0.1"
    )]
    NeedsToken(SocketAddr),
    /// A token too short or with characters a cookie or URL cannot carry as they are.
    #[error(
        "the token (--token, --token-file or VENA_TOKEN) must be at least {MIN_TOKEN_LEN} \
         characters of A-Z, a-z, 0-9, '-', '_', '.', '~'"
    )]
    BadToken,
}

/// The checks of every request.
#[derive(Clone, Debug)]
pub struct Security {
    token: Option<String>,
}

impl Security {
    /// The checks for a server on `addr` with `token`: refused off loopback without one.
    pub fn new(addr: SocketAddr, token: Option<String>) -> Result<Security, SecurityError> {
        if let Some(t) = &token
            && (t.len() < MIN_TOKEN_LEN
                || !t
                    .bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b"-_.~".contains(&b)))
        {
            return Err(SecurityError::BadToken);
        }
        if token.is_none() && !addr.ip().is_loopback() {
            return Err(SecurityError::NeedsToken(addr));
        }
        Ok(Security { token })
    }

    /// The token every request must carry, if any.
    pub fn token(&self) -> Option<&str> {
        self.token.as_deref()
    }

    fn token_ok(&self, given: Option<&str>) -> bool {
        match (&self.token, given) {
            (None, _) => true,
            (Some(t), Some(g)) => bool::from(t.as_bytes().ct_eq(g.as_bytes())),
            (Some(_), None) => false,
        }
    }
}

/// The middleware: host, token, origin; and, on every answer, the headers that keep the page
/// out of another site's frame (CSP `frame-ancestors 'none'`, `X-Frame-Options: DENY`).
pub async fn guard(State(security): State<Security>, request: Request, next: Next) -> Response {
    let mut response = check(&security, request, next).await;
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static("frame-ancestors 'none'"),
    );
    headers.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    response
}

async fn check(security: &Security, request: Request, next: Next) -> Response {
    let headers = request.headers();
    let host = headers
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .unwrap_or("");
    if security.token.is_none() && !is_loopback_host(host) {
        return refuse(
            StatusCode::FORBIDDEN,
            "this console answers on a loopback host only",
        );
    }
    let from_query = query_token(request.uri().query());
    let given = bearer(headers).or_else(|| cookie(headers)).or(from_query);
    // The page (`GET /`) rather than the API or an asset: a person at a browser.
    let page = request.method() == Method::GET && request.uri().path() == "/";
    if !security.token_ok(given) {
        if page {
            return (
                StatusCode::UNAUTHORIZED,
                [
                    (header::CONTENT_TYPE, "text/html; charset=utf-8"),
                    (header::CACHE_CONTROL, "no-store"),
                ],
                NEEDS_TOKEN_HTML,
            )
                .into_response();
        }
        return refuse(StatusCode::UNAUTHORIZED, "a valid token is needed");
    }
    if !matches!(*request.method(), Method::GET | Method::HEAD)
        && let Some(origin) = headers.get(header::ORIGIN)
        && origin.to_str().ok() != Some(&format!("http://{host}"))
    {
        return refuse(StatusCode::FORBIDDEN, "cross-origin requests are refused");
    }
    let set_cookie = match (&security.token, from_query) {
        (Some(t), Some(_)) => HeaderValue::from_str(&format!(
            "{TOKEN_COOKIE}={t}; HttpOnly; SameSite=Strict; Path=/"
        ))
        .ok(),
        _ => None,
    };
    let mut response = match &set_cookie {
        // The page's address with the token: the cookie now carries it, and a redirect takes
        // it out of the address bar (and so out of the history and of a shared screen).
        Some(_) if page => (
            StatusCode::SEE_OTHER,
            [
                (header::LOCATION, without_token(request.uri())),
                (header::CACHE_CONTROL, "no-store".to_owned()),
            ],
        )
            .into_response(),
        _ => next.run(request).await,
    };
    if let Some(c) = set_cookie {
        response.headers_mut().insert(header::SET_COOKIE, c);
    }
    response
}

/// The page's answer to a browser without the token.
const NEEDS_TOKEN_HTML: &str = "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
<title>vena console: token needed</title></head><body style=\"font-family:sans-serif;max-width:40em;margin:3em auto\">\
<h1>This console needs its token</h1>\
<p>Open the address that <code>vena serve</code> printed when it started: it ends in \
<code>/?token=&hellip;</code>. The page then keeps the token in a cookie and takes it out of the address bar.</p>\
<p>The token is the one given to <code>vena serve</code> by <code>--token-file</code>, \
<code>VENA_TOKEN</code> or <code>--token</code>; ask whoever started the console for the address.</p>\
<p>Scripts send it as <code>Authorization: Bearer TOKEN</code>.</p></body></html>\n";

/// `uri`'s path and query with every `token=` pair taken out.
fn without_token(uri: &axum::http::Uri) -> String {
    let rest: Vec<&str> = uri
        .query()
        .unwrap_or("")
        .split('&')
        .filter(|kv| !kv.is_empty() && !kv.starts_with("token="))
        .collect();
    if rest.is_empty() {
        uri.path().to_owned()
    } else {
        format!("{}?{}", uri.path(), rest.join("&"))
    }
}

fn refuse(status: StatusCode, why: &str) -> Response {
    (
        status,
        axum::Json(crate::replies::ErrorReply { error: why }),
    )
        .into_response()
}

/// Whether a `Host` header names this machine's loopback: `localhost`, `127.x.y.z`, `[::1]`,
/// with any port.
pub fn is_loopback_host(host: &str) -> bool {
    let name = match host.strip_prefix('[') {
        Some(rest) => rest.split(']').next().unwrap_or(""),
        None => host.rsplit_once(':').map_or(host, |(n, _)| n),
    };
    name.eq_ignore_ascii_case("localhost")
        || name
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

fn bearer(headers: &HeaderMap) -> Option<&str> {
    headers
        .get(header::AUTHORIZATION)?
        .to_str()
        .ok()?
        .strip_prefix("Bearer ")
}

fn cookie(headers: &HeaderMap) -> Option<&str> {
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .find_map(|kv| kv.trim().strip_prefix(TOKEN_COOKIE)?.strip_prefix('='))
}

fn query_token(query: Option<&str>) -> Option<&str> {
    query?.split('&').find_map(|kv| kv.strip_prefix("token="))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests: a panic is a failure
mod tests {
    use super::*;

    #[test]
    fn off_loopback_needs_a_token() {
        let lan: SocketAddr = "192.168.1.5:8080".parse().unwrap();
        let lo: SocketAddr = "127.0.0.1:8080".parse().unwrap();
        assert_eq!(
            Security::new(lan, None).err(),
            Some(SecurityError::NeedsToken(lan))
        );
        assert!(Security::new(lan, Some("0123456789abcdef".into())).is_ok());
        assert!(Security::new(lo, None).is_ok());
        assert_eq!(
            Security::new(lo, Some("short".into())).err(),
            Some(SecurityError::BadToken)
        );
        assert_eq!(
            Security::new(lo, Some("0123456789abcdef;x".into())).err(),
            Some(SecurityError::BadToken)
        );
    }

    #[test]
    fn loopback_hosts() {
        for h in [
            "127.0.0.1:8080",
            "localhost:1",
            "[::1]:80",
            "LOCALHOST",
            "127.0.0.2",
        ] {
            assert!(is_loopback_host(h), "{h}");
        }
        for h in ["evil.example:8080", "192.168.1.5:8080", "", "[fe80::1]:80"] {
            assert!(!is_loopback_host(h), "{h}");
        }
    }

    #[test]
    fn tokens_from_cookie_and_query() {
        let mut h = HeaderMap::new();
        h.insert(
            header::COOKIE,
            HeaderValue::from_static("a=b; vena_token=xyz; c=d"),
        );
        assert_eq!(cookie(&h), Some("xyz"));
        assert_eq!(query_token(Some("x=1&token=abc")), Some("abc"));
        assert_eq!(query_token(Some("x=1")), None);
        let uri = |u: &str| u.parse::<axum::http::Uri>().unwrap();
        assert_eq!(without_token(&uri("/?token=abc")), "/");
        assert_eq!(without_token(&uri("/?a=1&token=abc&b=2")), "/?a=1&b=2");
    }
}

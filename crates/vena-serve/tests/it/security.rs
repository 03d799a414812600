//! Loopback hosts, the token (header, cookie, query), the Origin of POSTs.

use crate::harness::{Server, get, post, raw_status};

const TOKEN: &str = "0123456789abcdef-token";

#[test]
fn another_sites_page_cannot_start_a_trial() {
    let server = Server::start(None);
    let url = server.url("/api/runs");
    let evil = post(
        &url,
        r#"{"realtime":false}"#,
        &[("Origin", "http://evil.example")],
    );
    assert_eq!(evil.status, 403);
    let null = post(&url, r#"{"realtime":false}"#, &[("Origin", "null")]);
    assert_eq!(null.status, 403);
    assert_eq!(
        get(&server.url("/api/trials"), &[]).json()["trials"],
        serde_json::json!([])
    );
    let own = format!("http://{}", server.addr);
    let ok = post(&url, r#"{"realtime":false}"#, &[("Origin", &own)]);
    assert_eq!(ok.status, 201, "{}", ok.body);
}

#[test]
fn a_host_that_is_not_loopback_is_refused_without_a_token() {
    let server = Server::start(None);
    let head = |host: &str| {
        format!("GET /api/trials HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n")
    };
    // DNS rebinding: a name of another site resolving to 127.0.0.1.
    assert_eq!(raw_status(server.addr, &head("evil.example:8080")), 403);
    assert_eq!(
        raw_status(
            server.addr,
            &head(&format!("localhost:{}", server.addr.port()))
        ),
        200
    );
}

#[test]
fn with_a_token_every_request_needs_it() {
    let server = Server::start(Some(TOKEN));
    for path in ["/", "/assets/app.js", "/api/trials", "/api/status"] {
        assert_eq!(get(&server.url(path), &[]).status, 401, "{path}");
        let wrong = get(
            &server.url(path),
            &[("Authorization", "Bearer 0123456789abcdef-tokem")],
        );
        assert_eq!(wrong.status, 401, "{path}");
    }
    assert_eq!(post(&server.url("/api/runs"), "{}", &[]).status, 401);
    let bearer = format!("Bearer {TOKEN}");
    assert_eq!(
        get(&server.url("/api/trials"), &[("Authorization", &bearer)]).status,
        200
    );
    // The page's address carries it once; the cookie it sets carries it after.
    let page = get(&server.url(&format!("/?token={TOKEN}")), &[]);
    assert_eq!(page.status, 200);
    let cookie = page.header("set-cookie").unwrap();
    assert!(
        cookie.starts_with(&format!("vena_token={TOKEN};")),
        "{cookie}"
    );
    assert!(cookie.contains("HttpOnly") && cookie.contains("SameSite=Strict"));
    let jar = format!("vena_token={TOKEN}");
    assert_eq!(
        get(&server.url("/api/trials"), &[("Cookie", &jar)]).status,
        200
    );
    // Off loopback names are fine with a token (the token is the check).
    let head = format!(
        "GET /api/trials HTTP/1.1\r\nHost: console.lan\r\nAuthorization: {bearer}\r\nConnection: close\r\n\r\n"
    );
    assert_eq!(raw_status(server.addr, &head), 200);
}

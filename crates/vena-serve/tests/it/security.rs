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
    // The page's address carries it once: the cookie it sets carries it after, and a
    // redirect takes it out of the address bar (other parameters kept).
    let page = get(&server.url(&format!("/?token={TOKEN}")), &[]);
    assert_eq!(page.status, 303, "{}", page.body);
    assert_eq!(page.header("location"), Some("/"));
    let kept = get(&server.url(&format!("/?a=1&token={TOKEN}")), &[]);
    assert_eq!(kept.header("location"), Some("/?a=1"));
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
    let opened = get(&server.url("/"), &[("Cookie", &jar)]);
    assert_eq!(opened.status, 200);
    assert!(opened.body.contains("<script"), "the console's page");
    // Scripts may still put it in an API request's query: answered, not redirected.
    let script = get(&server.url(&format!("/api/trials?token={TOKEN}")), &[]);
    assert_eq!(script.status, 200, "{}", script.body);
    // Off loopback names are fine with a token (the token is the check).
    let head = format!(
        "GET /api/trials HTTP/1.1\r\nHost: console.lan\r\nAuthorization: {bearer}\r\nConnection: close\r\n\r\n"
    );
    assert_eq!(raw_status(server.addr, &head), 200);
}

#[test]
fn a_browser_without_the_token_gets_a_page_saying_what_to_do() {
    let server = Server::start(Some(TOKEN));
    let page = get(&server.url("/"), &[]);
    assert_eq!(page.status, 401);
    assert!(
        page.header("content-type")
            .unwrap()
            .starts_with("text/html"),
        "{:?}",
        page.headers
    );
    assert!(page.body.contains("needs its token"), "{}", page.body);
    assert!(page.body.contains("/?token="), "{}", page.body);
    assert!(!page.body.contains(TOKEN));
    // The API stays JSON.
    let api = get(&server.url("/api/status"), &[]);
    assert_eq!(api.status, 401);
    assert_eq!(api.json()["error"], "a valid token is needed");
}

#[test]
fn no_answer_may_be_framed_by_another_page() {
    let open = Server::start(None);
    let guarded = Server::start(Some(TOKEN));
    for reply in [
        get(&open.url("/"), &[]),
        get(&open.url("/api/trials"), &[]),
        get(&open.url("/api/trials/999"), &[]),
        get(&guarded.url("/"), &[]),
        get(&guarded.url(&format!("/?token={TOKEN}")), &[]),
    ] {
        assert_eq!(
            reply.header("content-security-policy"),
            Some("frame-ancestors 'none'"),
            "{:?}",
            reply.headers
        );
        assert_eq!(reply.header("x-frame-options"), Some("DENY"));
    }
}

#[test]
fn api_errors_are_json_and_name_no_internal_type() {
    let server = Server::start(None);
    let url = |p: &str| server.url(p);
    let error = |r: &crate::harness::Reply| -> String {
        assert!(
            r.header("content-type")
                .unwrap()
                .starts_with("application/json"),
            "{} {:?}",
            r.body,
            r.headers
        );
        r.json()["error"].as_str().unwrap().to_owned()
    };
    let abc = get(&url("/api/trials/abc"), &[]);
    assert_eq!(abc.status, 400);
    assert!(
        error(&abc).contains("'abc' is not a trial id"),
        "{}",
        abc.body
    );
    for path in ["/api/trials/abc/export.csv", "/api/runs/x/events"] {
        let r = get(&url(path), &[]);
        assert_eq!(r.status, 400, "{path}");
        assert!(error(&r).contains("not a trial id"), "{path}: {}", r.body);
    }
    let nowhere = get(&url("/api/nowhere"), &[]);
    assert_eq!(nowhere.status, 404);
    assert_eq!(error(&nowhere), "not found");
    let wrong_method = get(&url("/api/runs"), &[]);
    assert_eq!(wrong_method.status, 405);
    error(&wrong_method);
    for body in ["[1, 2]", "\"fast\"", "{\"pitch_deg\": \"high\"}", "{"] {
        let r = post(&url("/api/runs"), body, &[]);
        assert!(r.status == 400 || r.status == 422, "{body}: {}", r.status);
        let e = error(&r);
        for internal in ["struct", "RunOptions", "Option<", "f64", "i64"] {
            assert!(!e.contains(internal), "{body}: {e}");
        }
    }
    let text = post(&url("/api/runs"), "\"fast\"", &[]);
    assert!(
        error(&text).contains("expected a JSON object"),
        "{}",
        text.body
    );
}

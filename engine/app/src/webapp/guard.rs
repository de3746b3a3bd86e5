//! Who may talk to the app. A server on 127.0.0.1 is reachable from every page the user has
//! open, so every request passes two checks before a handler sees it:
//!
//! - **Host**: the request must name the server by an IP address or `localhost`. A page on
//!   another site that rebinds its own domain name to 127.0.0.1 (DNS rebinding) sends its own
//!   name, and is refused; an IP address cannot be rebound, so a tablet on the same network
//!   that opens `http://192.168.1.20:8642` still works.
//! - **Origin**, for every request that changes something (anything but GET and HEAD): a
//!   browser's `Sec-Fetch-Site` must say `same-origin` (or `none`: typed by the user), an
//!   `Origin` header must be this server's own, and the body must be declared JSON
//!   (`Content-Type: application/json`). A cross-site form or `fetch` can satisfy none of the
//!   three; the page and scripts (curl, tests) satisfy all of them.
//!
//! Refusals are 403 (415 for the content type) with the API's `{"error": ...}` body.

use axum::body::Body;
use axum::http::{HeaderMap, Method, Request, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

/// Why a request was refused: its status and the message of the JSON body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refusal {
    /// 403 or 415.
    pub status: StatusCode,
    /// What was wrong and what is expected.
    pub message: String,
}

fn forbidden(message: String) -> Refusal {
    Refusal { status: StatusCode::FORBIDDEN, message }
}

/// The host name of a `Host` header value or an origin's authority, without the port.
fn host_name(authority: &str) -> &str {
    if let Some(rest) = authority.strip_prefix('[') {
        // [v6]:port
        return rest.split(']').next().unwrap_or(rest);
    }
    authority.rsplit_once(':').map_or(
        authority,
        |(h, port)| {
            if port.chars().all(|c| c.is_ascii_digit()) { h } else { authority }
        },
    )
}

/// Whether `name` is a name DNS rebinding cannot take over: an IP address or `localhost`.
fn trusted_host_name(name: &str) -> bool {
    name.parse::<std::net::IpAddr>().is_ok() || name.eq_ignore_ascii_case("localhost")
}

/// Checks a request's method and headers against the rules above.
pub fn check(method: &Method, headers: &HeaderMap) -> Result<(), Refusal> {
    let text = |name: header::HeaderName| headers.get(&name).map(|v| v.to_str().unwrap_or("\u{fffd}").trim());
    let Some(host) = text(header::HOST) else {
        return Err(forbidden("the request has no Host header (expected the server's address)".into()));
    };
    if !trusted_host_name(host_name(host)) {
        return Err(forbidden(format!(
            "Host '{host}': this server answers only to an IP address or localhost \
             (open it as http://127.0.0.1:PORT; other names are refused against DNS rebinding)"
        )));
    }
    if matches!(*method, Method::GET | Method::HEAD) {
        return Ok(());
    }
    if let Some(site) = text(header::HeaderName::from_static("sec-fetch-site"))
        && !matches!(site, "same-origin" | "none")
    {
        return Err(forbidden(format!(
            "{method} from another site (Sec-Fetch-Site: {site}): only this server's own page may change the session"
        )));
    }
    if let Some(origin) = text(header::ORIGIN) {
        let own = origin.strip_prefix("http://").is_some_and(|authority| authority.eq_ignore_ascii_case(host));
        if !own {
            return Err(forbidden(format!(
                "{method} from origin '{origin}': only this server's own page (http://{host}) may change the session"
            )));
        }
    }
    let json = text(header::CONTENT_TYPE).is_some_and(|ct| {
        ct.split(';').next().is_some_and(|mime| mime.trim().eq_ignore_ascii_case("application/json"))
    });
    if !json {
        return Err(Refusal {
            status: StatusCode::UNSUPPORTED_MEDIA_TYPE,
            message: format!("{method}: expected `Content-Type: application/json` (every API request body is JSON)"),
        });
    }
    Ok(())
}

/// The middleware: answers a refusal itself, passes everything else on, and turns an error
/// answer that is not JSON (the framework's own, e.g. a body over the limit) into the API's
/// `{"error": ...}`, so every error a client sees has one shape.
pub(super) async fn layer(request: Request<Body>, next: Next) -> Response {
    if let Err(r) = check(request.method(), request.headers()) {
        return json_error(r.status, r.message);
    }
    let response = next.run(request).await;
    let status = response.status();
    let is_json = response
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|ct| ct.starts_with("application/json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return response;
    }
    // The framework's messages are a line of text.
    let text = axum::body::to_bytes(response.into_body(), 64 << 10).await.unwrap_or_default();
    let text = String::from_utf8_lossy(&text).trim().to_string();
    let message = if text.is_empty() { status.canonical_reason().unwrap_or("error").to_string() } else { text };
    json_error(status, message)
}

fn json_error(status: StatusCode, message: String) -> Response {
    (status, axum::Json(serde_json::json!({ "error": message }))).into_response()
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    fn headers(pairs: &[(&'static str, &str)]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for (k, v) in pairs {
            h.insert(*k, HeaderValue::from_str(v).unwrap());
        }
        h
    }

    const JSON: (&str, &str) = ("content-type", "application/json");

    #[test]
    fn hosts_are_ip_addresses_or_localhost() {
        for host in ["127.0.0.1:8642", "localhost:8642", "LOCALHOST", "[::1]:8642", "192.168.1.20:80", "10.0.0.2"] {
            assert_eq!(check(&Method::GET, &headers(&[("host", host)])), Ok(()), "{host}");
        }
        for host in ["evil.example:8642", "evil.example", "127.0.0.1.nip.io:8642", "localhost.evil.example"] {
            let r = check(&Method::GET, &headers(&[("host", host)])).unwrap_err();
            assert_eq!(r.status, StatusCode::FORBIDDEN);
            assert!(r.message.contains(&format!("Host '{host}'")), "{}", r.message);
        }
        assert!(check(&Method::GET, &HeaderMap::new()).unwrap_err().message.contains("no Host header"));
    }

    #[test]
    fn changes_come_only_from_the_servers_own_page_with_a_json_body() {
        let host = ("host", "127.0.0.1:8642");
        // The page (same origin), and a script that sends no browser headers.
        let page = [host, JSON, ("origin", "http://127.0.0.1:8642"), ("sec-fetch-site", "same-origin")];
        assert_eq!(check(&Method::POST, &headers(&page)), Ok(()));
        assert_eq!(
            check(&Method::POST, &headers(&[host, ("content-type", "application/json; charset=utf-8")])),
            Ok(())
        );

        for (extra, needle) in [
            (("origin", "http://evil.example"), "origin 'http://evil.example'"),
            (("origin", "null"), "origin 'null'"),
            (("origin", "http://127.0.0.1:9999"), "origin 'http://127.0.0.1:9999'"),
            (("origin", "https://127.0.0.1:8642"), "origin 'https://127.0.0.1:8642'"),
            (("sec-fetch-site", "cross-site"), "Sec-Fetch-Site: cross-site"),
            (("sec-fetch-site", "same-site"), "Sec-Fetch-Site: same-site"),
        ] {
            let r = check(&Method::POST, &headers(&[host, JSON, extra])).unwrap_err();
            assert_eq!(r.status, StatusCode::FORBIDDEN);
            assert!(r.message.contains(needle), "{}", r.message);
        }
        // A form post (the one kind of body another site can send without asking first).
        for ct in [None, Some("text/plain"), Some("application/x-www-form-urlencoded"), Some("multipart/form-data")] {
            let mut h = headers(&[host]);
            if let Some(ct) = ct {
                h.insert("content-type", HeaderValue::from_static(ct));
            }
            let r = check(&Method::POST, &h).unwrap_err();
            assert_eq!(r.status, StatusCode::UNSUPPORTED_MEDIA_TYPE, "{ct:?}");
            assert!(r.message.contains("application/json"));
        }
        // Reading stays open to the page and scripts; the browser keeps other sites from
        // reading the answers.
        assert_eq!(check(&Method::GET, &headers(&[host, ("sec-fetch-site", "cross-site")])), Ok(()));
    }
}

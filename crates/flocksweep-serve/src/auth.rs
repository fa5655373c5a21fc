//! Who is answered, checked on every request before any route sees it (pages, `/api/*`,
//! assets and the fallback alike), as Jupyter checks:
//!
//! - **the Host header** must name a loopback address (`localhost`, `*.localhost`,
//!   `127.0.0.1`, `[::1]`), the address bound, or a name given with `--allow-host`, so that a
//!   page of another site cannot reach the server through a name it points at 127.0.0.1 (DNS
//!   rebinding). A request without one is refused too (HTTP/1.1 requires it);
//! - **the token** drawn at start (or given with `--token`): a request carries it as
//!   `?token=`, as the cookie [`COOKIE`] (set on the answer to a request whose `?token=` is
//!   right), or as `Authorization: token TOKEN`. A page asked for with `?token=` is redirected
//!   to its URL without it, so the token does not stay in the address bar or the history.
//!   Tokens are compared in constant time.

use std::net::IpAddr;
use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::{HeaderMap, HeaderValue, Method, StatusCode, Uri, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Redirect, Response};
use subtle::ConstantTimeEq;

use crate::error::{ApiError, ServeError};

/// The cookie that carries the token after the first visit.
pub(crate) const COOKIE: &str = "flocksweep_token";

/// The query key and the `Authorization` scheme that carry the token.
const KEY: &str = "token";

/// Random bytes of a drawn token: 48 hex digits, as Jupyter's.
const TOKEN_BYTES: usize = 24;

/// The longest host name a refusal repeats (the rest is cut).
const SHOWN_HOST: usize = 100;

/// A new token: [`TOKEN_BYTES`] bytes from the operating system's generator, in hex.
pub fn new_token() -> Result<String, ServeError> {
    let mut bytes = [0u8; TOKEN_BYTES];
    getrandom::fill(&mut bytes).map_err(|e| {
        ServeError::Token(format!("cannot draw a token: {e}; give one with --token"))
    })?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// Refuses a token that is empty or that a URL or a cookie would have to encode.
pub(crate) fn check_token(token: &str) -> Result<(), ServeError> {
    if token.is_empty() {
        return Err(ServeError::Token(
            "--token is empty: give a token (say, 32 random hex digits), or --no-token to \
             serve without one"
                .into(),
        ));
    }
    if let Some(c) = token
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || "-._~".contains(*c)))
    {
        return Err(ServeError::Token(format!(
            "--token: {c:?} cannot be in a token: use letters, digits and - . _ ~ only (it \
             goes into URLs and a cookie)"
        )));
    }
    Ok(())
}

/// The name of a Host header value (or a URI's authority) without its port, lower-case,
/// without a trailing dot; an IPv6 address keeps its brackets. None where it is no host.
fn host_name(value: &str) -> Option<String> {
    let value = value.trim();
    let name = if let Some(inner) = value.strip_prefix('[') {
        let (address, rest) = inner.split_once(']')?;
        let port_ok = rest.is_empty()
            || rest
                .strip_prefix(':')
                .is_some_and(|p| p.bytes().all(|b| b.is_ascii_digit()));
        if !port_ok {
            return None;
        }
        format!("[{address}]")
    } else {
        let name = match value.rsplit_once(':') {
            Some((name, port)) if port.bytes().all(|b| b.is_ascii_digit()) => name,
            Some(_) => return None,
            None => value,
        };
        if name.contains(':') {
            return None;
        }
        name.to_string()
    };
    let name = name.to_ascii_lowercase();
    let name = name.strip_suffix('.').unwrap_or(&name).to_string();
    let bad = name.is_empty() || name.bytes().any(|b| b.is_ascii_whitespace() || b == b'/');
    (!bad).then_some(name)
}

/// The address a host name writes, if it is one (`127.0.0.1`, `[::1]`).
fn address(name: &str) -> Option<IpAddr> {
    let bare = name
        .strip_prefix('[')
        .and_then(|n| n.strip_suffix(']'))
        .unwrap_or(name);
    bare.parse::<IpAddr>().ok().map(|a| a.to_canonical())
}

/// `--allow-host NAME` as the checks compare it.
pub(crate) fn allowed_name(name: &str) -> Result<String, ServeError> {
    host_name(name).ok_or_else(|| ServeError::AllowHost {
        name: name.to_string(),
        problem: "not a host name: give a name such as node12.cluster.example, or an address"
            .into(),
    })
}

/// What the checks let in.
#[derive(Debug, Clone)]
pub(crate) struct Guard {
    /// The token; None serves without one (`--no-token`).
    token: Option<String>,
    /// The address bound: a Host header may name it.
    bind: IpAddr,
    /// Further names a Host header may give (`--allow-host`), as [`host_name`] writes them.
    allowed: Vec<String>,
}

impl Guard {
    pub(crate) fn new(token: Option<String>, bind: IpAddr, allowed: Vec<String>) -> Guard {
        Guard {
            token,
            bind: bind.to_canonical(),
            allowed,
        }
    }

    /// Whether a Host header may name `name`.
    fn host_allowed(&self, name: &str) -> bool {
        if name == "localhost" || name.ends_with(".localhost") {
            return true;
        }
        if let Some(a) = address(name)
            && (a.is_loopback() || (a == self.bind && !a.is_unspecified()))
        {
            return true;
        }
        self.allowed.iter().any(|n| n == name)
    }

    /// The refusal of a request whose Host header (or absolute URI) names another host.
    fn check_host(&self, headers: &HeaderMap, uri: &Uri) -> Result<(), ApiError> {
        let Some(value) = headers.get(header::HOST) else {
            return Err(ApiError::new(
                StatusCode::BAD_REQUEST,
                "a request needs a Host header (HTTP/1.1 requires one)",
            ));
        };
        let given = String::from_utf8_lossy(value.as_bytes()).into_owned();
        let named = std::iter::once(given.clone()).chain(uri.authority().map(|a| a.to_string()));
        for value in named {
            match host_name(&value) {
                Some(name) if self.host_allowed(&name) => {}
                _ => {
                    let shown: String = value.chars().take(SHOWN_HOST).collect();
                    return Err(ApiError::new(
                        StatusCode::FORBIDDEN,
                        format!(
                            "host {shown:?} is refused: this server answers requests for \
                             localhost, a loopback address or the address it is bound to; to \
                             reach it under another name on purpose, start it with \
                             --allow-host NAME"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    fn is_token(&self, candidate: &str) -> bool {
        self.token
            .as_deref()
            .is_some_and(|t| bool::from(t.as_bytes().ct_eq(candidate.as_bytes())))
    }
}

/// The tokens a query string carries.
fn query_tokens(uri: &Uri) -> Vec<String> {
    let query = uri.query().unwrap_or("");
    form_urlencoded::parse(query.as_bytes())
        .filter(|(k, _)| k == KEY)
        .map(|(_, v)| v.into_owned())
        .collect()
}

/// The values of the token cookie.
fn cookie_tokens(headers: &HeaderMap) -> impl Iterator<Item = &str> {
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|pair| pair.trim().split_once('='))
        .filter(|(name, _)| *name == COOKIE)
        .map(|(_, value)| value.trim_matches('"'))
}

/// The token of an `Authorization: token TOKEN` (or `Bearer TOKEN`) header.
fn header_token(headers: &HeaderMap) -> Option<&str> {
    let value = headers.get(header::AUTHORIZATION)?.to_str().ok()?;
    let (scheme, token) = value.trim().split_once(' ')?;
    (scheme.eq_ignore_ascii_case(KEY) || scheme.eq_ignore_ascii_case("bearer"))
        .then_some(token.trim())
}

/// `uri`'s path and query without its `token` pairs, with one leading `/` (`//host/` would
/// send the browser to another site).
fn without_token(uri: &Uri) -> String {
    let path = format!("/{}", uri.path().trim_start_matches('/'));
    let kept: Vec<&str> = uri
        .query()
        .unwrap_or("")
        .split('&')
        .filter(|pair| {
            !pair.is_empty()
                && form_urlencoded::parse(pair.as_bytes())
                    .next()
                    .is_none_or(|(k, _)| k != KEY)
        })
        .collect();
    if kept.is_empty() {
        path
    } else {
        format!("{path}?{}", kept.join("&"))
    }
}

/// Whether `path` is a page a browser shows (the rest are scripts' and the pages' own).
fn is_page(path: &str) -> bool {
    !path.starts_with("/api/") && !path.starts_with("/assets/")
}

fn refused() -> Response {
    ApiError::new(
        StatusCode::FORBIDDEN,
        "this server needs its token: open the URL it printed when it started (it ends in \
         ?token=…), or send the header `Authorization: token TOKEN`",
    )
    .into_response()
}

/// The middleware: the Host check, then the token check; the cookie set where the query's
/// token is right.
pub(crate) async fn guard(
    State(guard): State<Arc<Guard>>,
    request: Request,
    next: Next,
) -> Response {
    if let Err(e) = guard.check_host(request.headers(), request.uri()) {
        return e.into_response();
    }
    let Some(token) = guard.token.clone() else {
        return next.run(request).await;
    };
    let by_query = query_tokens(request.uri())
        .iter()
        .any(|t| guard.is_token(t));
    let by_cookie = cookie_tokens(request.headers()).any(|t| guard.is_token(t));
    let by_header = header_token(request.headers()).is_some_and(|t| guard.is_token(t));
    if !(by_query || by_cookie || by_header) {
        return refused();
    }
    if !by_query {
        return next.run(request).await;
    }
    let get = matches!(*request.method(), Method::GET | Method::HEAD);
    let mut response = if get && is_page(request.uri().path()) {
        Redirect::to(&without_token(request.uri())).into_response()
    } else {
        next.run(request).await
    };
    let cookie = format!("{COOKIE}={token}; HttpOnly; SameSite=Strict; Path=/");
    // The token was checked to be URL-safe, so the cookie is a valid header value.
    if let Ok(value) = HeaderValue::from_str(&cookie) {
        response.headers_mut().append(header::SET_COOKIE, value);
    }
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_names_drop_the_port_and_keep_ipv6_brackets() {
        for (value, name) in [
            ("localhost:8050", Some("localhost")),
            ("LocalHost.", Some("localhost")),
            ("127.0.0.1", Some("127.0.0.1")),
            ("[::1]:8050", Some("[::1]")),
            ("evil.example:80", Some("evil.example")),
            ("::1", None),
            ("[::1]x", None),
            ("a b", None),
            ("", None),
            ("host:port", None),
        ] {
            assert_eq!(host_name(value).as_deref(), name, "{value:?}");
        }
    }

    #[test]
    fn loopback_names_the_bound_address_and_allowed_names_pass_and_others_not() {
        let g = Guard::new(None, "10.1.2.3".parse().unwrap(), vec!["node12".into()]);
        for ok in [
            "localhost",
            "app.localhost",
            "127.0.0.1",
            "127.8.9.1",
            "[::1]",
            "[::ffff:127.0.0.1]",
            "10.1.2.3",
            "node12",
        ] {
            assert!(g.host_allowed(ok), "{ok}");
        }
        for bad in [
            "evil.example",
            "localhost.evil.example",
            "10.1.2.4",
            "node13",
        ] {
            assert!(!g.host_allowed(bad), "{bad}");
        }
        // Bound to every address, the unspecified one is no name to be reached by.
        let any = Guard::new(None, "0.0.0.0".parse().unwrap(), vec![]);
        assert!(!any.host_allowed("0.0.0.0"));
    }

    #[test]
    fn tokens_are_hex_of_the_right_length_and_differ_and_bad_ones_are_refused() {
        let (a, b) = (new_token().unwrap(), new_token().unwrap());
        assert_eq!(a.len(), 2 * TOKEN_BYTES);
        assert!(a.bytes().all(|c| c.is_ascii_hexdigit()), "{a}");
        assert_ne!(a, b);
        assert!(check_token(&a).is_ok());
        assert!(check_token("").unwrap_err().to_string().contains("empty"));
        assert!(check_token("a;b").unwrap_err().to_string().contains("';'"));
    }

    #[test]
    fn the_token_is_dropped_from_a_redirected_url_and_the_rest_kept() {
        let uri: Uri = "/sweep/a?token=x&v=2&t%6fken=y".parse().unwrap();
        assert_eq!(without_token(&uri), "/sweep/a?v=2");
        assert_eq!(without_token(&"/?token=x".parse().unwrap()), "/");
        assert_eq!(
            without_token(&"//evil.example/?token=x".parse().unwrap()),
            "/evil.example/"
        );
        assert_eq!(query_tokens(&uri), ["x", "y"]);
    }
}

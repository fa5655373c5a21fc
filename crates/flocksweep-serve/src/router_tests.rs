//! The router in process (`tower::ServiceExt::oneshot`), as [`crate::serve`] builds it: every
//! route of [`Route`] with the token, without it, with a wrong one and with foreign or missing
//! Host headers; each malformed query; the cookie; 404 for what is missing and 500 for what
//! cannot be read; and no answer that names a path of this machine.

use std::path::{Path, PathBuf};

use axum::Router;
use axum::body::Body;
use axum::http::{HeaderMap, Request, StatusCode, header};
use flocksweep_sweep::exec::session::{Session, SessionEvent, SessionObserver, SessionOptions};
use flocksweep_sweep::spec::Sweep;
use strum::IntoEnumIterator;
use tower::ServiceExt;

use crate::api::Route;
use crate::error::ServeError;
use crate::{ServeOptions, app};

const TOKEN: &str = "0123456789abcdef0123456789abcdef";
const HOST: &str = "127.0.0.1:8050";

/// Four grid points of two realizations of 10 agents for one time unit: eight jobs that run
/// in a moment.
const SPEC: &str = r#"
version = 1
name = "tiny"
description = "a tiny K-r grid"
seed = 1
realizations = 2
[model]
n = 10
t_end = 1.0
[grid]
k = [0.0, 1.0]
r = [0.5, 1.5]
"#;

struct Quiet;

impl SessionObserver for Quiet {
    fn event(&self, _: SessionEvent) {}
}

/// `results/` with three sweep folders: `tiny` (finished), `fresh` (a spec, no job run yet)
/// and `broken` (tiny's spec and final files, the latter overwritten with garbage); the
/// cache `cache/` beside it.
fn folders() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let results = tmp.path().join("results");
    let tiny = results.join("tiny");
    let options = SessionOptions {
        threads: 1,
        ..SessionOptions::new(tiny.clone(), "tiny.toml", ("test".into(), None))
    };
    let sweep = Sweep::from_str(SPEC, "tiny.toml").unwrap();
    let session = Session::prepare(sweep, options, &Quiet).unwrap();
    assert!(session.run(&Quiet).unwrap().outcome.finalized);
    let fresh = results.join("fresh");
    std::fs::create_dir_all(&fresh).unwrap();
    std::fs::write(fresh.join("spec.toml"), SPEC).unwrap();
    let broken = results.join("broken");
    std::fs::create_dir_all(&broken).unwrap();
    std::fs::copy(tiny.join("spec.toml"), broken.join("spec.toml")).unwrap();
    for f in ["runs.parquet", "summary.parquet"] {
        assert!(tiny.join(f).is_file(), "{f}");
        std::fs::write(broken.join(f), "not parquet").unwrap();
    }
    (tmp, results)
}

fn options(tmp: &Path, token: Option<&str>) -> ServeOptions {
    ServeOptions {
        roots: vec![tmp.join("results")],
        bind: "127.0.0.1".parse().unwrap(),
        port: 0,
        cache: tmp.join("cache"),
        max_replays: 2,
        token: token.map(str::to_string),
        allow_hosts: vec!["node12.example".into()],
    }
}

/// The status, headers and body (as text, lossily) of a GET of `uri` with `headers`.
async fn ask(app: &Router, uri: &str, headers: &[(&str, &str)]) -> (StatusCode, HeaderMap, String) {
    let mut request = Request::builder().uri(uri);
    for (name, value) in headers {
        request = request.header(*name, *value);
    }
    let response = app
        .clone()
        .oneshot(request.body(Body::empty()).unwrap())
        .await
        .unwrap();
    let (parts, body) = response.into_parts();
    let bytes = axum::body::to_bytes(body, usize::MAX).await.unwrap();
    (
        parts.status,
        parts.headers,
        String::from_utf8_lossy(&bytes).into_owned(),
    )
}

/// A GET with the Host header and the token's `Authorization` header.
async fn get(app: &Router, uri: &str) -> (StatusCode, String) {
    let auth = format!("token {TOKEN}");
    let (status, _, body) = ask(app, uri, &[("host", HOST), ("authorization", &auth)]).await;
    (status, body)
}

/// A request of every route that is answered 200, by route: the pick is at the middle of
/// the first figure (inside its plot box).
async fn examples(app: &Router) -> Vec<(Route, String)> {
    let (status, state) = get(app, "/api/state?id=tiny").await;
    assert_eq!(status, StatusCode::OK, "{state}");
    let state: serde_json::Value = serde_json::from_str(&state).unwrap();
    let figure = &state["figures"][0];
    let (w, h) = (
        figure["width"].as_f64().unwrap(),
        figure["height"].as_f64().unwrap(),
    );
    Route::iter()
        .map(|route| {
            // A match, not a table: a new route does not compile until it has an example.
            let uri = match route {
                Route::Index => "/".to_string(),
                Route::Sweep => "/sweep/tiny".to_string(),
                Route::Sweeps => "/api/sweeps".to_string(),
                Route::IndexRows => "/api/index-rows".to_string(),
                Route::State => "/api/state?id=tiny".to_string(),
                Route::Figure => "/api/figure?id=tiny&n=0".to_string(),
                Route::Pick => format!("/api/pick?id=tiny&n=0&px={}&py={}", w / 2.0, h / 2.0),
                Route::Point => "/api/point?id=tiny&point=0".to_string(),
                Route::Replay => {
                    "/api/replay?id=tiny&point=0&realization=1&what=snapshot".to_string()
                }
                Route::Download => "/api/download?id=tiny&file=summary.parquet".to_string(),
                Route::AppJs => "/assets/app.js".to_string(),
                Route::StyleCss => "/assets/style.css".to_string(),
            };
            (route, uri)
        })
        .collect()
}

/// Each malformed or unanswerable request of a route, with the status it gets.
fn malformed(route: Route) -> Vec<(&'static str, StatusCode)> {
    const BAD: StatusCode = StatusCode::BAD_REQUEST;
    const MISSING: StatusCode = StatusCode::NOT_FOUND;
    match route {
        Route::Index | Route::Sweeps | Route::IndexRows | Route::AppJs | Route::StyleCss => {
            vec![]
        }
        Route::Sweep => vec![
            ("/sweep/nope", MISSING),
            ("/sweep/../x", BAD),
            ("/sweep/%2e%2e/x", BAD),
            ("/sweep/..%2Fx", BAD),
            ("/sweep/tiny/../../etc", BAD),
        ],
        Route::State => vec![
            ("/api/state", BAD),
            ("/api/state?id=nope", MISSING),
            ("/api/state?id=../x", BAD),
            ("/api/state?id=%2e%2e", BAD),
            ("/api/state?id=%2Fetc%2Fpasswd", BAD),
        ],
        Route::Figure => vec![
            ("/api/figure?id=tiny", BAD),
            ("/api/figure?n=0", BAD),
            ("/api/figure?id=tiny&n=zero", BAD),
            ("/api/figure?id=tiny&n=-1", BAD),
            ("/api/figure?id=tiny&n=99", MISSING),
            ("/api/figure?id=nope&n=0", MISSING),
            ("/api/figure?id=../x&n=0", BAD),
            ("/api/figure?id=%2e%2e&n=0", BAD),
            ("/api/figure?id=fresh&n=0", MISSING),
            ("/api/figure?id=tiny&n=0&obs=nonsense", BAD),
            ("/api/figure?id=tiny&n=0&format=gif", BAD),
            ("/api/figure?id=tiny&n=0&download=maybe", BAD),
            ("/api/figure?id=tiny&n=99&obs=polarization", MISSING),
        ],
        Route::Pick => vec![
            ("/api/pick?id=tiny&n=0&px=1", BAD),
            ("/api/pick?id=tiny&n=zero&px=1&py=1", BAD),
            ("/api/pick?id=tiny&n=0&px=x&py=1", BAD),
            ("/api/pick?id=tiny&n=0&px=nan&py=1", BAD),
            ("/api/pick?id=tiny&n=0&px=1&py=inf", BAD),
            ("/api/pick?id=tiny&n=99&px=1&py=1", MISSING),
            ("/api/pick?id=tiny&n=0&px=1&py=1", MISSING),
            ("/api/pick?id=nope&n=0&px=1&py=1", MISSING),
            ("/api/pick?id=../x&n=0&px=1&py=1", BAD),
            ("/api/pick?id=fresh&n=0&px=1&py=1", MISSING),
            ("/api/pick?id=tiny&n=0&px=1&py=1&obs=nonsense", BAD),
        ],
        Route::Download => vec![
            ("/api/download?id=tiny", BAD),
            ("/api/download?id=tiny&file=../spec.toml", BAD),
            ("/api/download?id=tiny&file=parts", BAD),
            ("/api/download?id=tiny&file=mesh.parquet", MISSING),
            ("/api/download?id=nope&file=spec.toml", MISSING),
            ("/api/download?id=%2e%2e&file=spec.toml", BAD),
            ("/api/download?id=fresh&file=runs.parquet", MISSING),
        ],
        Route::Point => vec![
            ("/api/point?id=tiny", BAD),
            ("/api/point?id=tiny&point=x", BAD),
            ("/api/point?id=tiny&point=-1", BAD),
            ("/api/point?id=tiny&point=4", MISSING),
            ("/api/point?id=nope&point=0", MISSING),
            ("/api/point?id=%2e%2e&point=0", BAD),
        ],
        Route::Replay => vec![
            ("/api/replay?id=tiny&point=0&realization=0", BAD),
            ("/api/replay?id=tiny&point=0&realization=0&what=movie", BAD),
            (
                "/api/replay?id=tiny&point=0&realization=x&what=snapshot",
                BAD,
            ),
            ("/api/replay?id=tiny&realization=0&what=snapshot", BAD),
            (
                "/api/replay?id=tiny&point=4&realization=0&what=snapshot",
                MISSING,
            ),
            (
                "/api/replay?id=tiny&point=0&realization=2&what=snapshot",
                MISSING,
            ),
            (
                "/api/replay?id=nope&point=0&realization=0&what=snapshot",
                MISSING,
            ),
            (
                "/api/replay?id=../x&point=0&realization=0&what=snapshot",
                BAD,
            ),
        ],
    }
}

/// What cannot be read: 500, with a message.
const UNREADABLE: [&str; 5] = [
    "/api/download?id=broken&file=summary.parquet",
    "/api/point?id=broken&point=0",
    "/api/figure?id=broken&n=0",
    "/api/pick?id=broken&n=0&px=1&py=1",
    "/api/replay?id=broken&point=0&realization=0&what=snapshot",
];

#[tokio::test]
async fn every_route_needs_the_token_and_a_host_of_its_own() {
    let (tmp, _) = folders();
    let (app, sweeps) = app(&options(tmp.path(), Some(TOKEN))).await.unwrap();
    assert_eq!(sweeps, 3);
    let mut uris = examples(&app).await;
    uris.push((Route::Index, "/nothing/here".into()));
    let wrong = "token ffffffffffffffffffffffffffffffff".to_string();
    let good = format!("token {TOKEN}");
    for (route, uri) in &uris {
        let want = if uri == "/nothing/here" {
            StatusCode::NOT_FOUND
        } else {
            StatusCode::OK
        };
        let (status, body) = get(&app, uri).await;
        assert_eq!(status, want, "{route:?} {uri}: {body}");

        // Without the token, or with a wrong one however it is sent.
        let with_query = |t: &str| {
            let sep = if uri.contains('?') { '&' } else { '?' };
            format!("{uri}{sep}token={t}")
        };
        let refused = [
            (uri.clone(), vec![("host", HOST)]),
            (with_query("nope"), vec![("host", HOST)]),
            (with_query(""), vec![("host", HOST)]),
            (uri.clone(), vec![("host", HOST), ("authorization", &wrong)]),
            (
                uri.clone(),
                vec![("host", HOST), ("authorization", TOKEN)], // no scheme
            ),
            (
                uri.clone(),
                vec![("host", HOST), ("cookie", "flocksweep_token=nope")],
            ),
            (
                uri.clone(),
                vec![
                    ("host", HOST),
                    ("cookie", "other_token=0123456789abcdef0123456789abcdef"),
                ],
            ),
        ];
        for (u, headers) in &refused {
            let (status, _, body) = ask(&app, u, headers).await;
            assert_eq!(status, StatusCode::FORBIDDEN, "{u} {headers:?}: {body}");
            assert!(
                body.contains("open the URL it printed") && body.contains("?token="),
                "{body}"
            );
            assert!(!body.contains(TOKEN));
        }

        // A foreign Host is refused even with the token; a missing one too.
        for host in [
            "evil.example",
            "evil.example:8050",
            "127.0.0.1.evil.example",
            "0.0.0.0:8050",
        ] {
            let (status, _, body) =
                ask(&app, uri, &[("host", host), ("authorization", &good)]).await;
            assert_eq!(status, StatusCode::FORBIDDEN, "{uri} Host {host}: {body}");
            assert!(
                body.contains(&format!("{host:?}")) && body.contains("--allow-host NAME"),
                "{body}"
            );
        }
        let (status, _, body) = ask(&app, uri, &[("authorization", &good)]).await;
        assert_eq!(
            status,
            StatusCode::BAD_REQUEST,
            "{uri} without Host: {body}"
        );
        assert!(body.contains("Host header"), "{body}");
        // A request with an absolute URI is checked by its authority too.
        let absolute = format!("http://evil.example{uri}");
        let (status, _, _) =
            ask(&app, &absolute, &[("host", HOST), ("authorization", &good)]).await;
        assert_eq!(status, StatusCode::FORBIDDEN, "{absolute}");

        // Loopback names and an allowed name pass.
        for host in [
            "localhost:8050",
            "LOCALHOST",
            "app.localhost",
            "[::1]:8050",
            "node12.example",
        ] {
            let (status, _, body) =
                ask(&app, uri, &[("host", host), ("authorization", &good)]).await;
            assert_eq!(status, want, "{uri} Host {host}: {body}");
        }
    }
}

#[tokio::test]
async fn the_token_in_a_query_sets_the_cookie_and_a_page_drops_it_from_its_url() {
    let (tmp, _) = folders();
    let (app, _) = app(&options(tmp.path(), Some(TOKEN))).await.unwrap();
    let cookie = format!("flocksweep_token={TOKEN}; HttpOnly; SameSite=Strict; Path=/");
    for (uri, to) in [
        (format!("/?token={TOKEN}"), "/"),
        (format!("/sweep/tiny?token={TOKEN}&x=1"), "/sweep/tiny?x=1"),
    ] {
        let (status, headers, _) = ask(&app, &uri, &[("host", HOST)]).await;
        assert_eq!(status, StatusCode::SEE_OTHER, "{uri}");
        assert_eq!(headers[header::LOCATION], to);
        assert_eq!(headers[header::SET_COOKIE], cookie.as_str());
    }
    // A script's route is answered at once, with the cookie.
    let (status, headers, body) = ask(
        &app,
        &format!("/api/sweeps?token={TOKEN}"),
        &[("host", HOST)],
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert_eq!(headers[header::SET_COOKIE], cookie.as_str());
    // Then the cookie lets a request in, among others, and sets nothing more.
    for sent in [
        format!("flocksweep_token={TOKEN}"),
        format!("a=1; flocksweep_token={TOKEN}; b=2"),
    ] {
        let (status, headers, body) = ask(&app, "/", &[("host", HOST), ("cookie", &sent)]).await;
        assert_eq!(status, StatusCode::OK, "{sent}: {body}");
        assert!(headers.get(header::SET_COOKIE).is_none());
    }
    let (status, _, _) = ask(
        &app,
        "/",
        &[
            ("host", HOST),
            ("authorization", &format!("Bearer {TOKEN}")),
        ],
    )
    .await;
    assert_eq!(status, StatusCode::OK);
}

#[tokio::test]
async fn without_a_token_every_route_is_open_and_the_host_still_checked() {
    let (tmp, _) = folders();
    let (app, _) = app(&options(tmp.path(), None)).await.unwrap();
    for (route, uri) in examples(&app).await {
        let (status, _, body) = ask(&app, &uri, &[("host", HOST)]).await;
        assert_eq!(status, StatusCode::OK, "{route:?} {uri}: {body}");
        let (status, _, _) = ask(&app, &uri, &[("host", "evil.example")]).await;
        assert_eq!(status, StatusCode::FORBIDDEN, "{uri}");
    }
}

#[tokio::test]
async fn each_malformed_query_gets_its_4xx_and_what_cannot_be_read_a_500() {
    let (tmp, _) = folders();
    let (app, _) = app(&options(tmp.path(), Some(TOKEN))).await.unwrap();
    for route in Route::iter() {
        for (uri, want) in malformed(route) {
            let (status, body) = get(&app, uri).await;
            assert_eq!(status, want, "{route:?} {uri}: {body}");
            assert!(!body.trim().is_empty(), "{uri}: a message");
        }
    }
    let (_, body) = get(&app, "/api/figure?id=fresh&n=0").await;
    assert!(body.contains("no diagrams yet"), "{body}");
    for uri in UNREADABLE {
        let (status, body) = get(&app, uri).await;
        assert_eq!(status, StatusCode::INTERNAL_SERVER_ERROR, "{uri}: {body}");
        // The message names the folder by its name under the root, not its path.
        assert!(
            body.contains("results/broken") || body.contains("broken:"),
            "{uri}: {body}"
        );
    }
    // A page of an unreadable sweep still loads, saying why it has no diagram.
    let (status, page) = get(&app, "/sweep/broken").await;
    assert_eq!(status, StatusCode::OK);
    assert!(page.contains("No diagram yet"), "{page}");
    // A worker that panics is a 500 too.
    let panicked = crate::views::blocking(|| panic!("on purpose"))
        .await
        .unwrap_err();
    assert_eq!(panicked.status, StatusCode::INTERNAL_SERVER_ERROR);
}

#[tokio::test]
async fn no_answer_names_a_path_of_this_machine() {
    let (tmp, _) = folders();
    let (app, _) = app(&options(tmp.path(), Some(TOKEN))).await.unwrap();
    let paths: Vec<String> = [tmp.path().to_path_buf(), tmp.path().canonicalize().unwrap()]
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let mut uris: Vec<String> = examples(&app).await.into_iter().map(|e| e.1).collect();
    uris.extend(Route::iter().flat_map(malformed).map(|m| m.0.to_string()));
    uris.extend(UNREADABLE.map(str::to_string));
    for id in ["fresh", "broken"] {
        uris.push(format!("/sweep/{id}"));
        uris.push(format!("/api/state?id={id}"));
    }
    for uri in &uris {
        let (_, headers, body) = ask(
            &app,
            uri,
            &[("host", HOST), ("authorization", &format!("token {TOKEN}"))],
        )
        .await;
        for p in &paths {
            assert!(!body.contains(p.as_str()), "{uri} names {p}: {body}");
            for (name, value) in &headers {
                assert!(
                    !value.to_str().unwrap_or("").contains(p.as_str()),
                    "{uri}: {name}"
                );
            }
        }
    }
    // The pages that used to show paths name the folders by their ids and names instead.
    let (_, index) = get(&app, "/").await;
    assert!(index.contains("Sweep folders under results"), "{index}");
    let (_, page) = get(&app, "/sweep/tiny").await;
    assert!(page.contains("Spec (tiny/spec.toml)"), "{page}");
    // The replay did run, into the cache.
    assert!(
        std::fs::read_dir(tmp.path().join("cache")).unwrap().count() > 0,
        "the replay cache is empty"
    );
}

#[tokio::test]
async fn a_cache_in_a_root_a_bad_token_or_host_name_stop_the_server_from_starting() {
    let (tmp, results) = folders();
    let inside = ServeOptions {
        cache: results.join("cache"),
        ..options(tmp.path(), Some(TOKEN))
    };
    let e = app(&inside).await.unwrap_err();
    assert!(
        matches!(e, ServeError::UnsafeCache { .. })
            && e.to_string().contains("inside the folder served"),
        "{e}"
    );
    assert!(!results.join("cache").exists());
    for token in ["", "has space", "a;b"] {
        let e = app(&options(tmp.path(), Some(token))).await.unwrap_err();
        assert!(matches!(e, ServeError::Token(_)), "{token:?}: {e}");
        assert!(e.to_string().contains("--token"), "{e}");
    }
    let bad_host = ServeOptions {
        allow_hosts: vec!["".into()],
        ..options(tmp.path(), Some(TOKEN))
    };
    assert!(matches!(
        app(&bad_host).await.unwrap_err(),
        ServeError::AllowHost { .. }
    ));
}

#[tokio::test]
async fn figures_come_for_any_observable_as_svg_or_png_and_files_as_downloads() {
    let (tmp, results) = folders();
    let (app, _) = app(&options(tmp.path(), Some(TOKEN))).await.unwrap();
    let auth = format!("token {TOKEN}");
    let headers = [("host", HOST), ("authorization", auth.as_str())];
    let (status, own, svg) = ask(&app, "/api/figure?id=tiny&n=0", &headers).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(own["content-type"], "image/svg+xml");
    let (status, _, other) = ask(&app, "/api/figure?id=tiny&n=0&obs=polarization", &headers).await;
    assert_eq!(status, StatusCode::OK, "{other}");
    assert_ne!(svg, other, "another observable, another figure");
    assert!(other.contains("polarization"), "its colour bar names it");
    let (status, png, body) = ask(
        &app,
        "/api/figure?id=tiny&n=0&obs=polarization&format=png&download=true",
        &headers,
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert_eq!(png["content-type"], "image/png");
    let disposition = png["content-disposition"].to_str().unwrap();
    assert!(
        disposition.starts_with("attachment; filename=\"tiny-polarization_"),
        "{disposition}"
    );
    // A hover's pick names the value drawn, its error and its realizations.
    let (_, _, state) = ask(&app, "/api/state?id=tiny", &headers).await;
    let state: serde_json::Value = serde_json::from_str(&state).unwrap();
    let (w, h) = (
        state["figures"][0]["width"].as_f64().unwrap(),
        state["figures"][0]["height"].as_f64().unwrap(),
    );
    let uri = format!(
        "/api/pick?id=tiny&n=0&px={}&py={}&obs=polarization",
        w / 2.0,
        h / 2.0
    );
    let (status, _, pick) = ask(&app, &uri, &headers).await;
    assert_eq!(status, StatusCode::OK, "{pick}");
    let pick: serde_json::Value = serde_json::from_str(&pick).unwrap();
    assert_eq!(pick["observable"]["name"], "polarization");
    assert_eq!(pick["observable"]["realizations"], 2);
    assert!(pick["observable"]["value"].is_number(), "{pick}");
    // The folder's files, as written.
    for file in ["spec.toml", "summary.parquet", "runs.parquet"] {
        let request = Request::builder()
            .uri(format!("/api/download?id=tiny&file={file}"))
            .header("host", HOST)
            .header("authorization", &auth)
            .body(Body::empty())
            .unwrap();
        let response = app.clone().oneshot(request).await.unwrap();
        assert_eq!(response.status(), StatusCode::OK, "{file}");
        let disposition = response.headers()["content-disposition"]
            .to_str()
            .unwrap()
            .to_string();
        assert_eq!(disposition, format!("attachment; filename=\"tiny-{file}\""));
        let bytes = axum::body::to_bytes(response.into_body(), usize::MAX)
            .await
            .unwrap();
        assert_eq!(
            bytes.as_ref(),
            std::fs::read(results.join("tiny").join(file)).unwrap(),
            "{file}"
        );
    }
}

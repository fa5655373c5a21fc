//! `flocksweep serve`: the index and a sweep's page over HTTP, live updates, clicks and
//! replays, and what it refuses (traversal, unknown sweeps and points, malformed requests).
//! The requests are written by hand on a socket, so that a path goes out exactly as written
//! (a client library would normalise `..` away). The browser test is `.ci/serve-check.sh`.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

use crate::common::{
    binary, files_under, flocksweep, ok, rows_in_parts, wait_for_saved_jobs, write_spec,
};

const SPEC: &str = r#"
version = 1
name = "serve-test"
description = "a K–r grid for the serve test"
seed = 3
realizations = 2

[model]
n = 20
t_end = 2.0

[grid]
k = [0.0, 1.0, 2.0]
r = [0.5, 1.5]
"#;

/// A running `flocksweep serve`, killed when dropped.
pub(crate) struct Server {
    child: Child,
    addr: SocketAddr,
    /// The token of the URL it printed, sent with every request of [`Server::raw`].
    token: Option<String>,
}

impl Server {
    pub(crate) fn start(roots: &[&Path], cache: &Path, extra: &[&str]) -> Server {
        let mut command = Command::new(binary());
        command
            .arg("serve")
            .args(roots)
            .args(["--port", "0", "--cache"])
            .arg(cache)
            .args(extra);
        Server::launch(command)
    }

    /// Starts `command` (a `flocksweep serve`) and reads the URL it prints.
    fn launch(mut command: Command) -> Server {
        let mut child = command
            .env_remove("FLOCKSWEEP_SERVE_TOKEN")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let addr = line
            .split("http://")
            .nth(1)
            .and_then(|s| s.split('/').next())
            .unwrap_or_else(|| panic!("no address in {line:?}"))
            .parse()
            .unwrap();
        let token = line
            .split("?token=")
            .nth(1)
            .map(|s| s.split_whitespace().next().unwrap_or("").to_string());
        Server { child, addr, token }
    }

    /// Sends `request_line` with a Host header naming the server, the token's
    /// `Authorization` header, and returns the status and body.
    fn raw(&self, request_line: &str) -> (u16, String) {
        let auth = self
            .token
            .as_ref()
            .map_or(String::new(), |t| format!("Authorization: token {t}\r\n"));
        let (status, _, body) = self.send(request_line, &format!("Host: {}\r\n{auth}", self.addr));
        (status, body)
    }

    /// Sends `request_line` with the header lines `headers` (each ending in CRLF), and returns
    /// the status, the head and the body.
    fn send(&self, request_line: &str, headers: &str) -> (u16, String, String) {
        let mut s = TcpStream::connect(self.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
        write!(s, "{request_line}\r\n{headers}Connection: close\r\n\r\n").unwrap();
        let mut text = Vec::new();
        s.read_to_end(&mut text).unwrap();
        let text = String::from_utf8_lossy(&text).into_owned();
        let status = text
            .split(' ')
            .nth(1)
            .and_then(|c| c.parse().ok())
            .unwrap_or_else(|| panic!("no status in {text:?}"));
        let (head, body) = text.split_once("\r\n\r\n").unwrap_or((&text, ""));
        (status, head.to_string(), body.to_string())
    }

    fn get(&self, path: &str) -> (u16, String) {
        self.raw(&format!("GET {path} HTTP/1.1"))
    }

    pub(crate) fn json(&self, path: &str) -> serde_json::Value {
        let (status, body) = self.get(path);
        assert_eq!(status, 200, "{path}: {body}");
        serde_json::from_str(&body).unwrap_or_else(|e| panic!("{path}: {e}: {body}"))
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Every file under `dir` with its length and time: what must not change.
fn listing(dir: &Path) -> Vec<(PathBuf, u64, SystemTime)> {
    files_under(dir)
        .into_iter()
        .map(|p| {
            let m = std::fs::metadata(dir.join(&p)).unwrap();
            (p, m.len(), m.modified().unwrap())
        })
        .collect()
}

fn finished_sweep(root: &Path) -> PathBuf {
    let spec = write_spec(root, "serve-test.toml", SPEC);
    let dir = root.join("results/serve-test");
    ok(flocksweep().arg("sweep").arg(&spec).arg("--out").arg(&dir));
    dir
}

#[test]
fn the_index_page_figures_clicks_and_replays_of_a_finished_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = finished_sweep(tmp.path());
    let before = listing(&dir);
    let cache = tmp.path().join("cache");
    let server = Server::start(&[&tmp.path().join("results")], &cache, &[]);

    let sweeps = server.json("/api/sweeps");
    let row = &sweeps["sweeps"][0];
    assert_eq!(row["id"], "serve-test");
    assert_eq!(
        (row["done"].as_u64(), row["total"].as_u64()),
        (Some(12), Some(12))
    );
    assert_eq!(row["failed"], 0);
    assert_eq!(row["running"], serde_json::Value::Null);
    let (status, index) = server.get("/");
    assert_eq!(status, 200);
    assert!(
        index.contains("a K–r grid for the serve test") && index.contains("12/12"),
        "{index}"
    );

    let (status, page) = server.get("/sweep/serve-test");
    assert_eq!(status, 200);
    assert!(page.contains("img class=\"diagram\""), "{page}");
    assert!(page.contains("[grid]"), "the spec is on the page");
    assert!(page.contains("spec_hash"), "the provenance is on the page");

    let state = server.json("/api/state?id=serve-test");
    let figures = state["figures"].as_array().unwrap();
    assert!(!figures.is_empty());
    let (status, svg) = server.get("/api/figure?id=serve-test&n=0");
    assert_eq!(status, 200);
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(80)]);

    // A click in the middle of the first figure's plot box picks a grid point; its rows are
    // its two realizations.
    let (w, h) = (
        figures[0]["width"].as_f64().unwrap(),
        figures[0]["height"].as_f64().unwrap(),
    );
    let picked = server.json(&format!(
        "/api/pick?id=serve-test&n=0&px={}&py={}",
        w / 2.0,
        h / 2.0
    ));
    let point = picked["point"].as_u64().unwrap();
    assert!(point < 6);
    let rows = server.json(&format!("/api/point?id=serve-test&point={point}"));
    assert_eq!(rows["rows"].as_array().unwrap().len(), 2);
    let pi = rows["columns"]
        .as_array()
        .unwrap()
        .iter()
        .position(|c| c == "point")
        .unwrap();
    assert_eq!(rows["rows"][0][pi], point.to_string());
    // A click outside the plot box picks nothing.
    let (status, _) = server.get("/api/pick?id=serve-test&n=0&px=1&py=1");
    assert_eq!(status, 404);

    // The replay's snapshot and animation come back as images, and the replay lies in the
    // cache, its record equal to the job's row.
    let (status, png) = server.get(&format!(
        "/api/replay?id=serve-test&point={point}&realization=1&what=snapshot"
    ));
    assert_eq!(status, 200);
    assert!(png.starts_with("\u{fffd}PNG"), "a PNG");
    let (status, gif) = server.get(&format!(
        "/api/replay?id=serve-test&point={point}&realization=1&what=animation"
    ));
    assert_eq!(status, 200);
    assert!(gif.starts_with("GIF89a"));
    let records: Vec<PathBuf> = files_under(&cache)
        .into_iter()
        .filter(|p| p.ends_with("observables.json"))
        .collect();
    assert_eq!(records.len(), 1, "{records:?}");
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cache.join(&records[0])).unwrap()).unwrap();
    assert_eq!(record["point"], point);
    assert_eq!(record["realization"], 1);

    assert_eq!(listing(&dir), before, "the sweep folder is left as it was");
}

#[test]
fn traversal_unknown_sweeps_and_points_and_malformed_requests_get_a_4xx() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = finished_sweep(tmp.path());
    let results = tmp.path().join("results");
    // A sweep folder outside the root, reached through a symlink under it.
    let outside = tmp.path().join("secret");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::copy(dir.join("spec.toml"), outside.join("spec.toml")).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(&outside, results.join("escape")).unwrap();
    let server = Server::start(&[&results], &tmp.path().join("cache"), &[]);

    let ids: Vec<String> = server.json("/api/sweeps")["sweeps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        ids,
        ["serve-test"],
        "the symlink out of the root is not served"
    );
    for (path, want) in [
        ("/sweep/escape", 404),
        ("/api/state?id=escape", 404),
        ("/sweep/../secret", 400),
        ("/sweep/..%2Fsecret", 400),
        ("/sweep/%2e%2e/%2e%2e/etc/passwd", 400),
        ("/api/state?id=..%2F..%2Fetc", 400),
        ("/api/state?id=%2Fetc%2Fpasswd", 400),
        ("/api/figure?id=serve-test/../serve-test&n=0", 400),
        ("/assets/..%2F..%2FCargo.toml", 404),
        ("/sweep/nope", 404),
        ("/api/state?id=nope", 404),
        ("/api/figure?id=serve-test&n=99", 404),
        ("/api/point?id=serve-test&point=6", 404),
        (
            "/api/replay?id=serve-test&point=6&realization=0&what=snapshot",
            404,
        ),
        (
            "/api/replay?id=serve-test&point=0&realization=2&what=snapshot",
            404,
        ),
        (
            "/api/replay?id=serve-test&point=0&realization=0&what=movie",
            400,
        ),
        ("/api/pick?id=serve-test&n=zero&px=1&py=1", 400),
        ("/api/pick?id=serve-test&n=0&px=nan&py=1", 400),
        ("/api/point?id=serve-test", 400),
        ("/api/point?id=serve-test&point=-1", 400),
        ("/nothing/here", 404),
    ] {
        let (status, body) = server.get(path);
        assert_eq!(status, want, "{path}: {body}");
        assert!(!body.trim().is_empty(), "{path}: a message");
    }
    let (status, _) = server.raw("GARBAGE");
    assert_eq!(status, 400);
    // The server is still up after all of them.
    assert_eq!(server.get("/").0, 200);
}

#[test]
fn a_running_sweep_shows_its_progress_and_new_checkpoints_change_its_diagrams() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(
        tmp.path(),
        "slow.toml",
        &SPEC
            .replace("n = 20\nt_end = 2.0", "n = 200\nt_end = 300.0")
            .replace("realizations = 2", "realizations = 4"),
    );
    let results = tmp.path().join("results");
    let dir = results.join("slow");
    std::fs::create_dir_all(&results).unwrap();
    let server = Server::start(&[&results], &tmp.path().join("cache"), &[]);
    let mut sweep = Command::new(binary())
        .args(["sweep"])
        .arg(&spec)
        .arg("--out")
        .arg(&dir)
        .args([
            "--threads",
            "1",
            "--checkpoint-every",
            "0.3",
            "--batch-size",
            "1",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // The sweep is paused (SIGSTOP) at each new checkpoint until the page shows it, then goes
    // on (SIGCONT): every checkpoint is seen, however fast the machine runs the jobs.
    let pid = sweep.id() as i32;
    // SAFETY: kill(2) on the PID of a child this test spawned and has not yet reaped.
    let send = |sig: i32| assert_eq!(unsafe { libc::kill(pid, sig) }, 0);
    let state = || {
        let (status, body) = server.get("/api/state?id=slow");
        (status == 200).then(|| serde_json::from_str::<serde_json::Value>(&body).unwrap())
    };
    let deadline = Instant::now() + Duration::from_secs(300);
    let mut seen: Vec<(u64, String, bool)> = Vec::new();
    let mut saved = 0;
    loop {
        assert!(Instant::now() < deadline, "no end in 300 s: {seen:?}");
        if !wait_for_saved_jobs(&mut sweep, &dir, saved) {
            break;
        }
        send(libc::SIGSTOP);
        saved = rows_in_parts(&dir);
        // The page's count is the folder's, once it has read the new part.
        let s = loop {
            if let Some(s) = state().filter(|s| s["done"].as_u64() == Some(saved as u64)) {
                break s;
            }
            assert!(
                Instant::now() < deadline,
                "the page never showed {saved} done"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        let version = s["figures_version"].as_str().unwrap_or("").to_string();
        seen.push((saved as u64, version, s["running"].is_string()));
        send(libc::SIGCONT);
    }
    let _ = sweep.wait();
    // The finished sweep, as the page shows it.
    loop {
        if let Some(s) = state().filter(|s| s["final"] == true) {
            let done = s["done"].as_u64().unwrap_or(0);
            let version = s["figures_version"].as_str().unwrap_or("").to_string();
            seen.push((done, version, s["running"].is_string()));
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the page never showed the final files"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let dones: Vec<u64> = seen.iter().map(|s| s.0).collect();
    assert!(dones.windows(2).all(|w| w[0] <= w[1]), "{dones:?}");
    assert!(
        seen.iter().any(|s| s.2 && s.0 > 0 && s.0 < 24),
        "seen running part-way: {seen:?}"
    );
    let versions: std::collections::HashSet<&String> = seen.iter().map(|s| &s.1).collect();
    assert!(
        versions.len() >= 3,
        "the figures changed as checkpoints came: {seen:?}"
    );
    assert_eq!(dones.last(), Some(&24));
}

#[test]
fn replays_beyond_max_replays_are_asked_to_wait_and_the_rest_are_served() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(
        tmp.path(),
        "slow.toml",
        &SPEC.replace("n = 20\nt_end = 2.0", "n = 100\nt_end = 50.0"),
    );
    let dir = tmp.path().join("results/slow");
    ok(flocksweep().arg("sweep").arg(&spec).arg("--out").arg(&dir));
    let server = Server::start(
        &[&tmp.path().join("results")],
        &tmp.path().join("cache"),
        &["--max-replays", "1"],
    );
    // Four replays asked at once, each of a job that takes a good part of a second.
    let answers: Vec<(u16, String)> = std::thread::scope(|s| {
        let asks: Vec<_> = (0..4u32)
            .map(|i| {
                let server = &server;
                s.spawn(move || {
                    server.get(&format!(
                        "/api/replay?id=slow&point={}&realization={}&what=snapshot",
                        i / 2,
                        i % 2
                    ))
                })
            })
            .collect();
        asks.into_iter().map(|a| a.join().unwrap()).collect()
    });
    let busy: Vec<&(u16, String)> = answers.iter().filter(|a| a.0 == 503).collect();
    let served = answers.iter().filter(|a| a.0 == 200).count();
    assert_eq!(
        busy.len() + served,
        4,
        "{:?}",
        answers.iter().map(|a| a.0).collect::<Vec<_>>()
    );
    assert!(
        served >= 1 && !busy.is_empty(),
        "one at a time: {served} served, {} busy",
        busy.len()
    );
    assert!(
        busy[0].1.contains("at most 1 replay at once"),
        "{}",
        busy[0].1
    );
    // Once they are done, asking again is served (from the cache for those that ran).
    for i in 0..4u32 {
        let path = format!(
            "/api/replay?id=slow&point={}&realization={}&what=snapshot",
            i / 2,
            i % 2
        );
        assert_eq!(server.get(&path).0, 200, "{path}");
    }
}

#[test]
fn ctrl_c_stops_it_and_another_bind_address_is_warned_of() {
    let tmp = tempfile::tempdir().unwrap();
    let results = tmp.path().join("results");
    std::fs::create_dir_all(&results).unwrap();
    let mut server = Server::start(
        &[&results],
        &tmp.path().join("cache"),
        &["--bind", "0.0.0.0"],
    );
    assert_eq!(server.addr.ip().to_string(), "0.0.0.0");
    let pid = server.child.id() as i32;
    // SAFETY: sending a signal to our own child.
    unsafe { libc::kill(pid, libc::SIGINT) };
    let started = Instant::now();
    let status = loop {
        if let Some(s) = server.child.try_wait().unwrap() {
            break s;
        }
        assert!(
            started.elapsed() < Duration::from_secs(10),
            "still running 10 s after Ctrl-C"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(status.code(), Some(0));
    let mut stderr = String::new();
    server
        .child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    assert!(stderr.contains("warning: --bind 0.0.0.0"), "{stderr}");
    assert!(stderr.contains("stopped"), "{stderr}");

    // A folder that is not there is bad input.
    let out = flocksweep()
        .args(["serve", "--port", "0"])
        .arg(tmp.path().join("missing"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing"));
}

#[test]
fn a_token_is_asked_for_the_host_is_checked_and_the_cache_is_the_users_own() {
    let tmp = tempfile::tempdir().unwrap();
    finished_sweep(tmp.path());
    let results = tmp.path().join("results");
    // The default cache, under $XDG_CACHE_HOME, and a token drawn at start.
    let xdg = tmp.path().join("xdg");
    let mut command = Command::new(binary());
    command
        .arg("serve")
        .arg(&results)
        .args(["--port", "0"])
        .env("XDG_CACHE_HOME", &xdg);
    let server = Server::launch(command);
    let token = server.token.clone().expect("a token in the printed URL");
    assert!(
        token.len() >= 32 && token.bytes().all(|b| b.is_ascii_hexdigit()),
        "{token}"
    );
    let cache = xdg.join("flocksweep/serve");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&cache).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o700, "{}", cache.display());
    }

    let host = format!("Host: {}\r\n", server.addr);
    let (status, _, body) = server.send("GET / HTTP/1.1", &host);
    assert_eq!(status, 403, "{body}");
    assert!(body.contains("open the URL it printed"), "{body}");
    // The printed URL sets the cookie and sends the browser on without the token.
    let (status, head, _) = server.send(&format!("GET /?token={token} HTTP/1.1"), &host);
    assert_eq!(status, 303, "{head}");
    let head = head.to_ascii_lowercase();
    assert!(
        head.contains(&format!(
            "set-cookie: flocksweep_token={token}; httponly; samesite=strict; path=/"
        )) && head.contains("location: /\r\n"),
        "{head}"
    );
    let cookie = format!("Cookie: flocksweep_token={token}\r\n");
    let (status, _, body) = server.send("GET / HTTP/1.1", &format!("{host}{cookie}"));
    assert_eq!(status, 200, "{body}");
    assert!(body.contains("serve-test"), "{body}");
    // A page reached under a foreign name (DNS rebinding) is refused, cookie or not, and so
    // is a request without a Host header.
    let (status, _, body) =
        server.send("GET / HTTP/1.1", &format!("Host: evil.example\r\n{cookie}"));
    assert_eq!(status, 403, "{body}");
    assert!(
        body.contains("evil.example") && body.contains("--allow-host"),
        "{body}"
    );
    assert_eq!(server.send("GET / HTTP/1.1", &cookie).0, 400);
    drop(server);

    // --token sets the token; --no-token serves without one, and says what that allows.
    let server = Server::start(&[&results], &cache, &["--token", "my-token_1"]);
    assert_eq!(server.token.as_deref(), Some("my-token_1"));
    assert_eq!(server.get("/").0, 200);
    drop(server);
    let mut open = Server::start(&[&results], &cache, &["--no-token"]);
    assert_eq!(open.token, None);
    assert_eq!(open.get("/").0, 200);
    open.child.kill().unwrap();
    open.child.wait().unwrap();
    let mut stderr = String::new();
    open.child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    assert!(
        stderr.contains("warning: --no-token: anyone with an account on this machine"),
        "{stderr}"
    );

    // Refused before serving, as bad input: an empty token, a cache inside the folder
    // served, a cache that is a symlink.
    let link = tmp.path().join("link");
    #[cfg(unix)]
    std::os::unix::fs::symlink(&cache, &link).unwrap();
    let inside = results.join("cache");
    for (args, says) in [
        (vec!["--token".into(), String::new()], "--token is empty"),
        (
            vec!["--cache".into(), inside.display().to_string()],
            "inside the folder served",
        ),
        (
            vec!["--cache".into(), link.display().to_string()],
            "symbolic link",
        ),
    ] {
        let out = flocksweep()
            .arg("serve")
            .arg(&results)
            .args(["--port", "0"])
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        if args[0] == "--cache" {
            assert!(stderr.contains("--cache DIR"), "{stderr}");
        }
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
    assert!(!inside.exists(), "nothing was made in the folder served");
}

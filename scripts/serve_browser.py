#!/usr/bin/env python3
"""The browser test of `flocksweep serve` (issue 27), run by .ci/serve-check.sh.

Headless Chromium (Debian's `chromium`), driven by Selenium through Debian's `chromedriver`,
against a server on loopback:

1. the index shows a running sweep whose done count grows, without a reload;
2. the sweep's page swaps its diagram after a new checkpoint, without a reload (the time from
   the checkpoint's file to the page showing it is printed).
   Both pages are opened while the sweep is paused (SIGSTOP) with jobs left, then it goes on:
   the checks wait on what the pages show, never on a race with the sweep's speed;
3. a click on a point of the diagram shows its realizations' rows; the replay button shows the
   replay's snapshot image, then its animation;
4. a traversal attempt is refused with a 400 and a message;
5. the sweep folder is left as it was;
6. the server asks for its token and checks the Host header (issue 36): every browser logs in by
   opening the URL the server printed (with `?token=`, which sets the cookie); a browser without
   the cookie, and plain HTTP without the token, are refused (403); so is a page reached under
   a foreign name (`Host: evil.example`, and a browser that resolves evil.example to 127.0.0.1,
   as DNS rebinding would).

7. live between checkpoints (issue 36): a sweep with the regular 30 s checkpoints is started,
   its page opened with the token within 3 s; the page shows a done count > 0 before the
   first regular checkpoint, and, with the sweep paused while its progress file holds jobs
   not yet checkpointed, exactly the progress file's count (more than the parts hold); the
   diagram appears after the early first checkpoint, without a reload; a hover over a cell
   shows its value with its realizations; the observable selector redraws the figure for
   polarization; the page's summary.parquet link downloads a table pyarrow reads.

Then the load check: a 100 x 100 grid's page, load times in the browser (cold: the server
draws; warm: cached), and 50 concurrent page loads (page, state, every figure) with no error,
each request carrying the token (`Authorization: token`).
Times are printed, not asserted (speed is measured, never a test's pass condition).

Screenshots go to ARTIFACTS (default ci-artifacts/serve/).

usage: serve_browser.py FLOCKSWEEP_BINARY [ARTIFACTS]
       serve_browser.py FLOCKSWEEP_BINARY ARTIFACTS --load ROOT SWEEP_ID   (the load check alone,
                                                  on an existing folder)
"""

import concurrent.futures
import http.client
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait

BIN = Path(sys.argv[1]).resolve()
ART = Path(sys.argv[2] if len(sys.argv) > 2 and not sys.argv[2].startswith("--") else "ci-artifacts/serve").resolve()

SLOW = """
version = 1
name = "live"
description = "a K-r grid that runs while the browser watches"
seed = 3
realizations = 4
[model]
n = 200
t_end = 300.0
[grid]
k = [0.0, 1.0, 2.0]
r = [0.5, 1.5]
"""

# 6 points x 40 realizations of N = 200 to t = 300: about a minute on 2 cores, paused and
# stopped by the checks long before.
STEADY = """
version = 1
name = "steady"
description = "a K-r grid with the regular checkpoints"
seed = 4
realizations = 40
[model]
n = 200
t_end = 300.0
[grid]
k = [0.0, 1.0, 2.0]
r = [0.5, 1.5]
"""

BIG = """
version = 1
name = "grid100"
description = "a 100 x 100 K-r grid (the load check)"
seed = 1
realizations = 1
[model]
n = 8
t_end = 0.5
[grid]
k = { linspace = [0.0, 2.0, 100] }
r = { linspace = [0.5, 5.0, 100] }
"""


def listing(d: Path):
    return sorted((str(p.relative_to(d)), p.stat().st_size, p.stat().st_mtime_ns)
                  for p in d.rglob("*") if p.is_file())


# The token of the server started last (from the URL it printed), sent by raw_get.
TOKEN = None


def start_server(root: Path, cache: Path):
    global TOKEN
    proc = subprocess.Popen([str(BIN), "serve", str(root), "--port", "0", "--cache", str(cache)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    m = re.search(r"http://([0-9.]+):(\d+)/\?token=([0-9a-f]{32,})", line)
    assert m, f"no address with a token in {line!r}"
    TOKEN = m.group(3)
    return proc, m.group(1), int(m.group(2))


def raw_get(host, port, path, token=True, host_header=None):
    """GET with the path sent exactly as written (no normalisation), with the token in an
    `Authorization: token` header unless told not to, and the Host header `host_header` if
    given."""
    c = http.client.HTTPConnection(host, port, timeout=60)
    c.putrequest("GET", path, skip_accept_encoding=True, skip_host=host_header is not None)
    if host_header is not None:
        c.putheader("Host", host_header)
    if token:
        c.putheader("Authorization", f"token {TOKEN}")
    c.endheaders()
    r = c.getresponse()
    body = r.read()
    c.close()
    return r.status, body


def login(driver, host, port):
    """Opens the URL the server printed, as a user does: its `?token=` sets the cookie, and the
    page comes back without the token in its address."""
    driver.get(f"http://{host}:{port}/?token={TOKEN}")
    wait(driver, "the index after logging in", lambda d: d.find_elements(By.ID, "sweeps"))
    assert "token=" not in driver.current_url, driver.current_url


def wait(driver, what, cond, timeout=60):
    return WebDriverWait(driver, timeout, poll_frequency=0.1).until(lambda d: cond(d), what)


def browser(*extra):
    opts = webdriver.ChromeOptions()
    opts.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for a in ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--window-size=1500,1300", "--hide-scrollbars", *extra]:
        opts.add_argument(a)
    service = Service(executable_path=shutil.which("chromedriver") or "/usr/bin/chromedriver")
    return webdriver.Chrome(service=service, options=opts)


def shot(driver, name):
    path = ART / name
    driver.save_screenshot(str(path))
    print(f"serve-check: screenshot {path}")


def part_count(d: Path) -> int:
    return len(list((d / "parts").glob("part-*.parquet")))


def newest_output_mtime(d: Path) -> float:
    """The newest checkpoint part or final file: what the page's next version comes from."""
    files = list((d / "parts").glob("part-*.parquet")) + [
        p for p in (d / "runs.parquet", d / "summary.parquet") if p.exists()]
    return max(p.stat().st_mtime for p in files) if files else 0.0


def pause_after_first_part(sweep: subprocess.Popen, out: Path):
    """Lets the sweep run in short bursts (SIGCONT, 20 ms, SIGSTOP) until its first checkpoint
    part is written, and leaves it stopped. However fast the machine, a burst finishes at most a
    few jobs, so the sweep is paused with jobs left to do; the checks below then wait on what the
    page shows, not on a race with the sweep."""
    sweep.send_signal(signal.SIGSTOP)
    deadline = time.time() + 120
    while part_count(out) == 0:
        assert sweep.poll() is None, f"the sweep exited {sweep.returncode} before its first part"
        assert time.time() < deadline, "no checkpoint part in 120 s of bursts"
        sweep.send_signal(signal.SIGCONT)
        time.sleep(0.02)
        sweep.send_signal(signal.SIGSTOP)
        time.sleep(0.01)


def live_checks(driver, host, port, root: Path, work: Path):
    """The index and the sweep's page are opened while the sweep is paused (SIGSTOP) with jobs
    left; then it continues (SIGCONT), and each page must change without a reload: the index's
    done count grows and the diagram is redrawn, whatever the machine's speed or kernel."""
    base = f"http://{host}:{port}"
    spec = work / "live.toml"
    spec.write_text(SLOW)
    out = root / "live"
    sweep = subprocess.Popen([str(BIN), "sweep", str(spec), "--out", str(out), "--threads", "1",
                              "--checkpoint-every", "0.5", "--batch-size", "1", "--progress", "none"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    page = browser()
    try:
        login(driver, host, port)
        login(page, host, port)
        pause_after_first_part(sweep, out)
        # 1. The index, while the sweep is paused: listed as running, with its done count.
        driver.get(base + "/")
        driver.execute_script("window.__noReload = true;")
        row = 'tr[data-id="live"]'
        # Read in one script call: the refresh replaces the rows, so an element found in one
        # call may be gone by the next.
        count = lambda d: d.execute_script(
            "const e = document.querySelector(arguments[0]); return e ? e.textContent : '';",
            f"{row} .done .count")
        wait(driver, "the paused sweep listed as running with its done count",
             lambda d: d.execute_script("return !!document.querySelector(arguments[0]);", f"{row} .live")
             and count(d).split("/")[0] not in ("", "0"))
        first = int(count(driver).split("/")[0])
        assert first < 24, f"the paused sweep shows {first}/24 done: no job left to watch"
        shot(driver, "1-index-running.png")

        # 2. The sweep's page, in a second browser, while the sweep is paused: its diagram.
        page.get(base + "/sweep/live")
        page.execute_script("window.__noReload = true;")
        wait(page, "a diagram", lambda d: d.find_elements(By.CSS_SELECTOR, "img.diagram"))
        version = page.find_element(By.ID, "diagrams").get_attribute("data-version")
        src = page.find_element(By.CSS_SELECTOR, "img.diagram").get_attribute("src")
        shot(page, "3-sweep-before.png")

        # The sweep goes on; both pages must follow it.
        sweep.send_signal(signal.SIGCONT)
        wait(driver, "the done count to grow", lambda d: int(count(d).split("/")[0]) > first, 120)
        grown = int(count(driver).split("/")[0])
        assert driver.execute_script("return window.__noReload === true;"), "the index reloaded"
        print(f"serve-check: index: done {first} -> {grown} of 24, no reload")
        shot(driver, "2-index-grown.png")
        wait(page, "the diagram to change",
             lambda d: d.find_element(By.ID, "diagrams").get_attribute("data-version") != version, 120)
        shown = time.time()
        t_file = newest_output_mtime(out)
        new_src = page.find_element(By.CSS_SELECTOR, "img.diagram").get_attribute("src")
        assert new_src != src, "the figure's source did not change"
        assert page.execute_script("return window.__noReload === true;"), "the page reloaded"
        print(f"serve-check: newest checkpoint -> page showing it: {shown - t_file:.2f} s "
              f"(the page polls every 1.5 s)")
        shot(page, "4-sweep-after-checkpoint.png")
        wait(driver, "the sweep to finish", lambda d: sweep.poll() is not None, 300)
        assert sweep.returncode == 0, f"the sweep exited {sweep.returncode}"
        wait(page, "the page to show the finished sweep",
             lambda d: "24/24" in d.find_element(By.ID, "status").text)
    finally:
        page.quit()
        if sweep.poll() is None:
            sweep.send_signal(signal.SIGCONT)
            sweep.kill()
    return out


def page_count(d):
    """The done count of a sweep page's status line (0 until shown)."""
    text = d.execute_script(
        "const e = document.querySelector('#status .count'); return e ? e.textContent : '';")
    return int(text.split("/")[0]) if text else 0


def between_checkpoints(driver, host, port, root: Path, work: Path):
    """7. What a page shows of a sweep between its checkpoints (issue 36)."""
    import io
    import json

    import pyarrow.parquet as pq

    base = f"http://{host}:{port}"
    spec = work / "steady.toml"
    spec.write_text(STEADY)
    out = root / "steady"
    started = time.time()
    sweep = subprocess.Popen([str(BIN), "sweep", str(spec), "--out", str(out), "--threads", "2",
                              "--progress", "none"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    page = browser()
    try:
        # The page, with the token in its URL, as soon as the folder is listed.
        while True:
            status, _ = raw_get(host, port, "/api/state?id=steady")
            if status == 200:
                break
            assert time.time() - started < 3, f"the sweep's folder not served within 3 s ({status})"
            time.sleep(0.05)
        page.get(f"{base}/sweep/steady?token={TOKEN}")
        opened = time.time() - started
        assert opened < 3, f"the page opened {opened:.1f} s after the sweep started"
        page.execute_script("window.__noReload = true;")
        wait(page, "a done count above 0", lambda d: page_count(d) > 0, 30)
        seen = time.time() - started
        assert seen < 30, f"the first done count came {seen:.1f} s in, after a regular checkpoint"
        print(f"serve-check: between checkpoints: page opened {opened:.1f} s after the start, "
              f"a done count ({page_count(page)}) at {seen:.1f} s, parts then: {part_count(out)}")
        # Paused while its progress file holds jobs not checkpointed (the next regular
        # checkpoint is 30 s off), the page shows the file's count, more than the parts hold.
        while True:
            assert sweep.poll() is None, "the sweep ended before the check"
            assert time.time() - started < 30, "no jobs waiting for a checkpoint in 30 s"
            try:
                record = json.loads((out / "progress-all.json").read_text())
            except (OSError, ValueError):
                record = {}
            if record.get("saved", 0) > 0 and record.get("unsaved", 0) > 0:
                sweep.send_signal(signal.SIGSTOP)
                record = json.loads((out / "progress-all.json").read_text())
                break
            time.sleep(0.05)
        wait(page, "the progress file's count", lambda d: page_count(d) == record["done"], 10)
        assert record["done"] > record["saved"], record
        note = page.find_element(By.CSS_SELECTOR, "#status .next-checkpoint").text
        assert "diagram updates at the next checkpoint" in note, note
        print(f"serve-check: paused: the page shows {record['done']} done, the parts hold "
              f"{record['saved']}; it says {note!r}")
        # The diagram of the early checkpoint, without a reload.
        img = wait(page, "the diagram of the early checkpoint",
                   lambda d: d.find_element(By.CSS_SELECTOR, "img.diagram"), 30)
        wait(page, "the diagram loaded",
             lambda d: d.execute_script("return arguments[0].naturalWidth > 0;", img))
        assert page.execute_script("return window.__noReload === true;"), "the page reloaded"
        shot(page, "11-between-checkpoints.png")
        # Hover across the plot box, left to right, until a cell computed so far shows its
        # value with its error and realizations (the others say "not computed yet").
        w, h = img.size["width"], img.size["height"]
        texts = []
        for fx in [-0.38, -0.3, -0.2, -0.12, -0.04, 0.04, 0.12]:
            for fy in [-0.25, 0.0, 0.2]:
                ActionChains(page).move_to_element_with_offset(img, int(w * fx), int(h * fy)).perform()
                try:
                    hover = wait(page, "the hover's value", lambda d: d.find_element(
                        By.CSS_SELECTOR, "figure .hover:not([hidden]) .hover-value"), 5)
                    texts.append(page.execute_script(
                        "return document.querySelector('figure .hover:not([hidden])').innerText;"))
                except Exception:
                    continue
                if "±" in texts[-1]:
                    break
            if texts and "±" in texts[-1]:
                break
        assert texts and "±" in texts[-1] and "realization" in texts[-1], texts
        print(f"serve-check: hover: {texts[-1]!r} (and {len(texts) - 1} cells before it)")
        shot(page, "12-hover.png")
        # The observable selector: the first figure redrawn for polarization.
        select = page.find_element(By.CSS_SELECTOR, "select.obs[data-n='0']")
        page.execute_script(
            "arguments[0].value = 'polarization'; arguments[0].dispatchEvent(new Event('change'));",
            select)
        wait(page, "the figure drawn for polarization", lambda d: d.execute_script(
            "const i = document.querySelector(\"img.diagram[data-n='0']\");"
            "return i.src.includes('obs=polarization') && i.complete && i.naturalWidth > 0;"), 30)
        png = page.find_element(By.CSS_SELECTOR, "figure .download-png").get_attribute("href")
        assert "obs=polarization" in png and "format=png" in png, png
        shot(page, "13-polarization.png")
        # The page's summary.parquet link: a table of the jobs checkpointed so far.
        href = page.find_element(By.CSS_SELECTOR, "a.download[data-file='summary.parquet']") \
            .get_attribute("href")
        status, body = raw_get(host, port, href[len(base):])
        assert status == 200, (status, body[:200])
        table = pq.read_table(io.BytesIO(body))
        assert table.num_rows > 0 and "theta_err_mean" in table.column_names, table.schema
        print(f"serve-check: downloaded summary.parquet: {table.num_rows} points, "
              f"{len(table.column_names)} columns")
    finally:
        page.quit()
        if sweep.poll() is None:
            sweep.send_signal(signal.SIGCONT)
            sweep.send_signal(signal.SIGINT)
            try:
                sweep.wait(timeout=60)
            except subprocess.TimeoutExpired:
                sweep.kill()


def click_and_replay(driver, host, port):
    base = f"http://{host}:{port}"
    # 3. A click on the middle of the first diagram's plot box (left of the colour bar).
    driver.get(base + "/sweep/live")
    img = wait(driver, "a diagram", lambda d: d.find_element(By.CSS_SELECTOR, "img.diagram"))
    wait(driver, "the image loaded", lambda d: d.execute_script("return arguments[0].naturalWidth > 0;", img))
    w = img.size["width"]
    ActionChains(driver).move_to_element_with_offset(img, -int(w * 0.12), 0).click().perform()
    table = wait(driver, "the point's rows", lambda d: d.find_element(By.CSS_SELECTOR, "#point-rows table"))
    hint = driver.find_element(By.ID, "point-hint").text
    cols = len(table.find_elements(By.CSS_SELECTOR, "tr:first-child th")) - 1
    assert cols == 4, f"{cols} realizations shown, not 4"
    print(f"serve-check: click -> {hint!r}, {cols} realizations")
    driver.find_elements(By.CSS_SELECTOR, "button.replay-snapshot")[1].click()
    wait(driver, "the replay's snapshot",
         lambda d: d.execute_script(
             "const i = document.getElementById('replay-image');"
             "return i && i.dataset.what === 'snapshot' && i.complete && i.naturalWidth > 0;"), 120)
    driver.execute_script("document.getElementById('replay').scrollIntoView();")
    shot(driver, "5-point-and-snapshot.png")
    driver.find_elements(By.CSS_SELECTOR, "button.replay-animation")[1].click()
    wait(driver, "the replay's animation",
         lambda d: d.execute_script(
             "const i = document.getElementById('replay-image');"
             "return i && i.dataset.what === 'animation' && i.complete && i.naturalWidth > 0;"), 180)
    shot(driver, "6-animation.png")


def traversal(driver, host, port):
    base = f"http://{host}:{port}"
    for path in ["/sweep/..%2F..%2Fetc%2Fpasswd", "/api/state?id=..%2F..%2Fetc",
                 "/sweep/%2e%2e/%2e%2e/etc/passwd", "/api/figure?id=/etc/passwd&n=0"]:
        status, body = raw_get(host, port, path)
        assert status == 400, f"{path}: {status} {body[:200]!r}"
        assert b"not a sweep id" in body, body
    status, _ = raw_get(host, port, "/sweep/../../etc/passwd")
    assert 400 <= status < 500, status
    driver.get(base + "/sweep/..%2F..%2Fetc%2Fpasswd")
    assert "not a sweep id" in driver.page_source
    shot(driver, "7-traversal-refused.png")
    print("serve-check: traversal attempts refused (400 with a message)")


def refusals(host, port):
    """6. Without the token, or under a foreign name, nothing is answered: plain HTTP, then a
    browser with no cookie that resolves evil.example to 127.0.0.1 (a DNS rebinding attack's
    view of the server)."""
    for path in ["/", "/api/sweeps", "/sweep/live", "/assets/app.js"]:
        status, body = raw_get(host, port, path, token=False)
        assert status == 403 and b"open the URL it printed" in body, f"{path}: {status} {body[:200]!r}"
        status, body = raw_get(host, port, path, host_header=f"evil.example:{port}")
        assert status == 403 and b"evil.example" in body, f"{path}: {status} {body[:200]!r}"
    status, _ = raw_get(host, port, f"/?token={'0' * len(TOKEN)}", token=False)
    assert status == 403, status
    print("serve-check: no token, a wrong one, or Host: evil.example: refused (403) on every route")
    other = browser("--host-resolver-rules=MAP evil.example 127.0.0.1")
    try:
        other.get(f"http://{host}:{port}/")
        assert "needs its token" in other.page_source, other.page_source[:500]
        shot(other, "9-no-token-refused.png")
        other.get(f"http://evil.example:{port}/?token={TOKEN}")
        assert "is refused" in other.page_source and "--allow-host" in other.page_source, \
            other.page_source[:500]
        shot(other, "10-foreign-host-refused.png")
    finally:
        other.quit()
    print("serve-check: a browser without the cookie, and one reaching the server as evil.example, "
          "are refused")


def make_grid100(root: Path, work: Path):
    spec = work / "grid100.toml"
    spec.write_text(BIG)
    started = time.time()
    subprocess.run([str(BIN), "sweep", str(spec), "--out", str(root / "grid100"), "--progress", "none"],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    print(f"serve-check: load: the 100 x 100 sweep ran in {time.time() - started:.1f} s")


def load_checks(driver, host, port, sweep_id="grid100"):
    base = f"http://{host}:{port}"
    times = []
    for i in range(6):
        driver.get(f"{base}/sweep/{sweep_id}")
        wait(driver, "the figures loaded", lambda d: d.execute_script(
            "return document.readyState === 'complete' && "
            "[...document.querySelectorAll('img.diagram')].every(i => i.complete && i.naturalWidth > 0);"))
        ms = driver.execute_script(
            "const n = performance.getEntriesByType('navigation')[0]; return n.loadEventEnd - n.startTime;")
        times.append(ms)
    shot(driver, f"8-{sweep_id.replace('/', '_')}.png")
    n_fig = len(driver.find_elements(By.CSS_SELECTOR, "img.diagram"))
    print(f"serve-check: load: {sweep_id}'s page ({n_fig} figures) in the browser, "
          f"navigation to load event with every figure: first (server draws) {times[0]:.0f} ms, "
          f"then {', '.join(f'{t:.0f}' for t in times[1:])} ms")

    def page_load(_):
        paths = [f"/sweep/{sweep_id}", f"/api/state?id={sweep_id}"] + [
            f"/api/figure?id={sweep_id}&n={k}" for k in range(n_fig)]
        t = time.time()
        for p in paths:
            status, body = raw_get(host, port, p)
            if status != 200 or not body:
                return (p, status, time.time() - t)
        return (None, 200, time.time() - t)

    for round_ in range(2):
        started = time.time()
        with concurrent.futures.ThreadPoolExecutor(max_workers=50) as pool:
            results = list(pool.map(page_load, range(50)))
        wall = time.time() - started
        errors = [r for r in results if r[0] is not None]
        assert not errors, f"errors under load: {errors[:5]}"
        per = sorted(r[2] for r in results)
        print(f"serve-check: load: 50 concurrent page loads ({2 + n_fig} requests each) on loopback, "
              f"round {round_ + 1}: no error, all done in {wall:.2f} s, per load median "
              f"{per[25]:.2f} s, slowest {per[-1]:.2f} s")


def load_only(root: Path, sweep_id: str):
    """The load check alone, on a sweep folder that exists (`--load ROOT ID`)."""
    work = Path(tempfile.mkdtemp(prefix="serve-load-"))
    proc, host, port = start_server(root, work / "cache")
    driver = browser()
    try:
        login(driver, host, port)
        load_checks(driver, host, port, sweep_id)
    finally:
        driver.quit()
        proc.terminate()
        proc.wait()
        shutil.rmtree(work, ignore_errors=True)


def main():
    ART.mkdir(parents=True, exist_ok=True)
    if "--load" in sys.argv:
        i = sys.argv.index("--load")
        return load_only(Path(sys.argv[i + 1]), sys.argv[i + 2])
    work = Path(tempfile.mkdtemp(prefix="serve-check-"))
    root = work / "results"
    root.mkdir()
    proc, host, port = start_server(root, work / "cache")
    assert host == "127.0.0.1", host
    driver = browser()
    try:
        between_checkpoints(driver, host, port, root, work)
        out = live_checks(driver, host, port, root, work)
        before = listing(out)
        click_and_replay(driver, host, port)
        traversal(driver, host, port)
        refusals(host, port)
        assert listing(out) == before, "the sweep folder changed while it was served"
        assert not any((out / n).exists() for n in ["snapshot.png", "animation.gif"])
        make_grid100(root, work)
        load_checks(driver, host, port)
    finally:
        driver.quit()
        proc.send_signal(2)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
        shutil.rmtree(work, ignore_errors=True)
    assert proc.returncode == 0, f"serve exited {proc.returncode} after Ctrl-C"
    print("serve-check: OK")


if __name__ == "__main__":
    main()

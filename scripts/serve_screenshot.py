#!/usr/bin/env python3
"""The README's screenshot of `flocksweep serve`: a sweep's page with a point clicked and its
replay's snapshot shown, taken with headless Chromium (as .ci/serve-check.sh installs it).

usage: serve_screenshot.py FLOCKSWEEP_BINARY RESULTS_DIR SWEEP_ID OUT.png [FX FY]

FX, FY: where to click, as fractions of the first diagram's width and height (default 0.3,
0.6). Needs selenium (pip install selenium) and Debian's chromium and chromium-driver.
"""

import re
import shutil
import subprocess
import sys
import tempfile

from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from serve_browser import browser, wait  # noqa: E402

binary, results, sweep_id, out = sys.argv[1:5]
fx, fy = (float(v) for v in sys.argv[5:7]) if len(sys.argv) > 6 else (0.3, 0.6)
cache = tempfile.mkdtemp(prefix="serve-shot-")
proc = subprocess.Popen([binary, "serve", results, "--port", "0", "--cache", cache],
                        stdout=subprocess.PIPE, text=True)
# The URL the server prints carries its token: opening it sets the cookie.
m = re.search(r"http://([0-9.:]+)/\?token=(\S+)", proc.stdout.readline())
addr, token = m.group(1), m.group(2)
driver = browser()
try:
    driver.set_window_size(1500, 1000)
    driver.get(f"http://{addr}/sweep/{sweep_id}?token={token}")
    img = wait(driver, "a diagram", lambda d: d.find_element(By.CSS_SELECTOR, "img.diagram"))
    wait(driver, "the image", lambda d: d.execute_script("return arguments[0].naturalWidth > 0;", img))
    w, h = img.size["width"], img.size["height"]
    ActionChains(driver).move_to_element_with_offset(img, int((fx - 0.5) * w), int((fy - 0.5) * h)).click().perform()
    wait(driver, "the rows", lambda d: d.find_element(By.CSS_SELECTOR, "#point-rows table"))
    driver.find_elements(By.CSS_SELECTOR, "button.replay-snapshot")[0].click()
    wait(driver, "the snapshot", lambda d: d.execute_script(
        "const i = document.getElementById('replay-image'); return i && i.complete && i.naturalWidth > 0;"), 300)
    driver.execute_script("window.scrollTo(0, 0); document.getElementById('point').scrollTop = 0;")
    driver.save_screenshot(out)
    print(out)
finally:
    driver.quit()
    proc.terminate()
    proc.wait()
    shutil.rmtree(cache, ignore_errors=True)

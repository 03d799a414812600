#!/usr/bin/env python3
"""The console in a real browser: headless Chromium (Debian's `chromium`) driven by playwright.

Loads the page, starts a simulated real-time trial, sees the plot update and the outcome
appear, starts a second one, opens a second page mid-trial (it fills in the samples it missed
from the record), presses STOP and sees it recorded as an operator stop, stops a third with
the Space key, stops one during its hold after a success (the outcome stands, said so), runs
a gated one and sees both channels (the tip's impedance and the confirmation's verdict), and
sees the connection state turn to lost when the server goes.
Measures the CPU of the open page (all of Chromium's processes), idle and during a 1 kHz
trial, in a Chromium of its own that nothing drives (playwright's instrumentation, its CDP
events for every Server-Sent Event, would be counted as the page's).

Usage: console.py VENA_BINARY [--screenshots DIR]
Every wait is bounded; the server listens on 127.0.0.1 only.
"""

import json
import os
import re
import subprocess
import sys
import tempfile
import time
import urllib.request

from playwright.sync_api import sync_playwright

CHROMIUM = os.environ.get("VENA_CHROMIUM", "/usr/bin/chromium")
# One of vena-vision's test images (VEINCV-RL, MIT: crates/vena-vision/tests/data/veins/LICENSE).
VEIN_IMAGE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "vena-vision",
                          "tests", "data", "veins", "images", "Image_F_21_low_2_on_144_4_R.png")
# Without these, Chromium's background connections fail on a closed network.
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
TICK = os.sysconf("SC_CLK_TCK")


def start_server(vena, db):
    proc = subprocess.Popen([vena, "serve", "--addr", "127.0.0.1:0", "--db", db],
                            stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    m = re.match(r"serve: (http://127\.0\.0\.1:\d+)", line)
    assert m, f"unexpected first line: {line!r}"
    return proc, m.group(1)


def cpu_s(profile_dir):
    """User + system CPU time, in s, of every process started with this --user-data-dir."""
    total = 0
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                if profile_dir.encode() not in f.read():
                    continue
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += int(fields[11]) + int(fields[12])
        except OSError:
            continue
    return total / TICK


def api(url, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.load(r)


def cpu_share(profile_dir, seconds):
    """The CPU of the processes of `profile_dir` over `seconds`, in cores."""
    c0, t0 = cpu_s(profile_dir), time.monotonic()
    time.sleep(seconds)
    return (cpu_s(profile_dir) - c0) / (time.monotonic() - t0)


def page_cpu(vena, work):
    """(idle, during a 1 kHz trial) CPU of one open page, in cores, over 3 s each.

    A console of its own (its own database) and a Chromium of its own that only shows the page,
    as an operator's would: the trial is started and stopped through the API, and the page
    picks it up as it does any trial started elsewhere (its 1 s status poll).
    """
    server, base = start_server(vena, os.path.join(work, "cpu.db"))
    profile_dir = os.path.join(work, "chromium-cpu")
    browser = subprocess.Popen([CHROMIUM, *ARGS, f"--user-data-dir={profile_dir}", "--window-size=1280,800",
                                base + "/"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(5)  # the page loads and settles (on a busy host, loading takes seconds)
        idle = cpu_share(profile_dir, 3)
        run = api(base + "/api/runs", {"rate_hz": 1000, "speed_mm_s": 0.6, "realtime": True})
        time.sleep(2)  # the page's poll finds the trial and its stream starts
        status = api(base + "/api/status")
        assert status["running"] == run["id"] and status["watching"] == 1, status
        trial = cpu_share(profile_dir, 3)
        api(f"{base}/api/runs/{run['id']}/stop", {})
        return idle, trial
    finally:
        browser.terminate()
        browser.wait(timeout=20)
        server.terminate()
        server.wait(timeout=20)


def main():
    vena = sys.argv[1]
    shots = sys.argv[sys.argv.index("--screenshots") + 1] if "--screenshots" in sys.argv else None
    work = tempfile.mkdtemp(prefix="vena-browser-")
    page_idle, page_trial = page_cpu(vena, work)
    profile_dir = os.path.join(work, "chromium-profile")
    server, base = start_server(vena, os.path.join(work, "trials.db"))
    try:
        with sync_playwright() as p:
            # A fresh profile (--user-data-dir), which playwright takes as a persistent context.
            browser = p.chromium.launch_persistent_context(
                profile_dir, executable_path=CHROMIUM, args=ARGS,
                viewport={"width": 1280, "height": 800})
            page = browser.new_page()
            errors = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(base + "/", timeout=15000)
            page.wait_for_selector("#conn.ok", timeout=10000)
            page.wait_for_timeout(2000)  # the load's own work done
            i0, it0 = cpu_s(profile_dir), time.monotonic()
            page.wait_for_timeout(3000)
            idle = (cpu_s(profile_dir) - i0) / (time.monotonic() - it0)

            # 1. A simulated real-time trial: the plot updates, the outcome appears.
            page.click("#start")
            page.wait_for_function("window.venaStats.redraws > 5", timeout=10000)
            page.wait_for_selector("#outcome[data-outcome]", timeout=30000)
            stats = page.evaluate("window.venaStats")
            assert stats["samples"] > 20 and stats["redraws"] > 5, stats
            text = page.inner_text("#outcome")
            assert "Success" in text and "recorded as trial 1" in text, text
            page.wait_for_selector("#trials tbody tr[data-id='1']", timeout=5000)
            page.click("#trials tbody tr[data-id='1']")
            page.wait_for_selector("#detail:not(.hidden)", timeout=5000)
            page.wait_for_timeout(300)
            if shots:
                page.evaluate("window.scrollTo(0, 0)")
                page.screenshot(path=os.path.join(shots, "console.png"), full_page=True)

            # 2. A second trial at 1 kHz, slow (0.6 mm/s: the entry is > 5 s away): the page's CPU over
            # 3 s of it, then STOP.
            page.fill("input[name=rate_hz]", "1000")
            page.fill("input[name=speed_mm_s]", "0.6")
            page.click("#start")
            page.wait_for_selector("#outcome.running", timeout=5000)
            page.wait_for_function("window.venaStats.samples > 300", timeout=10000)
            c0, t0 = cpu_s(profile_dir), time.monotonic()
            page.wait_for_timeout(3000)
            c1, t1 = cpu_s(profile_dir), time.monotonic()
            fps = page.inner_text("#fps")
            page.click("#stop")
            try:
                page.wait_for_selector("#outcome[data-stop-reason=operator_stop]", timeout=15000)
            except Exception:
                print("outcome:", page.inner_text("#outcome"), page.inner_text("#form-error"), page.evaluate("window.venaStats"), file=sys.stderr)
                page.screenshot(path=os.path.join(work, "failed.png"))
                print("screenshot", os.path.join(work, "failed.png"), file=sys.stderr)
                raise
            text = page.inner_text("#outcome")
            assert "Stopped by the operator" in text and "recorded as trial 2" in text, text
            assert "the operator's stop ended the trial first" in text, text
            record = api(base + "/api/trials/2")
            assert record["metrics"]["stop_reason"] == "operator_stop", record
            assert record["status"] == "complete", record
            frames = int(fps.split()[0])
            assert frames >= 20, f"display at {fps}"

            # 3. The Space key stops too.
            page.click("#start")
            page.wait_for_selector("#outcome.running", timeout=5000)
            page.wait_for_function("window.venaStats.ends === 2 && document.querySelector('#stop').disabled === false", timeout=5000)
            page.wait_for_timeout(500)
            page.keyboard.press("Space")
            page.wait_for_selector("#outcome[data-stop-reason=operator_stop]", timeout=15000)
            assert api(base + "/api/trials/3")["metrics"]["stop_reason"] == "operator_stop"

            # 3b. A trial planned from a vein image (the start form's path): a file that is not
            # a PNG is refused with the CLI's message; a NIR image's chosen site is shown live
            # and in the trial's details, with its overlay.
            page.wait_for_function("window.venaStats.ends === 3", timeout=5000)
            page.fill("input[name=rate_hz]", "")
            page.fill("input[name=speed_mm_s]", "")
            page.fill("input[name=target_image]", os.path.abspath(__file__))
            page.click("#start")
            page.wait_for_function("document.querySelector('#form-error').textContent.includes('not a PNG image')", timeout=5000)
            page.fill("input[name=target_image]", VEIN_IMAGE)
            page.fill("input[name=mm_per_px]", "0.4")
            page.click("#start")
            page.wait_for_function("document.querySelector('#site').textContent.startsWith('image site #')", timeout=5000)
            page.wait_for_function("window.venaStats.ends === 4", timeout=30000)
            text = page.inner_text("#outcome")
            assert "recorded as trial 4" in text, text
            record = api(base + "/api/trials/4")
            assert len(record["config"]["target_image"]["sha256"]) == 64, record
            page.click("#trials tbody tr[data-id='4']")
            page.wait_for_function("document.querySelector('#metrics').textContent.includes('vein image')", timeout=5000)
            page.wait_for_function("document.querySelector('#overlay').naturalWidth > 0", timeout=10000)
            page.fill("input[name=target_image]", "")
            page.fill("input[name=mm_per_px]", "")

            if shots:
                tablet = browser.new_page()
                tablet.set_viewport_size({"width": 820, "height": 1180})
                tablet.goto(base + "/", timeout=15000)
                tablet.wait_for_selector("#conn.ok", timeout=10000)
                tablet.wait_for_selector("#trials tbody tr[data-id='2']", timeout=5000)
                tablet.click("#trials tbody tr[data-id='2']")
                tablet.wait_for_selector("#detail:not(.hidden)", timeout=5000)
                tablet.wait_for_timeout(300)
                tablet.evaluate("window.scrollTo(0, 0)")
                tablet.screenshot(path=os.path.join(shots, "console-tablet.png"), full_page=True)
                tablet.close()

            # 3c. An operator stop during the hold, after a success: the outcome stands, and
            # the banner says which (issue 26 item 8). The page stops as soon as it shows the
            # hold (0.5 s long).
            page.wait_for_function("window.venaStats.ends === 4", timeout=5000)
            page.evaluate("""() => {
                const el = document.querySelector('#phase');
                const mo = new MutationObserver(() => {
                    if (el.textContent === 'hold') { mo.disconnect(); stop(); }
                });
                mo.observe(el, { childList: true, characterData: true, subtree: true });
            }""")
            page.click("#start")
            page.wait_for_function("window.venaStats.ends === 5", timeout=30000)
            record = api(base + "/api/trials/5")
            m = record["metrics"]
            assert record["outcome"] == "success", record
            assert "operator_stop" in (m.get("stop_reason"), record.get("abort"), m.get("abort")), record
            text = page.inner_text("#outcome")
            assert text.startswith("Success") and "it stands" in text, text
            assert page.evaluate("live.t.length") > 0

            # 3d. A page opened mid-trial fills in, from the record, the samples from before it
            # opened (its plot starts at the trial's start), and after the end its plot holds
            # the whole record, never nothing (issue 26 item 8).
            run = api(base + "/api/runs", {"rate_hz": 1000, "speed_mm_s": 0.6, "realtime": True})
            time.sleep(1.5)
            late = browser.new_page()
            late.on("pageerror", lambda e: errors.append(str(e)))
            late.goto(base + "/", timeout=15000)
            late.wait_for_function("window.venaStats.filled > 50 && window.venaStats.samples > 0", timeout=15000)
            first_t = late.evaluate("live.t[0]")
            assert first_t is not None and first_t < 0.1, f"the late page's plot starts at {first_t} s"
            api(f"{base}/api/runs/{run['id']}/stop", {})
            late.wait_for_selector("#outcome[data-stop-reason=operator_stop]", timeout=15000)
            late.wait_for_function("window.venaStats.filled > 150 && live.t.length > 150 && live.t[0] < 0.1", timeout=10000)
            late.close()
            page.wait_for_function("window.venaStats.ends === 6", timeout=10000)

            # 3e. Both channels (issue 27): a gated trial on the simulated rig's impedance
            # meter shows the tip's impedance live beside the detector, and the confirmation's
            # verdict; the trial's figure has the impedance under the force.
            # The page shows the newest reading and verdict: blood while the needle rests in
            # the vein, over range once it is withdrawn into the air. Every text each line
            # showed is kept, and blood must be among them.
            page.evaluate("""() => {
                window.venaShown = { confirmation: [], impedance: [] };
                for (const id of ['confirmation', 'impedance']) {
                    const el = document.getElementById(id);
                    new MutationObserver(() => window.venaShown[id].push(el.textContent))
                        .observe(el, { childList: true, characterData: true, subtree: true });
                }
            }""")
            page.select_option("select[name=confirm]", "gate")
            page.click("#start")
            page.wait_for_function("document.querySelector('#impedance').textContent.includes('Ω')", timeout=10000)
            page.wait_for_function("window.venaStats.ends === 7", timeout=30000)
            shown = page.evaluate("window.venaShown")
            assert any(t.startswith("blood since") for t in shown["confirmation"]), shown["confirmation"]
            assert any(t.endswith("blood") and "Ω" in t for t in shown["impedance"]), shown["impedance"][-20:]
            assert "Success" in page.inner_text("#outcome"), page.inner_text("#outcome")
            record = api(base + "/api/trials/7")
            assert record["metrics"]["verdict_at_rest"] == "blood", record
            page.select_option("select[name=confirm]", "")

            # The report's views: Table 2 (paper vs vena) and the cohort summary.
            page.click(".tab[data-view=table2]")
            page.wait_for_function("document.querySelectorAll('#table2 tbody tr').length === 12", timeout=60000)
            page.click(".tab[data-view=cohort]")
            page.wait_for_selector("#cohort tbody tr", timeout=5000)
            page.click(".tab[data-view=list]")

            # 4. The server goes: the page says the connection is lost.
            server.terminate()
            server.wait(timeout=20)
            page.wait_for_selector("#conn.lost", timeout=6000)
            page.evaluate("window.scrollTo(0, 0)")
            if shots:
                page.screenshot(path=os.path.join(shots, "console-lost.png"))
            assert not errors, errors
            browser.close()
        cpu = c1 - c0
        print(f"browser: ok; display {fps}; one open page: {100 * page_trial:.0f}% of one core during a "
              f"1 kHz trial, {100 * page_idle:.1f}% idle (Chromium's processes, 3 s each); driven by "
              f"playwright: {100 * cpu / (t1 - t0):.0f}% during the trial, {100 * idle:.1f}% idle")
    finally:
        if server.poll() is None:
            server.terminate()
            server.wait(timeout=20)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""The live view of `sylva run`, end to end, in headless Chromium (docs/RUNTIME.md "Live view").

    live_view.py --sylva SYLVA --recording REC.mcap --config CONFIG.toml --work DIR
                 [--screenshot FILE.png]

A replay paced in real time (speed 0.25 by default) with live_view.enabled, port 0 and linger_s. While it runs:
  * every server-sent event arrives within a second of the snapshot's publication (the
    snapshot's published_unix_ms against the arrival time), and the versions increase;
  * mid-replay (mission "running", at least two payloads in), Chromium draws /?once: the trees
    in the DOM (data-tree-id, data-state) equal /api/trees of the version the page says it drew
    (<body data-version>), and the per-state counts equal /api/status's; a screenshot is taken;
  * a second Chromium opened mid-replay on the live page (/, subscribed to /events) follows the
    events to the end: its DOM shows the final, finished snapshot.
After the end: exit status 0, and the final /api/trees (fetched while the daemon lingers) lists
exactly the trees of trees.csv, with the same reconstructed flags.
Exit 77 (ctest SKIP_RETURN_CODE) when chromium is not installed.
"""
import argparse
import atexit
import csv
import http.client
import json
import os
import re
import shutil
import subprocess
import sys
import threading
import time
import urllib.request

failures = []


def check(ok, message):
    print(("ok: " if ok else "FAIL: ") + message, flush=True)
    if not ok:
        failures.append(message)


def get(port, path):
    with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=10) as r:
        return json.loads(r.read().decode())


def chromium_command():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def chromium(browser, url, work, extra, timeout_s=120):
    # Root in CI: no sandbox. A fresh profile per run; no GPU on a headless machine.
    profile = os.path.join(work, "profile-" + str(time.monotonic_ns()))
    cmd = [browser, "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           "--no-first-run", "--user-data-dir=" + profile] + extra + [url]
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout_s)
    return r.returncode, r.stdout.decode(errors="replace")


def dom_trees(dom):
    trees = {}
    for m in re.finditer(r"<circle\b[^>]*>", dom):
        tag = m.group(0)
        tid = re.search(r'data-tree-id="(\d+)"', tag)
        state = re.search(r'data-state="([a-z]+)"', tag)
        if tid and state:
            trees[int(tid.group(1))] = state.group(1)
    return trees


def body_attr(dom, name):
    m = re.search(r"<body\b[^>]*\bdata-" + name + r'="([^"]*)"', dom)
    return m.group(1) if m else None


class EventListener(threading.Thread):
    """Reads /events; records (arrival unix ms, version) of each snapshot event."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.port, self.events, self.error = port, [], None

    def run(self):
        try:
            conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=30)
            conn.request("GET", "/events")
            r = conn.getresponse()
            if r.status != 200 or "text/event-stream" not in r.getheader("Content-Type", ""):
                self.error = f"/events: HTTP {r.status} {r.getheader('Content-Type')}"
                return
            name = None
            while True:
                line = r.fp.readline()
                if not line:
                    return  # the server ended the stream (mission over)
                line = line.decode().rstrip("\r\n")
                if line.startswith("event: "):
                    name = line[7:]
                elif line.startswith("data: ") and name == "snapshot":
                    data = json.loads(line[6:])
                    self.events.append((time.time() * 1000.0, data["version"],
                                        data["published_unix_ms"]))
        except Exception as e:  # a timeout or reset: reported by the test
            self.error = f"/events: {e}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sylva", required=True)
    ap.add_argument("--recording", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--screenshot", help="also copy the mid-replay screenshot here")
    ap.add_argument("--speed", default="0.25", help="replay speed (0.25: 32 s for the 8 s walk)")
    ap.add_argument("--min-payloads", type=int, default=2,
                    help="payloads processed before the browser looks")
    a = ap.parse_args()

    browser = chromium_command()
    if browser is None:
        print("SKIP: chromium is not installed (Debian package `chromium`; "
              "toolchains/install-deps-debian.sh installs it): the live view's browser test "
              "did not run")
        return 77
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    out = os.path.join(a.work, "out")
    log_path = os.path.join(a.work, "run.log")
    log = open(log_path, "w")
    daemon = subprocess.Popen([a.sylva, "run", "--replay", a.recording, "--speed", a.speed,
                               "--config", a.config, "--out", out, "--reconstruct-all"],
                              stdout=log, stderr=subprocess.STDOUT)
    atexit.register(lambda: daemon.poll() is None and daemon.kill())  # also when a check throws
    port = None
    for _ in range(600):
        text = open(log_path).read()
        m = re.search(r"live view: http://127\.0\.0\.1:(\d+)/", text)
        if m:
            port = int(m.group(1))
            break
        if daemon.poll() is not None:
            break
        time.sleep(0.1)
    if port is None:
        print(open(log_path).read())
        print("FAIL: the daemon did not print the live view's address")
        daemon.kill()
        return 1
    print(f"live view on port {port}", flush=True)
    listener = EventListener(port)
    listener.start()

    # Mid-replay: --min-payloads in, the mission still running.
    status = None
    for _ in range(600):
        status = get(port, "/api/status")
        if status["payloads"] >= a.min_payloads or status["mission"] != "running":
            break
        time.sleep(0.1)
    check(status["mission"] == "running" and status["payloads"] >= a.min_payloads,
          f"mid-replay snapshot: mission {status['mission']}, {status['payloads']} payloads")

    # The live page, subscribed: it runs until the server closes its stream at the end.
    follower = {}

    def follow():
        follower["result"] = chromium(browser, f"http://127.0.0.1:{port}/", a.work,
                                      ["--virtual-time-budget=3000", "--dump-dom"], 300)

    follower_thread = threading.Thread(target=follow, daemon=True)
    follower_thread.start()

    # A still image of the walk (the page without a subscription, ?once), then its DOM.
    shot = os.path.join(a.work, "live_view.png")
    rc, _ = chromium(browser, f"http://127.0.0.1:{port}/?once", a.work,
                     ["--virtual-time-budget=5000", "--window-size=1280,800",
                      "--screenshot=" + shot])
    png_ok = os.path.exists(shot) and open(shot, "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    check(rc == 0 and png_ok and os.path.getsize(shot) > 10000,
          f"screenshot {shot} ({os.path.getsize(shot) if os.path.exists(shot) else 0} bytes)")
    # Still running once the screenshot is written: what it shows was drawn mid-replay.
    shot_mid_replay = get(port, "/api/status")["mission"] == "running"
    check(shot_mid_replay, "the screenshot was taken before the mission ended")
    rc, dom = chromium(browser, f"http://127.0.0.1:{port}/?once", a.work,
                       ["--virtual-time-budget=5000", "--dump-dom"])
    open(os.path.join(a.work, "mid_replay.html"), "w").write(dom)
    check(rc == 0, f"chromium --dump-dom exit status {rc}")
    version = body_attr(dom, "version")
    drawn = dom_trees(dom)
    check(version is not None and int(version) >= 1, f"the page drew snapshot {version}")
    check(body_attr(dom, "mission") == "running", f"the page drew the walk mid-replay "
          f"(mission {body_attr(dom, 'mission')})")
    if version is not None and int(version) >= 1:
        served = get(port, f"/api/trees?version={version}")
        served_status = get(port, f"/api/status?version={version}")
        expected = {t["id"]: t["state"] for t in served["trees"]}
        check(len(expected) > 0, f"snapshot {version} has {len(expected)} trees")
        check(drawn == expected, f"the trees drawn ({len(drawn)}) equal /api/trees?version="
              f"{version} ({len(expected)}): {sorted(drawn.items())} vs {sorted(expected.items())}")
        for state in ("detected", "waiting", "reconstructed"):
            n = sum(1 for s in drawn.values() if s == state)
            check(n == served_status["trees"][state],
                  f"{n} trees drawn {state}, status says {served_status['trees'][state]}")
        check(re.search(r'<polyline\b[^>]*id="path"', dom) is not None or
              get(port, f"/api/trajectory?version={version}")["points"] == [],
              "the trajectory is drawn")
    if a.screenshot and png_ok and shot_mid_replay:
        shutil.copyfile(shot, a.screenshot)
        print(f"wrote {a.screenshot}")

    # The end: the daemon finishes, writes its outputs and lingers; the final snapshot.
    final = None
    for _ in range(1200):
        try:
            s = get(port, "/api/status")
        except Exception:
            break
        if s["mission"] == "finished":
            final = s
            break
        time.sleep(0.1)
    check(final is not None, "the final snapshot says the mission finished")
    final_trees = None
    if final is not None:
        time.sleep(0.5)  # the outputs are written after the final publish
        final_trees = get(port, f"/api/trees?version={final['version']}")
    status_code = daemon.wait(timeout=300)
    log.close()
    print(open(log_path).read())
    check(status_code == 0, f"sylva run exit status {status_code}")

    # Server-sent events: increasing versions, each within a second of its publication.
    listener.join(timeout=30)
    check(listener.error is None, f"event stream: {listener.error or 'ended with the server'}")
    versions = [v for _, v, _ in listener.events]
    check(len(versions) >= 3 and versions == sorted(set(versions)),
          f"snapshot events in increasing order: {versions}")
    if final is not None:
        check(versions and versions[-1] == final["version"],
              f"the last event is the final snapshot {final['version']}")
    late = [(v, round(arrival - published)) for arrival, v, published in listener.events[1:]
            if arrival - published > 1000.0]  # the first event: the state at connection time
    check(not late, f"every event within 1 s of its publication (late: {late})")

    # The follower page ended on the final snapshot.
    follower_thread.join(timeout=300)
    if "result" in follower:
        rc, dom = follower["result"]
        open(os.path.join(a.work, "followed.html"), "w").write(dom)
        check(final is not None and body_attr(dom, "version") == str(final["version"]) and
              body_attr(dom, "mission") == "finished",
              f"the subscribed page followed the events to the final snapshot "
              f"(drew {body_attr(dom, 'version')}, final {final and final['version']})")
        if final_trees is not None:
            check(dom_trees(dom) == {t["id"]: t["state"] for t in final_trees["trees"]},
                  "the subscribed page draws the final trees")
    else:
        check(False, "the subscribed chromium did not finish")

    # The final trees equal the tree list the daemon wrote.
    if final_trees is not None:
        with open(os.path.join(out, "trees.csv")) as f:
            rows = {int(r["tree_id"]): r["reconstructed"] == "1" for r in csv.DictReader(f)}
        served = {t["id"]: t["state"] == "reconstructed" for t in final_trees["trees"]}
        check(served == rows, f"final /api/trees ({len(served)} trees) equals trees.csv "
              f"({len(rows)}): {sorted(served.items())} vs {sorted(rows.items())}")
        dbh_ok = all(t["dbh_m"] is None or t["state"] == "reconstructed"
                     for t in final_trees["trees"])
        check(dbh_ok, "only reconstructed trees carry a DBH")
    print(f"{len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Fly the contact tool live from Lichtblick's Teleop panel, headless, and report what happened.

usage: scripts/live-teleop-check.py [--hitch target/release/hitch] [--out DIR]

Starts `hitch run` on a 20 s contact_stationary (the plate 0.5 m ahead of the tip; a person at the
haptic master instead of the script) with `--live --live-wait`, opens the project's viewer (the
Lichtblick build in ../shared/viewer, through its Playwright venv) on the live connection with a
layout holding a 3-D panel, a plot of the contact's normal force and a Teleop panel publishing
geometry_msgs/Twist on /cmd_vel, holds the Teleop panel's up button (0.15 m/s toward the plate)
for 5 s, and writes screenshots before and after into DIR. Then prints the normal force from the
run's log at every 0.5 s and the run's contact metrics. Not part of CI (it needs Chromium and
the viewer's venv: run ../shared/viewer/check once to set them up)."""
import argparse, functools, http.server, json, os, shutil, socket, subprocess, sys, tempfile, threading, time
from urllib.parse import quote

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VIEWER = os.path.join(os.path.dirname(ROOT), "shared", "viewer")

LAYOUT = {
    "configById": {
        "3D!live": {
            "cameraState": {"distance": 2.2, "perspective": True, "phi": 65, "thetaOffset": 50, "target": [0, 0, 0],
                            "targetOffset": [0.4, 0, 0], "targetOrientation": [0, 0, 0, 1], "fovy": 45, "near": 0.01, "far": 5000},
            "followTf": "base_link", "followMode": "follow-position", "scene": {"transforms": {"labelSize": 0.05, "axisScale": 0.1}},
            "transforms": {},
            "topics": {"/scene": {"visible": True}}, "layers": {}, "publish": {"type": "point"}, "imageMode": {}},
        "Plot!force": {
            "paths": [{"value": "/contact.f_n", "enabled": True, "timestampMethod": "receiveTime"},
                      {"value": "/contact.fd_n", "enabled": True, "timestampMethod": "receiveTime"}],
            "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True, "isSynced": True,
            "xAxisVal": "timestamp", "followingViewWidth": 20},
        "Teleop!cmd": {"topic": "/cmd_vel", "publishRate": 10,
                       "upButton": {"field": "linear-x", "value": 0.15}, "downButton": {"field": "linear-x", "value": -0.15},
                       "leftButton": {"field": "linear-y", "value": 0.15}, "rightButton": {"field": "linear-y", "value": -0.15}},
    },
    "layout": {"direction": "row", "first": "3D!live",
               "second": {"direction": "column", "first": "Plot!force", "second": "Teleop!cmd", "splitPercentage": 55},
               "splitPercentage": 60},
    "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1.0},
}


class Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *a):
        pass


def serve(root):
    s = socket.socket(); s.bind(("127.0.0.1", 0)); port = s.getsockname()[1]; s.close()
    handler = functools.partial(Quiet, directory=root)
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", port), handler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return f"http://127.0.0.1:{port}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hitch", default=os.path.join(ROOT, "target", "release", "hitch"))
    ap.add_argument("--out", default="live-teleop")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    work = tempfile.mkdtemp(prefix="live-teleop-")
    # contact_stationary, 20 s of it.
    scen = os.path.join(work, "contact_live.toml")
    shipped = None
    for dirpath, _, files in os.walk(os.path.join(ROOT, "crates")):
        for f in files:
            if f == "contact_stationary.toml":
                shipped = os.path.join(dirpath, f)
    if shipped is None:
        sys.exit("contact_stationary.toml not found under crates/")
    lines = [("duration = 20.0" if l.startswith("duration") else l) for l in open(shipped).read().splitlines()]
    open(scen, "w").write("\n".join(lines) + "\n")
    log = os.path.join(work, "contact_live.mcap")
    run = subprocess.Popen([a.hitch, "run", scen, "--live", "127.0.0.1:0", "--live-wait", "--out", log],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = run.stderr.readline()
    addr = line.split("ws://")[1].split(" ")[0]
    threading.Thread(target=lambda: run.stderr.read(), daemon=True).start()
    os.symlink(os.path.join(VIEWER, "app"), os.path.join(work, "app"))
    json.dump(LAYOUT, open(os.path.join(work, "layout.json"), "w"))
    base = serve(work)
    url = f"{base}/app/?ds=foxglove-websocket&ds.url={quote('ws://' + addr, safe='')}&layoutUrl={quote(base + '/layout.json', safe='')}"
    console = []
    from playwright.sync_api import sync_playwright
    with sync_playwright() as pw:
        br = pw.chromium.launch(executable_path=shutil.which("chromium") or "/usr/bin/chromium", headless=True,
                                args=["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"])
        pg = br.new_context(viewport={"width": 1600, "height": 1000}).new_page()
        pg.on("console", lambda m: console.append(f"{m.type}: {m.text[:300]}"))
        pg.goto(url, wait_until="load", timeout=60000)
        time.sleep(6)
        pg.screenshot(path=os.path.join(a.out, "1-before.png"))
        # Hold the Teleop panel's up arrow: the first button of its directional pad.
        box = None
        for panel in pg.locator("[data-testid$='-Teleop!cmd'], [id*='Teleop']").all():
            box = panel.bounding_box()
        if box is None:
            # The Teleop panel is the lower right one: its pad is centred, the up arrow above the centre.
            box = {"x": 960, "y": 550, "width": 640, "height": 450}
        cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        up = (cx, cy - min(box["width"], box["height"]) * 0.3)
        pg.mouse.move(*up); pg.mouse.down(); time.sleep(5); pg.mouse.up()
        pg.screenshot(path=os.path.join(a.out, "2-pushing.png"))
        time.sleep(4)
        pg.screenshot(path=os.path.join(a.out, "3-after.png"))
        br.close()
    run.wait(timeout=120)
    open(os.path.join(a.out, "console.txt"), "w").write("\n".join(console))
    # The force trace and the metrics, from the log.
    try:
        from mcap.reader import make_reader
    except ImportError:
        print("pip install mcap to read the log's force trace:", log); return
    nxt = 0.0
    inputs = 0
    for _, ch, m in make_reader(open(log, "rb")).iter_messages(topics=["/contact", "/metrics", "/events"]):
        v = json.loads(m.data)
        if ch.topic == "/contact" and v["t"] >= nxt:
            print(f"t {v['t']:5.2f} s  in_contact {int(v['in_contact'])}  f_n {v['f_n']:6.3f} N  tip_x {v['tip_x']:.3f} m")
            nxt += 0.5
        elif ch.topic == "/events" and v["kind"] == "operator_input":
            inputs += 1
        elif ch.topic == "/metrics":
            print("metrics:", {k: v[k] for k in ("touchdowns", "contact_time_s", "contact_losses") if k in v})
    print(f"operator_input events: {inputs}; screenshots in {a.out}; log {log}")


if __name__ == "__main__":
    main()

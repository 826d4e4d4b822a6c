"""report.html in a real browser: headless Chromium driven over the DevTools protocol.

The page must load with no console error and no network request (it is
self-contained: plotly.js and the PNGs are inlined), every interactive figure
must render (a screenshot of it is not blank), every PNG must decode, and
clicking a legend entry must hide its traces and clicking again show them.

Skipped, with the reason, where no Chromium is installed (Debian: ``apt-get
install chromium``) or the ``websockets`` client (dev extra) is missing.
"""

from __future__ import annotations

import base64
import io
import json
import os
import re
import shutil
import subprocess
import time
import urllib.request

import numpy as np
import pytest

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def _browser() -> str | None:
    env = os.environ.get("IMPEDANCE_PBD_BROWSER")
    if env:
        return env
    return next((p for p in map(shutil.which, BROWSERS) if p), None)


BROWSER = _browser()
pytestmark = pytest.mark.skipif(
    BROWSER is None, reason="no Chromium browser installed (Debian: apt-get install chromium; "
                            "or set IMPEDANCE_PBD_BROWSER): the report's browser test is skipped")

ws_sync = pytest.importorskip("websockets.sync.client",
                              reason="the websockets client (dev extra) drives the browser")


class Page:
    """One browser tab over the DevTools protocol; events are kept in ``events``."""

    def __init__(self, ws_url: str) -> None:
        # entered like a context manager (closed by close()), as websockets asks
        self.ws = ws_sync.connect(ws_url, max_size=None, open_timeout=20).__enter__()
        self.events: list[dict] = []
        self._id = 0

    def send(self, method: str, timeout: float = 60.0, **params):
        self._id += 1
        mid = self._id
        self.ws.send(json.dumps({"id": mid, "method": method, "params": params}))
        deadline = time.monotonic() + timeout
        while True:
            msg = json.loads(self.ws.recv(timeout=max(0.1, deadline - time.monotonic())))
            if msg.get("id") == mid:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            if "method" in msg:
                self.events.append(msg)

    def pump(self, seconds: float) -> None:
        """Collect events for ``seconds``."""
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            try:
                msg = json.loads(self.ws.recv(timeout=left))
            except TimeoutError:
                return
            if "method" in msg:
                self.events.append(msg)

    def eval(self, expr: str):
        res = self.send("Runtime.evaluate", expression=expr, returnByValue=True,
                        awaitPromise=True)
        if "exceptionDetails" in res:
            raise RuntimeError(f"{expr[:60]}: {res['exceptionDetails']}")
        return res["result"].get("value")

    def wait_for(self, expr: str, timeout: float = 30.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            v = self.eval(expr)
            if v:
                return v
            self.pump(0.2)
        raise TimeoutError(expr)

    def click(self, x: float, y: float) -> None:
        for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
            self.send("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left",
                      clickCount=1 if kind != "mouseMoved" else 0)

    def screenshot(self, clip: dict) -> np.ndarray:
        from PIL import Image

        res = self.send("Page.captureScreenshot", format="png", captureBeyondViewport=True,
                        clip={**clip, "scale": 1})
        img = Image.open(io.BytesIO(base64.b64decode(res["data"]))).convert("RGB")
        return np.asarray(img)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from impedance_pbd.pipeline import load_task, run_task, summarize
    from impedance_pbd.report import write_pipeline_report

    res = run_task(load_task("wipe-laboratory"))
    out = tmp_path_factory.mktemp("report")
    return write_pipeline_report(res, summarize(res), out)


@pytest.fixture(scope="module")
def page(report, tmp_path_factory):
    profile = tmp_path_factory.mktemp("chromium-profile")
    proc = subprocess.Popen(
        [BROWSER, "--headless", "--no-sandbox", "--disable-gpu",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--no-first-run", "--no-default-browser-check", f"--user-data-dir={profile}",
         "--remote-debugging-port=0", "--remote-allow-origins=*", "--window-size=1280,1000",
         "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        port = None
        deadline = time.monotonic() + 60
        while port is None and time.monotonic() < deadline:
            line = proc.stderr.readline()
            if not line and proc.poll() is not None:
                break
            m = re.search(r"DevTools listening on ws://[^:]+:(\d+)/", line)
            if m:
                port = int(m.group(1))
        if port is None:
            pytest.fail(f"{BROWSER} did not start its DevTools endpoint")
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=20) as r:
            targets = json.load(r)
        tab = next(t for t in targets if t.get("type") == "page")
        pg = Page(tab["webSocketDebuggerUrl"])
        for domain in ("Runtime", "Log", "Page", "Network"):
            pg.send(f"{domain}.enable")
        pg.send("Emulation.setDeviceMetricsOverride", width=1280, height=1000,
                deviceScaleFactor=1, mobile=False)
        pg.send("Page.navigate", url=report.resolve().as_uri())
        pg.wait_for("document.readyState === 'complete'", timeout=60)
        pg.wait_for("Array.from(document.querySelectorAll('.plotly-graph-div'))"
                    ".every(d => d._fullLayout && d.querySelector('.main-svg'))", timeout=60)
        pg.pump(1.0)
        yield pg
        pg.ws.close()
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        proc.stderr.close()


def test_page_loads_without_console_errors_or_network(page):
    errors = []
    for e in page.events:
        m, p = e["method"], e.get("params", {})
        if m == "Runtime.exceptionThrown":
            errors.append(p["exceptionDetails"].get("text"))
        elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            errors.append([a.get("value", a.get("description")) for a in p.get("args", [])])
        elif m == "Log.entryAdded" and p["entry"].get("level") == "error":
            errors.append(p["entry"].get("text"))
    assert not errors, errors
    urls = [e["params"]["request"]["url"] for e in page.events
            if e["method"] == "Network.requestWillBeSent"]
    remote = [u for u in urls if not u.startswith(("file:", "data:", "about:"))]
    assert not remote, remote  # self-contained: nothing fetched from anywhere
    assert page.eval("typeof Plotly") == "object"


def test_every_figure_renders(page):
    n_png = page.eval("document.images.length")
    assert n_png >= 10
    assert page.eval("Array.from(document.images).every(i => i.complete && i.naturalWidth > 0)")
    plots = page.eval("""Array.from(document.querySelectorAll('.plotly-graph-div')).map(d => {
        const r = d.getBoundingClientRect();
        return {id: d.id, traces: d.data.length, x: r.left + window.scrollX,
                y: r.top + window.scrollY, w: r.width, h: r.height};
    })""")
    # demonstration, identification and one per replayed surface
    assert len(plots) >= 3 + 4, plots
    for p in plots:
        assert p["traces"] >= 2 and p["w"] > 300 and p["h"] > 300, p
        clip = {"x": p["x"], "y": p["y"], "width": p["w"], "height": p["h"]}
        img = page.screenshot(clip).astype(int)
        dark = (img.min(axis=2) < 200).mean()  # share of pixels that are not near-white
        # the same figure with every trace hidden: what the traces themselves painted
        page.eval(f"Plotly.restyle('{p['id']}', {{visible: false}}).then(() => true)")
        page.pump(0.3)
        bare = page.screenshot(clip).astype(int)
        page.eval(f"Plotly.restyle('{p['id']}', {{visible: true}}).then(() => true)")
        drawn = (np.abs(img - bare).max(axis=2) > 40).mean()
        assert dark > 0.005 and drawn > 0.003, (p["id"], dark, drawn)


def test_legend_click_toggles_traces(page):
    pid = page.eval("document.querySelectorAll('.plotly-graph-div')[0].id")
    item = page.eval(f"""(() => {{
        const gd = document.getElementById('{pid}');
        gd.scrollIntoView();
        const t = gd.querySelector('.legend .traces .legendtoggle');
        const r = t.getBoundingClientRect();
        return {{x: r.left + r.width / 2, y: r.top + r.height / 2,
                 group: gd.querySelector('.legend .traces').__data__[0].trace.legendgroup}};
    }})()""")
    state = (f"document.getElementById('{pid}')._fullData"
             f".filter(t => t.legendgroup === {json.dumps(item['group'])})"
             ".map(t => t.visible)")
    assert all(v is True for v in page.eval(state))
    page.pump(0.2)
    page.click(item["x"], item["y"])
    page.pump(0.8)  # plotly waits out the double-click interval
    hidden = page.eval(state)
    assert hidden and all(v == "legendonly" for v in hidden), hidden
    page.click(item["x"], item["y"])
    page.pump(0.8)
    assert all(v is True for v in page.eval(state))

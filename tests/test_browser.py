"""The scenario map and the Snakemake report of the quick run in a real headless browser.

A module fixture installs Debian's ``chromium`` if it is missing (``apt-get``, as the SLURM
test installs SLURM) and starts it headless; the tests drive it through the Chrome DevTools
protocol (a WebSocket, ``websocket-client``), which reports every console message and
uncaught exception of the page directly, so no chromedriver/selenium layer is needed.

* the quick run's ``map.html``: loads with no console error or exception, Bokeh has every
  layer by name with its data (route numbers equal ``routes.geojson``'s), each layer is
  rendered (has a view), one route set shown at first, the plot takes most of the window and
  the legend little of it, the service circle is as wide as it is high on screen, the
  selector switches the routes and the table, a click on the table's CGRfh head sorts it,
  the pointer's lon/lat are read out, hovering a route shows its numbers, and a screenshot
  is not blank;
* the same map with a SORA footprint GeoJSON written here: the footprint layers are drawn,
  off until their checkbox is ticked, then the shown set's only;
* ``snakemake --report``: the report opens with no console error, lists the map and the
  figures, and one figure opened from it shows its image; the map opened from the zip report
  draws its Bokeh document in the report's frame (the single-file report embeds it as a data:
  URL, which Chromium refuses over 2 MB).

Skipped, with the reason, only where chromium cannot be installed (no root, no network or no
apt-get); any failure after that is a failure.
"""

from __future__ import annotations

import base64
import io
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
import urllib.request
import zipfile
from pathlib import Path

import numpy as np
import pytest

from conftest import QUICK, snakemake
from uastpr.outputs import webmap
from uastpr.physics.grid import lonlat_transformer
from uastpr.planning.plan import ratio_tag

pytestmark = pytest.mark.slow

PACKAGES = ("chromium",)
S = "results/quick"
RATIOS = ("0:1", "1:4", "1:1", "4:1", "1:0")   # config/config.yaml's plan.ratios (the quick run's)


def _install_chromium() -> str:
    """The chromium binary, installed with apt-get if missing (pytest.skip where that is impossible)."""
    exe = shutil.which("chromium")
    if exe:
        return exe
    if os.geteuid() != 0:
        pytest.skip(f"chromium is not installed and the tests do not run as root, so `apt-get install "
                    f"{' '.join(PACKAGES)}` is impossible")
    if not shutil.which("apt-get"):
        pytest.skip("chromium is not installed and there is no apt-get on this machine")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    cmd = ["apt-get", "install", "-y", "-q", "--no-install-recommends", *PACKAGES]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
    if proc.returncode != 0:
        # the package lists may be missing or stale (a fresh container): update once, retry
        upd = subprocess.run(["apt-get", "update", "-q"], capture_output=True, text=True, env=env, timeout=600)
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
        if upd.returncode != 0 or proc.returncode != 0:
            pytest.skip(f"cannot install {' '.join(PACKAGES)} with apt-get: {(upd.stderr + proc.stderr)[-600:]}")
    exe = shutil.which("chromium")
    assert exe, f"apt-get installed {PACKAGES} but there is no chromium on PATH:\n{proc.stdout[-2000:]}"
    return exe


class Chromium:
    """Headless chromium driven through the DevTools protocol; console errors collected per page."""

    def __init__(self, exe: str, width: int = 1400, height: int = 1200):
        import websocket

        self.profile = Path(tempfile.mkdtemp(prefix="uastpr-chromium-"))
        # --no-sandbox: the tests run as root in CI, where chromium's sandbox refuses to start
        self.proc = subprocess.Popen(
            [exe, "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
             "--no-default-browser-check", "--allow-file-access-from-files", "--remote-debugging-port=0",
             "--remote-allow-origins=*", f"--user-data-dir={self.profile}", f"--window-size={width},{height}",
             "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        port_file = self.profile / "DevToolsActivePort"   # chromium writes its port here
        deadline = time.monotonic() + 60
        while not (port_file.exists() and port_file.read_text().strip()):
            assert self.proc.poll() is None, f"chromium exited ({self.proc.returncode}) before it listened"
            assert time.monotonic() < deadline, "chromium did not open its DevTools port within 60 s"
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        tabs = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=30))
        tab = next(t for t in tabs if t["type"] == "page")
        self.ws = websocket.create_connection(tab["webSocketDebuggerUrl"], timeout=60)
        self.n = 0
        self.events: list[dict] = []
        for method in ("Page.enable", "Runtime.enable", "Log.enable"):
            self.call(method)

    def _recv(self) -> dict:
        msg = json.loads(self.ws.recv())
        if "method" in msg:
            self.events.append(msg)
        return msg

    def call(self, method: str, **params):
        self.n += 1
        self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:
            msg = self._recv()
            if msg.get("id") == self.n:
                assert "error" not in msg, f"{method}: {msg['error']}"
                return msg.get("result", {})

    def open(self, path: Path, settle_s: float = 1.5) -> None:
        """Load ``path`` (file://), wait for its load event, then ``settle_s`` for its scripts to draw."""
        self.events.clear()
        self.call("Page.navigate", url=path.resolve().as_uri())
        deadline = time.monotonic() + 120
        while not any(e["method"] == "Page.loadEventFired" for e in self.events):
            assert time.monotonic() < deadline, f"{path} did not load within 120 s"
            self._recv()
        self.wait(settle_s)

    def wait(self, seconds: float) -> None:
        """Let the page run for ``seconds``, collecting its events."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self.ws.settimeout(left)
            try:
                self._recv()
            except Exception:  # the timeout: nothing more arrived
                break
        self.ws.settimeout(60)

    def js(self, expr: str):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        assert "exceptionDetails" not in r, f"{expr[:120]}: {r['exceptionDetails']}"
        return r["result"].get("value")

    def errors(self) -> list[str]:
        """Console errors (SEVERE), failed assertions, uncaught exceptions and error log entries so far."""
        out = []
        for e in self.events:
            m, p = e["method"], e["params"]
            if m == "Runtime.exceptionThrown":
                d = p["exceptionDetails"]
                out.append(d.get("exception", {}).get("description") or d.get("text", "exception"))
            elif m == "Runtime.consoleAPICalled" and p["type"] in ("error", "assert"):
                out.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p["args"]))
            elif m == "Log.entryAdded" and p["entry"]["level"] == "error":
                out.append(f"{p['entry']['text']} ({p['entry'].get('url', '')})")
        return out

    def screenshot(self):
        from PIL import Image

        png = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        return Image.open(io.BytesIO(png)).convert("RGB")

    def close(self) -> None:
        try:
            self.ws.close()
        finally:
            self.proc.terminate()
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            shutil.rmtree(self.profile, ignore_errors=True)


@pytest.fixture(scope="module")
def browser():
    c = Chromium(_install_chromium())
    yield c
    c.close()
    assert c.proc.poll() is not None


# JavaScript helpers: the names of the models that have a view (are rendered), a route's point
# on screen, and the text of Bokeh's tooltips (they live in shadow roots).
VIEWS = "[...Bokeh.index.all_views()].map(v => v.model.name).filter(Boolean)"
ROUTE_POINT = """((name, i) => {
  const rv = [...Bokeh.index.all_views()].find(v => v.model.name === name);
  const d = rv.model.data_source.data, k = Math.max(1, Math.floor(d.xs[i].length / 2));
  const x = (d.xs[i][k] + d.xs[i][k - 1]) / 2, y = (d.ys[i][k] + d.ys[i][k - 1]) / 2;
  const pv = rv.plot_view, b = pv.canvas_view.el.getBoundingClientRect();
  return [b.left + pv.frame.x_scale.compute(x), b.top + pv.frame.y_scale.compute(y)];
})"""
TOOLTIPS = """(() => { const out = [];
  const walk = (n) => { if (!n) return; if (n.shadowRoot) walk(n.shadowRoot);
    for (const c of n.children || []) walk(c);
    if (n.classList && [...n.classList].some(c => c.toLowerCase().includes('tooltip'))
        && n.getBoundingClientRect().width > 0) out.push(n.textContent); };
  walk(document.body); return out.join(' | '); })()"""


GEOMETRY = """(() => { const views = [...Bokeh.index.all_views()];
  const rv = views.find(v => v.model.name === 'service area'), pv = rv.plot_view, d = rv.model.data_source.data;
  const xs = Array.from(d.x).map(x => pv.frame.x_scale.compute(x)), ys = Array.from(d.y).map(y => pv.frame.y_scale.compute(y));
  const lv = views.find(v => v.model.name === 'legend');
  return [Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys), pv.frame.bbox.width,
          pv.frame.bbox.height, window.innerWidth, window.innerHeight, lv.bbox.width, lv.bbox.height]; })()"""
SCREEN_POINT = """((x, y) => { const pv = [...Bokeh.index.all_views()].find(v => v.model.name === 'hub').plot_view;
  const b = pv.canvas_view.el.getBoundingClientRect();
  return [b.left + pv.frame.x_scale.compute(x), b.top + pv.frame.y_scale.compute(y)]; })"""
_SHADOW_ALL = """const all = []; const walk = (n) => { if (!n) return; if (n.shadowRoot) walk(n.shadowRoot);
  for (const c of n.children || []) { all.push(c); walk(c); } }; walk(document.body);"""


def SORT_BY(title: str) -> str:
    """JS: click the shown route table's column head ``title`` (SlickGrid sorts on it); true if found."""
    return f"""(() => {{ {_SHADOW_ALL}
  const h = all.find(e => e.classList && e.classList.contains('slick-header-column')
                          && e.textContent.trim() === {json.dumps(title)} && e.getBoundingClientRect().width > 0);
  if (!h) return false; h.click(); return true; }})()"""


def TABLE_COLUMN(k: int) -> str:
    """JS: the text of column ``k`` of the shown route table's rows, top to bottom."""
    return f"""(() => {{ {_SHADOW_ALL}
  const rows = all.filter(e => e.classList && e.classList.contains('slick-row') && e.getBoundingClientRect().height > 0)
                  .sort((a, b) => a.getBoundingClientRect().top - b.getBoundingClientRect().top);
  return rows.map(r => r.querySelectorAll('.slick-cell')[{k}].textContent.trim()); }})()"""


def _layer_names(footprint_ratios=()) -> list[str]:
    return [*webmap.LAYER_NAMES, *(webmap.contour_layer(v) for v in (1e-6, 1e-5, 1e-4)),
            *(webmap.route_layer(r) for r in RATIOS), *(webmap.footprint_layer(r) for r in footprint_ratios)]


SHOWN = (f"{json.dumps([webmap.route_layer(r) for r in RATIOS])}"
         ".map(n => Bokeh.documents[0].get_model_by_name(n).visible)")


def _not_blank(img) -> None:
    a = np.asarray(img).reshape(-1, 3)
    colours = np.unique(a, axis=0)
    assert len(colours) > 200, f"screenshot has only {len(colours)} colours"
    # the IR raster's reds and the routes' colours cover part of the page, not one pixel or two
    reddish = (a[:, 0] > 180) & (a[:, 1] < 150) & (a[:, 2] < 100)
    assert reddish.mean() > 0.002, reddish.mean()


def test_map_in_browser(quick_run, browser, tmp_path):
    page = quick_run / S / "map.html"
    assert page.stat().st_size < 5e6                       # a few MB at most
    browser.open(page)
    assert browser.errors() == []
    assert browser.js("Bokeh.documents.length") == 1
    doc_types = browser.js(f"{json.dumps(_layer_names())}.map(n => "
                           "{ const m = Bokeh.documents[0].get_model_by_name(n); return m && m.type; })")
    assert doc_types == ["GlyphRenderer"] * len(_layer_names())
    assert set(_layer_names()) <= set(browser.js(VIEWS))    # every layer has a view: it is drawn
    assert browser.js("Bokeh.documents[0].get_model_by_name('population').visible") is False
    # the route data in the page are routes.geojson's
    for ratio in RATIOS:
        fc = json.loads((quick_run / S / f"he2022/risk_ratio~{ratio_tag(ratio)}/routes.geojson").read_text())
        got = browser.js(f"(() => {{ const d = Bokeh.documents[0].get_model_by_name({json.dumps(webmap.route_layer(ratio))})"
                         ".data_source.data; return [d.route_id, d.cgrfh, d.flights_per_year, d.length_m]; })()")
        props = [f["properties"] for f in fc["features"]]
        assert got == [[p[k] for p in props] for k in ("route_id", "cgrfh", "flights_per_year", "length_m")]
    _not_blank(browser.screenshot())

    # one route set shown (the first ratio); the plot takes most of the window, the legend little
    # of the plot; one scale on both axes: the service circle as wide as it is high on screen
    assert browser.js(SHOWN) == [True] + [False] * (len(RATIOS) - 1)
    w, h, fw, fh, ww, wh, lw, lh = browser.js(GEOMETRY)
    assert fw * fh > 0.3 * ww * wh and lw * lh < 0.15 * fw * fh, (fw, fh, ww, wh, lw, lh)
    assert w > 100 and abs(w - h) <= 1.0, (w, h)
    # the selector shows 1:1 (its routes and, in the table, its rows); the CGRfh head sorts the table
    browser.js("Bokeh.documents[0].get_model_by_name('route selector').value = '1:1'")
    browser.wait(1.0)
    fc = json.loads((quick_run / S / "he2022/risk_ratio~1-1/routes.geojson").read_text())
    assert browser.js(SHOWN) == [r == "1:1" for r in RATIOS]
    tables = browser.js(f"{json.dumps([webmap.route_table(r) for r in RATIOS])}"
                        ".map(n => Bokeh.documents[0].get_model_by_name(n).visible)")
    assert tables == [r == "1:1" for r in RATIOS]
    assert browser.js(TABLE_COLUMN(0))[:5] == [f["properties"]["route_id"] for f in fc["features"]][:5]
    assert browser.js(SORT_BY("CGRfh")) is True
    browser.wait(1.0)
    first = [float(v) for v in browser.js(TABLE_COLUMN(2))[:5]]
    assert first == pytest.approx(sorted(f["properties"]["cgrfh"] for f in fc["features"])[:5], rel=1e-3)
    # the pointer's position in lon/lat: at the hub, the hub's
    hub = (84500.0, 446500.0)
    x, y = browser.js(f"{SCREEN_POINT}({hub[0]}, {hub[1]})")
    browser.call("Input.dispatchMouseEvent", type="mouseMoved", x=x, y=y)
    browser.wait(0.5)
    text = browser.js("Bokeh.documents[0].get_model_by_name('cursor').text")
    lon, lat = lonlat_transformer("EPSG:28992").transform(*hub)
    m = re.search(r"([0-9.]+)° N, ([0-9.]+)° E", text)
    assert m, text
    assert float(m.group(1)) == pytest.approx(lat, abs=2e-4) and float(m.group(2)) == pytest.approx(lon, abs=2e-4)

    # hover: the tooltip shows the numbers of the route under the mouse
    fc = json.loads((quick_run / S / "he2022/risk_ratio~1-1/routes.geojson").read_text())
    by_id = {f["properties"]["route_id"]: f["properties"] for f in fc["features"]}
    # a route point on screen outside the legend (drawn inside the frame, top left), one the
    # tooltip answers (where routes of a tree share a segment, any of them may)
    lx, ly, lw, lh = browser.js("(() => { const v = [...Bokeh.index.all_views()].find(v => v.model.name === 'legend');"
                                " const b = v.plot_view.canvas_view.el.getBoundingClientRect();"
                                " return [b.left + v.bbox.left, b.top + v.bbox.top, v.bbox.width, v.bbox.height]; })()")
    m, text = None, ""
    for i in [len(by_id) // 2, *range(len(by_id))][:12]:
        x, y = browser.js(f"{ROUTE_POINT}('routes 1:1', {i})")
        if lx - 10 <= x <= lx + lw + 10 and ly - 10 <= y <= ly + lh + 10:
            continue
        browser.call("Input.dispatchMouseEvent", type="mouseMoved", x=x + 1, y=y)
        browser.call("Input.dispatchMouseEvent", type="mouseMoved", x=x, y=y)
        browser.wait(1.0)
        text = browser.js(TOOLTIPS)
        m = re.search(r"route: (\S+) \(ratio 1:1\).*?CGRfh \(per flight h\): (\S+) \[(\S+), (\S+)\]", text)
        if m:
            break
    assert m, text[:500]
    p = by_id[m.group(1)]
    for got, key in zip(m.groups()[1:], ("cgrfh", "cgrfh_ci95_lo", "cgrfh_ci95_hi")):
        assert float(got) == pytest.approx(p[key], rel=1e-3)  # shown with 4 significant digits
    assert f"UA type: {p['ua_type']}" in re.sub(r"\s+", " ", text)
    assert browser.errors() == []


def test_map_with_sora_footprints_in_browser(quick_run, browser, tmp_path):
    from uastpr.stages.map import map_scenario

    res = quick_run / S
    hub = (84500.0, 446500.0)
    tr = lonlat_transformer("EPSG:28992")
    fps = []
    for k, ratio in enumerate(RATIOS):
        ring = np.array([(-150, -80), (150, -80), (150, 80), (-150, 80), (-150, -80)]) * (1 + 0.3 * k) + hub
        lon, lat = tr.transform(ring[:, 0], ring[:, 1])
        fc = {"type": "FeatureCollection", "features": [{
            "type": "Feature", "properties": {"route": f"r{ratio_tag(ratio)}_d0", "igrc": 4 + k % 2,
                                              "density": 2500.0},
            "geometry": {"type": "Polygon", "coordinates": [[[float(a), float(b)] for a, b in zip(lon, lat)]]}}]}
        fps.append(tmp_path / f"sora_{k}.geojson")
        fps[-1].write_text(json.dumps(fc))
    inputs = {"ir": res / "blom2021/ir.tif", "contours": res / "blom2021/ir_contours.gpkg",
              "population": res / "inputs/population.tif",
              "routes": [res / f"he2022/risk_ratio~{ratio_tag(r)}/routes.geojson" for r in RATIOS],
              "footprints": fps}
    page = tmp_path / "map.html"
    map_scenario(inputs, {"html": page}, ratios=list(RATIOS), hub_xy=list(hub), label="quick with footprints")
    browser.open(page)
    assert browser.errors() == []
    assert set(_layer_names(RATIOS)) <= set(browser.js(VIEWS))
    got = browser.js("Bokeh.documents[0].get_model_by_name('sora 1:4').data_source.data.igrc")
    assert got == [5]
    visible = (f"{json.dumps([webmap.footprint_layer(r) for r in RATIOS])}"
               ".map(n => Bokeh.documents[0].get_model_by_name(n).visible)")
    assert browser.js(visible) == [False] * len(RATIOS)              # off at first
    browser.js("Bokeh.documents[0].get_model_by_name('footprint toggle').active = [0]")
    browser.wait(0.5)
    assert browser.js(visible) == [r == RATIOS[0] for r in RATIOS]   # the shown set's
    browser.js("Bokeh.documents[0].get_model_by_name('route selector').value = '1:4'")
    browser.wait(0.5)
    assert browser.js(visible) == [r == "1:4" for r in RATIOS]
    _not_blank(browser.screenshot())
    _not_blank(browser.screenshot())


class _TileServer:
    """A tile service on 127.0.0.1 (a thread): every GET is answered with one 256 x 256 PNG of
    :data:`TILE_RGB` and its path recorded, as a WMS answers GetMap."""

    def __init__(self):
        import http.server
        import threading

        from PIL import Image

        buf = io.BytesIO()
        Image.new("RGB", (256, 256), TILE_RGB).save(buf, format="PNG")
        png, self.paths = buf.getvalue(), []
        server = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self):  # noqa: N802 (http.server's name)
                server.paths.append(self.path)
                self.send_response(200)
                self.send_header("Content-Type", "image/png")
                self.send_header("Content-Length", str(len(png)))
                self.send_header("Access-Control-Allow-Origin", "*")
                self.end_headers()
                self.wfile.write(png)

            def log_message(self, *args):
                pass

        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.port = self.httpd.server_address[1]
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    def close(self):
        self.httpd.shutdown()
        self.httpd.server_close()


TILE_RGB = (23, 171, 97)


def test_map_with_a_basemap_in_browser(quick_run, browser, tmp_path):
    """A configured basemap (map.basemap_url): the page asks its service for square tiles in the
    grid's CRS that cover the view, draws them under the risk layers (the tile colour on screen,
    the circle still round), and shows a hostile attribution as text, running nothing."""
    from urllib.parse import parse_qs, urlsplit

    from uastpr.stages.map import map_scenario

    res = quick_run / S
    inputs = {"ir": res / "blom2021/ir.tif", "contours": res / "blom2021/ir_contours.gpkg",
              "population": res / "inputs/population.tif",
              "routes": [res / f"he2022/risk_ratio~{ratio_tag(r)}/routes.geojson" for r in RATIOS]}
    tiles = _TileServer()
    try:
        url = (f"http://127.0.0.1:{tiles.port}/wms?SERVICE=WMS&VERSION=1.3.0&REQUEST=GetMap&LAYERS=standaard"
               "&CRS=EPSG:28992&BBOX={XMIN},{YMIN},{XMAX},{YMAX}&WIDTH=256&HEIGHT=256&FORMAT=image/png")
        page = tmp_path / "map.html"
        map_scenario(inputs, {"html": page}, ratios=list(RATIOS), hub_xy=[84500.0, 446500.0], label="basemap",
                     service_radius_m=2500.0, basemap_url=url,
                     basemap_attribution='<img src=x onerror="window.pwned=1">Kadaster & co')
        browser.open(page, settle_s=3.0)
        assert browser.errors() == []
        assert "basemap" in browser.js("[...Bokeh.index.all_views()].map(v => v.model.name)")
        assert tiles.paths, "the page asked its tile service for nothing"
        view = browser.js("(() => { const p = Bokeh.documents[0].get_model_by_name('plot');"
                          " return [p.x_range.start, p.y_range.start, p.x_range.end, p.y_range.end]; })()")
        boxes = []
        for path in tiles.paths:
            q = parse_qs(urlsplit(path).query)
            assert q["CRS"] == ["EPSG:28992"] and q["WIDTH"] == ["256"], path
            x0, y0, x1, y1 = (float(v) for v in q["BBOX"][0].split(","))
            assert x1 - x0 == pytest.approx(y1 - y0, rel=1e-9) and x1 > x0, path   # square in the grid's metres
            boxes.append((x0, y0, x1, y1))
        # near the view: Bokeh fetches the tiles over it and a ring round it, at its zoom level and
        # the next coarser one (twice the side)
        side = max(b[2] - b[0] for b in boxes)
        for b in boxes:
            cx, cy = (b[0] + b[2]) / 2, (b[1] + b[3]) / 2
            assert view[0] - 1.5 * side < cx < view[2] + 1.5 * side and view[1] - 1.5 * side < cy < view[3] + 1.5 * side, \
                (b, view, side)
        for cx in (view[0] + 1, view[2] - 1):       # the tiles cover the view, corner to corner
            for cy in (view[1] + 1, view[3] - 1):
                assert any(b[0] <= cx <= b[2] and b[1] <= cy <= b[3] for b in boxes), (cx, cy, view)
        a = np.asarray(browser.screenshot()).reshape(-1, 3).astype(int)
        tile_share = (np.abs(a - TILE_RGB).max(axis=1) <= 2).mean()
        assert 0.01 < tile_share < 0.9, tile_share   # drawn, under the IR raster and the other layers
        w, h, *_ = browser.js(GEOMETRY)
        assert w > 100 and abs(w - h) <= 1.0, (w, h)
        # the attribution is text: its markup shown, not run
        shown = browser.js(f"(() => {{ {_SHADOW_ALL} return all.filter(e => e.children.length === 0"
                           " && e.textContent.includes('Kadaster')).map(e => e.textContent); })()")
        assert any('<img src=x onerror="window.pwned=1">Kadaster & co' in t for t in shown), shown
        assert browser.js("typeof window.pwned") == "undefined"
        assert browser.errors() == []
    finally:
        tiles.close()


def test_snakemake_report_in_browser(quick_run, browser, tmp_path):
    report = tmp_path / "report.html"
    snakemake("--report", str(report), "--configfile", str(QUICK), "-d", str(quick_run))
    browser.open(report, settle_s=3.0)
    assert browser.errors() == []
    text = browser.js("document.body.innerText")
    for category in ("Maps", "Blom 2021", "He 2022"):
        assert category in text, text[:1000]
    # the report's own data: every result it embeds, the map among them
    results = browser.js("Object.keys(results)")
    assert f"{S}/map.html" in results and f"{S}/blom2021/figures/fig7_ir_surface.png" in results
    # open one figure the way a reader does: its category, then the eye icon of its row
    click = """(name) => { const els = [...document.querySelectorAll('a, button, li, div, span, td')]
                 .filter(e => e.innerText && e.innerText.trim() === name);
                 if (!els.length) return false; els[els.length - 1].click(); return true; }"""
    eye = """(name) => { const els = [...document.querySelectorAll('td, tr, div, span, a')]
               .filter(e => e.innerText && e.innerText.trim() === name);
               if (!els.length) return 'no row'; let row = els[els.length - 1];
               for (let k = 0; k < 4 && row && !row.querySelector('svg'); k++) row = row.parentElement;
               const b = row && row.querySelector('svg'); if (!b) return 'no icon';
               (b.closest('a, button') || b).dispatchEvent(new MouseEvent('click', {bubbles: true})); return true; }"""
    assert browser.js(f"({click})('Blom 2021')") is True
    browser.wait(1.5)
    assert browser.js(f"({eye})('{S}/blom2021/figures/fig7_ir_surface.png')") is True
    browser.wait(2.0)
    sizes = browser.js("[...document.querySelectorAll('img')].filter(i => i.complete)"
                       ".map(i => [i.naturalWidth, i.naturalHeight])")
    assert any(w > 500 and h > 300 for w, h in sizes), sizes
    assert browser.errors() == []
    _not_blank(browser.screenshot())

    # the map, opened from the report: Chromium loads no data: URL over 2 MB into a frame, which
    # is how the single-file report embeds an HTML result, so the map is opened from the zip
    # report (files beside report.html): a frame holding the page, its Bokeh document drawn
    snakemake("--report", str(tmp_path / "report.zip"), "--configfile", str(QUICK), "-d", str(quick_run))
    with zipfile.ZipFile(tmp_path / "report.zip") as z:
        z.extractall(tmp_path / "unzipped")
    (home,) = (tmp_path / "unzipped").glob("*/report.html")
    browser.open(home, settle_s=3.0)
    assert browser.errors() == []
    assert browser.js(f"({click})('Maps')") is True
    browser.wait(1.5)
    n_events = len(browser.events)
    assert browser.js(f"({eye})('{S}/map.html')") is True
    browser.wait(4.0)
    frames = browser.js("[...document.querySelectorAll('iframe')].map(f => f.src)")
    assert len(frames) == 1 and frames[0].startswith("file://") and frames[0].endswith("/map.html"), frames
    contexts = [e["params"]["context"] for e in browser.events[n_events:]
                if e["method"] == "Runtime.executionContextCreated"
                and e["params"]["context"].get("auxData", {}).get("isDefault")]
    found = []
    for ctx in contexts:   # the frame's own JavaScript context (another origin than the report's)
        r = browser.call("Runtime.evaluate", contextId=ctx["id"], returnByValue=True,
                         expression="typeof Bokeh === 'undefined' ? null : Bokeh.documents[0]"
                                    ".get_model_by_name('routes 1:1').data_source.data.route_id.length")
        found.append(r["result"].get("value"))
    n_routes = len(json.loads((quick_run / S / "he2022/risk_ratio~1-1/routes.geojson").read_text())["features"])
    assert n_routes in found, found
    assert browser.errors() == []
    _not_blank(browser.screenshot())


HOSTILE_LABEL = ("</script><script>alert('label')</script><img src=x onerror=alert('img')>\n\n"
                 ".. raw:: html\n\n   <b id=\"injected\">raw</b><script>alert('rst')</script>\n\n"
                 "`click <javascript:alert('link')>`_ javascript:alert('uri')")


def test_a_hostile_label_opens_no_dialog_in_the_report(browser, tmp_path):
    """A scenario label with a script end tag, an RST raw-HTML block and javascript: links: the
    report of the wind figures (whose job params carry the label) opens in Chromium with no
    dialog and no injected element, and the figures are drawn with the label as text."""
    overlay = tmp_path / "hostile.yaml"
    overlay.write_text(yaml_dump({"scenario": {"label": HOSTILE_LABEL}}))
    wd = tmp_path / "wd"
    targets = [f"{S}/figures/wind_speed_120m.png", f"{S}/figures/wind_rose_120m.png"]
    snakemake("--cores", "1", "--configfile", str(QUICK), str(overlay), "-d", str(wd), *targets)
    report = tmp_path / "report.html"
    snakemake("--report", str(report), "--configfile", str(QUICK), str(overlay), "-d", str(wd), *targets)
    html = report.read_text()
    assert "<script>alert(" not in html and "<b id=\"injected\">" not in html
    browser.call("Page.enable")
    browser.open(report, settle_s=3.0)
    dialogs = [e for e in browser.events if e["method"] == "Page.javascriptDialogOpening"]
    assert dialogs == [], dialogs
    assert browser.js("document.getElementById('injected') === null") is True
    assert browser.js("[...document.querySelectorAll('a')].filter(a => a.href.startsWith('javascript:')).length") == 0
    assert browser.js("typeof results") == "object"  # the report's data parsed: its script was not broken
    params = browser.js("Object.values(results).map(r => JSON.stringify(r.job_properties.params)).join(' ')")
    assert "uastpr-text:%3C/script%3E" in params  # the label is in the params, as inert text
    assert browser.errors() == []


def yaml_dump(obj) -> str:
    import yaml

    return yaml.safe_dump(obj, allow_unicode=True)

#!/usr/bin/env python
"""Open a Snakemake report in headless Chromium and click through it; prints what it shows.

    python tools/check_report.py report.html OUTDIR "Blom 2021::eye:results/<scenario>/blom2021/figures/fig7_ir_surface.png" ...

Each further argument is a path of clicks separated by ``::`` from the report's home page (a
menu entry by its text; ``eye:<file>`` opens that file's view); after each path it prints the
page text and the natural size of every image shown, and saves a screenshot to OUTDIR.
Needs ``chromium`` (Debian package) and ``websocket-client`` (pip); neither is in the
project's lock, since this is a one-off check of the report, not part of the pipeline.
"""
import base64
import json
import subprocess
import sys
import time
import urllib.request

import websocket

html, outdir = sys.argv[1], sys.argv[2]
proc = subprocess.Popen(["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                         "--remote-debugging-port=9333", "--remote-allow-origins=*", "--window-size=1400,1000", "about:blank"],
                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
try:
    for _ in range(50):
        try:
            tabs = json.load(urllib.request.urlopen("http://127.0.0.1:9333/json"))
            break
        except Exception:
            time.sleep(0.2)
    tab = [t for t in tabs if t["type"] == "page"][0]
    ws = websocket.create_connection(tab["webSocketDebuggerUrl"], timeout=60)
    n = [0]
    def call(method, **params):
        n[0] += 1
        ws.send(json.dumps({"id": n[0], "method": method, "params": params}))
        while True:
            msg = json.loads(ws.recv())
            if msg.get("id") == n[0]:
                return msg.get("result", msg)
    def js(expr):
        r = call("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        return r.get("result", {}).get("value")
    def shot(name):
        data = call("Page.captureScreenshot", format="png")["data"]
        open(f"{outdir}/{name}.png", "wb").write(base64.b64decode(data))
    call("Page.enable")
    call("Page.navigate", url="file://" + html)
    time.sleep(4)
    print("title:", js("document.title"))
    print("errors shown:", js("document.body.innerText.includes('Error')"))
    shot("00_home")
    click = """(name) => { const els = [...document.querySelectorAll('a, button, li, div, span, td, tr')].filter(e => e.innerText && e.innerText.trim() === name);
                 if (!els.length) return false; els[els.length - 1].click(); return true; }"""
    eye = """(name) => { const els = [...document.querySelectorAll('td, tr, div, span, a')].filter(e => e.innerText && e.innerText.trim() === name);
               if (!els.length) return 'no row'; let row = els[els.length - 1];
               for (let k = 0; k < 4 && row && !row.querySelector('svg'); k++) row = row.parentElement;
               const b = row && row.querySelector('svg'); if (!b) return 'no icon';
               (b.closest('a, button') || b).dispatchEvent(new MouseEvent('click', {bubbles: true})); return true; }"""
    for i, spec in enumerate(sys.argv[3:]):
        call("Page.navigate", url="file://" + html)
        time.sleep(3)
        for step in spec.split("::"):
            if step.startswith("eye:"):
                ok = js(f"({eye})({json.dumps(step[4:])})")
            else:
                ok = js(f"({click})({json.dumps(step)})")
            time.sleep(2)
            print(f"clicked {step!r}: {ok}")
        text = js("document.body.innerText")
        imgs = js("[...document.querySelectorAll('img')].map(i => [i.naturalWidth, i.naturalHeight])")
        print(f"  page text: {text[:200]!r}; images (natural size): {imgs}")
        shot(f"{i + 1:02d}")
finally:
    proc.terminate()

"""A screenshot of a web page after it has had time to draw, from headless Chromium over the DevTools
protocol (Chromium's own --screenshot fires at the load event, before a WebAssembly app such as Rerun's web
viewer has drawn a frame). For the documents' pictures: the Rerun web viewer on a recording, report.html.

    python3 deploy/scripts/screenshot.py URL OUT.png [--wait S] [--size WxH] [--full-page]

Needs chromium (Debian's package) and websocket-client (pip install websocket-client)."""

import argparse
import base64
import json
import subprocess
import tempfile
import time
import urllib.request

import websocket


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("url")
    p.add_argument("out")
    p.add_argument("--wait", type=float, default=20.0, help="seconds to let the page draw")
    p.add_argument("--size", default="1600x1000")
    p.add_argument("--full-page", action="store_true")
    p.add_argument("--port", type=int, default=9339)
    a = p.parse_args()
    w, h = (int(v) for v in a.size.split("x"))
    profile = tempfile.mkdtemp(prefix="convcao-chromium-")
    chrome = subprocess.Popen([
        "chromium", "--headless=new", "--no-sandbox", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        f"--user-data-dir={profile}", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--ignore-gpu-blocklist", "--hide-scrollbars", f"--window-size={w},{h}",
        f"--remote-debugging-port={a.port}", "--remote-allow-origins=*", "about:blank",
    ], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(100):
            try:
                targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{a.port}/json"))
                page = next(t for t in targets if t["type"] == "page")
                break
            except Exception:
                time.sleep(0.2)
        ws = websocket.create_connection(page["webSocketDebuggerUrl"], timeout=120, suppress_origin=True)
        ids = iter(range(1, 1_000_000))

        def call(method: str, **params):
            i = next(ids)
            ws.send(json.dumps({"id": i, "method": method, "params": params}))
            while True:
                m = json.loads(ws.recv())
                if m.get("id") == i:
                    return m.get("result", {})

        call("Page.enable")
        call("Page.navigate", url=a.url)
        time.sleep(a.wait)
        params = {"format": "png"}
        if a.full_page:
            metrics = call("Page.getLayoutMetrics")
            size = metrics["cssContentSize"]
            params["clip"] = {"x": 0, "y": 0, "width": size["width"], "height": size["height"], "scale": 1}
            params["captureBeyondViewport"] = True
        shot = call("Page.captureScreenshot", **params)
        with open(a.out, "wb") as f:
            f.write(base64.b64decode(shot["data"]))
        print(f"wrote {a.out}")
    finally:
        chrome.terminate()


if __name__ == "__main__":
    main()

"""Screenshots of Rerun's web viewer, for docs/LOOKING.md.

    pip install playwright   # the Python package only; it drives Debian's chromium
    foldsformer run --task all-corners-inward --rotate-deg 30 --rerun serve &
    python3 tools/screenshots/rerun_web.py URL docs/img/rerun-run.png [--time-s 10] [--wait-s 20]

URL is the address `--rerun serve` prints. The viewer renders with WebGL
on SwiftShader (no GPU needed). `--step K` or `--sim-time S` clicks nothing:
the viewer opens at the end of the recording, which is what is shown.
"""

import argparse
import sys
import time

from playwright.sync_api import sync_playwright


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("url")
    ap.add_argument("out")
    ap.add_argument("--wait-s", type=float, default=25.0, help="time for the viewer to load and draw")
    ap.add_argument("--width", type=int, default=1600)
    ap.add_argument("--height", type=int, default=900)
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    a = ap.parse_args()
    flags = [
        "--no-sandbox",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--ignore-gpu-blocklist",
    ]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=a.chromium, headless=True, args=flags)
        page = browser.new_page(viewport={"width": a.width, "height": a.height})
        messages = []
        page.on("console", lambda m: messages.append(m.text))
        page.goto(a.url)
        time.sleep(a.wait_s)
        page.screenshot(path=a.out)
        browser.close()
    errors = [m for m in messages if "error" in m.lower()]
    if errors:
        print("\n".join(errors[:10]), file=sys.stderr)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Check in a real headless browser that a report's verdict table is on the first screen.

Usage (from the repository root)::

    python scripts/check_report_first_screen.py REPORT.html [--screenshot first-screen.png]
        [--width 1280] [--height 800] [--chromium /usr/bin/chromium]

How: the report is copied into a temporary folder with a small script appended that, once the
page has loaded and laid out, writes the bounding rectangle of every ``table.verdict`` (and the
viewport size) as JSON into a ``<pre id="inertia-geometry">`` element. Headless Chromium loads
that copy in a window of the given size and dumps the DOM (``--dump-dom``); the check reads the
geometry back and requires the first verdict table to lie entirely inside the first screen
(``0 <= top`` and ``bottom <= innerHeight``). ``--screenshot`` also renders the unmodified
report's first screen to a PNG for a visual check. Each browser run gets a fresh
``--user-data-dir`` and no network or sync services.

Exit status: 0 the table is on the first screen, 1 it is not (or there is no verdict table),
2 usage error or no Chromium found.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run")

_PROBE = """
<script>
window.addEventListener("load", function () {
  var out = {innerWidth: window.innerWidth, innerHeight: window.innerHeight, tables: []};
  document.querySelectorAll("table.verdict").forEach(function (t) {
    var r = t.getBoundingClientRect();
    out.tables.push({id: t.id, top: r.top, bottom: r.bottom, left: r.left, right: r.right,
                     rows: t.rows.length});
  });
  var pre = document.createElement("pre");
  pre.id = "inertia-geometry";
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>
"""


@dataclass(frozen=True)
class FirstScreen:
    """Geometry of the first verdict table in a ``width`` x ``height`` window [CSS px]."""

    on_first_screen: bool
    top: float | None
    bottom: float | None
    viewport_height: float
    viewport_width: float
    tables: int
    rows: int

    def describe(self) -> str:
        if self.tables == 0:
            return "no verdict table (table.verdict) in the report"
        where = "inside" if self.on_first_screen else "NOT inside"
        return (f"verdict table ({self.rows} rows) spans y = {self.top:.0f}..{self.bottom:.0f} px: {where} the first "
                f"screen of {self.viewport_width:.0f} x {self.viewport_height:.0f} px ({self.tables} verdict table(s))")


def find_chromium(explicit: str | None = None) -> str | None:
    """Path of a Chromium-family browser: ``explicit``, ``$CHROMIUM``, or the first on PATH."""
    for cand in (explicit, os.environ.get("CHROMIUM")):
        if cand:
            return cand if shutil.which(cand) or Path(cand).is_file() else None
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def _run(chromium: str, args: list[str], timeout_s: float) -> subprocess.CompletedProcess[str]:
    with tempfile.TemporaryDirectory(prefix="inertia-chromium-") as profile:
        cmd = [chromium, *FLAGS, f"--user-data-dir={profile}", *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, check=False)


def check_first_screen(report: str | os.PathLike[str], *, chromium: str, width: int = 1280, height: int = 800,
                       screenshot: str | os.PathLike[str] | None = None, timeout_s: float = 120.0) -> FirstScreen:
    """Measure the verdict table of ``report`` in headless Chromium (module docstring)."""
    src = Path(report).resolve()
    text = src.read_text(encoding="utf-8")
    probe = text.replace("</body>", _PROBE + "</body>", 1) if "</body>" in text else text + _PROBE
    with tempfile.TemporaryDirectory(prefix="inertia-report-") as tmp:
        page = Path(tmp) / "report.html"
        page.write_text(probe, encoding="utf-8")
        res = _run(chromium, [f"--window-size={width},{height}", "--virtual-time-budget=10000", "--dump-dom",
                              page.as_uri()], timeout_s)
    m = re.search(r'<pre id="inertia-geometry">(.*?)</pre>', res.stdout, re.S)
    if m is None:
        raise RuntimeError(f"chromium did not return the page geometry (exit {res.returncode}): {res.stderr[-500:]}")
    geo: dict[str, Any] = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    if screenshot is not None:
        shot = Path(screenshot).resolve()
        _run(chromium, [f"--window-size={width},{height}", f"--screenshot={shot}", "--hide-scrollbars",
                        src.as_uri()], timeout_s)
        if not shot.is_file():
            raise RuntimeError(f"chromium wrote no screenshot to {shot}")
    tables = geo.get("tables", [])
    vh, vw = float(geo["innerHeight"]), float(geo["innerWidth"])
    if not tables:
        return FirstScreen(False, None, None, vh, vw, 0, 0)
    t = tables[0]
    ok = 0 <= t["top"] and t["bottom"] <= vh
    return FirstScreen(bool(ok), float(t["top"]), float(t["bottom"]), vh, vw, len(tables), int(t["rows"]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("report", help="an HTML report written by inertia (predict, qualify --report, report)")
    ap.add_argument("--screenshot", help="also write the first screen as a PNG")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=800)
    ap.add_argument("--chromium", help="browser executable (default: $CHROMIUM or chromium on PATH)")
    args = ap.parse_args(argv)
    browser = find_chromium(args.chromium)
    if browser is None:
        print("no Chromium found (install the Debian package 'chromium' or pass --chromium)", file=sys.stderr)
        return 2
    if not Path(args.report).is_file():
        print(f"{args.report}: no such file", file=sys.stderr)
        return 2
    fs = check_first_screen(args.report, chromium=browser, width=args.width, height=args.height,
                            screenshot=args.screenshot)
    print(f"{args.report}: {fs.describe()}" + (f"; screenshot {args.screenshot}" if args.screenshot else ""))
    return 0 if fs.on_first_screen else 1


if __name__ == "__main__":
    sys.exit(main())

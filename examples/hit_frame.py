"""A frame of the robot hitting, for the README: one serve of the main job's scenario played by a
player, posed at the racket's contact in a static Meshcat page, and photographed by headless Chromium.

    python examples/hit_frame.py [--player adaptive] [--serve 0] [--out docs/hit_frame.png]

Needs Debian's `chromium` on the PATH for the PNG (the HTML is written beside it either way).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from tabletennis.evaluation.recording import snapshot
from tabletennis.scenario import Scenario

CHROMIUM = ["--headless", "--no-sandbox", "--disable-gpu", "--use-gl=angle",
            "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            # no waiting on a network that drops the browser's own calls home
            "--disable-quic", "--host-resolver-rules=MAP * ~NOTFOUND", "--disable-dev-shm-usage",
            "--virtual-time-budget=4000", "--window-size=960,600"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--player", default="adaptive")
    ap.add_argument("--serve", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("docs/hit_frame.png"))
    a = ap.parse_args(argv)
    html, t = snapshot(Scenario(), a.serve, a.out.with_suffix(".html"), player=a.player)
    print(f"serve {a.serve}, {a.player}: the racket's contact at t = {t:.3f} s -> {html}")
    if shutil.which("chromium") is None:
        print("chromium not found: no PNG", file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(["chromium", *CHROMIUM, f"--user-data-dir={profile}",
                        f"--screenshot={a.out.resolve()}", html.resolve().as_uri()],
                       check=True, capture_output=True, timeout=180)
    print(a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The viewer's targets: ``uavai plot`` of N = 1000 <= 3 s; the HTML viewer of a 100-hotspot mission
<= 2 MB and smooth (no frame over 50 ms while it plays in headless Chromium).

    python benchmarks/viewer.py [--repeats 3]

Reference beside ``uavai plot``: the bare matplotlib figure of the same route (one scatter, one line,
no legend, arrows or labels) saved to PNG in the same process, i.e. the floor any plot pays. Frame
times come from the page itself (``performance.now()`` around each frame's drawing, and the time
between animation frames), read through selenium after the whole mission has played.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from uavai.cli import main as cli_main


def _fresh_process_s(cmd: list[str], repeats: int) -> tuple[float, float]:
    """Median wall time and median CPU time (s) of ``cmd`` in a fresh interpreter."""
    walls, cpus = [], []
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        walls.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def _bare_matplotlib_s(scenario_file: Path, plan_file: Path, out: Path, repeats: int) -> float:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from uavai.network.scenario_io import load_scenario

    s = load_scenario(scenario_file)
    index = {h: i for i, h in enumerate(s.ids)}
    route = [index[h] for h in json.loads(plan_file.read_text())["route"]]
    pts = np.vstack([s.depot, s.centres[route], s.depot])
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fig, ax = plt.subplots(figsize=(9, 6.2), dpi=110)
        ax.scatter(s.centres[:, 0], s.centres[:, 1], s=10)
        ax.plot(pts[:, 0], pts[:, 1], lw=0.6)
        fig.savefig(out)
        plt.close(fig)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _play_in_browser(page: Path) -> dict[str, float]:
    from selenium.webdriver.common.by import By

    from uavai.viewer.browser import headless_chromium

    with headless_chromium() as driver:
        driver.get(page.resolve().as_uri())
        driver.find_element(By.ID, "play").click()
        deadline = time.time() + 60
        while time.time() < deadline and driver.find_element(By.ID, "play").text != "Play":
            time.sleep(0.5)
        draw = driver.execute_script("return window.uavaiFrameMs")
        gaps = driver.execute_script("return window.uavaiFrameGapMs")
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    return {"frames": len(draw), "draw_p50": float(np.median(draw)), "draw_max": float(np.max(draw)),
            "gap_p50": float(np.median(gaps)), "gap_p99": float(np.percentile(gaps, 99)),
            "gap_max": float(np.max(gaps)), "console_errors": len(errors)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    rows: list[tuple[str, str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        big, plan, png = tmp / "s1000.json", tmp / "plan.json", tmp / "plot.png"
        assert cli_main(["scenario", "--hotspots", "1000", "--map", "uniform", "--area", "10000x10000",
                         "--out", str(big)]) == 0
        proc = subprocess.run([sys.executable, "-m", "uavai", "solve", str(big), "--json"], check=True,
                              capture_output=True, text=True)
        plan.write_text(proc.stdout)
        wall, cpu = _fresh_process_s([sys.executable, "-m", "uavai", "plot", str(big), "--plan", str(plan),
                                      "--out", str(png)], args.repeats)
        bare = _bare_matplotlib_s(big, plan, tmp / "bare.png", args.repeats)
        rows += [("uavai plot, N = 1000 with its route (fresh process), wall", f"{wall:.2f} s"),
                 ("uavai plot, N = 1000 (fresh process), CPU", f"{cpu:.2f} s"),
                 ("reference: bare matplotlib scatter + line -> PNG (in process)", f"{bare:.2f} s")]
        dyn, page = tmp / "dyn100.json", tmp / "mission.html"
        assert cli_main(["scenario", "--hotspots", "100", "--seed", "1", "--appear", "10", "--disappear",
                         "10", "--users-change", "5", "--out", str(dyn)]) == 0
        assert cli_main(["mission", str(dyn), "--method", "optimizer", "--quiet", "--html", str(page)]) == 0
        size_mb = page.stat().st_size / 1e6
        rows.append(("HTML viewer, 100-hotspot mission with 25 events, size", f"{size_mb:.3f} MB"))
        played = _play_in_browser(page)
        rows += [("viewer in headless Chromium: frames played", f"{played['frames']}"),
                 ("  drawing per frame, median / max",
                  f"{played['draw_p50']:.2f} / {played['draw_max']:.2f} ms"),
                 ("  time between frames, median / p99 / max",
                  f"{played['gap_p50']:.1f} / {played['gap_p99']:.1f} / {played['gap_max']:.1f} ms"),
                 ("  console errors", f"{played['console_errors']}")]
    print(f"# {time.strftime('%Y-%m-%d %H:%M')}, Python {platform.python_version()}, {platform.machine()},"
          f" load average {os.getloadavg()[0]:.2f} (2 cores)")
    for label, value in rows:
        print(f"{label:<66} {value:>22}")
    print(f"target uavai plot N = 1000 <= 3 s: {'met' if wall <= 3 else 'MISSED'} ({wall:.2f} s wall)")
    print(f"target HTML <= 2 MB: {'met' if size_mb <= 2 else 'MISSED'} ({size_mb:.3f} MB)")
    smooth = played["draw_max"] <= 50
    print(f"target no frame over 50 ms (drawing): {'met' if smooth else 'MISSED'}"
          f" ({played['draw_max']:.2f} ms); longest gap between frames {played['gap_max']:.1f} ms")


if __name__ == "__main__":
    main()

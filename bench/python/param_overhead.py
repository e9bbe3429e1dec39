"""Overhead of the Python module: uvbrush.parameterize() wall time against the stage times the CLI
reports for the same map (`uvbrush param --json`, stage_ms), best of N runs each, per mesh.
    PYTHONPATH=build/python /usr/bin/python3 bench/python/param_overhead.py --cli build/cli/uvbrush MESH...
Prints a table; "wall vs CLI" is (Python wall - CLI stages) / CLI stages, "wall vs own" the same
against the Python call's own stage times (what the binding itself adds: copies, bookkeeping).
--tune applies the CLI's process tuning (uvbrush.tune_process()) first."""
import argparse
import json
import os
import subprocess
import tempfile
import time

import uvbrush

ap = argparse.ArgumentParser()
ap.add_argument("--cli", required=True)
ap.add_argument("--runs", type=int, default=5)
ap.add_argument("--tune", action="store_true", help="call uvbrush.tune_process() first (the CLI's malloc/OpenBLAS tuning)")
ap.add_argument("meshes", nargs="+")
a = ap.parse_args()
if a.tune:
    uvbrush.tune_process()

print(f"{'mesh':<16} {'faces':>7} {'CLI stages ms':>14} {'py stages ms':>13} {'py wall ms':>11} {'wall vs CLI':>12} "
      f"{'wall vs own':>12} {'L2 equal':>9}")
with tempfile.TemporaryDirectory() as tmp:
    for path in a.meshes:
        cli_best, cli_l2 = float("inf"), None
        for _ in range(a.runs):
            out = subprocess.run([a.cli, "param", path, "-o", os.path.join(tmp, "m.obj"), "--json"],
                                 check=True, capture_output=True, text=True).stdout
            j = json.loads(out)
            cli_best = min(cli_best, sum(j["stage_ms"].values()))
            cli_l2 = j["L2_stretch"]
        V, F = uvbrush.load(path)
        wall_best, stages_best = float("inf"), float("inf")
        for _ in range(a.runs):
            t0 = time.perf_counter()
            r = uvbrush.parameterize(V, F)
            wall_best = min(wall_best, 1000 * (time.perf_counter() - t0))
            stages_best = min(stages_best, sum(r.metrics["stage_ms"].values()))
        same = abs(r.metrics["L2_stretch"] - cli_l2) <= 1e-12
        print(f"{os.path.basename(path):<16} {len(F):>7} {cli_best:>14.1f} {stages_best:>13.1f} {wall_best:>11.1f} "
              f"{100 * (wall_best - cli_best) / cli_best:>+11.1f}% {100 * (wall_best - stages_best) / stages_best:>+11.1f}% "
              f"{str(same):>9}")

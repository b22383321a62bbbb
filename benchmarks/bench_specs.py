"""Wall time of ``excavator-size specs`` against the import floor (issue 9, Performance). Not a test.

    .venv/bin/python benchmarks/bench_specs.py [--repeat 7]

``excavator-size specs --format json`` on the bundled design, ``excavator-size check --quiet`` for
reference, and ``python -c "import numpy, scipy.optimize"`` (the import floor) in the same run,
interleaved; medians reported (target: specs under 1.5x the floor). Then the library calls alone,
in process: the digging curves, the working range, the lift grid and the pin loads.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

from bench_cli import console_script, wall

RATIO_TARGET = 1.5


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    exe = console_script()
    env = {**os.environ, "NO_COLOR": "1"}
    cmds = {"import numpy, scipy.optimize": [sys.executable, "-c", "import numpy, scipy.optimize"],
            "excavator-size specs --format json": [exe, "specs", "--format", "json"],
            "excavator-size check --quiet": [exe, "check", "--quiet"]}
    for cmd in cmds.values():  # warm the file cache and __pycache__
        wall(cmd, env, ok=(0, 1))
    times = {k: [] for k in cmds}
    for _ in range(args.repeat):
        for k, cmd in cmds.items():
            times[k].append(wall(cmd, env, ok=(0, 1)))
    floor = statistics.median(times["import numpy, scipy.optimize"])
    for k, ts in times.items():
        m = statistics.median(ts)
        print(f"{k:38s}: median {m*1e3:7.1f} ms (min {min(ts)*1e3:.1f}, max {max(ts)*1e3:.1f}); {m/floor:.2f}x the floor")
    ratio = statistics.median(times["excavator-size specs --format json"]) / floor
    print(f"specs / import floor: {ratio:.2f}x (target < {RATIO_TARGET}x: {'met' if ratio < RATIO_TARGET else 'NOT met'})")

    from excavator_sizing import specs as sp
    from excavator_sizing.design import load_design

    design = load_design()
    for label, fn in (("digging_curves (2 x 181 poses)", lambda: sp.digging_curves(design)),
                      ("working_range", lambda: sp.working_range(design)),
                      ("lift_capacity", lambda: sp.lift_capacity(design)),
                      ("pin_load_peaks (9 motion cases + ISO cases)", lambda: sp.pin_load_peaks(design))):
        ts = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        print(f"  {label:44s}: median {statistics.median(ts)*1e3:7.1f} ms")
    print(f"cpus: {os.cpu_count()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Every benchmark's measurement in one table: quantity, this tool, baseline in the same run, ratio.

Run:  python benchmarks/run_all.py [--quick] [--format text|markdown]

Each ``benchmarks/bench_*.py`` script exposes ``measure(quick) -> list of rows`` (its own ``main``
prints the detailed figures). The baseline of each row is measured in the same process and the same
run as the tool's figure, so the ratio holds even on a loaded machine (the absolute times do not).
Ratio = this tool / baseline (below 1: faster than the baseline). The machine is printed last.
Not a test: read the figures.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def machine() -> str:
    """nproc, the CPU model from /proc/cpuinfo, the Python version (and the load, which moves times)."""
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        model = platform.processor() or model
    load = ""
    if hasattr(os, "getloadavg"):
        load = ", load average {:.1f} {:.1f} {:.1f}".format(*os.getloadavg())
    return (f"{len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count()} CPUs (nproc), "
            f"{model}, Python {platform.python_version()}{load}")


def scripts() -> list[Path]:
    return sorted(HERE.glob("bench_*.py"))


def load(path: Path):
    if str(HERE) not in sys.path:  # the scripts import each other's helpers (e.g. bench_cli.console_script)
        sys.path.insert(0, str(HERE))
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    if not hasattr(module, "measure"):
        raise SystemExit(f"{path.name} has no measure(quick) function; add one so run_all.py can run it")
    return module


def table(rows: list[dict], markdown: bool) -> str:
    head = ("benchmark", "quantity", "this tool", "baseline (same run)", "baseline is", "ratio")
    body = [(r["script"], r["quantity"], f"{r['tool']:.4g}", f"{r['baseline']:.4g}", r["baseline_is"],
             f"{r['tool'] / r['baseline']:.3g}") for r in rows]
    if markdown:
        out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        out += ["| " + " | ".join(b) + " |" for b in body]
        return "\n".join(out)
    widths = [max(len(x[i]) for x in [head, *body]) for i in range(len(head))]
    line = lambda cells: "  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()  # noqa: E731
    return "\n".join([line(head), line(["-" * w for w in widths])] + [line(b) for b in body])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and sizes (a smoke run)")
    ap.add_argument("--format", choices=("text", "markdown"), default="text")
    args = ap.parse_args(argv)
    rows = []
    for path in scripts():
        print(f"running {path.name} ...", file=sys.stderr, flush=True)
        for row in load(path).measure(quick=args.quick):
            rows.append({"script": path.stem.removeprefix("bench_"), **row})
    print(table(rows, args.format == "markdown"))
    print()
    print(f"machine: {machine()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

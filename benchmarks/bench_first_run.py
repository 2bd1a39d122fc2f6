"""The first ``svfb reproduce`` on a fresh machine (nothing compiled yet) and a warm one.

Each repeat runs, in fresh processes, for this checkout and for a baseline (another
revision's ``src``, exported into a temporary folder and put first on ``PYTHONPATH``):

- cold: ``svfb reproduce`` with an empty compiled-code cache (``NUMBA_CACHE_DIR`` and
  ``XDG_CACHE_HOME`` pointed at a new temporary folder), as on a fresh install;
- warm: the same command again, on the cache the cold run left.

The two versions alternate within each repeat, back to back, so that both see the same
load; ``python -c "import svfb"`` is timed beside them as a floor. Printed per version:
the median wall seconds and the median CPU seconds (the process and every child it
waited for, compiling processes included) over the repeats, with the load average
(``os.getloadavg``) before and after. The machine is usually shared: read the CPU
seconds beside the wall seconds.

    python benchmarks/bench_first_run.py [--repeats 3] [--baseline main] [--runs 100]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def export_source(revision: str, into: Path) -> Path:
    """``src/`` of ``revision`` (a git revision of this repository) under ``into``."""
    archive = into / "src.tar"
    with archive.open("wb") as file:
        subprocess.run(
            ["git", "-C", str(ROOT), "archive", revision, "src"], stdout=file, check=True
        )
    with tarfile.open(archive) as tar:
        tar.extractall(into, filter="data")
    archive.unlink()
    return into / "src"


def timed(command: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU seconds (user + system, the process and its waited-for children)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"{' '.join(command)} failed:\n{done.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def environment(source: Path, cache: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(source)
    env["NUMBA_CACHE_DIR"] = str(cache / "numba")
    env["XDG_CACHE_HOME"] = str(cache)
    return env


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=3, help="cold+warm pairs per version")
    parser.add_argument(
        "--baseline", default="main", help="git revision whose src/ is the baseline"
    )
    parser.add_argument("--runs", type=int, default=100, help="svfb reproduce --runs")
    args = parser.parse_args()
    results: dict[str, dict[str, list[tuple[float, float]]]] = {}
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="svfb-first-run-") as scratch:
        base = Path(scratch)
        (base / "baseline").mkdir()
        versions = {
            f"baseline ({args.baseline})": export_source(args.baseline, base / "baseline"),
            "this checkout": ROOT / "src",
        }
        for repeat in range(args.repeats):
            order = list(versions.items())
            if repeat % 2:
                order.reverse()
            for name, source in order:
                cache = Path(tempfile.mkdtemp(dir=base, prefix="cache-"))
                env = environment(source, cache)
                out = cache / "results"
                command = [
                    sys.executable,
                    "-m",
                    "svfb.cli",
                    "reproduce",
                    "--runs",
                    str(args.runs),
                    "--out",
                    str(out),
                ]
                cell = results.setdefault(name, {"cold": [], "warm": [], "import svfb": []})
                cell["cold"].append(timed(command, env))
                cell["warm"].append(timed(command, env))
                cell["import svfb"].append(timed([sys.executable, "-c", "import svfb"], env))
                cold, warm = cell["cold"][-1], cell["warm"][-1]
                print(
                    f"repeat {repeat + 1}, {name}: cold {cold[0]:.1f} s wall ({cold[1]:.1f} s CPU),"
                    f" warm {warm[0]:.1f} s wall ({warm[1]:.1f} s CPU)",
                    flush=True,
                )
    load_after = os.getloadavg()
    print()
    print(f"svfb reproduce --runs {args.runs}, median of {args.repeats} fresh processes each;")
    print(
        f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f}"
        f" ({os.cpu_count()} cores)"
    )
    print(f"{'version':<24}{'what':<14}{'wall s':>9}{'CPU s':>9}")
    for name, cell in results.items():
        for what, samples in cell.items():
            wall = statistics.median(s[0] for s in samples)
            cpu = statistics.median(s[1] for s in samples)
            print(f"{name:<24}{what:<14}{wall:>9.2f}{cpu:>9.2f}")
        extra = statistics.median(
            c[0] - w[0] for c, w in zip(cell["cold"], cell["warm"], strict=True)
        )
        print(f"{name:<24}{'cold - warm':<14}{extra:>9.2f}")


if __name__ == "__main__":
    main()

"""Start-up time of the command line and of a Monte-Carlo worker (prints figures; not a test).

    .venv/bin/python benchmarks/bench_startup.py            # 7 repetitions each
    .venv/bin/python benchmarks/bench_startup.py --repeat 15

Measures, as wall time of fresh processes (median and min over --repeat):

* ``auv-track --version`` and ``auv-track run --help`` (the whole command:
  interpreter, imports, every subcommand's parser);
* ``import auv_mujoco`` and the import a Monte-Carlo worker makes
  (``from auv_mujoco.studies.montecarlo import run_chunk``), with the heavy modules
  each leaves loaded (matplotlib, imageio and mujoco should not be);
* a worker's start-up: a spawn-context ``ProcessPoolExecutor`` with one
  worker, from creating the pool to the first result of a task that imports
  ``run_chunk`` (what a dask or ray worker also pays; the default Linux
  pool forks and inherits the parent's imports instead), and the same for a
  fork-context pool.

The machine's load is printed first: figures on a loaded machine are slower.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import statistics
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

HEAVY = ("matplotlib", "imageio", "mujoco", "gymnasium", "numba", "scipy")


def _wall(cmd, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times)


def _worker_import():
    from auv_mujoco.studies.montecarlo import run_chunk  # noqa: F401

    return os.getpid()


def _pool_first_result(method, repeat):
    times = []
    ctx = multiprocessing.get_context(method)
    for _ in range(repeat):
        start = time.perf_counter()
        with ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
            pool.submit(_worker_import).result()
            times.append(time.perf_counter() - start)
    return statistics.median(times), min(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    exe = Path(sys.executable).with_name("auv-track")
    print(
        f"load: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} "
        f"(1, 5, 15 min) on {os.cpu_count()} CPUs; python {sys.version.split()[0]}"
    )
    rows = [("python -c pass (the interpreter alone)", _wall([sys.executable, "-c", "pass"], args.repeat))]
    rows.append(("auv-track --version", _wall([str(exe), "--version"], args.repeat)))
    rows.append(("auv-track run --help", _wall([str(exe), "run", "--help"], args.repeat)))
    for code in ("import auv_mujoco", "from auv_mujoco.studies.montecarlo import run_chunk"):
        rows.append((f"python -c '{code}'", _wall([sys.executable, "-c", code], args.repeat)))
    rows.append(("worker start-up, spawn pool (to first result)", _pool_first_result("spawn", args.repeat)))
    print(f"\n| {'what':50s} | median (s) | min (s) |")
    print(f"|{'-' * 52}|------------|---------|")
    for name, (med, lo) in rows:
        print(f"| {name:50s} | {med:10.3f} | {lo:7.3f} |")
    for code in (
        "from auv_mujoco.cli import main as cli; cli.build_parser()",
        "from auv_mujoco.studies.montecarlo import run_chunk",
        "import auv_mujoco",
    ):
        probe = f"{code}; import sys; print(' '.join(m for m in {HEAVY!r} if m in sys.modules) or '-')"
        loaded = subprocess.check_output([sys.executable, "-c", probe], text=True).strip()
        print(f"heavy modules loaded by {code!r}: {loaded}")


if __name__ == "__main__":
    main()

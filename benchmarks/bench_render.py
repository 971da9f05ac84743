"""Benchmark: render the paper's 40 s run as a 640x480, 30 fps MP4 (1,200 frames).

Target (issue 6): <= 60 s wall on the project's 2-core CPU machine with
Mesa's software EGL.  Prints the wall time, frames, ms per frame and the
time spent in the renderer (the rest is ffmpeg's encoding, run in its own
process, and setup).

    .venv/bin/python benchmarks/bench_render.py                 # synthetic 40 s run
    .venv/bin/python benchmarks/bench_render.py --run runs/paper
    .venv/bin/python benchmarks/bench_render.py --variants      # + shadows, MSAA, single views

The synthetic run (``auv_mujoco.io.render.demo_results``) has the paper's
duration, sampling period and reference; rendering cost does not depend on
how well the controller tracks.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", metavar="RUN_DIR", help="a saved run (default: a synthetic 40 s run)")
    p.add_argument("--duration", type=float, default=40.0, help="synthetic run length (s)")
    p.add_argument("--variants", action="store_true", help="also time costly settings (each on 10 s)")
    p.add_argument("--keep", metavar="FILE.mp4", help="keep the video here")
    args = p.parse_args(argv)

    from auv_mujoco.engine.results import Results
    from auv_mujoco.io.render import RenderOptions, choose_gl_backend, demo_results, render_video

    backend = choose_gl_backend()
    results = Results.load(args.run) if args.run else demo_results(args.duration)
    out = Path(args.keep) if args.keep else Path(tempfile.mkdtemp()) / "bench.mp4"
    print(
        f"GL backend: MUJOCO_GL={backend}; cores: {os.cpu_count()}; load average: "
        f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}"
    )
    rows = [("default (both cameras, panel, trail, fog)", {}, results)]
    if args.variants:
        short = demo_results(10.0)
        rows += [
            ("overview only", {"camera": "overview"}, short),
            ("chase only", {"camera": "chase"}, short),
            ("default", {}, short),
            ("no panel", {"panel": False}, short),
            ("multisample 4", {"multisample": 4}, short),
            ("shadows", {"shadows": True}, short),
        ]
    print(f"{'setting':44s} {'frames':>7s} {'wall s':>8s} {'ms/frame':>9s} {'render s':>9s} {'MB':>6s}")
    for label, opts, res in rows:
        start = time.perf_counter()
        info = render_video(res, out, RenderOptions.from_dict(opts))
        wall = time.perf_counter() - start
        size = out.stat().st_size / 1e6
        print(
            f"{label:44s} {info['frames']:7d} {wall:8.2f} {1e3 * wall / info['frames']:9.2f} "
            f"{info['render_seconds']:9.2f} {size:6.2f}"
        )
        sys.stdout.flush()
    if args.keep:
        print(f"video kept: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""What compressing a run's results.npz costs: CPU time and size per zlib level (issue 30, item 4).

Saves the series of one run (default: the embedded paper scenario, 40 s at dt = 1 ms, ~25 MB of float64)
with ``auv_mujoco.base.npz.write_npz`` at levels 0 (stored, what ``np.savez`` wrote), 1 (the default,
``base.npz.COMPRESS_LEVEL``), 6 (``np.savez_compressed``'s) and 9, and reads each back with
``base.npz.read_npz``.  CPU time (``time.process_time``), so a loaded machine changes it little.  "1 sel": level 1 on the members that
compress only (the default).

    python benchmarks/npz_compression.py [RUN_DIR]
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from auv_mujoco.base.npz import read_npz, write_npz


def arrays_of(results) -> dict:
    out = {name: results[name] for name in results.layout.names}
    out["_meta"] = np.array(json.dumps({"layout": [list(c) for c in results.layout.columns]}))
    return out


def main(argv) -> None:
    from auv_mujoco.engine.results import Results

    if argv:
        results = Results.load(argv[0])
    else:
        from auv_mujoco.engine.simulation import simulate
        from auv_mujoco.schema.scenario import load_scenario

        results = simulate(load_scenario(None, []))
    arrays = arrays_of(results)
    raw = sum(a.nbytes for a in arrays.values())
    print(f"{results.samples} samples, {len(arrays)} arrays, {raw / 1e6:.1f} MB in memory")
    print(f"{'level':>5s} {'size MB':>8s} {'ratio':>6s} {'write s (CPU)':>14s} {'read s (CPU)':>13s}")
    with tempfile.TemporaryDirectory() as d:
        for level, selective in ((0, False), (1, True), (1, False), (6, False), (9, False)):
            path = Path(d) / f"l{level}.npz"
            best_w = best_r = float("inf")
            for _ in range(3):
                t = time.process_time()
                write_npz(path, arrays, level=level, selective=selective)
                best_w = min(best_w, time.process_time() - t)
                t = time.process_time()
                read_npz(path, kinds={"_meta": "U"})
                best_r = min(best_r, time.process_time() - t)
            size = path.stat().st_size
            label = f"{level}{' sel' if selective else ''}"
            print(f"{label:>5s} {size / 1e6:8.2f} {raw / size:6.2f} {best_w:14.3f} {best_r:13.3f}")


if __name__ == "__main__":
    main(sys.argv[1:])

"""Load a run's results.npz into pandas, without auv-mujoco installed.

    python examples/results_to_pandas.py runs/paper-ode          # after `auv-track run`

``results.npz`` holds one array per series (``time``, ``eta`` (N, 5),
``delta`` (N, 3), ...; names and widths in ``docs`` and in the file's own
``_meta`` entry) and the trigger instants.  This script needs only numpy
and pandas: the column names come from the file itself, so a run saved by
any version of the package, or a controller with other diagnostics, loads
the same way.  It prints the table's shape and a few of the run's figures
recomputed from the columns.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

# the components of the multi-column series, for readable column names
COMPONENTS = {
    "eta": ("x", "y", "z", "theta", "psi"),
    "nu": ("u", "v", "w", "q", "r"),
    "reference": ("x", "y", "z"),
    "target": ("x", "y", "z"),
}
CHANNELS = ("u", "q", "r")


def load_run(folder) -> pd.DataFrame:
    """One row per sample, indexed by time (s); a column per series component ("eta.x", "delta.q", ...)."""
    with np.load(Path(folder) / "results.npz", allow_pickle=False) as data:
        meta = json.loads(str(data["_meta"]))
        columns = {}
        for name, _start, width in meta["layout"]:
            values = np.asarray(data[name]).reshape(len(data["time"]), -1)
            parts = COMPONENTS.get(name, CHANNELS if width == 3 else tuple(str(i) for i in range(width)))
            if width == 1:
                columns[name] = values[:, 0]
            else:
                for i in range(width):
                    columns[f"{name}.{parts[i] if i < len(parts) else i}"] = values[:, i]
    frame = pd.DataFrame(columns).set_index("time")
    frame.attrs["failure"] = meta.get("failure")
    return frame


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir", help="a folder written by `auv-track run`")
    args = ap.parse_args(argv)
    frame = load_run(args.run_dir)
    position = frame[["eta.x", "eta.y", "eta.z"]].to_numpy()
    reference = frame[["reference.x", "reference.y", "reference.z"]].to_numpy()
    distance = np.linalg.norm(position - reference, axis=1)
    print(f"{frame.shape[0]} samples x {frame.shape[1]} columns, t = {frame.index[0]:g} ... {frame.index[-1]:g} s")
    print(
        f"mean distance to p_h: {distance.mean():.4f} m; trigger events u/q/r: "
        + "/".join(str(int(frame[f"triggered.{c}"].sum())) for c in CHANNELS)
    )
    print(f"failure: {frame.attrs['failure']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

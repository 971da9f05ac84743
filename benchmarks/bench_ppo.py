"""PPO trained by ``examples/train_ppo.py`` against random, zero action and the paper's controller (not a test).

    nice -n 10 .venv-rl/bin/python benchmarks/bench_ppo.py             # 10 min of training, 20 held-out starts
    nice -n 10 .venv-rl/bin/python benchmarks/bench_ppo.py --minutes 2 --eval-runs 5

Needs the extra ``rl`` (stable-baselines3, torch).  The claim it checks
(issue 30): PPO trained for at most 10 minutes on 2 cores beats uniform
random actions and zero action in mean return on 20 starts of a study no
training run drew from, and no PPO episode ends at the pitch limit; its
return is printed beside the paper controller's.  The machine's load is
printed first: on a shared machine the steps trained in 10 minutes vary.
"""

from __future__ import annotations

import os
import runpy
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "train_ppo.py"


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    print(f"load: {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min) on {os.cpu_count()} CPUs")
    defaults = {"--minutes": "10", "--eval-runs": "20"}
    for flag, value in defaults.items():
        if flag not in argv:
            argv += [flag, value]
    example = runpy.run_path(str(EXAMPLE))
    example["main"](argv + ["--json"])
    print(f"load after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()

"""``python -m auv_mujoco.cli``: the same as its ``main`` (``auv-track``)."""

import sys

from .main import main

sys.exit(main())

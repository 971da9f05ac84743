"""The paper's controller as registered versions (docs/versions.md).

A behaviour change of the paper's controller is a new version, not one more
switch: each version is :class:`~.paper.PaperController` with its own default
set of the same parameters (``controllers/paper.py``), registered under its
own name (entry points ``paper-v0``, ``paper-v1``, ...).  ``paper`` is the
alias of the current default, :data:`DEFAULT`, so that ``name = "paper"``
keeps meaning the controller this project recommends.
"""

from __future__ import annotations

from .paper import PaperController, PaperV0Params, PaperV1Params


class PaperV0Controller(PaperController):
    """``paper-v0``: the controller as printed (models/paper-literal.toml); it fails its own scenario."""

    Params = PaperV0Params
    NAME = "paper-v0"
    VERSION_OF = None


class PaperV1Controller(PaperController):
    """``paper-v1``: the repaired controller, from t = 0 at every start."""

    Params = PaperV1Params
    NAME = "paper-v1"
    VERSION_OF = "paper-v0"  # the same keys, other defaults (docs/versions.md)


class PaperV2Controller(PaperV1Controller):
    """``paper-v2``: ``paper-v1`` behind the planned capture (models/paper.toml), the default.  Where the
    controller alone, predicted on the model hull, would not be on p_h by min(T_c, max_horizon), a witnessed
    plan brings the vehicle onto p_h first and hands over to ``paper-v1`` (docs/diagnosis.md, mode 23); every
    other start is ``paper-v1``'s run, bit for bit.  The controller's keys and defaults are ``paper-v1``'s; the
    capture's are the scenario's ``[capture]`` table."""

    NAME = "paper-v2"
    VERSION_OF = "paper-v1"
    CAPTURE = "planned"


VERSIONS = {"paper-v0": PaperV0Controller, "paper-v1": PaperV1Controller, "paper-v2": PaperV2Controller}
DEFAULT = "paper-v2"
"""The version that ``paper`` names."""

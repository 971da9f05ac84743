"""Shared fixtures: scenarios, a repaired controller configuration, the CLI.

Tests read every number they need from the scenario (``models/paper.toml``
is being repaired upstream; nothing here hard-codes today's run figures).
``REPAIRED`` is an explicit override set that completes the 40 s paper run
with the current controller, so tests that need a *running* closed loop do
not depend on what the embedded default selects.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from auv_mujoco.schema.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]

REPAIRED = (
    'controller.guidance.los_sign="target-ahead"',
    "controller.guidance.lookahead=3.0",
    "controller.guidance.rho_d=3.0",
    "controller.virtual_control.alpha_limits=[3,3,3]",
    'controller.bound.release="decay"',
    'controller.bound.bound_rate="transient"',
    'controller.bound.bound_init="scaled"',
)


@pytest.fixture(scope="session")
def paper():
    return load_scenario("paper")


@pytest.fixture(scope="session")
def repaired():
    return load_scenario("paper", REPAIRED)


def _reject_constant(name):
    raise ValueError(f"JSON contains the non-standard constant {name}")


def parse_strict_json(text: str):
    """json.loads that refuses NaN / Infinity (the CLI promises neither)."""
    return json.loads(text, parse_constant=_reject_constant)


@pytest.fixture
def run_cli(tmp_path):
    """Run ``python -m auv_mujoco.cli ARGS`` in a subprocess; return CompletedProcess."""

    def run(*args, timeout=60):
        env = dict(os.environ, MUJOCO_GL="egl", PYTHONWARNINGS="ignore")
        return subprocess.run(
            [sys.executable, "-m", "auv_mujoco.cli", *args],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env,
        )

    return run

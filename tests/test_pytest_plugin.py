"""The pytest plugin for tracking-error bounds (``auv_mujoco.testing``, entry point ``pytest11``), run as a
user's test session would run it: a test file of the user's, in a fresh pytest process (``pytester``).

The passing case uses the paper run, whose summary (docs/cli.md) has the distance settling at 3.46 s < T_c,
the distance after T_c below 0.1 m, no bound violation and >= 99.48 % of transmissions saved; the failing
cases check that each assertion fails, and that its message names the run, the time, the channel and the
value, with the values recomputed here from the log."""

from __future__ import annotations

import numpy as np
import pytest

from auv_mujoco.core import jit

pytest_plugins = ["pytester"]

IMPORTS = (
    "from auv_mujoco.testing import assert_bound_respected, assert_settles_within, assert_tracks, "
    "assert_transmissions_saved\n"
)


@pytest.fixture(autouse=True)
def installed_cache(monkeypatch):
    """pytester gives its session a HOME of its own, so the user's cache folder would be a new, empty one and the
    session would compile every block again (30 s): the session finds the install's cache, as a user's does."""
    if jit.CACHE is not None:
        monkeypatch.setenv("NUMBA_CACHE_DIR", str(jit.CACHE.parent))


def run(pytester, body):
    pytester.makepyfile(test_user=IMPORTS + body)
    return pytester.runpytest_subprocess("-p", "no:cacheprovider", "-p", "no:xdist")


def test_the_default_controller_passes_and_failures_name_the_run_time_channel_and_value(pytester):
    """One user session (one pytest process: its start-up, numba's cache included, is most of the cost):
    the paper run passes every assertion; each failing case fails, naming what it must."""
    result = run(
        pytester,
        """
def test_paper(auv_run):
    res = auv_run("paper", duration=20.0)
    assert res.extra["engine"] == "compiled"
    assert_tracks(res, distance_band=0.1, after="2Tc")
    assert_settles_within(res)
    assert_bound_respected(res)
    assert_transmissions_saved(res, 0.99)

def test_tight_band(auv_run):
    assert_tracks(auv_run("paper", duration=8.0), distance_band=0.01, after="Tc")

def test_stopped_run(auv_run):
    assert_tracks(auv_run("paper-literal"))

def test_never_settles(auv_run):
    assert_settles_within(auv_run("paper", duration=8.0), within=1.0)
""",
    )
    result.assert_outcomes(passed=1, failed=3)
    text = result.stdout.str()
    for name in ("test_tight_band", "test_stopped_run", "test_never_settles"):
        assert f"FAILED test_user.py::{name}" in text
    assert "distance to p_h" in text and "> 0.01 m at t = " in text and "required for t >= 5 s" in text
    assert "stopped at t = 0.003 s, channel u" in text
    assert "settles at t = 3.4" in text and "later than 1 s" in text


def test_bound_violation_message_matches_the_log(auv_run):
    from auv_mujoco.testing import assert_bound_respected

    res = auv_run("paper", duration=1.0)
    k, i = 400, 1  # push channel q over its bound at t = 0.4 s
    res["bound"][k, i] = 0.5 * abs(res["delta"][k, i])
    with pytest.raises(pytest.fail.Exception) as err:
        assert_bound_respected(res)
    message = str(err.value)
    assert "channel q" in message and "t = 0.4 s" in message
    assert f"{abs(res['delta'][k, i]):.4g}" in message and f"{res['bound'][k, i]:.4g}" in message


def test_envelope_fixture_runs_the_acceptance_starts(auv_envelope):
    from auv_mujoco.studies import acceptance

    runs = auv_envelope(2, duration=1.0)
    assert len(runs) == 2
    eta0 = np.array([r.scenario["initial"]["eta"] for r in runs])
    nominal = np.array([1.5, 9.5, 9.5, 0.0, 0.0])
    # the starts lie in the envelope's box about the paper's start, and they differ
    assert np.all(np.abs(eta0[:, :3] - nominal[:3]) <= acceptance.ENVELOPE_DRAWS["position"])
    assert np.all(np.abs(eta0[:, 3]) <= acceptance.ENVELOPE_DRAWS["pitch"])
    assert not np.array_equal(eta0[0], eta0[1])
    assert all(r.scenario["uncertainty"]["mode"] == "random" for r in runs)

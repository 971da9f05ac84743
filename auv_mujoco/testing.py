"""A pytest plugin for tracking-error bounds: fixtures that run a controller, and assertions on what it did.

Installed with the package (entry point ``pytest11``: ``auv_mujoco = "auv_mujoco.testing"``), so a user's
own test file needs no import to get the fixtures::

    from auv_mujoco.testing import assert_bound_respected, assert_settles_within, assert_tracks

    def test_my_controller_tracks(auv_run):
        res = auv_run("paper", controller="my-controller", duration=20.0)
        assert_tracks(res, distance_band=0.1, after="2Tc")   # |p - p_h| <= 0.1 m for all t >= 2 T_c
        assert_settles_within(res)                           # on p_h to stay by T_c
        assert_bound_respected(res)                          # |delta_i| <= varpi_i, the PPC's promise

    def test_my_controller_on_the_envelope(auv_envelope):
        for res in auv_envelope(8, controller="my-controller"):
            assert_tracks(res, after="2Tc")

Fixtures:

* ``auv_run(scenario="paper", controller=None, trigger=None, plant=None, duration=None, overrides=())``:
  one run (``engine.simulation.simulate``: the compiled loop where the components have kernels). A
  ``controller`` (``trigger``) is a registered name or a component object;
* ``auv_envelope(n, seed=2026, ...)``: n single runs from the acceptance tier's envelope of starts
  (``studies.acceptance.ENVELOPE_DRAWS``: +-5 m, yaw +-pi, pitch +-0.3 rad, velocities +-0.3; Delta
  redrawn in U[0, 0.3] at every sample), each with its full log.

Assertions (plain functions; each failure names the run, the time, the channel and the value, and a run
that stopped fails every assertion with its failure): :func:`assert_tracks`, :func:`assert_settles_within`,
:func:`assert_bound_respected`, :func:`assert_transmissions_saved`.
"""

from __future__ import annotations

import numpy as np
import pytest

from .engine.metrics import last_exceedance, scenario_tc

CHANNELS = ("u", "q", "r")


def _name(results) -> str:
    scenario = results.scenario or {}
    controller = scenario.get("controller", {}).get("name", "?")
    eta0 = scenario.get("initial", {}).get("eta")
    start = "" if eta0 is None else " from eta0 = [" + ", ".join(f"{x:.3g}" for x in eta0) + "]"
    return f"{controller} on {results.plant}{start}"


def _after(results, after) -> float:
    """A time: a number (s), or "k Tc" / "kTc" / "Tc" in units of the run's T_c."""
    if isinstance(after, str):
        text = after.replace(" ", "")
        if not text.endswith("Tc"):
            raise ValueError(f"after = {after!r}: a time in s, or a multiple of Tc such as '2Tc'")
        factor = text[:-2]
        return (float(factor) if factor else 1.0) * scenario_tc(results.scenario or {})
    return float(after)


def _completed(results) -> None:
    if results.failure is not None:
        f = results.failure
        pytest.fail(
            f"run {_name(results)} stopped at t = {f['time']:.4g} s, channel {f['channel']}: {f['reason']}",
            pytrace=False,
        )


def _distance(results) -> np.ndarray:
    return np.linalg.norm(results["eta"][:, :3] - results["reference"], axis=1)


def assert_tracks(results, distance_band: float = 0.1, after="2Tc") -> None:
    """|p(t) - p_h(t)| <= ``distance_band`` (m) for every sample with t >= ``after``."""
    _completed(results)
    t0 = _after(results, after)
    t, d = results.time, _distance(results)
    late = t >= t0 - 1e-12
    if not late.any():
        pytest.fail(f"run {_name(results)} ends at t = {t[-1]:.4g} s, before t = {t0:.4g} s", pytrace=False)
    k = int(np.argmax(np.where(late, d, -np.inf)))
    if d[k] > distance_band:
        pytest.fail(
            f"run {_name(results)}: distance to p_h {d[k]:.4g} m > {distance_band:g} m at t = {t[k]:.4g} s "
            f"(required for t >= {t0:.4g} s; channel: position)",
            pytrace=False,
        )


def assert_settles_within(results, within=None, distance_band: float = 0.1) -> None:
    """On p_h to stay by ``within`` (default: the run's T_c): the distance settling time of the summary
    (``metrics.last_exceedance``: the last time |p - p_h| > ``distance_band``) is at most ``within``."""
    _completed(results)
    limit = scenario_tc(results.scenario or {}) if within is None else _after(results, within)
    t, d = results.time, _distance(results)
    settled = last_exceedance(t, d, distance_band)
    if settled is None or settled > limit:
        k = int(np.nonzero(d > distance_band)[0][-1])
        when = "never settles" if settled is None else f"settles at t = {settled:.4g} s"
        pytest.fail(
            f"run {_name(results)} {when}, later than {limit:.4g} s: distance to p_h {d[k]:.4g} m > "
            f"{distance_band:g} m at t = {t[k]:.4g} s (channel: position)",
            pytrace=False,
        )


def assert_bound_respected(results) -> None:
    """|delta_i(t)| <= varpi_i(t) at every sample and channel (the prescribed performance bound, (23))."""
    _completed(results)
    names = results.layout.names
    if "bound" not in names:
        pytest.fail(f"run {_name(results)}: the controller logs no 'bound' series", pytrace=False)
    delta = np.abs(results["delta" if "delta" in names else "los"])
    bound = results["bound"]
    excess = delta - bound
    k, i = np.unravel_index(int(np.argmax(excess)), excess.shape)
    if excess[k, i] > 0.0:
        pytest.fail(
            f"run {_name(results)}: |delta_{CHANNELS[i]}| = {delta[k, i]:.4g} > bound {bound[k, i]:.4g} at "
            f"t = {results.time[k]:.4g} s (channel {CHANNELS[i]})",
            pytrace=False,
        )


def assert_transmissions_saved(results, at_least: float = 0.99) -> None:
    """Per channel, the share of samples at which the trigger did not transmit is >= ``at_least``."""
    _completed(results)
    fired = results["triggered"].astype(bool)
    saved = 1.0 - fired.mean(axis=0)
    i = int(np.argmin(saved))
    if saved[i] < at_least:
        first = results.time[np.nonzero(fired[:, i])[0]]
        pytest.fail(
            f"run {_name(results)}: channel {CHANNELS[i]} saved {saved[i]:.2%} of transmissions < {at_least:.2%} "
            f"({int(fired[:, i].sum())} of {len(fired)} samples, from t = {first[0]:.4g} s)",
            pytrace=False,
        )


def _overrides(controller, trigger, plant, duration, overrides):
    out = list(overrides)
    for key, value in (("controller.name", controller), ("trigger.name", trigger), ("plant.name", plant)):
        if isinstance(value, str):
            out.append((key, value))
    if duration is not None:
        out.append(("simulation.duration", float(duration)))
    return out


def _components(controller, trigger):
    objects = {}
    if controller is not None and not isinstance(controller, str):
        objects["controller"] = controller
    if trigger is not None and not isinstance(trigger, str):
        objects["trigger"] = trigger
    return objects


@pytest.fixture
def auv_run():
    """Run a scenario (see the module docstring); returns its ``Results``."""
    from .engine.simulation import simulate
    from .schema.scenario import load_scenario

    def run(scenario="paper", controller=None, trigger=None, plant=None, duration=None, overrides=()):
        sc = load_scenario(scenario, _overrides(controller, trigger, plant, duration, overrides))
        return simulate(sc, **_components(controller, trigger))

    return run


@pytest.fixture
def auv_envelope():
    """n single runs from the envelope of starts (see the module docstring); returns their ``Results``."""
    from .engine.simulation import simulate
    from .schema.scenario import load_scenario
    from .studies import acceptance
    from .studies import montecarlo as mc

    def runs(n, seed=2026, scenario="paper", controller=None, trigger=None, plant=None, duration=20.0, overrides=()):
        extra = list(acceptance.ENVELOPE_OVERRIDES) + _overrides(controller, trigger, plant, duration, overrides)
        sc = load_scenario(scenario, extra)
        draws = mc.parse_draws([f"{k}={v!r}" for k, v in acceptance.ENVELOPE_DRAWS.items()])
        starts = mc.draw_runs(sc, int(n), draws, seed)
        return [simulate(starts.member_scenario(sc, i), **_components(controller, trigger)) for i in range(n)]

    return runs

"""Summary metrics of one run (the JSON of ``auv-track run --json``).

Errors are the *controlled* errors delta = (rho_e - rho_d, theta_e, phi_e)
(with the paper's reading rho_d = 0 and delta is the LOS error itself).
"After T_c" means t >= T_c.  No metric is ever NaN: one that cannot be
computed (no sample after T_c, never settles) is null.
"""

from __future__ import annotations

import math

import numpy as np

from ..controllers.base import CHANNELS

KEYS = ("rho", "theta", "phi")
# T_c of a controller without one: the paper's 5 s (Table 3), so that "after T_c" means the same
# window for every controller of a comparison.
DEFAULT_TC = 5.0


def scenario_tc(scenario: dict) -> float:
    """The controller's T_c from a scenario dict (:data:`DEFAULT_TC` if it has none)."""
    return float(scenario.get("controller", {}).get("Tc", DEFAULT_TC))


def scenario_distance_band(scenario: dict) -> float:
    """metrics.distance_band from a scenario dict (the MetricsParams default if absent)."""
    from ..schema.scenario import MetricsParams  # on use: the scenario loads numba (the CLI parser imports metrics)

    return float(scenario.get("metrics", {}).get("distance_band", MetricsParams().distance_band))


def scenario_settle_band(scenario: dict) -> list:
    """metrics.settle_band from a scenario dict (the MetricsParams default if absent)."""
    from ..schema.scenario import MetricsParams

    return list(scenario.get("metrics", {}).get("settle_band", MetricsParams().settle_band))


def json_float(x):
    """A JSON-safe float: NaN and inf become None."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


_f = json_float


def settling_times(t, err, band):
    """Per channel, the last time |err| is outside ``band`` (0.0 if never;
    None if still outside at the last sample)."""
    out = []
    for i in range(err.shape[1]):
        outside = np.abs(err[:, i]) > band[i]
        if not outside.any():
            out.append(0.0)
        elif outside[-1]:
            out.append(None)
        else:
            out.append(float(t[np.nonzero(outside)[0][-1]]))
    return out


def last_exceedance(t, x, band):
    """The last time x > band (0.0 if never; None if still above it at the last sample)."""
    outside = x > band
    if not outside.any():
        return 0.0
    if outside[-1]:
        return None
    return float(t[np.nonzero(outside)[0][-1]])


def path_distance(position, reference) -> np.ndarray:
    """|p - p_h| per sample (rows of ``position`` and ``reference``)."""
    d = position - reference
    return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]) if len(d) else np.zeros(0)


def distance_settling(results):
    """The summary's ``distance_to_reference.settling_time`` alone (:func:`summarize` computes it the same way):
    the last time |p - p_h| > metrics.distance_band, None if still outside at the end or nothing was logged."""
    if not results.samples:
        return None
    dist = path_distance(results["eta"][:, :3], results["reference"])
    return last_exceedance(results.time, dist, scenario_distance_band(results.scenario))


def literal_transform(scenario: dict) -> bool:
    """Whether the run's controller reads (22)-(24) literally: ``[controller.bound] transform = "literal"``
    (or the flat ``transform`` of a run saved before the tables, read from its scenario.toml)."""
    controller = scenario.get("controller", {})
    return controller.get("bound", {}).get("transform", controller.get("transform")) == "literal"


def bound_violations(results, delta, bound):
    """Samples outside the bound, per channel, in the run's own reading of (22):
    |delta| >= varpi for the symmetric transform; for the one-sided literal
    one, delta on the far side of varpi from where delta(0) started."""
    if literal_transform(results.scenario):
        side = np.where(bound[0] - delta[0] >= 0, 1.0, -1.0)
        return ((bound - delta) * side <= 0).sum(axis=0)
    return (np.abs(delta) >= bound).sum(axis=0)


def inter_event_times(t, fired):
    instants = t[fired > 0.5]
    return np.diff(instants)


def path_turns(results):
    """Net turns of the reference's horizontal heading over the run."""
    ref = results["reference"]
    if ref.shape[0] < 3:
        return 0.0
    heading = np.unwrap(np.arctan2(np.gradient(ref[:, 1]), np.gradient(ref[:, 0])))
    return float((heading[-1] - heading[0]) / (2 * np.pi))


def summarize(results) -> dict:
    t = results.time
    n = results.samples
    Tc = results.Tc
    delta = results["delta"] if "delta" in results.layout.names else results["los"]
    bound = results["bound"] if "bound" in results.layout.names else None
    after = t >= Tc - 1e-12
    band = scenario_settle_band(results.scenario)
    distance_band = scenario_distance_band(results.scenario)
    eta, nu = results["eta"], results["nu"]
    pos = eta[:, :3]
    ref = results["reference"]
    # |p - p_h| and its sums as the batch reduction (engine.batch) forms them: sqrt(dx dx + dy dy + dz dz),
    # summed sample by sample (np.cumsum, not np.mean's pairwise sum), so that a run's
    # distance_to_reference agrees to the last bit however it was run (--chunk, --engine python)
    dist = path_distance(pos, ref)
    applied = results["applied"]
    fired = results["triggered"]
    dt = float(results.scenario["simulation"]["dt"])

    absd = np.abs(delta)
    if n:
        mean_abs = absd.mean(axis=0)
        iae = absd.sum(axis=0) * dt
        itae = (absd * t[:, None]).sum(axis=0) * dt
        energy = (applied**2).sum(axis=0) * dt
        tv = np.abs(np.diff(applied, axis=0)).sum(axis=0)
    else:
        mean_abs = iae = itae = energy = tv = [None] * 3
    max_after = absd[after].max(axis=0) if after.any() else [None] * 3
    violations = bound_violations(results, delta, bound) if bound is not None and n else np.zeros(3, int)
    triggers = fired.sum(axis=0) if n else np.zeros(3)
    iet = [inter_event_times(t, fired[:, i]) for i in range(3)]
    return build_summary(
        failure=results.failure,
        n=n,
        duration=_f(t[-1]) if n else 0.0,
        Tc=Tc,
        band=band,
        mean_abs=mean_abs,
        max_after=max_after,
        settle=settling_times(t, delta, band) if n else [None] * 3,
        violations=violations,
        triggers=triggers,
        saturated_fraction=results["saturated"].mean(axis=0) if n else [None] * 3,
        reverse_after=_f((nu[after, 0] < 0).mean()) if after.any() else None,
        net_yaw=_f((eta[-1, 4] - eta[0, 4]) / (2 * np.pi)) if n else 0.0,
        reference_turns=path_turns(results),
        distance=(
            _f(sequential_sum(dist) / n) if n else None,
            _f(sequential_sum(dist[after]) / int(after.sum())) if after.any() else None,
            _f(dist[after].max()) if after.any() else None,
            last_exceedance(t, dist, distance_band) if n else None,
        ),
        iae=iae,
        itae=itae,
        energy=energy,
        tv=tv,
        inter_events=iet,
        wall_time_s=results.wall_time_s,
        plant=results.plant,
    )


def sequential_sum(x: np.ndarray) -> float:
    """x[0] + x[1] + ... in that order (as a running sum in a compiled loop adds), not pairwise."""
    return float(np.cumsum(x)[-1]) if x.size else 0.0


def build_summary(
    *,
    failure,
    n,
    duration,
    Tc,
    band,
    mean_abs,
    max_after,
    settle,
    violations,
    triggers,
    saturated_fraction,
    reverse_after,
    net_yaw,
    reference_turns,
    distance,
    iae,
    itae,
    energy,
    tv,
    inter_events,
    wall_time_s,
    plant,
) -> dict:
    """The summary dict from its reduced quantities (per-channel triples).

    One definition of the keys for the single run (:func:`summarize`) and the
    batch (``auv_mujoco.engine.batch``), which reduce the same quantities differently.
    """

    def per_channel(values, keys=KEYS):
        return {k: _f(v) for k, v in zip(keys, values)}

    return {
        "completed": failure is None,
        "failure": failure,
        "samples": int(n),
        "duration": duration,
        "mean_abs_error": per_channel(mean_abs),
        "max_abs_error_after_tc": per_channel(max_after),
        "settling_time": per_channel(settle),
        "settle_band": per_channel(band),
        "bound_violations": int(np.sum(violations)),
        "bound_violations_per_channel": {k: int(v) for k, v in zip(KEYS, violations)},
        "triggers": {k: int(v) for k, v in zip(CHANNELS, triggers)},
        "saved": per_channel([1.0 - tr / n if n else None for tr in triggers], CHANNELS),
        "saturated_fraction": per_channel(saturated_fraction, CHANNELS),
        "reverse_fraction_after_tc": reverse_after,
        "net_yaw_turns": net_yaw,
        "reference_turns": reference_turns,
        "distance_to_reference": {
            "mean": distance[0],
            "mean_after_tc": distance[1],
            "max_after_tc": distance[2],
            "settling_time": distance[3],
        },
        "iae": per_channel(iae),
        "itae": per_channel(itae),
        "control_energy": per_channel(energy, CHANNELS),
        "total_variation": per_channel(tv, CHANNELS),
        "inter_event_time": {
            ch: {"min": _f(x.min()) if x.size else None, "median": _f(np.median(x)) if x.size else None}
            for ch, x in zip(CHANNELS, inter_events)
        },
        "Tc": Tc,
        "wall_time_s": _f(wall_time_s),
        "plant": plant,
    }

"""Theorem 1's H-infinity claim measured: empirical finite-horizon L2 gains.

Theorem 1 with (45)-(47) claims, per channel v in {u, q, r},

    int_0^T |Z_v|^2 dt <= Upsilon^2 int_0^T f_v^2 dt      (26)

for the performance output (32) and the lumped disturbance f_v of (8)-(9).
This module measures both sides on closed-loop runs, from logged signals:

* Z (32), per channel: Z_v = (lambda_z1 xi_v, lambda_z2 v_e,v), with xi the
  transformed error (24) and v_e the velocity error the controller uses (the
  scenario's readings: NOTES 8 symmetric transform, NOTES 7 v_e = v - alpha_c;
  with the lookahead repair xi is the transform of delta_u = rho_e - L(t)).
  Z stacks the three channels (6 entries).
* omega: the external disturbance of the plant (5 entries, N and N m).
* f (8)-(9), per actuated channel: f_v = m_v (v' - P_v) - tau_av with the
  nominal m_v and drift P_v of (43), the law's command tau_av and the
  plant's acceleration v' over each sample (the forward difference of the
  logged velocity: the applied torque is held over the sample).  It holds omega, the
  model uncertainty, saturation and the trigger's error tau_s - tau_a.

Three gains per run, each sqrt(sum_k |a_k|^2 dt) / sqrt(sum_k |b_k|^2 dt) over
the samples t_k = k dt of the horizon (:func:`l2_norm`, :func:`l2_gain`):

* ``raw``: |Z|_2 / |omega|_2, the ratio the brief names.  It holds the
  start-up transient (V(0) > 0), which the L2-gain definition (26) excludes.
* ``incremental``: |Z - Z0|_2 / |omega|_2, Z0 the same run with omega = 0
  (same start, Delta and trigger): the part of Z the disturbance causes.
* ``lumped``: |Z|_2 / |f|_2 (the theorem's own input), and per channel
  max_v |Z_v|_2 / |f_v|_2 (the theorem is stated per channel).

The disturbance families (:class:`Family`) are functions omega(t)
injected into the analytic plant (:class:`DisturbedPlant`), so the one
closed loop of ``simulation.simulate`` runs them.  The batch path cannot:
its plant takes the scenario's disturbance model, and the gains need Z at
every sample, which a batch reduces away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..base.errors import ScenarioError, SimulationFailure
from ..base.tables import markdown_table
from ..components.plants.ode import OK, AnalyticPlant, axpy, failure_reason, rhs, rk4_combine, state_check
from ..core.disturbance import paper_disturbance
from ..core.vehicle import effective_parameters
from ..engine.simulation import simulate
from ..schema.scenario import apply_overrides, build_scenario

ACTUATED = (0, 3, 4)
"""omega entries of the actuated channels u, q, r (omega = (w_u, w_v, w_w, w_q, w_r))."""
CHANNELS = ("u", "q", "r")


# ------------------------------------------------------------------ L2 norms
def l2_norm(signal, dt: float) -> float:
    """sqrt(sum_k |signal_k|^2 dt): the L2 norm over the sampled horizon.

    ``signal`` is (samples,) or (samples, entries); rows are the samples."""
    a = np.asarray(signal, float)
    return float(math.sqrt(float(np.sum(a * a)) * dt))


def l2_gain(output, disturbance, dt: float) -> float | None:
    """|output|_2 / |disturbance|_2 over the same samples (None if |disturbance|_2 = 0)."""
    den = l2_norm(disturbance, dt)
    return None if den == 0.0 else l2_norm(output, dt) / den


# ------------------------------------------------------------------ disturbance families
def _directions(channels: str):
    if channels == "actuated":
        return ACTUATED
    if channels == "all":
        return (0, 1, 2, 3, 4)
    raise ScenarioError("channels", channels, "'actuated' (u, q, r) or 'all' (u, v, w, q, r)")


@dataclass(frozen=True)
class Family:
    """One disturbance omega(t): ``kind`` and its parameters.

    * ``paper``: Section V's omega (NOTES 5) times ``scale``;
    * ``sine``: ``amplitude`` sin(``frequency`` t) (rad/s) in every entry of ``channels``;
    * ``step``: ``amplitude`` for t >= ``start`` (s) in every entry of ``channels``;
    * ``noise``: band-limited noise of RMS ``amplitude`` per entry: a sum of
      ``components`` cosines at frequencies spread evenly over (0, ``frequency``]
      rad/s with random phases (``seed``); exactly band-limited and defined at
      every t, so RK4's stage times see one continuous signal.

    Amplitudes are N in u, v, w and N m in q, r.
    """

    kind: str
    amplitude: float = 0.0
    frequency: float = 0.0
    start: float = 0.0
    channels: str = "actuated"
    seed: int = 0
    components: int = 32
    phases: tuple = field(default=(), compare=False, repr=False)

    def __post_init__(self):
        if self.kind not in ("paper", "sine", "step", "noise", "none"):
            raise ScenarioError("family.kind", self.kind, "one of paper, sine, step, noise, none")
        _directions(self.channels)
        if not (math.isfinite(self.amplitude) and self.amplitude >= 0):
            raise ScenarioError(f"{self.kind}.amplitude", self.amplitude, "a finite number >= 0")
        if self.kind in ("sine", "noise") and not (math.isfinite(self.frequency) and self.frequency > 0):
            raise ScenarioError(f"{self.kind}.frequency", self.frequency, "a finite frequency > 0 (rad/s)")
        if self.kind == "noise":
            rng = np.random.default_rng([int(self.seed), 10])
            object.__setattr__(self, "phases", tuple(rng.uniform(0, 2 * math.pi, (5, self.components)).ravel()))

    @property
    def label(self) -> str:
        if self.kind == "paper":
            return f"paper x{self.amplitude:g}"
        if self.kind == "sine":
            return f"sine {self.amplitude:g} at {self.frequency:g} rad/s ({self.channels})"
        if self.kind == "step":
            return f"step {self.amplitude:g} at t = {self.start:g} s ({self.channels})"
        if self.kind == "noise":
            return f"noise rms {self.amplitude:g}, band {self.frequency:g} rad/s ({self.channels})"
        return "none"

    def __call__(self, t):
        """omega = (w_u, w_v, w_w, w_q, w_r) at time t (a float, or an array of times)."""
        zero = 0.0 * np.asarray(t, float)
        if self.kind == "none" or self.amplitude == 0.0:
            return (zero,) * 5
        if self.kind == "paper":
            if isinstance(t, float):  # in the plant: the package's own function, so the paper family is the scenario's
                return paper_disturbance(t, self.amplitude, 0.0)
            return tuple(self.amplitude * w for w in _paper_omega(t))
        if self.kind == "sine":
            value = self.amplitude * np.sin(self.frequency * t)
            return self._spread(zero, lambda i: value)
        if self.kind == "step":
            value = self.amplitude * np.where(np.asarray(t) >= self.start, 1.0, 0.0) + zero
            return self._spread(zero, lambda i: value)
        # noise: each entry its own phases; amplitude sqrt(2 / K) rms per cosine -> rms `amplitude`
        k = self.components
        freqs = self.frequency * np.arange(1, k + 1) / k
        a = self.amplitude * math.sqrt(2.0 / k)

        def entry(i):
            ph = self.phases[i * k : (i + 1) * k]
            total = zero
            for w, p in zip(freqs, ph):
                total = total + a * np.cos(w * t + p)
            return total

        return self._spread(zero, entry)

    def _spread(self, zero, value_of):
        dirs = _directions(self.channels)
        return tuple(value_of(i) if i in dirs else zero for i in range(5))


def _paper_omega(t):
    """Section V's omega (NOTES 5) at t: the formula of ``auv_mujoco.core.disturbance`` on numpy arrays."""
    c04 = np.cos(0.4 * t)
    return (
        3.0 + 0.3 * np.cos(t) * c04 - 0.3 * np.sin(0.3 * t) * np.cos(0.8 * t),
        0.04 * np.cos(0.1 * t),
        0.04 * np.sin(0.1 * t),
        2.0 * np.sin(0.8 * t) * np.cos(0.2 * t),
        2.0 * np.sin(0.6 * t) * c04,
    )


class DisturbedPlant(AnalyticPlant):
    """The analytic plant (4)-(5) driven by ``family`` instead of the scenario's disturbance.

    It overrides ``advance`` (RK4 as ``plants.ode.advance``, with the family's
    omega at the stage times), so it has no compiled loop (``Plant.compiled_loop``: a new ``advance``
    is a new plant) and ``simulation.simulate`` runs it in the Python loop with the compiled blocks."""

    def __new__(cls, scenario, family: Family):
        return super().__new__(cls, scenario)  # AnalyticPlant.__new__ picks subclasses by scenario only

    def __init__(self, scenario, family: Family):
        super().__init__(scenario)
        self.family = family

    def advance(self, tau, delta):
        pp = self.kernel
        m, d, G = effective_parameters(pp.m, pp.d, pp.restoring, tuple(float(x) for x in delta))
        tau = tuple(float(x) for x in tau)
        t = self._t0 + self._k * pp.dt
        t_next = self._t0 + (self._k + 1) * pp.dt
        h = pp.dt / pp.substeps
        s = self._s
        for j in range(pp.substeps):
            t_end = t_next if j == pp.substeps - 1 else t + h
            h2 = 0.5 * h
            w0, w_mid, w_end = (_floats(self.family(x)) for x in (t, t + h2, t_end))
            k1 = rhs(pp, s, tau, w0, m, d, G)
            k2 = rhs(pp, axpy(s, h2, k1), tau, w_mid, m, d, G)
            k3 = rhs(pp, axpy(s, h2, k2), tau, w_mid, m, d, G)
            k4 = rhs(pp, axpy(s, h, k3), tau, w_end, m, d, G)
            s = rk4_combine(s, h / 6.0, k1, k2, k3, k4)
            t = t + h
        code = state_check(s)
        if code != OK:
            raise SimulationFailure("plant", failure_reason(code, s))
        self._k += 1
        self._s = s
        return self.state


def _floats(omega):
    return tuple(float(w) for w in omega)


# ------------------------------------------------------------------ signals of a run
def performance_output(results, lambda_z1: float, lambda_z2: float) -> np.ndarray:
    """Z (32) of every logged sample: (samples, 6) = (l1 xi_u, l2 ve_u, l1 xi_q, l2 ve_q, l1 xi_r, l2 ve_r)."""
    xi = results["xi"]
    ve = results["velocity_error"]
    z = np.empty((xi.shape[0], 6))
    z[:, 0::2] = lambda_z1 * xi
    z[:, 1::2] = lambda_z2 * ve
    return z


def disturbance_series(family: Family, time) -> np.ndarray:
    """omega at the logged sample times: (samples, 5)."""
    t = np.asarray(time, float)
    return np.column_stack([np.broadcast_to(np.asarray(w, float), t.shape) for w in family(t)])


def nominal_drift(theta, nu, m, d, restoring):
    """(P_u, P_q, P_r) of (43) (P_r per NOTES 4) on logged arrays: ``controllers/hinf.py``'s drift, vectorised."""
    u, v, w, q, r = nu
    m11, m22, m33, m55, m66 = m
    return (
        (m22 * v * r - m33 * q * w - d[0] * u) / m11,
        ((m33 - m11) * u * w - d[3] * q - restoring * np.sin(theta)) / m55,
        ((m11 - m22) * u * v - d[4] * r) / m66,
    )


def lumped_disturbance(results, scenario) -> np.ndarray:
    """f (8)-(9) of the actuated channels at every sample: (samples, 3).

    f_v = m_v (v' - P_v) - tau_av over each sample [t_k, t_k+1), where the
    applied torque is held: v' = (v_{k+1} - v_k) / dt and P_v (43) at the
    mid-sample state (nominal m_v, d_v), so both are the sample's means to
    O(dt^2); tau_av is the law's command.  Only logged signals are used, so
    any plant works; the last sample repeats the one before."""
    eta, nu, command = results["eta"], results["nu"], results["command"]
    dt = float(results.scenario["simulation"]["dt"])
    veh = scenario.vehicle
    n = nu.shape[0]
    if n < 2:
        return np.zeros((n, 3))
    acc = np.diff(nu[:, [0, 3, 4]], axis=0) / dt
    mid_nu = 0.5 * (nu[1:] + nu[:-1])
    mid_theta = 0.5 * (eta[1:, 3] + eta[:-1, 3])
    p = nominal_drift(mid_theta, tuple(mid_nu[:, i] for i in range(5)), veh.m, veh.d, veh.restoring)
    m_nom = (veh.m[0], veh.m[3], veh.m[4])
    f = np.column_stack([m_nom[i] * (acc[:, i] - p[i]) - command[:-1, i] for i in range(3)])
    return np.vstack([f, f[-1:]])


def on_trajectory_start(scenario):
    """(eta0, nu0) on p_h(0), heading along its tangent at the reference speed (NED: z' = -u sin theta)."""
    ref = scenario.reference.sample(0.0)
    dx, dy, dz = ref.dp
    speed = math.sqrt(dx * dx + dy * dy + dz * dz)
    theta = -math.asin(dz / speed) if speed > 0 else 0.0
    psi = math.atan2(dy, dx) if speed > 0 else 0.0
    return [*ref.p, theta, psi], [speed, 0.0, 0.0, 0.0, 0.0]


# ------------------------------------------------------------------ the study
@dataclass(frozen=True)
class Grid:
    """The disturbance families of a study (amplitudes N / N m, frequencies rad/s)."""

    paper_scales: tuple = (0.5, 1.0, 2.0, 4.0)
    sine_frequencies: tuple = (0.05, 0.2, 0.5, 1.0, 2.0, 5.0, 20.0)
    sine_amplitudes: tuple = (2.0, 10.0, 40.0)
    all_channel_frequencies: tuple = (0.2, 1.0, 5.0)
    all_channel_amplitude: float = 10.0
    step_amplitudes: tuple = (2.0, 10.0, 40.0)
    step_start: float = 10.0
    noise_amplitudes: tuple = (2.0, 10.0, 40.0)
    noise_band: float = 2.0
    wide_noise_band: float = 20.0
    wide_noise_amplitude: float = 10.0
    upsilons: tuple = (0.1, 0.03)
    """Other levels Upsilon of the design (47), each run on :meth:`upsilon_families` (the claim is "for any
    Upsilon"; below ~sqrt(dt / 4) the term v_e / (2 Upsilon^2) of (47) is unstable at the sampling period)."""

    def upsilon_families(self) -> list:
        return [Family("paper", amplitude=1.0)] + [
            Family("sine", amplitude=10.0, frequency=w) for w in (0.5, 2.0, 10.0)
        ]

    def families(self) -> list:
        out = [Family("paper", amplitude=s) for s in self.paper_scales]
        out += [Family("sine", amplitude=a, frequency=w) for a in self.sine_amplitudes for w in self.sine_frequencies]
        out += [
            Family("sine", amplitude=self.all_channel_amplitude, frequency=w, channels="all")
            for w in self.all_channel_frequencies
        ]
        out += [Family("step", amplitude=a, start=self.step_start) for a in self.step_amplitudes]
        out += [
            Family("noise", amplitude=a, frequency=self.noise_band, seed=i) for i, a in enumerate(self.noise_amplitudes)
        ]
        if self.wide_noise_amplitude:
            out.append(Family("noise", amplitude=self.wide_noise_amplitude, frequency=self.wide_noise_band, seed=99))
        return out


QUICK_GRID = Grid(
    paper_scales=(1.0,),
    sine_frequencies=(0.5, 5.0),
    sine_amplitudes=(10.0,),
    all_channel_frequencies=(),
    step_amplitudes=(10.0,),
    step_start=2.0,
    noise_amplitudes=(10.0,),
    wide_noise_amplitude=0.0,
    upsilons=(0.1,),
)
QUICK_DURATION = 8.0
"""``--quick``: one point per family over 8 s (what the tests run)."""

CONFIGS = ("trigger", "untriggered")
"""The scenario's own trigger (the paper's, in the default), and every sample transmitted."""
STARTS = ("on-trajectory", "paper")
"""On p_h(0) along its tangent (V(0) ~ 0, as (26) assumes), or the scenario's own start (paper family only)."""


def config_scenario(config: str, start: str, scenario, duration: float, upsilon=None) -> dict:
    """The scenario dict of one (config, start, Upsilon)."""
    raw = scenario.to_dict()
    over = [("simulation.duration", float(duration))]
    if upsilon is not None:
        over.append(("controller.upsilon", float(upsilon)))
    if config == "untriggered":
        raw["trigger"] = {"name": "periodic", "every": 1}
    if start == "on-trajectory":
        eta0, nu0 = on_trajectory_start(scenario)
        over += [("initial.eta", eta0), ("initial.nu", nu0)]
    apply_overrides(raw, over)
    return raw


def plan(scenario, grid: Grid, duration: float) -> list:
    """Every run of the study: (config, start, Upsilon, family) with its scenario dict; the omega = 0 runs first."""
    tasks = []
    none = Family("none")
    base = scenario.controller.params.upsilon
    levels = [(None, base)] + [(u, u) for u in grid.upsilons if u != base]
    for start in STARTS:
        for config in CONFIGS:
            for override, level in levels:
                if start == "paper" and override is not None:
                    continue
                if start == "on-trajectory":
                    fams = grid.families() if override is None else grid.upsilon_families()
                else:
                    fams = [f for f in grid.families() if f.kind == "paper"]
                raw = config_scenario(config, start, scenario, duration, override)
                build_scenario(raw, source=scenario.source)  # validated before anything runs
                for fam in [none] + fams:
                    tasks.append(
                        {
                            "config": config,
                            "start": start,
                            "upsilon": level,
                            "family": fam,
                            "scenario": raw,
                            "source": scenario.source,
                        }
                    )
    tasks.sort(key=lambda t: t["family"].kind != "none")
    return tasks


def run_one(task: dict) -> dict:
    """Simulate one task; return its signals' norms and Z (a plain function: any executor can ship it)."""
    scen = build_scenario(task["scenario"], source=task["source"])
    fam = task["family"]
    results = simulate(scen, plant=DisturbedPlant(scen, fam))
    p: Any = scen.controller.params  # the paper controller's (checked by the command)
    dt = scen.simulation.dt
    z = performance_output(results, p.lambda_z1, p.lambda_z2)
    omega = disturbance_series(fam, results.time)
    f = lumped_disturbance(results, scen)
    zc = [z[:, 2 * i : 2 * i + 2] for i in range(3)]
    summary = results.summary()
    return {
        "config": task["config"],
        "start": task["start"],
        "family": fam,
        "dt": dt,
        "z": z,
        "samples": results.samples,
        "failure": results.failure,
        "norm_z": l2_norm(z, dt),
        "norm_omega": l2_norm(omega, dt),
        "norm_f": l2_norm(f, dt),
        "norm_z_channel": [l2_norm(c, dt) for c in zc],
        "norm_f_channel": [l2_norm(f[:, i], dt) for i in range(3)],
        "upsilon": p.upsilon,
        "lambda_z": (p.lambda_z1, p.lambda_z2),
        "saturated": summary["saturated_fraction"],
        "saved": summary["saved"],
        "distance_mean": summary["distance_to_reference"]["mean"],
    }


def _ratio(a, b):
    return None if a is None or b is None or b == 0.0 else a / b


def gains(rec: dict, zero: dict | None) -> dict:
    """The three gains of one run (module docstring); ``zero``: its omega = 0 twin."""
    inc = None
    if zero is not None and rec["family"].kind != "none":
        if rec["samples"] == zero["samples"]:  # a failed run (or twin) has no twin to compare against
            inc = _ratio(l2_norm(rec["z"] - zero["z"], rec["dt"]), rec["norm_omega"])
    per = [_ratio(zc, fc) for zc, fc in zip(rec["norm_z_channel"], rec["norm_f_channel"])]
    per_known = [g for g in per if g is not None]
    return {
        "raw": _ratio(rec["norm_z"], rec["norm_omega"]),
        "incremental": inc,
        "lumped": _ratio(rec["norm_z"], rec["norm_f"]),
        "lumped_channel": per,
        "lumped_channel_max": max(per_known) if per_known else None,
    }


def run_study(scenario, grid: Grid, duration: float, workers: int = 2, progress=None) -> list:
    """Every run of :func:`plan`; one row per run with its gains (Z dropped)."""
    from concurrent.futures import ProcessPoolExecutor

    tasks = plan(scenario, grid, duration)
    total = len(tasks)
    if progress is not None:
        progress(0, total)
    if workers <= 1:
        records = []
        for i, t in enumerate(tasks):
            records.append(run_one(t))
            if progress is not None:
                progress(i + 1, total)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            records = []
            for i, rec in enumerate(pool.map(run_one, tasks)):
                records.append(rec)
                if progress is not None:
                    progress(i + 1, total)
    zeros = {(r["config"], r["start"], r["upsilon"]): r for r in records if r["family"].kind == "none"}
    rows = []
    for r in records:
        zero = zeros.get((r["config"], r["start"], r["upsilon"]))
        g = gains(r, zero if zero is not None and zero["failure"] is None and r["failure"] is None else None)
        fam = r["family"]
        rows.append(
            {
                "family": fam.kind,
                "label": fam.label,
                "amplitude": fam.amplitude,
                "frequency": fam.frequency if fam.kind in ("sine", "noise") else None,
                "channels": fam.channels,
                "config": r["config"],
                "start": r["start"],
                "status": "completed"
                if r["failure"] is None
                else f"failed at t = {r['failure']['time']:.3f} s ({r['failure']['channel']})",
                "failure": r["failure"],
                "norm_omega": r["norm_omega"],
                "norm_z": r["norm_z"],
                "norm_f": r["norm_f"],
                "gain_raw": g["raw"],
                "gain_incremental": g["incremental"],
                "gain_lumped": g["lumped"],
                "gain_lumped_channel_max": g["lumped_channel_max"],
                **{f"gain_lumped_{c}": v for c, v in zip(CHANNELS, g["lumped_channel"])},
                "upsilon": r["upsilon"],
                "distance_mean": r["distance_mean"],
                **{f"saturated_{c}": r["saturated"][c] for c in CHANNELS},
                **{f"saved_{c}": r["saved"][c] for c in CHANNELS},
            }
        )
    return rows


# ------------------------------------------------------------------ tables and figure
def verdict(rows) -> list[dict]:
    """Per (config, start, Upsilon): the largest gain of each reading over the disturbed runs, against Upsilon."""
    out = []
    levels = sorted({r["upsilon"] for r in rows}, reverse=True)
    for start in STARTS:
        for upsilon in levels:
            for config in CONFIGS:
                sel = [
                    r
                    for r in rows
                    if r["config"] == config
                    and r["start"] == start
                    and r["upsilon"] == upsilon
                    and r["family"] != "none"
                ]
                if not sel:
                    continue
                entry = {
                    "config": config,
                    "start": start,
                    "runs": len(sel),
                    "failed": sum(r["failure"] is not None for r in sel),
                    "upsilon": upsilon,
                }
                for key in ("gain_raw", "gain_incremental", "gain_lumped", "gain_lumped_channel_max"):
                    vals = [(r[key], r["label"]) for r in sel if r[key] is not None]
                    best = max(vals) if vals else (None, None)
                    entry[key] = best[0]
                    entry[key + "_at"] = best[1]
                    entry[key + "_below_upsilon"] = None if best[0] is None else bool(best[0] < upsilon)
                out.append(entry)
    return out


def _num(x, spec=".3g"):
    return "–" if x is None else format(x, spec)


def _yes(x):
    return "–" if x is None else ("yes" if x else "**no**")


READINGS = (
    ("gain_raw", "raw ‖Z‖/‖ω‖"),
    ("gain_incremental", "incremental ‖Z−Z⁰‖/‖ω‖"),
    ("gain_lumped", "lumped ‖Z‖/‖f‖"),
    ("gain_lumped_channel_max", "per-channel ‖Z_v‖/‖f_v‖"),
)


def summary_lines(rows) -> list[str]:
    """The answer in words: does every gain stay below Upsilon, and by how much at worst."""
    disturbed = [r for r in rows if r["family"] != "none"]
    failed = [r for r in disturbed if r["failure"] is not None]
    worst = None
    above = []
    for r in disturbed:
        for key, name in READINGS:
            if r[key] is None:
                continue
            share = r[key] / r["upsilon"]
            if worst is None or share > worst[0]:
                worst = (share, key, name, r)
            if not r[key] < r["upsilon"]:
                above.append((name, r))
    lines = [f"- {len(disturbed)} disturbed runs, {len(failed)} failed."]
    if worst is None:
        return lines + ["- No gain could be computed."]
    share, key, name, r = worst
    if above:
        lines.append(
            f"- **{len(above)} measured gains reach or exceed Υ**: "
            + "; ".join(
                f"{n} of {x['label']} ({x['config']}, {x['start']}, Υ = {x['upsilon']:g})" for n, x in above[:5]
            )
            + ("; ..." if len(above) > 5 else "")
            + "."
        )
    else:
        lines.append("- **Every measured gain stays below Υ**, for every family, scale, trigger, start and Υ.")
    lines.append(
        f"- The largest gain relative to its Υ is the {name} of {r['label']} ({r['config']}, {r['start']}, "
        f"Υ = {r['upsilon']:g}): {r[key]:.3g}, i.e. "
        f"{100 * share:.3g} % of Υ."
    )
    return lines


def markdown(rows, verdicts, note: str) -> str:
    lines = (
        [note, ""]
        + summary_lines(rows)
        + [
            "",
            "### Largest gain over the disturbed runs, against Υ",
            "",
        ]
        + markdown_table(
            [
                "trigger",
                "start",
                "runs",
                "failed",
                "Υ",
                "max raw ‖Z‖/‖ω‖",
                "< Υ",
                "max incremental ‖Z−Z⁰‖/‖ω‖",
                "< Υ",
                "at",
                "max lumped ‖Z‖/‖f‖",
                "< Υ",
                "max per-channel ‖Z_v‖/‖f_v‖",
                "< Υ",
            ],
            (
                [
                    v["config"],
                    v["start"],
                    v["runs"],
                    v["failed"],
                    f"{v['upsilon']:g}",
                    _num(v["gain_raw"]),
                    _yes(v["gain_raw_below_upsilon"]),
                    _num(v["gain_incremental"]),
                    _yes(v["gain_incremental_below_upsilon"]),
                    v["gain_incremental_at"] or "–",
                    _num(v["gain_lumped"]),
                    _yes(v["gain_lumped_below_upsilon"]),
                    _num(v["gain_lumped_channel_max"]),
                    _yes(v["gain_lumped_channel_max_below_upsilon"]),
                ]
                for v in verdicts
            ),
        )
    )
    lines += ["", "### Every run", ""]
    header = [
        "disturbance",
        "trigger",
        "start",
        "Υ",
        "status",
        "‖ω‖₂",
        "‖Z‖₂",
        "‖f‖₂",
        "raw",
        "incremental",
        "lumped",
        "lumped u / q / r",
        "saturated u / q / r",
        "mean \\|p − p_h\\| (m)",
    ]
    cells = []
    for r in rows:
        per = " / ".join(_num(r[f"gain_lumped_{c}"]) for c in CHANNELS)
        sat = " / ".join("–" if r[f"saturated_{c}"] is None else f"{100 * r[f'saturated_{c}']:.1f} %" for c in CHANNELS)
        cells.append(
            [
                r["label"],
                r["config"],
                r["start"],
                f"{r['upsilon']:g}",
                r["status"],
                _num(r["norm_omega"]),
                _num(r["norm_z"]),
                _num(r["norm_f"]),
                _num(r["gain_raw"]),
                _num(r["gain_incremental"]),
                _num(r["gain_lumped"]),
                per,
                sat,
                _num(r["distance_mean"]),
            ]
        )
    lines += markdown_table(header, cells)
    return "\n".join(lines) + "\n"


def figure(path, rows, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(16, 4.8), gridspec_kw={"width_ratios": [1.2, 1.2, 0.8]})
    upsilon = (
        next(r["upsilon"] for r in rows if r["start"] == "paper")
        if any(r["start"] == "paper" for r in rows)
        else max(r["upsilon"] for r in rows)
    )
    base = [r for r in rows if r["upsilon"] == upsilon]
    styles = {"trigger": "-", "untriggered": "--"}
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    sines = [r for r in base if r["family"] == "sine" and r["channels"] == "actuated" and r["start"] == "on-trajectory"]
    amps = sorted({r["amplitude"] for r in sines})
    for c, a in enumerate(amps):
        for config in CONFIGS:
            sel = sorted(
                (r for r in sines if r["amplitude"] == a and r["config"] == config), key=lambda r: r["frequency"]
            )
            pts = [(r["frequency"], r["gain_incremental"]) for r in sel if r["gain_incremental"] is not None]
            if pts:
                ax1.plot(
                    *zip(*pts),
                    styles[config],
                    marker="o",
                    ms=3,
                    color=colors[c % len(colors)],
                    label=f"amplitude {a:g}, {config}",
                )
            lum = [(r["frequency"], r["gain_lumped"]) for r in sel if r["gain_lumped"] is not None]
            if lum and config == "untriggered":
                ax1.plot(
                    *zip(*lum),
                    ":",
                    marker="x",
                    ms=3,
                    color=colors[c % len(colors)],
                    label=f"amplitude {a:g}, lumped ‖Z‖/‖f‖, {config}",
                )
    ax1.axhline(upsilon, color="k", lw=1.2, label=f"Υ = {upsilon:g}")
    ax1.set_xscale("log")
    ax1.set_yscale("log")
    ax1.set_xlabel("sine frequency (rad/s), on u, q, r")
    ax1.set_ylabel("incremental gain ‖Z − Z⁰‖₂ / ‖ω‖₂")
    ax1.set_title(f"Sinusoids, start on p_h, Υ = {upsilon:g}")
    ax1.legend(fontsize=6, loc="best")
    kinds = ("paper", "step", "noise", "sine")
    for j, key in enumerate(("gain_raw", "gain_incremental", "gain_lumped")):
        for config in CONFIGS:
            xs, ys = [], []
            for i, kind in enumerate(kinds):
                for r in base:
                    if r["family"] == kind and r["config"] == config and r[key] is not None:
                        xs.append(i + 0.25 * (j - 1) + (0.06 if config == "untriggered" else -0.06))
                        ys.append(r[key])
            ax2.scatter(
                xs,
                ys,
                s=12,
                marker="o" if config == "trigger" else "^",
                color=colors[j],
                label=f"{key.replace('gain_', '')}, {config}",
                alpha=0.8,
            )
    ax2.axhline(upsilon, color="k", lw=1.2, label=f"Υ = {upsilon:g}")
    ax2.set_xticks(range(len(kinds)), kinds)
    ax2.set_yscale("log")
    ax2.set_ylabel("gain")
    ax2.set_title(f"Every family (Υ = {upsilon:g}): raw, incremental, lumped ‖Z‖/‖f‖")
    ax2.legend(fontsize=6, loc="best")
    levels = sorted({r["upsilon"] for r in rows})
    for j, key in enumerate(("gain_incremental", "gain_lumped")):
        for config in CONFIGS:
            pts = []
            for u in levels:
                vals = [
                    r[key]
                    for r in rows
                    if r["upsilon"] == u
                    and r["config"] == config
                    and r["start"] == "on-trajectory"
                    and r[key] is not None
                ]
                if vals:
                    pts.append((u, max(vals)))
            if pts:
                ax3.plot(
                    *zip(*pts),
                    styles[config],
                    marker="o",
                    color=colors[j + 1],
                    label=f"max {key.replace('gain_', '')}, {config}",
                )
    lo, hi = min(levels) / 2, max(levels) * 2
    ax3.plot([lo, hi], [lo, hi], "k", lw=1.2, label="gain = Υ")
    ax3.set_xscale("log")
    ax3.set_yscale("log")
    ax3.set_xlabel("Υ of the design (47)")
    ax3.set_ylabel("largest measured gain")
    ax3.set_title("Against the design level Υ")
    ax3.legend(fontsize=6, loc="best")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)

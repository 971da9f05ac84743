"""The paper's figures (Figs 4-12 of Section V) drawn from saved results.

Every function reads :class:`~auv_mujoco.engine.results.Results` objects and
never re-simulates.  Comparison figures take several labelled runs
(``{"Proposed": r1, "Reference 1": r2}``); the others take one run.

=========  =====================================================  ==========================
file       content                                                paper
=========  =====================================================  ==========================
fig04      3-D trajectories of p_h and of each method             Fig. 4 (and Fig. 7)
fig05      x, y, z against time, each method and p_h              Fig. 5
fig06      LOS errors rho_e, theta_e, phi_e (13)-(14) per method  Fig. 6, Table 4
fig07      3-D trajectory of the primary run                      Fig. 7
fig08      the model-uncertainty draws Delta (8)                  Fig. 8
fig09      controlled errors inside the self-adjusting bound (23) Fig. 9
fig10      a fixed-bound run (kappa_c1 = 0) and its failure       Fig. 10
fig11      tau_a, held tau_bar (48), applied tau_s (6), limits    Fig. 11
fig12      trigger instants and inter-event intervals (48)-(51)   Fig. 12, Table 5
=========  =====================================================  ==========================

A failed run is drawn up to its failure, marked with a cross and a
vertical line.  z is depth (NED, positive down): the 3-D plots turn the z
axis so that down is down.  Everything uses matplotlib's object API with
the Agg canvas (no pyplot state, nothing opens a window).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

LOS_LABELS = (r"$\rho_e$ (m)", r"$\theta_e$ (rad)", r"$\varphi_e$ (rad)")
DELTA_LABELS = (r"$\delta_u=\rho_e-\rho_d$ (m)", r"$\delta_q=\theta_e$ (rad)", r"$\delta_r=\varphi_e$ (rad)")
INPUT_LABELS = (r"$\tau_u$ (N)", r"$\tau_q$ (N m)", r"$\tau_r$ (N m)")
DELTA_NAMES = (
    tuple(f"$\\Delta_{{m{j}}}$" for j in (1, 2, 3, 5, 6))
    + tuple(f"$\\Delta_{{d{j}}}$" for j in (1, 2, 3, 5, 6))
    + (r"$\Delta_g$",)
)
FORMATS = ("png", "pdf")


def _figure(w=7.0, h=4.5):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, out_dir: Path, stem: str, formats=FORMATS) -> list[Path]:
    from .atomic import replacing

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in formats:
        p = out_dir / f"{stem}.{ext}"
        with replacing(p) as tmp:  # an interrupted save leaves the earlier figure, not half a file
            fig.savefig(tmp, format=ext)
        paths.append(p)
    return paths


def _valid(r) -> int:
    """Samples to draw: up to the first non-finite pose (a failed run's tail)."""
    eta = r["eta"]
    ok = np.all(np.isfinite(eta), axis=1)
    bad = np.nonzero(~ok)[0]
    return int(bad[0]) if len(bad) else len(eta)


def _mark_failure(ax, r, x=None, y=None):
    if r.failure is None or r.failure.get("time") is None:
        return
    t = float(r.failure["time"])
    ax.axvline(t, color="red", lw=0.8, ls=":")
    if x is not None and y is not None:
        ax.plot([x], [y], "x", color="red", ms=8, mew=2)


def _label(name, r):
    if r.failure is not None and r.failure.get("time") is not None:
        return f"{name} (failed at {float(r.failure['time']):.2f} s)"
    return name


def _has(r, name) -> bool:
    return name in r.layout.names


def is_fixed_bound(r) -> bool:
    """True for a run whose bound cannot widen (kappa_c1 = 0 in (23))."""
    k = r.scenario.get("controller", {}).get("kappa_c1")
    if k is None:
        return False
    k = k if isinstance(k, (list, tuple)) else [k]
    return all(float(v) == 0.0 for v in k)


def _colors(n):
    base = ["tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:pink"]
    return [base[i % len(base)] for i in range(n)]


def _reference_of(runs):
    """p_h of the longest run (every method tracks the same reference)."""
    r = max(runs.values(), key=lambda x: x.samples)
    return r.time, r["reference"]


# ---------------------------------------------------------------- comparison figures
def trajectory_3d(runs: dict, out_dir, stem="fig04_trajectory_3d", title="3-D trajectory tracking", formats=FORMATS):
    fig = _figure(6.5, 5.5)
    ax = fig.add_subplot(projection="3d")
    t, ref = _reference_of(runs)
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], "k--", lw=1.2, label="reference $p_h$")
    for (name, r), c in zip(runs.items(), _colors(len(runs))):
        n = _valid(r)
        p = r["eta"][:n, :3]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=c, lw=1.0, label=_label(name, r))
        ax.plot([p[0, 0]], [p[0, 1]], [p[0, 2]], "o", color=c, ms=4)
        if r.failure is not None:
            ax.plot([p[-1, 0]], [p[-1, 1]], [p[-1, 2]], "x", color="red", ms=8, mew=2)
    ax.set_xlabel("x (m, north)")
    ax.set_ylabel("y (m, east)")
    ax.set_zlabel("z (m, depth)")
    ax.invert_zaxis()  # NED: depth grows downwards
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=8)
    return _save(fig, Path(out_dir), stem, formats)


def positions_vs_time(runs: dict, out_dir, stem="fig05_xyz", formats=FORMATS):
    fig = _figure(7.0, 6.5)
    axes = fig.subplots(3, 1, sharex=True)
    t, ref = _reference_of(runs)
    for i, (ax, name) in enumerate(zip(axes, ("x (m)", "y (m)", "z (m, depth)"))):
        ax.plot(t, ref[:, i], "k--", lw=1.2, label="reference")
        for (label, r), c in zip(runs.items(), _colors(len(runs))):
            n = _valid(r)
            ax.plot(r.time[:n], r["eta"][:n, i], color=c, lw=1.0, label=_label(label, r))
            _mark_failure(ax, r, r.time[n - 1], r["eta"][n - 1, i])
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=2)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Three-directional trajectory tracking")
    return _save(fig, Path(out_dir), stem, formats)


def _errors(r):
    try:
        return r["los"], LOS_LABELS
    except KeyError:
        return r["delta"], DELTA_LABELS


def los_errors(runs: dict, out_dir, stem="fig06_los_errors", formats=FORMATS):
    fig = _figure(7.0, 6.5)
    axes = fig.subplots(3, 1, sharex=True)
    for (name, r), c in zip(runs.items(), _colors(len(runs))):
        e, labels = _errors(r)
        n = _valid(r)
        for i, ax in enumerate(axes):
            ax.plot(r.time[:n], e[:n, i], color=c, lw=1.0, label=_label(name, r))
            _mark_failure(ax, r, r.time[n - 1], e[n - 1, i])
            ax.set_ylabel(labels[i])
    for ax in axes:
        ax.axhline(0.0, color="k", lw=0.5)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("LOS error comparison")
    return _save(fig, Path(out_dir), stem, formats)


# ---------------------------------------------------------------- one-run figures
def uncertainty(r, out_dir, stem="fig08_uncertainty", max_points=4000, formats=FORMATS):
    fig = _figure(7.0, 4.0)
    ax = fig.add_subplot()
    n = _valid(r)
    step = max(1, n // max_points)  # random draws change every sample: thin for a readable plot
    d = r["uncertainty"][:n:step]
    t = r.time[:n:step]
    for j in range(d.shape[1]):
        ax.plot(t, d[:, j], ".", ms=1.0, alpha=0.5, label=DELTA_NAMES[j] if j < len(DELTA_NAMES) else None)
    mode = r.scenario.get("uncertainty", {}).get("mode", "")
    shown = "every sample" if step == 1 else f"one sample in {step} shown"
    ax.set_title(f"Model uncertainty $\\Delta$ ({mode}; {shown})")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(r"$\Delta$")
    ax.legend(fontsize=6, ncol=6, markerscale=6, loc="upper right")
    _mark_failure(ax, r)
    return _save(fig, Path(out_dir), stem, formats)


def _bound_axes(r, axes, title_note=""):
    n = _valid(r)
    t = r.time[:n]
    delta, bound = r["delta"][:n], r["bound"][:n]
    try:
        base = bound - r["widening"][:n]  # the bound before self-adjustment
    except KeyError:
        base = None
    for i, ax in enumerate(axes):
        ax.plot(t, delta[:, i], color="tab:red", lw=1.0, label=r"error $\delta$")
        ax.plot(t, bound[:, i], color="tab:blue", lw=1.0, label=r"bound $\pm\varpi$")
        ax.plot(t, -bound[:, i], color="tab:blue", lw=1.0)
        if base is not None and np.any(np.abs(base[:, i] - bound[:, i]) > 1e-12):
            ax.plot(t, base[:, i], "g--", lw=0.8, label="bound without widening")
            ax.plot(t, -base[:, i], "g--", lw=0.8)
        # the error sets the scale; the bound's transient and its widening
        # spikes (up to 1e4 under saturation) run off the axes
        finite_b = np.abs(bound[:, i][np.isfinite(bound[:, i])])
        typical_b = float(np.median(finite_b)) if len(finite_b) else 0.0
        lim = 1.3 * max(np.nanmax(np.abs(delta[:, i])), typical_b, 1e-3)
        if math.isfinite(lim):
            ax.set_ylim(-lim, lim)
        ax.set_ylabel(DELTA_LABELS[i])
        ax.grid(alpha=0.3)
        _mark_failure(ax, r, t[-1], delta[-1, i])
    axes[0].legend(fontsize=8, ncol=3)
    axes[-1].set_xlabel("t (s)")


def bounds(r, out_dir, stem="fig09_bounds", formats=FORMATS):
    fig = _figure(7.0, 6.5)
    _bound_axes(r, fig.subplots(3, 1, sharex=True))
    fig.suptitle("Errors inside the self-adjusting bounds (23)")
    return _save(fig, Path(out_dir), stem, formats)


def fixed_bound(r, out_dir, stem="fig10_fixed_bound", formats=FORMATS):
    fig = _figure(7.0, 6.5)
    _bound_axes(r, fig.subplots(3, 1, sharex=True))
    note = ""
    if r.failure is not None and r.failure.get("time") is not None:
        note = (
            f"\nstops at t = {float(r.failure['time']):.3f} s, channel {r.failure.get('channel')}: "
            f"{r.failure.get('reason', '')}"
        )
    fig.suptitle("Non-adjustable (fixed) bound" + note, fontsize=9)
    return _save(fig, Path(out_dir), stem, formats)


def control_inputs(r, out_dir, stem="fig11_control_inputs", formats=FORMATS):
    fig = _figure(7.0, 6.5)
    axes = fig.subplots(3, 1, sharex=True)
    n = _valid(r)
    t = r.time[:n]
    limits = r.scenario.get("actuators", {}).get("limits", [math.inf] * 3)
    cmd, held, applied = r["command"][:n], r["held"][:n], r["applied"][:n]
    for i, ax in enumerate(axes):
        ax.plot(t, cmd[:, i], color="0.6", lw=0.6, label=r"command $\tau_a$")
        ax.step(t, held[:, i], where="post", color="tab:orange", lw=0.8, label=r"held $\bar\tau$ (event-triggered)")
        ax.plot(t, applied[:, i], color="tab:blue", lw=0.9, ls="--", label=r"applied $\tau_s$ (saturated)")
        lim = float(limits[i])
        if math.isfinite(lim):
            ax.axhline(lim, color="k", ls="--", lw=0.8, label="saturation limits")
            ax.axhline(-lim, color="k", ls="--", lw=0.8)
            ax.set_ylim(-1.3 * lim, 1.3 * lim)
        ax.set_ylabel(INPUT_LABELS[i])
        ax.grid(alpha=0.3)
        _mark_failure(ax, r)
    axes[0].legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Control inputs")
    return _save(fig, Path(out_dir), stem, formats)


def triggers(r, out_dir, stem="fig12_triggers", formats=FORMATS):
    fig = _figure(7.0, 6.5)
    axes = fig.subplots(3, 1, sharex=True)
    n = _valid(r)
    for i, ax in enumerate(axes):
        ti = r.time[:n][r["triggered"][:n, i] > 0.5]
        if len(ti) > 1:
            intervals = np.diff(ti)
            floor = 0.5 * float(np.min(intervals))  # a log axis has no 0: stems start below the shortest interval
            ax.vlines(ti[1:], floor, intervals, color="tab:blue", lw=0.6)
            ax.plot(ti[1:], intervals, ".", color="tab:blue", ms=2)
        saved = 1.0 - len(ti) / max(n, 1)
        ax.set_ylabel(f"interval {INPUT_LABELS[i].split(' ')[0]} (s)")
        ax.set_title(
            f"{INPUT_LABELS[i].split(' ')[0]}: {len(ti)} triggers in {n} samples, {saved:.2%} saved", fontsize=8
        )
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
        _mark_failure(ax, r)
    axes[-1].set_xlabel("trigger time (s)")
    fig.suptitle("Trigger instants and inter-event intervals")
    return _save(fig, Path(out_dir), stem, formats)


# ---------------------------------------------------------------- all of them
# The run names of `auv-track reproduce` (auv_mujoco.studies.study.RUNS): Figs 4-6
# compare the paper's three methods; Figs 7-12 show its random-Delta study.
STUDY_COMPARISON = ("proposed", "reference-1", "reference-2")
STUDY_PRIMARY = "random"
STUDY_LABELS = {"proposed": "Proposed", "reference-1": "Reference 1", "reference-2": "Reference 2"}
FIXED_SUFFIX = "-fixed-bound"


def primary_label(runs: dict) -> str:
    """The run the one-run figures show: the first labelled 'proposed', else the first."""
    for name in runs:
        if "proposed" in name.lower():
            return name
    return next(iter(runs))


def _relabel(runs: dict) -> dict:
    return {STUDY_LABELS.get(k, k): v for k, v in runs.items()}


def write_study_figures(runs: dict, out_dir, primary: str | None = None, compare=None, formats=FORMATS) -> list[Path]:
    """Write Figs 4-12 for labelled runs; return the files written.

    ``compare`` (the runs of Figs 4-6) defaults to the study's
    ``proposed``/``reference-1``/``reference-2`` where present, else every
    run without a fixed bound.  ``primary`` (the run of Figs 7-9, 11, 12)
    defaults to the study's ``random`` run (the paper's Figs 7-12 are its
    random-Delta study), else :func:`primary_label` of the compared runs.
    Each fixed-bound run (kappa_c1 = 0) gets a fig10; where the study also
    holds its self-adjusting twin (``X`` for ``X-fixed-bound``), that twin
    gets its own fig09 beside it.  A figure with nothing to show (fig10
    without a fixed-bound run; fig09 for a controller that logs no PPC
    bound) is not written.  ``formats``: file types (matplotlib's names).
    """
    if not runs:
        raise ValueError("no runs to plot")
    out_dir = Path(out_dir)
    fixed = {k: v for k, v in runs.items() if is_fixed_bound(v)}
    if compare is None:
        compare = [k for k in STUDY_COMPARISON if k in runs] or [k for k in runs if k not in fixed] or list(runs)
    missing = [k for k in compare if k not in runs]
    if missing:
        raise KeyError(f"no run named {missing[0]!r}; have: {', '.join(runs)}")
    compared = {k: runs[k] for k in compare}
    if primary is None:
        primary = STUDY_PRIMARY if STUDY_PRIMARY in runs else primary_label(compared)
    r = runs[primary]
    written = []
    written += trajectory_3d(_relabel(compared), out_dir, formats=formats)
    written += positions_vs_time(_relabel(compared), out_dir, formats=formats)
    written += los_errors(_relabel(compared), out_dir, formats=formats)
    written += trajectory_3d(
        {primary: r}, out_dir, stem="fig07_trajectory_3d", title=f"3-D trajectory tracking: {primary}", formats=formats
    )
    written += uncertainty(r, out_dir, formats=formats)
    has_bound = {k: _has(v, "bound") and _has(v, "delta") for k, v in runs.items()}
    if has_bound[primary]:
        written += bounds(r, out_dir, formats=formats)
    for i, name in enumerate(k for k in fixed if has_bound[k]):
        stem = "fig10_fixed_bound" + (f"_{name}" if i else "")
        written += fixed_bound(fixed[name], out_dir, stem=stem, formats=formats)
        twin = name[: -len(FIXED_SUFFIX)] if name.endswith(FIXED_SUFFIX) else None
        if twin in runs and twin != primary and has_bound[twin]:
            written += bounds(runs[twin], out_dir, stem=f"fig09_bounds_{twin}", formats=formats)
    written += control_inputs(r, out_dir, formats=formats)
    written += triggers(r, out_dir, formats=formats)
    return written


# ---------------------------------------------------------------- study figures (many runs)
# Monte-Carlo and pt-study draw these into their --out folder, as PNG only (a study's folder is compared
# byte for byte in tests; matplotlib's PDF carries its creation date).
STUDY_FORMATS = ("png",)


def _finite(values) -> np.ndarray:
    """The values as floats, None (not computable: never settled, a failed run) as inf."""
    return np.array([math.inf if v is None else float(v) for v in values], float)


def settling_distribution(
    groups: dict,
    out_dir,
    duration: float,
    stem="settling_time",
    what="distance to p_h settled (s)",
    title="",
    formats=STUDY_FORMATS,
) -> list[Path]:
    """A histogram and the ECDF of each group's settling times: ``groups`` maps a label to
    ``(times, Tc)``, a time per run (None or inf: not settled within the run, a failed run included).

    The ECDF is over every run of the group, so it levels off at the share that settled; T_c and 2 T_c
    are marked (dashed, dotted)."""
    fig = _figure(11.0, 4.2)
    hist, ecdf = fig.subplots(1, 2)
    colors = _colors(len(groups))
    finite_all = np.concatenate([t[np.isfinite(t)] for t in (_finite(v[0]) for v in groups.values())] + [[0.0]])
    top = max(float(finite_all.max()), *(2.0 * float(tc) for _, tc in groups.values()))
    right = min(float(duration), 1.1 * top) if top > 0 else float(duration)
    edges = np.histogram_bin_edges(finite_all[finite_all <= right], bins=30, range=(0.0, right))
    for (label, (times, tc)), c in zip(groups.items(), colors):
        t = np.sort(_finite(times))
        n, settled = t.size, t[np.isfinite(t)]
        name = f"{label}: {settled.size} of {n} settled" if label else f"{settled.size} of {n} runs settled"
        hist.hist(settled, bins=edges, color=c, alpha=0.55 if len(groups) > 1 else 0.8, label=name)
        x = np.concatenate([[0.0], settled, [right]])
        y = np.concatenate([[0.0], np.arange(1, settled.size + 1) / max(n, 1), [settled.size / max(n, 1)]])
        ecdf.step(x, y, where="post", color=c, label=name)
        for ax in (hist, ecdf):
            for mark, ls in ((float(tc), "--"), (2.0 * float(tc), ":")):
                if mark <= right:  # a T_c beyond the run is not drawn outside the axes' range
                    ax.axvline(mark, color=c, ls=ls, lw=1)
    hist.set_xlim(0.0, right)
    hist.set_ylim(bottom=0.0, top=None if finite_all.size > 1 else 1.0)  # no run settled: an empty 0-1 axis
    hist.set_xlabel(what)
    hist.set_ylabel("runs")
    hist.set_title("histogram (dashed: T_c, dotted: 2 T_c)")
    hist.legend(fontsize=8)
    ecdf.set_xlim(0.0, right)
    ecdf.set_ylim(0.0, 1.02)
    ecdf.set_xlabel(what)
    ecdf.set_ylabel("share of the runs settled")
    ecdf.set_title("ECDF over every run (unsettled runs keep it below 1)")
    ecdf.legend(loc="lower right", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, Path(out_dir), stem, formats)


def success_by_geometry(
    geometry: dict,
    success: dict,
    out_dir,
    stem="success_geometry",
    what="success",
    title="",
    bins: int = 8,
    formats=STUDY_FORMATS,
) -> list[Path]:
    """Success against the start's geometry: a panel per coordinate of ``geometry`` (label -> one value per
    run), each run a tick at 1 (success) or 0, and the share of successes in ``bins`` bins of equal counts
    for each labelled success array of ``success`` (label -> one bool per run)."""
    fig = _figure(4.0 * len(geometry), 3.8)
    axes = np.atleast_1d(fig.subplots(1, len(geometry)))
    colors = _colors(len(success))
    for ax, (name, values) in zip(axes, geometry.items()):
        x = np.asarray(values, float)
        order = np.argsort(x, kind="stable")
        groups = [g for g in np.array_split(order, min(bins, x.size)) if g.size]
        for k, ((label, ok), c) in enumerate(zip(success.items(), colors)):
            ok = np.asarray(ok, bool)
            offset = 0.03 * k  # the ticks of several labels side by side, not on top of each other
            ax.plot(x[ok], np.full(ok.sum(), 1.0 + offset), "|", color=c, alpha=0.5, ms=8)
            ax.plot(x[~ok], np.full((~ok).sum(), 0.0 - offset), "|", color=c, alpha=0.5, ms=8)
            centres = [float(np.median(x[g])) for g in groups]
            shares = [float(np.mean(ok[g])) for g in groups]
            ax.plot(centres, shares, "o-", color=c, ms=4, label=label or "share per bin (bins of equal counts)")
        ax.set_xlabel(name)
        ax.set_ylim(-0.1, 1.1 + 0.03 * len(success))
    axes[0].set_ylabel(f"{what} (1) or not (0)")
    axes[0].legend(fontsize=8, loc="lower left")
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, Path(out_dir), stem, formats)


def settled_within_tc(
    settling: dict,
    shares: list[dict],
    out_dir,
    duration: float,
    stem="pt_study",
    title="",
    formats=STUDY_FORMATS,
) -> list[Path]:
    """pt-study's figure: the ECDF of the run settling time (max over channels) per T_c, ``settling``
    mapping T_c to one time per run (inf: not settled), and the shares settled within T_c (``shares``:
    one dict per T_c with ``Tc``, ``runs``, ``settled_within_tc`` and ``within_tc.rho|theta|phi``)."""
    fig = _figure(11.0, 4.2)
    ax1, ax2 = fig.subplots(1, 2)
    tcs = list(settling)
    for tc, col in zip(tcs, _colors(len(tcs))):
        ts = np.sort(_finite(settling[tc]))
        n, finite = ts.size, ts[np.isfinite(ts)]
        if finite.size:
            x = np.concatenate([[0.0], finite, [duration]])
            y = np.concatenate([[0.0], np.arange(1, finite.size + 1) / n, [finite.size / n]])
            ax1.step(x, y, where="post", color=col, label=f"T_c = {tc:g} s")
        else:
            ax1.plot([0, duration], [0, 0], color=col, label=f"T_c = {tc:g} s (none settled)")
        ax1.axvline(tc, color=col, ls="--", lw=1)
    longest = max((float(t) for ts in settling.values() for t in _finite(ts) if math.isfinite(t)), default=0.0)
    ax1.set_xlim(0, min(duration, 1.2 * max(2.0 * max(tcs), longest)))
    ax1.set_ylim(0, 1.02)
    ax1.set_xlabel("run settling time: max over rho, theta, phi (s)")
    ax1.set_ylabel("share of runs settled")
    ax1.set_title("ECDF of the settling time (dashed: T_c)")
    ax1.legend(loc="lower right", fontsize=8)
    width = 0.2
    keys = {"all": "settled_within_tc", "rho": "within_tc.rho", "theta": "within_tc.theta", "phi": "within_tc.phi"}
    x = np.arange(len(shares))
    for j, (lab, key) in enumerate(keys.items()):
        ax2.bar(x + (j - 1.5) * width, [e[key] or 0.0 for e in shares], width, label=lab)
    ax2.set_xticks(x, [f"{e['Tc']:g}" for e in shares])
    ax2.set_xlabel("T_c (s)")
    ax2.set_ylabel("share settled within T_c")
    ax2.set_ylim(0, 1.05)
    ax2.set_title(f"{shares[0]['runs']} random initial conditions per T_c")
    ax2.legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, Path(out_dir), stem, formats)


__all__ = [
    "write_study_figures",
    "settling_distribution",
    "success_by_geometry",
    "settled_within_tc",
    "trajectory_3d",
    "positions_vs_time",
    "los_errors",
    "uncertainty",
    "bounds",
    "fixed_bound",
    "control_inputs",
    "triggers",
    "is_fixed_bound",
    "primary_label",
]

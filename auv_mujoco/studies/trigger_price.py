"""The event trigger's price: transmissions saved against tracking, per trigger family.

Each trigger family of ``controllers/triggers.py`` is swept over its
threshold parameters (:data:`FAMILIES`, scaled from Table 3's thresholds so
that scale 1 is the paper's, or the matched baseline of docs/baselines.md).
Every point runs the paper scenario (one run, the plain loop) and, on a
smaller grid, Monte-Carlo starts (``montecarlo.draw_runs``: the same starts
at every point, one batch per point).  Per point:

* ``saved``: 1 - transmissions / samples, the mean over u, q, r;
* ``itae_ratio``: the mean over (rho, theta, phi) of ITAE / ITAE of the
  untriggered run (``periodic``, every = 1) over the same starts
  (dimensionless; 1 = tracks as well as sending every sample);
* ``distance``: the mean |p - p_h| after T_c (m).

The Pareto front (:func:`pareto_front`) is the set of points that no other
point beats in both saved (higher) and cost (lower).  A point with a failed
run is kept out of the front and reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..base.errors import ScenarioError
from ..base.params import to_table
from ..base.tables import markdown_table

CHANNELS = ("u", "q", "r")
ERRORS = ("rho", "theta", "phi")
COSTS = ("itae_ratio", "distance")


# ------------------------------------------------------------------ Pareto front
def pareto_front(saved, cost) -> list[int]:
    """Indices of the non-dominated points, by decreasing saved.

    Point i is dominated if some j has saved_j >= saved_i and cost_j <= cost_i
    with one of them strict.  Points with a non-finite value are left out.
    Ties (equal saved and cost) are all kept."""
    s = np.asarray(saved, float)
    c = np.asarray(cost, float)
    idx = [i for i in range(s.size) if math.isfinite(s[i]) and math.isfinite(c[i])]
    idx.sort(key=lambda i: (-s[i], c[i]))
    front: list[int] = []
    best = math.inf  # lowest cost among points with strictly higher saved
    k = 0
    while k < len(idx):
        j = k
        while j < len(idx) and s[idx[j]] == s[idx[k]]:
            j += 1
        group = idx[k:j]  # equal saved, sorted by cost
        low = c[group[0]]
        if low < best:
            front.extend(i for i in group if c[i] == low)
            best = low
        k = j
    return front


def front_excess(saved, cost, front, i) -> float | None:
    """cost_i / (the lowest front cost among front points saving at least as much as i); 1 on the front."""
    cands = [cost[j] for j in front if saved[j] >= saved[i]]
    if not cands or not math.isfinite(cost[i]):
        return None
    return cost[i] / min(cands) if min(cands) > 0 else None


# ------------------------------------------------------------------ the grid
@dataclass(frozen=True)
class Point:
    family: str  # the registry name of the trigger
    label: str
    table: dict  # the [trigger] table
    paper: bool = False  # the paper's own trigger with Table 3's values
    twin: bool = False  # the transmit = "command" variant with Table 3's values


def _scaled(values, s):
    return [float(v) * s for v in values]


def table3(scenario) -> dict:
    """Table 3's trigger values: the scenario's paper trigger, else the paper trigger's defaults."""
    from ..controllers.triggers import DynamicRelativeThresholdParams

    raw = scenario.to_dict()["trigger"]
    if raw.get("name") == "paper":
        return {k: raw[k] for k in ("mu0", "d_mu", "j", "j_bar", "epsilon")}
    return to_table(DynamicRelativeThresholdParams())


@dataclass(frozen=True)
class GridSpec:
    """Threshold scales s (thresholds = s x Table 3's j, jbar) and the other swept values."""

    paper_scales: tuple = (0.25, 1.0, 4.0)
    paper_mu0: tuple = (0.005, 0.02, 0.1)
    relative_scales: tuple = (0.25, 1.0, 4.0)
    relative_mu: tuple = (0.02, 0.1)
    fixed_scales: tuple = (0.25, 1.0, 4.0, 16.0)
    dynamic_scales: tuple = (0.25, 1.0, 4.0)
    periodic_every: tuple = (1, 3, 10, 30, 100, 300)


FULL = GridSpec(paper_mu0=(0.02, 0.1), relative_mu=(0.1,))
MC_GRID = GridSpec(
    paper_scales=(0.25, 1.0),
    paper_mu0=(0.02,),
    relative_scales=(1.0,),
    relative_mu=(0.02,),
    fixed_scales=(1.0, 4.0),
    dynamic_scales=(1.0, 4.0),
    periodic_every=(1, 10, 100),
)
QUICK = GridSpec(
    paper_scales=(1.0,),
    paper_mu0=(0.02,),
    relative_scales=(1.0,),
    relative_mu=(0.02,),
    fixed_scales=(1.0,),
    dynamic_scales=(1.0,),
    periodic_every=(1, 10),
)


def grid_points(spec: GridSpec, t3: dict) -> list[Point]:
    """Every point of the sweep; the untriggered point (periodic, every 1) first."""
    pts = [
        Point("periodic", f"periodic every {e}", {"name": "periodic", "every": int(e)})
        for e in sorted(spec.periodic_every)
    ]
    if 1 not in spec.periodic_every:
        pts.insert(0, Point("periodic", "periodic every 1", {"name": "periodic", "every": 1}))
    j, jb, eps = t3["j"], t3["j_bar"], t3["epsilon"]
    for transmit in ("paper", "command"):
        for s in spec.paper_scales:
            for mu0 in spec.paper_mu0:
                table = {
                    "name": "paper",
                    "mu0": [mu0] * 3,
                    "d_mu": list(t3["d_mu"]),
                    "j": _scaled(j, s),
                    "j_bar": _scaled(jb, s),
                    "epsilon": list(eps),
                    "transmit": transmit,
                }
                is_paper = transmit == "paper" and s == 1.0 and list(table["mu0"]) == list(t3["mu0"])
                name = "paper" if transmit == "paper" else "paper, transmit = command"
                is_twin = transmit == "command" and s == 1.0 and list(table["mu0"]) == list(t3["mu0"])
                pts.append(
                    Point(
                        "paper" if transmit == "paper" else "paper-command",
                        f"{name}: thresholds x{s:g}, mu0 {mu0:g}",
                        table,
                        is_paper,
                        is_twin,
                    )
                )
    for s in spec.relative_scales:
        for mu in spec.relative_mu:
            pts.append(
                Point(
                    "relative-threshold",
                    f"relative: thresholds x{s:g}, mu {mu:g}",
                    {
                        "name": "relative-threshold",
                        "mu": [mu] * 3,
                        "j": _scaled(j, s),
                        "j_bar": _scaled(jb, s),
                        "epsilon": list(eps),
                    },
                )
            )
    for name, scales in (("fixed-threshold", spec.fixed_scales), ("dynamic-threshold", spec.dynamic_scales)):
        short = name.split("-")[0]
        for s in scales:
            pts.append(
                Point(
                    name,
                    f"{short}: m x{s:g}, mbar = jbar x{s:g}",
                    {"name": name, "m": _scaled(j, s), "m_bar": _scaled(jb, s), "epsilon": list(eps)},
                )
            )
            pts.append(
                Point(
                    name,
                    f"{short}: m x{s:g}, mbar = 0 (send tau)",
                    {"name": name, "m": _scaled(j, s), "m_bar": [0.0] * 3, "epsilon": list(eps)},
                )
            )
    return pts


# ------------------------------------------------------------------ running
SINGLE_RUNS_UP_TO = 8
"""Monte-Carlo points of at most this many starts run as single runs (the plain loop), not a batch."""


def point_scenario(scenario, point: Point, duration: float):
    from ..schema.scenario import apply_overrides, build_scenario, raw_controller_alone

    raw = raw_controller_alone(scenario.to_dict())  # the capture bypasses the trigger it would be priced on
    raw["trigger"] = dict(point.table)
    apply_overrides(raw, [("simulation.duration", float(duration))])
    return build_scenario(raw, source=scenario.source)


def run(
    scenario,
    spec: GridSpec,
    mc_spec: GridSpec | None,
    duration: float,
    mc_runs: int,
    mc_duration: float,
    ranges=None,
    seed=None,
    workers: int = 2,
    progress=None,
) -> dict:
    """Every point on the paper scenario (and on ``mc_runs`` starts for ``mc_spec``); rows per study."""
    from ..engine.batch import RunSet
    from . import montecarlo as mc

    t3 = table3(scenario)
    studies = {"paper": (grid_points(spec, t3), duration)}
    if mc_spec is not None and mc_runs > 0:
        studies["montecarlo"] = (grid_points(mc_spec, t3), mc_duration)
    # a batch step costs about the same for 1 or 500 runs: few starts run faster one by one
    # (a batch member equals its single run, tests/test_batch.py)
    chunk = 1 if mc_runs <= SINGLE_RUNS_UP_TO else mc.DEFAULT_CHUNK
    tasks: list[dict] = []
    owners: list[tuple] = []
    for study, (pts, dur) in studies.items():
        for k, pt in enumerate(pts):
            scen = point_scenario(scenario, pt, dur)  # validates every point before anything runs
            runs = (
                RunSet.nominal(scen, 1)
                if study == "paper"
                else mc.draw_runs(scen, mc_runs, ranges, seed if seed is not None else scenario.simulation.seed)
            )
            new = mc.make_tasks(scen, runs, chunk, None, first_id=len(tasks), tag=(study, k))
            tasks.extend(new)
            owners.extend([(study, k)] * len(new))
    # the long single runs first, so the pool does not end on one of them
    order = sorted(range(len(tasks)), key=lambda i: owners[i][0] != "montecarlo")
    results = mc.execute([tasks[i] for i in order], workers=workers, progress=progress)
    by_owner: dict[tuple, list] = {}
    for i, res in zip(order, results):
        by_owner.setdefault(owners[i], []).extend(res["summaries"])
    out = {}
    for study, (pts, _) in studies.items():
        out[study] = point_rows(pts, [by_owner[(study, k)] for k in range(len(pts))])
    return out


def point_rows(points, summaries) -> list[dict]:
    """One row per point: saved, ITAE (and its ratio to the untriggered point), distance, failures, front."""
    untrig = next(i for i, p in enumerate(points) if p.table == {"name": "periodic", "every": 1})
    rows = []
    for pt, sums in zip(points, summaries):
        done = [s for s in sums if s["failure"] is None]
        row = {
            "family": pt.family,
            "label": pt.label,
            "paper": pt.paper,
            "twin": pt.twin,
            "runs": len(sums),
            "failed": len(sums) - len(done),
            "trigger": pt.table,
        }
        for ch in CHANNELS:
            row[f"saved_{ch}"] = _mean([s["saved"][ch] for s in done])
        row["saved"] = _mean([row[f"saved_{ch}"] for ch in CHANNELS])
        for e in ERRORS:
            row[f"itae_{e}"] = _mean([s["itae"][e] for s in done])
        row["distance"] = _mean([s["distance_to_reference"]["mean_after_tc"] for s in done])
        row["distance_max"] = _max([s["distance_to_reference"]["max_after_tc"] for s in done])
        rows.append(row)
    ref = rows[untrig]
    for row in rows:
        ratios = [_ratio(row[f"itae_{e}"], ref[f"itae_{e}"]) for e in ERRORS]
        row["itae_ratio"] = None if any(r is None for r in ratios) else float(np.mean(ratios))
        for e, r in zip(ERRORS, ratios):
            row[f"itae_ratio_{e}"] = r
    for cost in COSTS:
        ok = [i for i, r in enumerate(rows) if r["failed"] == 0 and r["saved"] is not None and r[cost] is not None]
        saved = [rows[i]["saved"] for i in ok]
        costs = [rows[i][cost] for i in ok]
        front = pareto_front(saved, costs)
        on = {ok[f] for f in front}
        for n, i in enumerate(ok):
            rows[i][f"front_{cost}"] = i in on
            rows[i][f"excess_{cost}"] = front_excess(saved, costs, front, n)
        for i, r in enumerate(rows):
            r.setdefault(f"front_{cost}", False)
            r.setdefault(f"excess_{cost}", None)
    return rows


def _mean(values):
    vals = [v for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


def _max(values):
    vals = [v for v in values if v is not None]
    return float(max(vals)) if vals else None


def _ratio(a, b):
    return None if a is None or b is None or b == 0 else a / b


# ------------------------------------------------------------------ tables and figure
def _num(x, spec=".3g"):
    return "–" if x is None else format(x, spec)


def _pct(x):
    return "–" if x is None else f"{100 * x:.2f} %"


def markdown(results: dict, notes: dict) -> str:
    lines = []
    titles = {"paper": "Paper scenario", "montecarlo": "Monte-Carlo starts"}
    for study, rows in results.items():
        lines += [f"### {titles[study]}", "", notes[study], ""]
        lines += verdict_lines(rows)
        lines += [""] + equal_tracking_lines(rows)
        header = [
            "trigger",
            "runs",
            "failed",
            "saved (mean u, q, r)",
            "saved u / q / r",
            "ITAE / untriggered",
            "ITAE ratio ρ / θ / φ",
            "mean \\|p − p_h\\| after T_c (m)",
            "on ITAE front",
            "ITAE excess",
            "on distance front",
            "distance excess",
        ]
        cells = [
            [
                f"**{r['label']}** (paper's)" if r["paper"] else r["label"],
                r["runs"],
                r["failed"],
                _pct(r["saved"]),
                " / ".join(_pct(r[f"saved_{c}"]) for c in CHANNELS),
                _num(r["itae_ratio"]),
                " / ".join(_num(r[f"itae_ratio_{e}"]) for e in ERRORS),
                _num(r["distance"], ".4f"),
                "yes" if r["front_itae_ratio"] else "no",
                _num(r["excess_itae_ratio"]),
                "yes" if r["front_distance"] else "no",
                _num(r["excess_distance"]),
            ]
            for r in rows
        ]
        lines += [""] + markdown_table(header, cells)
        lines.append("")
    return "\n".join(lines) + "\n"


EQUAL_TRACKING = (1.5, 3.0, 10.0)
"""ITAE-ratio caps of the equal-tracking table: the best saving of each family among its points under the cap."""


def equal_tracking(rows, caps=EQUAL_TRACKING) -> list[dict]:
    """Per family: the highest saving among its points with ITAE ratio <= cap (no failed run), per cap."""
    out = []
    for fam in MARKERS:
        entry: dict = {"family": fam}
        for cap in caps:
            sel = [
                r
                for r in rows
                if r["family"] == fam
                and r["failed"] == 0
                and r["itae_ratio"] is not None
                and r["saved"] is not None
                and r["itae_ratio"] <= cap
            ]
            best = max(sel, key=lambda r: r["saved"]) if sel else None
            entry[cap] = (
                None
                if best is None
                else {"saved": best["saved"], "label": best["label"], "itae_ratio": best["itae_ratio"]}
            )
        if any(entry[c] is not None for c in caps) or any(r["family"] == fam for r in rows):
            out.append(entry)
    return out


def equal_tracking_lines(rows, caps=EQUAL_TRACKING) -> list[str]:
    lines = [
        "Best saving of each family at equal tracking (ITAE ratio at most the cap):",
        "",
    ]
    cells = [
        [e["family"]] + ["–" if e[c] is None else f"{_pct(e[c]['saved'])} ({e[c]['label']})" for c in caps]
        for e in equal_tracking(rows, caps)
        if any(r["family"] == e["family"] for r in rows)
    ]
    return lines + markdown_table(["family"] + [f"ITAE ratio ≤ {c:g}" for c in caps], cells)


def verdict(rows) -> dict:
    paper = next((r for r in rows if r["paper"]), None)
    if paper is None:
        return {}
    out = {
        "paper_saved": paper["saved"],
        "paper_itae_ratio": paper["itae_ratio"],
        "paper_distance": paper["distance"],
        "paper_failed": paper["failed"],
    }
    for cost in COSTS:
        out[f"on_front_{cost}"] = paper[f"front_{cost}"]
        out[f"excess_{cost}"] = paper[f"excess_{cost}"]
        better = [r for r in rows if r[f"front_{cost}"] and r["saved"] >= paper["saved"]]
        best = min(better, key=lambda r: r[cost]) if better else None
        out[f"best_at_paper_saving_{cost}"] = (
            None if best is None else {"label": best["label"], "saved": best["saved"], cost: best[cost]}
        )
    twin = next((r for r in rows if r.get("twin")), None)
    if twin is not None:
        out["variant"] = {
            "label": twin["label"],
            "saved": twin["saved"],
            "failed": twin["failed"],
            **{cost: twin[cost] for cost in COSTS},
            **{f"on_front_{cost}": twin[f"front_{cost}"] for cost in COSTS},
            **{f"dominates_paper_{cost}": _dominates(twin, paper, cost) for cost in COSTS},
        }
    return out


def _dominates(a, b, cost) -> bool | None:
    """a at least as good as b in saved and cost, and better in one."""
    if None in (a["saved"], b["saved"], a[cost], b[cost]) or a["failed"]:
        return None
    return a["saved"] >= b["saved"] and a[cost] <= b[cost] and (a["saved"] > b["saved"] or a[cost] < b[cost])


def verdict_lines(rows) -> list[str]:
    v = verdict(rows)
    if not v:
        return ["(the paper's own trigger point is not in this grid)"]
    lines = []
    for cost, name in (("itae_ratio", "ITAE"), ("distance", "distance to p_h")):
        best = v[f"best_at_paper_saving_{cost}"]
        on = v[f"on_front_{cost}"]
        where = "**on** the front" if on else f"**not on** the front ({_num(v[f'excess_{cost}'])}× the front's cost)"
        tail = (
            ""
            if best is None
            else (
                f"; the front's best at ≥ its saving is {best['label']} "
                f"(saved {_pct(best['saved'])}, {name} {_num(best[cost])})"
            )
        )
        lines.append(
            f"- {name}: the paper's trigger (saved {_pct(v['paper_saved'])}, {name} "
            f"{_num(v['paper_' + cost])}) is {where}{tail}."
        )
    t = v.get("variant")
    if t is not None:

        def yes(x):
            return "–" if x is None else ("yes" if x else "no")

        lines.append(
            f'- The variant `transmit = "command"` at the same thresholds saves {_pct(t["saved"])}, ITAE '
            f"{_num(t['itae_ratio'])}, distance {_num(t['distance'])}; on the ITAE / distance front: "
            f"{yes(t['on_front_itae_ratio'])} / {yes(t['on_front_distance'])}; it dominates the paper's "
            f"point in ITAE / distance: {yes(t['dominates_paper_itae_ratio'])} / "
            f"{yes(t['dominates_paper_distance'])}."
        )
    return lines


MARKERS = {
    "paper": "*",
    "paper-command": "P",
    "relative-threshold": "v",
    "fixed-threshold": "s",
    "dynamic-threshold": "D",
    "periodic": "o",
}


def figure(path, results: dict, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    studies = list(results)
    fig, axes = plt.subplots(len(studies), 2, figsize=(12, 4.4 * len(studies)), squeeze=False)
    colors = dict(zip(MARKERS, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    names = {"paper": "Paper scenario", "montecarlo": "Monte-Carlo starts"}
    for row_ax, study in zip(axes, studies):
        rows = results[study]
        for ax, cost, ylabel in zip(
            row_ax, COSTS, ("ITAE / untriggered ITAE (mean over ρ, θ, φ)", "mean |p − p_h| after T_c (m)")
        ):
            for fam, marker in MARKERS.items():
                sel = [r for r in rows if r["family"] == fam and r[cost] is not None and r["saved"] is not None]
                if not sel:
                    continue
                x = [max(1.0 - r["saved"], 1e-5) for r in sel]
                y = [r[cost] for r in sel]
                face = [colors[fam] if r["failed"] == 0 else "none" for r in sel]
                ax.scatter(x, y, marker=marker, s=40, facecolors=face, edgecolors=colors[fam], label=fam)
            front = sorted((r for r in rows if r[f"front_{cost}"]), key=lambda r: r["saved"])
            if front:
                ax.step(
                    [max(1.0 - r["saved"], 1e-5) for r in front],
                    [r[cost] for r in front],
                    where="post",
                    color="k",
                    lw=1,
                    label="Pareto front",
                )
            paper = next((r for r in rows if r["paper"] and r[cost] is not None), None)
            if paper is not None:
                ax.scatter(
                    [1.0 - paper["saved"]],
                    [paper[cost]],
                    marker="*",
                    s=260,
                    facecolors="none",
                    edgecolors="r",
                    linewidths=1.5,
                    label="paper's trigger (Table 3)",
                )
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("share transmitted, 1 − saved (mean over u, q, r)")
            ax.set_ylabel(ylabel)
            ax.set_title(
                f"{names[study]}: saved vs {'ITAE' if cost == 'itae_ratio' else 'distance to p_h'}", fontsize=9
            )
            ax.grid(True, which="both", alpha=0.3)
        row_ax[0].legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)


def check_counts(mc_runs, duration, mc_duration, workers):
    if isinstance(mc_runs, bool) or not isinstance(mc_runs, int) or mc_runs < 0:
        raise ScenarioError("--mc-runs", mc_runs, "an integer >= 0 (0: no Monte-Carlo study)")
    for name, v in (("--duration", duration), ("--mc-duration", mc_duration)):
        if v is not None and not (math.isfinite(v) and 0 < v <= 3600):
            raise ScenarioError(name, v, "a number of seconds in (0, 3600]")
    if workers is None or workers < 1:
        raise ScenarioError("--workers", workers, "an integer >= 1")

"""A fair tuned comparison (``auv-track compare``, docs/tune.md): the proposed controller, Reference 1
and Reference 2, each tuned by :mod:`auv_mujoco.studies.tune` with the same space, objective, budget,
starts and seed, then measured on held-out starts beside their hand-tuned selves.

The methods are the comparison study's (``studies/study.py``'s RUNS): the scenario as given
(``proposed``) and the same scenario with ``controller.name`` set to ``fixed-time`` (Reference 1) or
``predefined-pi`` (Reference 2), which keep the whole ``[controller]`` table and the trigger.  The space
may name any key the three share (the paper's gains, T_c, the trigger's thresholds); a method's own
time-scaling exponents are not tuned (they are not in the others' tables).  Each method's study is one
optuna study (named after the method) in the same database, resumable as a tune is.

Tables on the held-out starts (means over the runs that completed; stops counted):

* Table 4: mean |rho_e|, |theta_e|, |phi_e|, the mean distance to p_h and the ITAE, per method, hand-tuned
  and tuned;
* Table 5: the proposed trigger's saved share per channel, hand-tuned and tuned;
* Table 6: the saved share per channel of every method, hand-tuned and tuned (each with the paper trigger,
  its thresholds tuned with the gains where the space names them).

:func:`run_compare_triggers` is Table 6 proper (``auv-track compare --what triggers``): the trigger
families of :data:`FAMILIES` on the proposed controller, each over its own thresholds, with the same
objective, budget, starts and seed; the objective's ``constraints`` bounded by one family's hand-set
tracking (default the paper's), the same bounds for every family; each family's hand-set thresholds are
its trial 0; then hand-set and tuned on the held-out starts, with what the vehicle does beside the saving.
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np

from ..base.errors import ScenarioError
from ..base.params import nearest
from ..controllers.base import CHANNELS
from ..schema.scenario import build_scenario
from . import montecarlo as mc
from . import tune

METHODS = (
    ("proposed", None, "Proposed method"),
    ("reference-1", "fixed-time", "Reference 1 (fixed-time H∞)"),
    ("reference-2", "predefined-pi", "Reference 2 (predefined-time, π-form)"),
)
ERRORS = ("rho", "theta", "phi")


def method_config(config: tune.TuneConfig, controller: str | None) -> tune.TuneConfig:
    """The tune of one method: the scenario with its controller name (the [controller] table kept)."""
    if controller is None:
        return config
    raw = copy.deepcopy(config.scenario)
    raw["controller"]["name"] = controller
    return replace(config, scenario=raw)


def _means(summaries) -> dict:
    done = [s for s in summaries if s["completed"]]

    def mean(get):
        vals = [get(s) for s in done]
        vals = [v for v in vals if v is not None]
        return float(np.mean(vals)) if vals else None

    return {
        "runs": len(summaries),
        "stops": len(summaries) - len(done),
        "mean_abs_error": {e: mean(lambda s, e=e: s["mean_abs_error"][e]) for e in ERRORS},
        "distance": mean(lambda s: s["distance_to_reference"]["mean"]),
        "itae": mean(lambda s: sum(s["itae"][e] for e in ERRORS)),
        "saved": {ch: mean(lambda s, ch=ch: s["saved"][ch]) for ch in CHANNELS},
    }


def run_compare(config, n_trials, storage, n_holdout, executor=None, progress=None, work=None) -> dict:
    """Tune every method (``progress(method, done, total)``) and measure hand-tuned and tuned on the
    held-out starts; every number of the tables."""
    storage = tune.open_storage(storage) if isinstance(storage, str) else storage
    runs = tune.holdout_runs(config, n_holdout)
    out: dict = {"methods": {}, "holdout": {"starts": n_holdout, "first_index": config.n_starts}}
    for name, controller, label in METHODS:
        cfg = method_config(config, controller)
        report = None if progress is None else (lambda d, t, _n=name: progress(_n, d, t))
        result = tune.run_tune(cfg, n_trials, storage, name, executor, report, work)
        given = tune.given_on_tuning_starts(cfg, executor, work) if cfg.objective.no_worse else None
        best = tune.best_trial(result.study, cfg.objective, given)
        hand = tune.evaluate(cfg, cfg.scenario, runs, executor, work)
        tuned = tune.evaluate(cfg, tune.apply_params(cfg.scenario, cfg.dims, best.params), runs, executor, work)
        out["methods"][name] = {
            "label": label,
            "controller": cfg.scenario["controller"]["name"],
            "best_trial": best.number,
            "best_values": list(best.values),
            "params": dict(best.params),
            "trials_complete": len(tune.complete_trials(result.study)),
            "hand": {"objective": hand["values"], **_means(hand["summaries"])},
            "tuned": {"objective": tuned["values"], **_means(tuned["summaries"])},
        }
    return out


def _f(x, spec=".4g"):
    return "–" if x is None else format(x, spec)


def markdown(rep: dict, title: str) -> str:
    ho = rep["holdout"]
    lines = [
        f"# {title}",
        "",
        f"Held-out starts: {ho['starts']} (draw indices {ho['first_index']} on), never seen by the tuning. "
        "Means over the completed runs.",
        "",
        "### Table 4 — mean errors, distance to p_h and ITAE",
        "",
        "| Method | gains | objective | stops | mean ρ_e (m) | mean θ_e (rad) | mean φ_e (rad) | distance (m) | ITAE |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for m in rep["methods"].values():
        for kind in ("hand", "tuned"):
            c = m[kind]
            e = c["mean_abs_error"]
            obj = ", ".join(f"{v:.4g}" for v in c["objective"])
            lines.append(
                f"| {m['label']} | {kind} | {obj} | {c['stops']} | {_f(e['rho'])} | {_f(e['theta'])} | "
                f"{_f(e['phi'])} | {_f(c['distance'])} | {_f(c['itae'])} |"
            )
    lines += ["", "### Table 5 — the proposed trigger: saved share of transmissions", ""]
    lines += ["| Channel | hand-tuned | tuned |", "|---|---|---|"]
    prop = rep["methods"].get("proposed")
    if prop:
        for ch in CHANNELS:
            lines.append(
                f"| τ_{ch} | {_f(prop['hand']['saved'][ch], '.2%')} | {_f(prop['tuned']['saved'][ch], '.2%')} |"
            )
    lines += ["", "### Table 6 — saved share of transmissions per method (paper trigger)", ""]
    head = ["Channel"] + [f"{m['label']} {k}" for m in rep["methods"].values() for k in ("hand", "tuned")]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for ch in CHANNELS:
        cells = [f"τ_{ch}"] + [_f(m[k]["saved"][ch], ".2%") for m in rep["methods"].values() for k in ("hand", "tuned")]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "### Tuned values", ""]
    for name, m in rep["methods"].items():
        vals = ", ".join(f"{k} = {v:.5g}" for k, v in m["params"].items())
        lines.append(f"- {m['label']} (trial {m['best_trial']} of {m['trials_complete']}): {vals}")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- Table 6: the triggers tuned alike
FAMILIES = (
    ("paper", "Proposed: dynamic relative threshold (48)-(51)"),
    ("fixed-threshold", "Fixed threshold (ref. [32]; Xing et al. 2017)"),
    ("dynamic-threshold", "Dynamic threshold (ref. [33]; Girard 2015)"),
)
"""Table 6's trigger families (``controllers/triggers.py``; docs/baselines.md), each a study named
``trigger-<family>`` in the comparison's database."""
PROPOSED_FAMILY = "paper"
REFERENCE_FAMILY = PROPOSED_FAMILY
"""The default reference of the bounds: Table 6's proposed trigger, hand-set (``--reference`` names another)."""


def family_scenario(raw: dict, family: str) -> dict:
    """The scenario with trigger ``family``: the trigger as given for the paper's family (the hand-set
    reference), another family at its registered defaults (Table 3's j and j̄ as its m and m̄), every
    key resolved so that a space can name it."""
    if raw["trigger"]["name"] == family:
        return copy.deepcopy(raw)
    out = copy.deepcopy(raw)
    out["trigger"] = {"name": family}
    return build_scenario(out, source="<trigger family>").to_dict()


def _reprefix(err: ScenarioError, family: str) -> ScenarioError:
    name = err.field
    name = f"space.{family}.{name[len('space.') :]}" if name.startswith("space.") else f"space.{family}.{name}"
    return ScenarioError(name, err.value, err.allowed)


def parse_trigger_spaces(table, scenario) -> dict:
    """Validate the trigger comparison's ``[space]`` table: one sub-table per family of :data:`FAMILIES`
    (``[space.fixed-threshold]``), each of that family's ``trigger.`` keys with their ranges, checked
    against the family's scenario as :func:`tune.parse_space` checks a tune's; family -> dimensions."""
    names = [f for f, _ in FAMILIES]
    example = '[space.fixed-threshold] "trigger.m[1]" = {low = 2, high = 16, scale = "log"}'
    if not isinstance(table, dict) or not table:
        raise ScenarioError("space", table, f"one table per trigger family ({', '.join(names)}), e.g. {example}")
    raw = scenario.to_dict()
    out = {}
    for family, sub in table.items():
        if family not in names:
            raise ScenarioError(
                f"space.{family}", family, "a trigger family: " + ", ".join(names) + nearest(family, names)
            )
        if not isinstance(sub, dict) or not sub:
            raise ScenarioError(f"space.{family}", sub, f"a table of that family's trigger keys, e.g. {example}")
        for key in sub:
            if not key.startswith("trigger."):
                raise ScenarioError(
                    f"space.{family}.{key}",
                    key,
                    "a [trigger] key, e.g. trigger.j[1] (the trigger comparison tunes thresholds; the gains stay "
                    "the scenario's)",
                )
        fam_raw = family_scenario(raw, family)
        try:
            out[family] = tune.parse_space(sub, build_scenario(fam_raw, source=scenario.source))
        except ScenarioError as err:
            raise _reprefix(err, family) from None
    return {f: out[f] for f in names if f in out}  # Table 6's order


def _vehicle(summaries) -> dict:
    """What the vehicle does: the mean distance after T_c over the completed runs, the worst start's
    largest distance after T_c, the mean share of the time after T_c it moves backwards (surge u < 0), and
    the mean number of yaw turns it makes beyond the reference's (|net yaw turns - the path's|)."""
    done = [s for s in summaries if s["completed"]]

    def mean_of(values):
        values = [v for v in values if v is not None and np.isfinite(v)]
        return float(np.mean(values)) if values else None

    extra = {
        "reversing_after_tc": mean_of([s.get("reverse_fraction_after_tc") for s in done]),
        "extra_turns": mean_of(
            [
                abs(s["net_yaw_turns"] - s["reference_turns"])
                if s.get("net_yaw_turns") is not None and s.get("reference_turns") is not None
                else None
                for s in done
            ]
        ),
    }
    after = [s["distance_to_reference"]["mean_after_tc"] for s in done]
    worst = [s["distance_to_reference"]["max_after_tc"] for s in done]
    after, worst = [v for v in after if v is not None], [v for v in worst if v is not None]  # runs shorter than T_c
    return {
        "distance_after_tc": float(np.mean(after)) if after else None,
        "worst_max_after_tc": float(np.max(worst)) if worst else None,
        **extra,
    }


def _measured(check: dict) -> dict:
    return {
        "objective": check["values"],
        "aggregate": check["aggregate"],
        **_means(check["summaries"]),
        **_vehicle(check["summaries"]),
    }


def _own_reading(cfg, trials, hand_tuning, tuned_pair, held, executor, work) -> dict | None:
    """The second reading: of the same trials (nothing more is tuned), the one that transmits least while
    tracking no worse than the family's own hand-set on the tuning starts, measured on the held-out starts
    (``tuned_pair``: the tuned trial and its held-out check, reused if it is the same trial)."""
    own_bounds = tuple((m, hand_tuning["aggregate"][m]) for m in cfg.objective.constraints)
    own_cfg = replace(cfg, bounds=own_bounds)
    within = [t for t in trials if tune.feasible(t, own_cfg)] if own_bounds else []
    if not within:
        return None
    pick = min(within, key=lambda t: t.values[0])
    best, tuned = tuned_pair
    check = (
        tuned
        if pick.number == best.number
        else tune.evaluate(cfg, tune.apply_params(cfg.scenario, cfg.dims, pick.params), held, executor, work)
    )
    return {
        "bounds": dict(own_bounds),
        "trial": pick.number,
        "value": pick.values[0],
        "params": dict(pick.params),
        "trials_within": len(within),
        **_measured(check),
    }


def run_compare_triggers(
    config,
    spaces: dict,
    n_trials,
    storage,
    n_holdout,
    executor=None,
    progress=None,
    work=None,
    reference_family: str = REFERENCE_FAMILY,
):
    """Tune every family of ``spaces`` (``progress(family, done, total)``) with ``config``'s objective,
    budget, starts and seed, its constraints bounded by the hand-set ``reference_family`` (default the
    paper's trigger) on the tuning starts, the same bounds for every family; then each family hand-set and
    tuned on the held-out starts."""
    from optuna.trial import TrialState

    names = [f for f, _ in FAMILIES]
    if reference_family not in names:
        raise ScenarioError("--reference", reference_family, "a trigger family: " + ", ".join(names))
    if config.scenario["trigger"]["name"] != PROPOSED_FAMILY:
        raise ScenarioError(
            "trigger.name", config.scenario["trigger"]["name"], "paper (the hand-set reference of the comparison)"
        )
    storage = tune.open_storage(storage) if isinstance(storage, str) else storage
    tuning = mc.draw_runs(
        build_scenario(config.scenario, source=config.source), config.n_starts, config.ranges, config.seed
    )
    held = tune.holdout_runs(config, n_holdout)
    reference = replace(config, scenario=family_scenario(config.scenario, reference_family), dims=[])
    bounds = tune.set_bounds(reference, executor=executor, work=work).bounds
    # no_worse (which only picks the tuned trial) against the same reference
    given = tune.given_on_tuning_starts(reference, executor, work) if config.objective.no_worse else None
    ref_held = tune.evaluate(reference, reference.scenario, held, executor, work)
    out: dict = {
        "reference": reference_family,
        "objective": config.objective.table(),
        "bounds": dict(bounds),
        "families": {},
        "tuning": {"starts": config.n_starts, "first_index": 0},
        "holdout": {"starts": n_holdout, "first_index": config.n_starts},
        "reference_holdout": _measured(ref_held),
    }
    for family, label in FAMILIES:
        if family not in spaces:
            continue
        cfg = replace(config, scenario=family_scenario(config.scenario, family), dims=spaces[family], bounds=bounds)
        report = None if progress is None else (lambda d, t, _n=family: progress(_n, d, t))
        name = f"trigger-{family}"
        hand_params = tune.given_params(cfg.scenario, cfg.dims)
        study = tune.open_study(cfg, storage, name)
        if hand_params is not None and not study.trials:
            # the family's hand-set thresholds are its first trial: its tuned point is then no worse than
            # its hand-set on the tuning starts wherever the hand-set meets the bounds
            study.enqueue_trial(hand_params)
        result = tune.run_tune(cfg, n_trials, storage, name, executor, report, work)
        best = tune.best_trial(result.study, cfg.objective, given, cfg)
        trials = tune.complete_trials(result.study)
        hand_tuning = tune.evaluate(cfg, cfg.scenario, tuning, executor, work)
        hand = ref_held if family == reference_family else tune.evaluate(cfg, cfg.scenario, held, executor, work)
        tuned = tune.evaluate(cfg, tune.apply_params(cfg.scenario, cfg.dims, best.params), held, executor, work)
        out["families"][family] = {
            "label": label,
            "space": [{"key": d.key, "low": d.low, "high": d.high, "scale": d.scale} for d in cfg.dims],
            "best_trial": best.number,
            "best_values": list(best.values),
            "params": dict(best.params),
            "tuned_feasible": tune.feasible(best, cfg),
            "trials_complete": len(trials),
            "trials_refused": len(result.study.get_trials(deepcopy=False, states=(TrialState.FAIL,))),
            "trials_feasible": sum(tune.feasible(t, cfg) for t in trials),
            "trials": [
                {
                    "number": t.number,
                    "aggregate": t.user_attrs.get("metrics", {}).get("aggregate", {}),
                    "stops": t.user_attrs.get("metrics", {}).get("stops"),
                    "feasible": tune.feasible(t, cfg),
                }
                for t in trials
            ],
            "hand_on_tuning_starts": {"aggregate": hand_tuning["aggregate"], "stops": hand_tuning["stops"]},
            "hand_enqueued": hand_params is not None,
            "hand": _measured(hand),
            "tuned": _measured(tuned),
            "own": _own_reading(cfg, trials, hand_tuning, (best, tuned), held, executor, work),
        }
    ref = out["reference_holdout"]["aggregate"]
    for fam in out["families"].values():  # the constraints on the held-out starts, against the reference there
        for kind in ("hand", "tuned", "own"):
            c = fam[kind]
            if c is None:
                continue
            c["within_reference"] = {m: bool(c["aggregate"][m] <= ref[m]) for m in config.objective.constraints}
    return out


def _pct(x):
    return "–" if x is None else f"{100 * x:.2f} %"


def triggers_markdown(rep: dict, title: str) -> str:
    """Table 6, hand-set and tuned, on the held-out starts, with the tracking beside the saving."""
    ho, tu = rep["holdout"], rep["tuning"]
    obj = rep.get("objective", {})
    cons = obj.get("constraints", [])
    bounds = ", ".join(f"{m} ≤ {b:.5g}" for m, b in rep["bounds"].items()) or "none"
    ref = rep.get("reference", REFERENCE_FAMILY)
    weights = " + ".join(m if w == 1 else f"{w:g} {m}" for m, w in obj.get("weights", {}).items())
    lines = [
        f"# {title}",
        "",
        f"Every family tuned on the same {tu['starts']} starts (draw indices 0–{tu['starts'] - 1}), seed, budget "
        f"and objective: minimise {weights} ({obj.get('aggregate', 'mean')} over the starts)"
        + (
            f" subject to {', '.join(cons)} no worse than the hand-set {ref} trigger's there ({bounds})."
            if cons
            else "."
        ),
        f"Held-out starts: {ho['starts']} (draw indices {ho['first_index']}–{ho['first_index'] + ho['starts'] - 1}), "
        "never seen by the tuning. Means over the completed runs; ITAE summed over ρ, θ, φ; distance = |p − p_h|.",
        "",
        "### Table 6 — saved share of transmissions, with the tracking it costs (held-out starts)",
        "",
        "| Trigger | thresholds | saved τ_u | saved τ_q | saved τ_r | saved, mean | ITAE | distance (m) "
        "| after T_c (m) | worst max after T_c (m) | reversing after T_c | extra yaw turns | stops |"
        + (f" within the hand-set {ref}'s " + " / ".join(cons) + " |" if cons else ""),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|" + ("---|" if cons else ""),
    ]
    for family, fam in rep["families"].items():
        tuned_name = "tuned" if not cons else f"tuned at the {ref}'s tracking"
        if cons and not fam["tuned_feasible"]:  # no trial met the bounds: the nearest one
            tuned_name = f"tuned: the nearest to the {ref}'s tracking"
        kinds = [("hand", "hand-set"), ("tuned", tuned_name)]
        if family != ref and fam.get("own") is not None:
            kinds.append(("own", "tuned at its own hand-set tracking"))
        for kind, name in kinds:
            c = fam[kind]
            saved = [c["saved"][ch] for ch in CHANNELS]
            mean_saved = None if any(v is None for v in saved) else float(np.mean(saved))
            cells = [fam["label"], name, *(_pct(v) for v in saved), _pct(mean_saved), _f(c["itae"]), _f(c["distance"])]
            cells += [_f(c["distance_after_tc"]), _f(c["worst_max_after_tc"])]
            cells += [_pct(c.get("reversing_after_tc")), _f(c.get("extra_turns"), ".3f"), str(c["stops"])]
            if "within_reference" in c:
                cells.append(" / ".join("yes" if c["within_reference"][m] else "no" for m in cons))
            lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "### The tunes (tuning starts)", ""]
    lines += [
        "| Trigger | trials complete | refused | with a stopped run | meeting the constraints | tuned trial | its objective | tuned values "
        "| within its own hand-set tracking | that tuned trial | its objective | its values |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for fam in rep["families"].values():
        vals = ", ".join(f"{k} = {v:.4g}" for k, v in fam["params"].items())
        met = "" if fam["tuned_feasible"] else " (misses the constraints: the nearest trial)"
        own = fam.get("own")
        own_cells = (
            ["–", "–", "–", "–"]
            if own is None
            else [
                str(own["trials_within"]),
                str(own["trial"]),
                f"{own['value']:.5g}",
                ", ".join(f"{k} = {v:.4g}" for k, v in own["params"].items()),
            ]
        )
        lines.append(
            f"| {fam['label']} | {fam['trials_complete']} | {fam['trials_refused']} | "
            f"{sum(1 for t in fam['trials'] if t.get('stops'))} | {fam['trials_feasible']} | "
            f"{fam['best_trial']}{met} | {', '.join(f'{v:.5g}' for v in fam['best_values'])} | {vals} | "
            + " | ".join(own_cells)
            + " |"
        )
    lines += dominance_lines(rep)
    lines += [
        "",
        "Trial 0 of every family is its hand-set thresholds (where they lie in its space). "
        "'Tuned at its own hand-set tracking': of the same trials, the one that transmits least with "
        + (" and ".join(cons) or "the tracking")
        + " no worse than the family's own hand-set's on the tuning starts.",
    ]
    lines += [
        "",
        "Figure: triggers.png (every trial of every family: transmissions against ITAE on the tuning starts).",
    ]
    return "\n".join(lines) + "\n"


def dominated_by(points: np.ndarray, others: np.ndarray) -> np.ndarray:
    """Which of ``points`` (n, k) some row of ``others`` (m, k) dominates (no worse in every column, better
    in one; all minimised)."""
    if not len(others) or not len(points):
        return np.zeros(len(points), bool)
    no_worse = np.all(others[None, :, :] <= points[:, None, :], axis=2)
    better = np.any(others[None, :, :] < points[:, None, :], axis=2)
    return np.any(no_worse & better, axis=1)


def dominance_lines(rep: dict, metrics=("transmissions", "itae", "distance")) -> list:
    """How many of each baseline's trials the paper family's trials dominate in ``metrics`` on the tuning
    starts, and the reverse: whether either family's whole search reaches the other's region."""
    fams = rep["families"]
    if PROPOSED_FAMILY not in fams or len(fams) < 2:
        return []

    def points(fam):
        rows = [[t["aggregate"].get(m) for m in metrics] for t in fam["trials"]]
        return np.array([r for r in rows if None not in r], float).reshape(-1, len(metrics))

    paper = points(fams[PROPOSED_FAMILY])
    out = ["", f"Dominance on the tuning starts ({', '.join(metrics)}, all minimised):", ""]
    for family, fam in fams.items():
        if family == PROPOSED_FAMILY:
            continue
        mine = points(fam)
        out.append(
            f"- {fam['label']}: {int(dominated_by(mine, paper).sum())} of its {len(mine)} trials are dominated by "
            f"a trial of the paper's family; {int(dominated_by(paper, mine).sum())} of the paper family's "
            f"{len(paper)} by one of its."
        )
    return out


def triggers_figure(path, rep: dict, x: str = "transmissions", y: str = "itae") -> None:
    """Every family's trials in the plane (x, y) of their aggregates on the tuning starts, each family's
    non-dominated trials joined, the hand-set point (a cross) and the tuned one (a star); the bounds as
    dashed lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 5.0))
    for i, fam in enumerate(rep["families"].values()):
        colour = f"C{i}"
        # a trial with a stopped run is left out: its metrics carry the failure penalty, off any scale
        pts = [(t["aggregate"].get(x), t["aggregate"].get(y), t["number"]) for t in fam["trials"] if not t.get("stops")]
        pts = [p for p in pts if p[0] is not None and p[1] is not None]
        left_out = len(fam["trials"]) - len(pts)
        if pts:
            xy = np.array([(p[0], p[1]) for p in pts], float)
            mask = tune.pareto_mask(xy)
            ax.scatter(xy[:, 0], xy[:, 1], s=8, c=colour, alpha=0.3)
            order = np.argsort(xy[mask, 0])
            note = f" ({left_out} with a stop left out)" if left_out else ""
            ax.plot(xy[mask, 0][order], xy[mask, 1][order], "o-", ms=3, c=colour, label=f"{fam['label']}: front{note}")
            best = [p for p in pts if p[2] == fam["best_trial"]]
            if best:
                ax.scatter([best[0][0]], [best[0][1]], s=140, marker="*", c=colour, edgecolors="k", zorder=5)
        hand = fam["hand_on_tuning_starts"]["aggregate"]
        if x in hand and y in hand:
            ax.scatter([hand[x]], [hand[y]], s=70, marker="X", c=colour, edgecolors="k", zorder=5)
    for name, line in ((x, ax.axvline), (y, ax.axhline)):
        if name in rep["bounds"]:
            line(rep["bounds"][name], ls="--", c="0.4", lw=1)
    ax.set_xlabel(f"{x} (share of samples that transmit, mean over u, q, r)" if x == "transmissions" else x)
    ax.set_ylabel(f"{y} (sum over ρ, θ, φ)" if y == "itae" else y)
    ax.set_title(
        "Triggers tuned alike (tuning starts): × hand-set, ★ tuned,\n"
        f"dashed: the hand-set {rep.get('reference', REFERENCE_FAMILY)} trigger's bound"
    )
    for get, scale in ((ax.get_xlim, ax.set_xscale), (ax.get_ylim, ax.set_yscale)):
        low, high = get()
        if low > 0 and high / low > 5:  # a spread of several times: a log scale keeps the fronts readable
            scale("log")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

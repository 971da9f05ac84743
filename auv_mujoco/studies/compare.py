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
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np

from ..controllers.base import CHANNELS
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

"""Figures of docs/diagnosis.md: how the literal reading fails, and the repair.

Every figure is made from fresh runs of the embedded scenarios (the
overrides are printed in each title), so ``auv-track repairs --figures DIR``
regenerates them.
"""

from __future__ import annotations

from math import inf
from pathlib import Path
from typing import Any

import numpy as np

from ..base.atomic import note, replacing
from ..engine.simulation import simulate
from ..schema.scenario import controller_alone, load_scenario

GENTLE: list[tuple[str, Any]] = [
    ("controller.bound.transform", "symmetric"),
    ("controller.bound.bound_rate", "transient"),
]
# name -> (scenario, overrides)
DIAGNOSIS_RUNS: dict[str, tuple[str, list[tuple[str, Any]]]] = {
    "literal": ("paper-literal", []),
    "gentle-instant": ("paper-literal", GENTLE),
    "gentle-decay": ("paper-literal", GENTLE + [("controller.bound.release", "decay")]),
    "fixed-bound": ("paper-literal", [("controller.bound.transform", "symmetric"), ("controller.kappa_c1", [0, 0, 0])]),
    # turn-first guidance needs the target-ahead LOS (repairs.REPAIRS): it goes with it, as in the ablation
    "all-but-target-ahead": (
        "paper",
        [
            ("controller.guidance.los_sign", "paper"),
            ("controller.virtual_control.turn_first", [-inf, -inf]),
            ("controller.guidance.turn_window", [inf, inf]),
        ],
    ),
    "repaired": ("paper", []),
}


def run_all():
    return {name: simulate(controller_alone(load_scenario(scen, ov))) for name, (scen, ov) in DIAGNOSIS_RUNS.items()}


def _label(name):
    scen, ov = DIAGNOSIS_RUNS[name]
    return scen + ("" if not ov else " + " + ", ".join(f"{k.split('.')[-1]}={v}" for k, v in ov))


def write_figures(out_dir, runs=None, kind: str | None = None) -> list[Path]:
    """The diagnosis figures as PNGs in ``out_dir``, each written atomically; ``kind``: the writer's name
    in the folder's manifest, each figure named there before it is written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = runs or run_all()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []

    def save(fig, name):
        fig.tight_layout()
        path = out / f"{name}.png"
        if kind is not None:
            note(path, kind)
        with replacing(path) as tmp:
            fig.savefig(tmp, dpi=90, format="png")
        plt.close(fig)
        written.append(path)

    # 1. literal start-up: the bound widens on the first saturated sample and overflows
    r = runs["literal"]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
    t_ms = r.time * 1e3
    for i, ch in enumerate("uqr"):
        ax[0].semilogy(t_ms, np.abs(r["bound"][:, i]), "o-", label=f"|varpi_{ch}|")
        ax[1].semilogy(t_ms, np.abs(r["alpha"][:, i]) + 1e-12, "o-", label=f"|alpha_{ch}|")
    ax[0].set(xlabel="t (ms)", title="bound (23)")
    ax[1].set(xlabel="t (ms)", title="virtual control (36)")
    for a in ax:
        a.legend()
    f = r.failure
    fig.suptitle(
        f"{_label('literal')}: fails at t = {f['time'] * 1e3:.0f} ms ({f['channel']}: {f['reason']})", fontsize=9
    )
    save(fig, "literal-startup")

    # 2./4. a bound that snaps back, and a fixed bound: the transform goes singular
    for name, title in (("gentle-instant", "instant release"), ("fixed-bound", "fixed bound (kappa_c1 = 0)")):
        r = runs[name]
        f = r.failure
        ch = "uqr".index(f["channel"]) if f and f["channel"] in "uqr" else 0
        fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
        ax[0].plot(r.time, np.abs(r["delta"][:, ch]), label=f"|delta_{'uqr'[ch]}|")
        ax[0].plot(r.time, r["bound"][:, ch], "--", label=f"varpi_{'uqr'[ch]}")
        ax[0].set(xlabel="t (s)", ylim=(0, 3 * max(1e-3, np.abs(r["delta"][:, ch]).max())), title=title)
        ax[0].legend()
        ax[1].plot(r.time, r["applied"][:, ch], label=f"applied tau_{'uqr'[ch]}")
        ax[1].plot(r.time, r["saturated"][:, ch] * r.scenario["actuators"]["limits"][ch], ":", label="saturated")
        ax[1].set(xlabel="t (s)")
        ax[1].legend()
        fig.suptitle(f"{_label(name)}: fails at t = {f['time']:.3f} s ({f['channel']}: {f['reason']})", fontsize=9)
        save(fig, name)

    # 3./5. completes, but reverses and spins (paper's LOS sign) vs the repaired default
    for name in ("gentle-decay", "all-but-target-ahead", "repaired"):
        r = runs[name]
        s = r.summary()
        fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
        ax[0].plot(r["reference"][:, 0], r["reference"][:, 1], "k--", label="p_h")
        ax[0].plot(r["eta"][:, 0], r["eta"][:, 1], label="vehicle")
        ax[0].set(xlabel="x (m)", ylabel="y (m)", title="top view", aspect="equal")
        ax[0].legend()
        ax[1].plot(r.time, r["nu"][:, 0], label="u (m/s)")
        ax[1].plot(r.time, r["eta"][:, 4] / (2 * np.pi), label="psi (turns)")
        ax[1].axhline(0, color="k", lw=0.5)
        ax[1].set(xlabel="t (s)", title="surge speed and yaw")
        ax[1].legend()
        d = np.linalg.norm(r["eta"][:, :3] - r["reference"], axis=1)
        ax[2].plot(r.time, d, label="|p - p_h| (m)")
        for i, key in enumerate(("delta_rho", "theta_e", "phi_e")):
            ax[2].plot(r.time, np.abs(r["delta"][:, i]), lw=0.8, label=f"|{key}|")
        ax[2].set(xlabel="t (s)", yscale="log", ylim=(1e-4, 10), title="distance vs controlled errors")
        ax[2].legend(fontsize=7)
        fig.suptitle(
            f"{_label(name)}: mean |errors| {s['mean_abs_error']['rho']:.3f} / "
            f"{s['mean_abs_error']['theta']:.3f} / {s['mean_abs_error']['phi']:.3f}, "
            f"reversing after T_c {s['reverse_fraction_after_tc']:.0%}, "
            f"net yaw {s['net_yaw_turns']:+.2f} turns, mean distance "
            f"{s['distance_to_reference']['mean']:.2f} m",
            fontsize=9,
        )
        save(fig, name)
    return written

"""REMUS 100's capture beside the relaxed vehicle's best one (issue 29): on a few envelope starts, the distance
to the helix's circle e = rho - R_h, the course gamma against the tangent and the path's curvature, of the
controller's run (ODE plant, still water) and of the best path found for the relaxed vehicle of
``remus_trajectory_bound.py`` (curvature <= 1 / r_min at a constant 1.5 m/s: the DP's policy refined by the
direct optimisation). Prints per start the run means of |e| and where the time goes; draws the figure.

    nice -n 10 .venv/bin/python benchmarks/remus_capture_compare.py [--starts 0,9,1] [--out renders/remus100-capture.png]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

# benchmarks/ is on sys.path when this runs as a script
import remus_capture_bound as cb
import remus_trajectory_bound as tb
from remus_targets import DRAWS
from remus_turn_limit import steady_turn

from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import montecarlo as mc

SPEED = 1.5  # m/s: the helix's, the relaxed vehicle's


def remus_run(sc, k, seed, centre, radius):
    """(t, e, gamma, kappa, speed, results) of the controller's run from start k (gamma mirrored as the bound's)."""
    runs = mc.draw_runs(sc, 1, DRAWS, seed, start=k)
    res = simulate(runs.member_scenario(sc, 0))
    t = res.time
    x, y = res["eta"][:, 0] - centre[0], res["eta"][:, 1] - centre[1]
    vx, vy = np.gradient(x, t), np.gradient(y, t)
    chi = np.unwrap(np.arctan2(vy, vx))
    speed = np.hypot(vx, vy)
    # mirrored (the helix turns clockwise): gamma = pi - (phi + pi/2 - chi), curvature into the turn positive
    phi = np.arctan2(y, x)
    gamma = np.array([math.remainder(math.pi - (p + math.pi / 2 - c), 2 * math.pi) for p, c in zip(phi, chi)])
    kappa = -np.gradient(chi, t) / np.maximum(speed, 1e-6)
    e = np.hypot(x, y) - radius
    return t, e, gamma, kappa, speed, res


def relaxed_path(e0, gamma0, kappa, seg, radius):
    """(s, e, gamma, kappa) along the relaxed path of curvature kappa[j] on segment j."""
    x, y, chi = tb.pose(e0, gamma0, radius)
    s, es, gs, ks = [0.0], [e0], [gamma0], [kappa[0]]
    one = np.empty(1)
    for j, k in enumerate(kappa):
        one[0] = k
        _, x, y, chi = tb.path_cost(x, y, chi, radius, one, seg, 1, 0.0)
        e, g = tb.polar(x, y, chi, radius)
        s.append((j + 1) * seg)
        es.append(e)
        gs.append(g)
        ks.append(k)
    return np.array(s), np.array(es), np.array(gs), np.array(ks)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="remus100-tracking")
    ap.add_argument("--starts", default="0,9,1")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="renders/remus100-capture.png")
    args = ap.parse_args()

    sc = load_scenario(args.scenario, [("current.speed", 0.0), ("plant.name", "ode")])
    duration = sc.simulation.duration
    ks = [int(x) for x in args.starts.split(",")]
    starts, runs, centre, radius = tb.envelope_starts(sc, max(ks) + 1, args.seed)
    rpm = cb.BANDS[0][2]
    _, _, steady = steady_turn(args.scenario, "ode", rpm)
    r_min = steady / max(1.0, cb.transient_curvature_ratio(args.scenario, "ode", rpm))
    horizon = SPEED * duration
    sol = tb.solve(tb.make_grid(0.005, 5e-4), radius, r_min, horizon, 0.5, keep=list(np.arange(20.0, horizon, 20.0)))

    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.2 * len(ks), 8.4), constrained_layout=True)
    axes = fig.subplots(3, len(ks), squeeze=False)
    print(f"r_min {r_min:.2f} m (1 / r_min = {1 / r_min:.4f} 1/m), helix 1 / R_h = {1 / radius:.4f} 1/m")
    print(
        "| start | e0 (m) | gamma0 (rad) | mean abs(e): REMUS / best path / pointwise bound (m) "
        "| largest e: REMUS / best (m) | largest gamma: REMUS / best (rad) | REMUS at 90 % of 1/r_min after (s) "
        "| REMUS's largest curvature (1/m), at t (s), speed there (m/s), r / U there (1/m) "
        "| least gamma (rad), at t (s): REMUS / best | within 0.1 m of the circle from t (s): REMUS / best |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for col, k in enumerate(ks):
        e0, g0 = starts[k]
        kap, _ = tb.rollout(sol, e0, g0, horizon)
        kap, cost = tb.direct(e0, g0, radius, r_min, horizon, kappa0=kap)
        s, e_r, g_r, k_r = relaxed_path(e0, g0, kap, 0.5, radius)
        t, e, gamma, kappa, speed, res = remus_run(sc, k, args.seed, centre, radius)
        eta = runs.eta0[k]
        gap = cb.radial_gap(eta[:2], eta[4], centre, radius, r_min, horizon)
        tt = np.arange(1, int(round(duration / cb.DT)) + 1) * cb.DT
        point = float(cb.radial_bound_in_time(gap, tt, SPEED, SPEED, cb.DT).mean())
        reach = t[np.argmax(kappa >= 0.9 / r_min)] if np.any(kappa >= 0.9 / r_min) else math.nan
        window = (t >= 1.0) & (t <= 40.0)
        peak = int(np.argmax(np.where(window, kappa, -np.inf)))
        yaw_rate = abs(float(res["nu"][peak, 4]))
        tr = s / SPEED
        low, low_r = int(np.argmin(gamma)), int(np.argmin(g_r))

        def settled(time, err):
            off = np.flatnonzero(np.abs(err) > 0.1)
            return time[min(off[-1] + 1, time.size - 1)] if off.size else 0.0

        print(
            f"| {k} | {e0:+.3f} | {g0:+.3f} | {np.abs(e).mean():.4f} / {cost / horizon:.4f} / {point:.4f} "
            f"| {e.max():.2f} / {e_r.max():.2f} | {gamma.max():.3f} / {g_r.max():.3f} | {reach:.2f} "
            f"| {kappa[peak]:.4f}, {t[peak]:.1f}, {speed[peak]:.3f}, {yaw_rate / speed[peak]:.4f} "
            f"| {gamma[low]:.3f}, {t[low]:.1f} / {g_r[low_r]:.3f}, {tr[low_r]:.1f} "
            f"| {settled(t, e):.1f} / {settled(tr, e_r):.1f} |",
            flush=True,
        )
        late = 40.0
        for row, (y_remus, y_relaxed, label) in enumerate(
            (
                (e, e_r, r"$e=\rho-R_h$ (m)"),
                (gamma, g_r, r"$\gamma$ (rad), + out of the turn"),
                (kappa, k_r, r"path curvature into the turn (1/m)"),
            )
        ):
            ax = axes[row, col]
            keep = t <= late
            ax.plot(t[keep], y_remus[keep], label="REMUS (controller, ODE)")
            ax.plot(tr[tr <= late], y_relaxed[tr <= late], "--", label="relaxed vehicle, best path found")
            if row == 2:
                for lim in (1 / r_min, -1 / r_min):
                    ax.axhline(lim, color="grey", lw=0.6)
                ax.axhline(1 / radius, color="grey", lw=0.6, ls=":")
                ax.set_xlabel("t (s)")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0, col].set_title(f"start {k}: e0 {e0:+.2f} m, gamma0 {g0:+.2f} rad")
    axes[0, 0].legend(fontsize=8)
    fig.savefig(args.out, dpi=80)
    print(f"figure: {args.out}")


if __name__ == "__main__":
    main()

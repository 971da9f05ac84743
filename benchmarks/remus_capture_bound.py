"""A lower bound on REMUS 100's envelope mean distance to p_h in still water (issue 29): what no controller beats.

The helix of ``remus100-tracking`` is a circle of radius R_h = 30 m about a centre C in the horizontal plane
(descending at 0.1 m/s). For any vehicle position p and any reference point p_h on that circle,

    |p - p_h| >= sqrt((rho - R_h)^2 + (z - z_h)^2),       rho = |p_xy - C|

(the horizontal distance between two points is at least the difference of their distances from C). So a
pointwise-in-time lower bound on |rho - R_h| and on |z - z_h|, each over every motion the vehicle could
make, bounds the distance at every time, and its time mean bounds the run's mean distance. The vehicle is
relaxed to something more capable than REMUS, so that whatever it cannot do, REMUS cannot either:

* **speed** at most V (any time history in [0, V], changed instantly): in time t it travels an arc of length
  s <= V t, and any s in [0, V t];
* **horizontal curvature** of its path at most 1 / R_min(V), R_min(V) the radius of REMUS's steady
  full-rudder turn at the water speed V measured on the plant (``remus_turn_limit.steady_turn``; it shrinks
  with the speed, so at every speed <= V the radius is at least R_min(V)), switched instantly. That the
  transient turn is never tighter than the steady one is the assumption of the bound; the script measures it
  on the plant (the path's curvature after a step of full rudder from straight running) and prints the ratio;
* **depth** changing at most V (|z'| <= V whatever the pitch): |z - z_h| >= |z0 - z_h0| - (V + 0.1 m/s) t;
* **along-track**: not used (the vehicle may be anywhere on the circle; the bound only grows with it).

In arc length s the radial motion is speed-free: rho' = sin(gamma), gamma' = kappa - cos(gamma) / rho (gamma:
the course against the circle's tangent through the vehicle, kappa the path's curvature). The least rho
(outside the circle) or the largest (inside) reachable at arc length s is Pontryagin's extremal: full
curvature toward the radial line through C, then straight along it (the singular arc of the problem is
gamma = -+ pi / 2 with kappa = 0); the script follows it for both turn senses and takes the better, up to
its first turning point (past it, e.g. a turning circle that holds C and never points at it, the extreme so
far is kept), and checks it against random bang-bang paths (none may come closer; tests/ checks it too). A yaw error away from the turn must first be
turned out at the curvature margin 1 / R_min - 1 / R_h, and meanwhile the vehicle drifts outward by about
gamma0^2 / (2 (1 / R_min - 1 / R_h)): 1.2 m for 0.2 rad at 1.5 m/s (R_min 20 m), whatever the controller.

The starts are the envelope's (``remus_targets.DRAWS``, montecarlo's draws, seed 0): per start the bound's
mean over the scenario's duration; printed per top speed V, with the share of it from the radial part.

    nice -n 10 .venv/bin/python benchmarks/remus_capture_bound.py [--starts 100] [--plant ode]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

# benchmarks/ is on sys.path when this runs as a script (and the tests put it there)
from remus_targets import DRAWS
from remus_turn_limit import open_water, steady_turn

from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies import montecarlo as mc
from auv_mujoco.studies.openloop import Inputs, run_openloop

DS = 0.01  # m: the arc-length step of the extremals (exact arcs and lines; the gap is taken less DS, below)
DT = 0.01  # s: the time grid of the mean (per step the least bound over the step: the sum is itself a lower bound)


def helix_circle(sc):
    """(C, R_h, z-rate) of the scenario's reference: its horizontal circle and its descent rate."""
    s = sc.reference.sample(0.0)
    p, dp, ddp = (np.asarray(a, float) for a in (s.p, s.dp, s.ddp))
    v2 = float(dp[:2] @ dp[:2])
    a = ddp[:2] - (ddp[:2] @ dp[:2]) / v2 * dp[:2]  # the normal acceleration |p'|^2 / R towards C
    radius = v2 / float(np.linalg.norm(a))
    centre = p[:2] + radius * a / np.linalg.norm(a)
    return centre, radius, float(dp[2])


def extremal_rho(p0, chi0, centre, r_min, s_max, sense, outward):
    """rho(s) on [0, s_max] (step DS) of the path turning at 1 / r_min with ``sense`` (+1: chi grows) until
    its course is radial (away from C if ``outward``, toward it otherwise), then straight."""
    n = int(math.ceil(s_max / DS)) + 1
    x, y, chi = float(p0[0]), float(p0[1]), float(chi0)
    rho = np.empty(n)
    turning, before = True, math.nan
    for i in range(n):
        dx, dy = x - centre[0], y - centre[1]
        rho[i] = math.hypot(dx, dy)
        radial = math.atan2(dy, dx) if outward else math.atan2(-dy, -dx)
        miss = math.remainder(radial - chi, 2 * math.pi)
        ahead = sense * miss  # the turn still to go, falling by about DS (1 / r_min -+ 1 / |p - C|) a step
        if turning and before > 0.0 >= ahead:  # the course has just crossed the radial line: straight on it
            # (the heading snaps by less than one step's turn, DS / r_min = 5e-4 rad: below the bound's digits)
            chi, turning = radial, False
        before = ahead
        if turning:
            # an exact arc of radius r_min, length DS
            dchi = sense * DS / r_min
            x += r_min * sense * (math.sin(chi + dchi) - math.sin(chi))
            y -= r_min * sense * (math.cos(chi + dchi) - math.cos(chi))
            chi += dchi
        else:
            x += DS * math.cos(chi)
            y += DS * math.sin(chi)
    # Past its first turning point (toward C: the first least rho; away: the first largest) the extremal is
    # no longer the extreme path: the straight line through C grows again, and a turning circle that holds C
    # never points at it and circles back. From there on the least (largest) rho is at most (at least) the
    # extreme reached so far, which is kept: the bound only loosens by it.
    slope = np.diff(rho) if outward else -np.diff(rho)
    turned = np.flatnonzero((slope[:-1] > 0.0) & (slope[1:] <= 0.0))
    if turned.size:
        i = int(turned[0]) + 1
        rho[i:] = np.maximum.accumulate(rho[i:]) if outward else np.minimum.accumulate(rho[i:])
    return rho


def radial_gap(p0, chi0, centre, radius, r_min, s_max):
    """b(s) <= |rho(s) - R_h| for every path of arc length s (step DS): max(0, rho_min(s) - R_h, R_h - rho_max(s)).

    The rho reachable at arc length s form an interval [rho_min(s), rho_max(s)] (the paths are a connected
    set), so |rho - R_h| >= the gap between that interval and R_h. rho_min and rho_max are the extremals
    toward and away from C, each the better of the two turn senses. Less DS: between two samples rho moves
    by at most DS (|rho'| <= 1), so the sampled gap, less DS, bounds the continuous one.
    """
    low = high = None
    for sense in (1.0, -1.0):
        inward = extremal_rho(p0, chi0, centre, r_min, s_max, sense, outward=False)
        outward = extremal_rho(p0, chi0, centre, r_min, s_max, sense, outward=True)
        low = inward if low is None else np.minimum(low, inward)
        high = outward if high is None else np.maximum(high, outward)
    return np.maximum(np.maximum(low - radius, radius - high) - DS, 0.0)


def window_min(values, lo, hi):
    """min(values[lo[k] : hi[k] + 1]) for each k (a sparse table: O(n log n) to build, O(1) a query)."""
    table = [values]
    while 2 ** len(table) <= values.size:
        prev, half = table[-1], 2 ** (len(table) - 1)
        table.append(np.minimum(prev[:-half], prev[half:]))
    length = hi - lo + 1
    level = np.floor(np.log2(length)).astype(int)
    out = np.empty(lo.size)
    for j in np.unique(level):
        k = level == j
        out[k] = np.minimum(table[j][lo[k]], table[j][hi[k] - 2**j + 1])
    return out


def radial_bound_in_time(gap, t, v_lo, v_hi, dt=0.0):
    """The least gap over the arc lengths s in [v_lo (t - dt), v_hi t]: those a speed within [v_lo, v_hi]
    reaches at some time of [t - dt, t], so a bound on |rho - R_h| over that whole step."""
    lo = np.minimum(np.floor(v_lo * np.maximum(t - dt, 0.0) / DS).astype(int), gap.size - 1)
    hi = np.minimum(np.ceil(v_hi * t / DS).astype(int), gap.size - 1)
    return window_min(gap, lo, hi)


def random_paths_check(p0, chi0, centre, radius, r_min, s_max, gap, n=400, seed=1):
    """The largest gap(s) - |rho(s) - R_h| over ``n`` random bang-bang paths (curvature in {-1, 0, 1} / r_min,
    switched every 0.5 m at random) up to s_max: <= 0 when no path came closer than the bound says."""
    rng = np.random.default_rng(seed)
    m = int(math.ceil(s_max / DS)) + 1
    worst = -math.inf
    for _ in range(n):
        kappa = np.repeat(rng.integers(-1, 2, size=m // 50 + 1), 50)[:m] / r_min
        chi = chi0 + np.concatenate([[0.0], np.cumsum(kappa[:-1] * DS)])
        x = p0[0] + np.concatenate([[0.0], np.cumsum(np.cos(chi[:-1]) * DS)])
        y = p0[1] + np.concatenate([[0.0], np.cumsum(np.sin(chi[:-1]) * DS)])
        dist = np.abs(np.hypot(x - centre[0], y - centre[1]) - radius)
        worst = max(worst, float(np.max(gap[: dist.size] - dist)))
    return worst


def transient_curvature_ratio(source, plant, rpm):
    """max |kappa| of the path after a step of full rudder from straight running, over the steady turn's."""
    sc = open_water(source, plant, rpm)
    dt = sc.simulation.dt
    rows, per = 90, int(round(1.0 / dt))  # 30 s straight, then 60 s of full rudder
    u = np.array([[0.0, 0.0, float(rpm)]] * 30 + [[sc.actuators.fin_limit, 0.0, float(rpm)]] * (rows - 29))
    out = run_openloop(sc, Inputs(t=np.arange(rows + 1) * 1.0, u=u, steps=np.array([per] * rows + [0])))
    tr = out.trajectory
    t, x, y = tr[:, 0], tr[:, 1], tr[:, 2]
    vx, vy = np.gradient(x, t), np.gradient(y, t)
    ax, ay = np.gradient(vx, t), np.gradient(vy, t)
    kappa = np.abs(vx * ay - vy * ax) / np.hypot(vx, vy) ** 3
    turning = t >= 31.0
    steady = kappa[t >= rows - 20].mean()
    return float(kappa[turning][5:-5].max() / steady)


# (v_lo, v_hi, rpm): speed bands of the bound, each with the propeller speed whose steady full-rudder turn is at
# a water speed >= v_hi (so its radius is at most R_min at every speed of the band)
BANDS = ((1.5, 1.5, 920), (1.2, 1.8, 1100), (1.0, 2.5, 1525), (0.5, 2.5, 1525))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="remus100-tracking")
    ap.add_argument("--plant", default="ode", choices=("ode", "mujoco"))
    ap.add_argument("--starts", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--check", type=int, default=3, help="starts whose extremals are checked against random paths")
    args = ap.parse_args()

    sc = load_scenario(args.scenario)
    centre, radius, z_rate = helix_circle(sc)
    duration = sc.simulation.duration
    print(
        f"{args.scenario}: circle of radius {radius:.2f} m about {np.round(centre, 3)}, descent {z_rate} m/s, "
        f"{duration:g} s; envelope {DRAWS}, seed {args.seed}"
    )
    runs = mc.draw_runs(sc, args.starts, DRAWS, args.seed)
    ref0 = np.asarray(sc.reference.sample(0.0).p, float)
    t = np.arange(1, int(round(duration / DT)) + 1) * DT  # the steps' right ends; b_z falls, so its value there
    print(
        "| speeds (m/s) | rpm | steady radius (m) | transient / steady curvature | radius used (m) | starts "
        "| bound on the mean distance (m) | radial part alone (m) | largest of a start (m) | random-path check (m) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for v_lo, v_hi, rpm in BANDS:
        speed, _, steady = steady_turn(args.scenario, args.plant, rpm)
        if speed < v_hi:
            raise SystemExit(f"{rpm} rpm turns at {speed:.3f} m/s < {v_hi}: its radius does not bound the band's")
        ratio = max(1.0, transient_curvature_ratio(args.scenario, args.plant, rpm))
        r_min = steady / ratio
        s_max = v_hi * duration
        means, radial_means, worst = [], [], -math.inf
        for j in range(runs.n):
            eta = runs.eta0[j]
            gap = radial_gap(eta[:2], eta[4], centre, radius, r_min, s_max)
            b_r = radial_bound_in_time(gap, t, v_lo, v_hi, DT)
            b_z = np.maximum(abs(eta[2] - ref0[2]) - (v_hi + abs(z_rate)) * t, 0.0)
            means.append(float(np.sqrt(b_r**2 + b_z**2).mean()))
            radial_means.append(float(b_r.mean()))
            if j < args.check:
                worst = max(worst, random_paths_check(eta[:2], eta[4], centre, radius, r_min, min(s_max, 60.0), gap))
        print(
            f"| {v_lo:g}-{v_hi:g} | {rpm} | {steady:.2f} | {ratio:.3f} | {r_min:.2f} | {runs.n} | "
            f"{np.mean(means):.4f} | {np.mean(radial_means):.4f} | {np.max(means):.3f} | {worst:+.4f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()

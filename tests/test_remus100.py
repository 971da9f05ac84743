"""REMUS 100 against an independent implementation written here from the model
description (models/remus100/README.md), integrated by scipy's DOP853.

The reference equations below are written in matrix form from Fossen (2021)
and the README: M_RB from the CG offset by Eq. (3.44) (not H^T M H), C_RB by
the velocity-independent parametrisation (3.63) (not Kirchhoff's m2c; both
give the same C_RB(nu) nu), C_A written out entry by entry with the zeroed
entries left out, the rotation from scipy, the cross-flow integral as a
vectorised sum.  None of it calls the product.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies.openloop import Inputs, run_openloop

RHO, G = 1026.0, 9.81
L, DIAM = 1.6, 0.19
A_SEMI, B_SEMI = L / 2, DIAM / 2
ZG = 0.02
DEG = math.pi / 180


def S(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]], dtype=float)


class Reference:
    """REMUS 100 of the README, in matrix form."""

    def __init__(self, r_bg=(0.0, 0.0, ZG), current=(0.0, 0.0), lagged=True, profile=None):
        a, b = A_SEMI, B_SEMI
        m = 4 / 3 * math.pi * RHO * a * b * b
        Ix, Iy = 0.4 * m * b * b, 0.2 * m * (a * a + b * b)
        rg = np.array(r_bg)
        Ig = np.diag([Ix, Iy, Iy])
        self.m, self.rg = m, rg
        self.Io = Ig - m * S(rg) @ S(rg)
        self.MRB = np.block([[m * np.eye(3), -m * S(rg)], [m * S(rg), self.Io]])
        e = math.sqrt(1 - (b / a) ** 2)
        lg = math.log((1 + e) / (1 - e))
        al = 2 * (1 - e * e) / e**3 * (lg / 2 - e)
        be = 1 / e**2 - (1 - e * e) / (2 * e**3) * lg
        kp = e**4 * (be - al) / ((2 - e * e) * (2 * e * e - (2 - e * e) * (be - al)))
        self.A = np.array([m * al / (2 - al), m * be / (2 - be), m * be / (2 - be), 0.3 * Ix, kp * Iy, kp * Iy])
        self.M = self.MRB + np.diag(self.A)
        self.W = m * G
        wr = math.sqrt(self.W * rg[2] / self.M[3, 3]) if rg[2] > 0 else 0.0
        wp = math.sqrt(self.W * rg[2] / self.M[4, 4]) if rg[2] > 0 else 0.0
        Md = np.diag(self.M)
        self.D0 = np.array([Md[0] / 20, Md[1] / 20, Md[2] / 20, Md[3] * 0.6 * wr, Md[4] * 1.6 * wp, Md[5] / 1])
        self.Sref = 0.7 * L * DIAM
        self.CD0 = 0.42 * math.pi * b * b / self.Sref
        x = np.interp(0.5, [0.4933, 0.5585], [1.2108, 1.0836])  # Hoerner at B / 2T = 1/2
        self.cd2d = x
        self.vc_ned = np.array([current[0] * math.cos(current[1]), current[0] * math.sin(current[1]), 0.0])
        self.lagged = lagged
        self.profile = profile

    def R(self, phi, theta, psi):
        return Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()

    def CRB(self, nu):
        w = nu[3:]
        m, rg = self.m, self.rg
        return np.block([[m * S(w), -m * S(w) @ S(rg)], [m * S(rg) @ S(w), -S(self.Io @ w)]])

    def CA(self, nu):
        _, A2, A3, A4, A5, A6 = self.A
        _, v, w, p, q, r = nu
        C = np.zeros((6, 6))
        C[1, 3], C[2, 3] = -A3 * w, A2 * v  # kept entries of -S(A nu_1)
        C[3, 1], C[3, 2] = A3 * w, -A2 * v
        C[3:, 3:] = -S(np.array([A4 * p, A5 * q, A6 * r]))
        return C

    def current_body(self, eta):
        f = 1.0 if self.profile is None else np.interp(eta[2], *self.profile)
        return self.R(*eta[3:6]).T @ (f * self.vc_ned)

    def forces(self, eta, nu, act):
        dr, ds, n = act
        nu_c = np.concatenate([self.current_body(eta), np.zeros(3)])
        nr = nu - nu_c
        Ur = np.linalg.norm(nr[:3])
        U = np.linalg.norm(nu[:3])
        alpha = math.atan2(nr[2], nr[0])
        # hull lift and drag (wing of span D, area S)
        AR = DIAM**2 / self.Sref
        CL = math.pi * AR / (1 + math.sqrt(1 + AR * AR / 4)) * alpha
        CD = self.CD0 + CL**2 / (math.pi * 0.7 * AR)
        qS = 0.5 * RHO * Ur**2 * self.Sref
        flow = np.array([[math.cos(alpha), -math.sin(alpha)], [math.sin(alpha), math.cos(alpha)]]) @ [
            -qS * CD,
            -qS * CL,
        ]
        tau = np.zeros(6)
        tau[0] += flow[0]
        tau[2] += flow[1]
        # cross-flow
        xs = np.linspace(-L / 2, L / 2, 21)
        vv = nr[1] + xs * nr[5]
        dY = -0.5 * RHO * DIAM * self.cd2d * np.abs(vv) * vv * (L / 20)
        tau[1] += dY.sum()
        tau[5] += (xs * dY).sum()
        # propeller
        Dp, ns = 0.14, n / 60
        if ns > 0:
            Ja = 0.944 * U / (ns * Dp)
            KT = 0.4566 + (0.1798 - 0.4566) / 0.6632 * Ja
            KQ = 0.0700 + (0.0312 - 0.0700) / 0.6632 * Ja
        else:
            KT, KQ = 0.4566, 0.0700
        T = RHO * Dp**4 * KT * abs(ns) * ns
        Q = RHO * Dp**5 * KQ * abs(ns) * ns
        # fins at x = -L/2, two fins of 0.00665 m^2 each
        Uh2, Uv2 = nr[0] ** 2 + nr[1] ** 2, nr[0] ** 2 + nr[2] ** 2
        Yr = -0.5 * RHO * Uh2 * 2 * 0.00665 * 0.5 * dr
        Zs = -0.5 * RHO * Uv2 * 2 * 0.00665 * 0.7 * ds
        tau += [0.9 * T + Yr * dr + Zs * ds, Yr, Zs, Q / 10, A_SEMI * Zs, -A_SEMI * Yr]
        # restoring (W = B, CG at r_bg, CB at the CO)
        Rm = self.R(*eta[3:6])
        fg = Rm.T @ np.array([0, 0, self.W])
        g = -np.concatenate([np.zeros(3), np.cross(self.rg, fg)])
        D = self.D0 * np.array([math.exp(-3 * Ur), math.exp(-3 * Ur), 1, 1, 1, 1])
        return tau - (self.CRB(nr) + self.CA(nr)) @ nr - D * nr - g, nu_c

    def rhs(self, t, x, cmd):
        eta, nu, act = x[:6], x[6:12], x[12:]
        phi, th, psi = eta[3:6]
        Rm = self.R(phi, th, psi)
        T = np.array(
            [
                [1, math.sin(phi) * math.tan(th), math.cos(phi) * math.tan(th)],
                [0, math.cos(phi), -math.sin(phi)],
                [0, math.sin(phi) / math.cos(th), math.cos(phi) / math.cos(th)],
            ]
        )
        deta = np.concatenate([Rm @ nu[:3], T @ nu[3:]])
        a = act if self.lagged else np.asarray(cmd)
        f, nu_c = self.forces(eta, nu, a)
        # d/dt (R^T v_c) = -S(omega) R^T v_c + R^T v_c'(z) z'
        dnu_c = -S(nu[3:]) @ nu_c[:3]
        if self.profile is not None:
            zs, fs = self.profile
            h = 1e-6
            dfdz = (np.interp(eta[2] + h, zs, fs) - np.interp(eta[2] - h, zs, fs)) / (2 * h)
            dnu_c = dnu_c + Rm.T @ self.vc_ned * dfdz * deta[2]
        dnu = np.concatenate([dnu_c, np.zeros(3)]) + np.linalg.solve(self.M, f)
        dact = (np.asarray(cmd) - act) / np.array([0.1, 0.1, 1.0]) if self.lagged else np.zeros(3)
        return np.concatenate([deta, dnu, dact])

    def simulate(self, x0, segments):
        """segments: [(t_end, cmd)], piecewise-constant commands from t = 0."""
        x, t, out = np.asarray(x0, float), 0.0, []
        for t_end, cmd in segments:
            sol = solve_ivp(self.rhs, (t, t_end), x, method="DOP853", rtol=1e-11, atol=1e-12, args=(cmd,))
            x, t = sol.y[:, -1], t_end
            out.append((t, x.copy()))
        return out


def product_run(overrides, segments, dt=0.01):
    sc = load_scenario("remus100", [("simulation.dt", dt)] + list(overrides))
    t = [0.0] + [s[0] for s in segments]
    u = np.array([s[1] for s in segments] + [segments[-1][1]])
    steps = np.append(np.rint(np.diff(t) / dt), 0).astype(np.int64)
    res = run_openloop(sc, Inputs(t=np.array(t), u=u, steps=steps))
    assert res.completed, res.failure
    return res.trajectory


def step_segments():
    """PythonVehicleSimulator's step test: rudder 5 deg until 100 s, stern planes -5 deg until 50 s, 1525 rpm."""
    return [(50.0, (5 * DEG, -5 * DEG, 1525.0)), (100.0, (5 * DEG, 0.0, 1525.0)), (150.0, (0.0, 0.0, 1525.0))]


def test_step_test_matches_independent_implementation():
    """The product's RK4 (dt = 0.01 s) against DOP853 on the reference equations:
    <= 1e-4 m and 1e-6 rad over the 150 s step test (RK4's error at this step is ~1e-7)."""
    ref = Reference().simulate(np.zeros(15), step_segments())
    traj = product_run([], step_segments())
    for t_end, x in ref:
        row = traj[np.argmin(abs(traj[:, 0] - t_end))]
        assert row[0] == pytest.approx(t_end)
        np.testing.assert_allclose(row[1:4], x[0:3], atol=1e-4)
        np.testing.assert_allclose(row[4:7], x[3:6], atol=1e-6)
        np.testing.assert_allclose(row[7:13], x[6:12], atol=1e-6)
    # the step test turns (rudder) and changes depth (stern planes): not a trivial trajectory
    assert abs(ref[0][1][2]) > 5.0 and abs(ref[1][1][5]) > 2.0


def test_current_lag_and_full_attitude_match_independent_implementation():
    """A 0.5 m/s current at 60 deg, ideal actuators, and a start rolled, pitched and turning."""
    segs = [(20.0, (-3 * DEG, 4 * DEG, 1000.0)), (40.0, (8 * DEG, -2 * DEG, -400.0))]
    x0 = np.zeros(15)
    x0[3:6] = (0.2, -0.15, 0.7)
    x0[6:12] = (1.0, 0.1, -0.05, 0.1, 0.02, 0.05)
    ref = Reference(current=(0.5, math.pi / 3), lagged=False).simulate(x0, segs)
    traj = product_run(
        [
            ("current.speed", 0.5),
            ("current.direction", math.pi / 3),
            ("actuators.dynamics", "ideal"),
            ("initial.eta", [0, 0, 0, -0.15, 0.7]),
            ("initial.nu", [1.0, 0.1, -0.05, 0.02, 0.05]),
            ("initial.roll", [0.2, 0.1]),
        ],
        segs,
    )
    for t_end, x in ref:
        row = traj[np.argmin(abs(traj[:, 0] - t_end))]
        np.testing.assert_allclose(row[1:13], x[:12], atol=1e-5)


def test_passive_neutral_body_drifts_with_the_current():
    """No CG offset (no restoring), no thrust, water-relative velocity 0 at the start, at an arbitrary
    attitude: every hydrodynamic force is 0 and stays 0, so p(t) = p(0) + V_c (cos beta, sin beta, 0) t."""
    V, beta, T = 0.6, 2.3, 60.0
    phi, theta, psi = 0.3, 0.25, -1.1
    nu_c = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix().T @ [V * math.cos(beta), V * math.sin(beta), 0]
    traj = product_run(
        [
            ("current.speed", V),
            ("current.direction", beta),
            ("remus100.r_bg", [0.0, 0.0, 0.0]),
            ("initial.eta", [1.0, 2.0, 3.0, theta, psi]),
            ("initial.nu", list(nu_c[:2]) + [nu_c[2], 0, 0]),
            ("initial.roll", [phi, 0.0]),
            ("actuators.dynamics", "ideal"),
        ],
        [(T, (0.0, 0.0, 0.0))],
    )
    end = traj[-1]
    np.testing.assert_allclose(end[1:4], [1.0 + V * math.cos(beta) * T, 2.0 + V * math.sin(beta) * T, 3.0], atol=1e-9)
    np.testing.assert_allclose(end[4:7], [phi, theta, psi], atol=1e-12)


def test_drift_follows_the_depth_profile():
    """At rest in the water at 7.5 m where the profile is halfway between 1.0 (5 m) and 0.5 (10 m): x = 0.75 V t."""
    V = 0.4
    traj = product_run(
        [
            ("current.speed", V),
            ("current.profile_depths", [5.0, 10.0]),
            ("current.profile_factors", [1.0, 0.5]),
            ("initial.eta", [0, 0, 7.5, 0, 0]),
            ("initial.nu", [0.75 * V, 0, 0, 0, 0]),
            ("actuators.dynamics", "ideal"),
        ],
        [(30.0, (0.0, 0.0, 0.0))],
    )
    np.testing.assert_allclose(traj[-1][1:4], [0.75 * V * 30.0, 0.0, 7.5], atol=1e-9)


def test_depth_profile_in_motion_matches_independent_implementation():
    """A diving, turning run through a sheared current (the nu_c' z' term)."""
    segs = [(30.0, (4 * DEG, 6 * DEG, 1200.0))]
    prof = ([0.0, 5.0, 20.0], [1.0, 0.8, 0.2])
    x0 = np.zeros(15)
    x0[2] = 1.0
    ref = Reference(current=(0.5, 0.4), lagged=False, profile=prof).simulate(x0, segs)
    traj = product_run(
        [
            ("current.speed", 0.5),
            ("current.direction", 0.4),
            ("current.profile_depths", prof[0]),
            ("current.profile_factors", prof[1]),
            ("actuators.dynamics", "ideal"),
            ("initial.eta", [0, 0, 1.0, 0, 0]),
        ],
        segs,
        dt=0.005,
    )
    # the profile's kinks make the RHS non-smooth: RK4 at a fixed step is good to ~1e-6 there
    np.testing.assert_allclose(traj[-1][1:13], ref[-1][1][:12], atol=1e-4)
    assert traj[-1][3] > 5.0  # it dived through the kink at 5 m


def test_top_speed_is_the_published_one():
    """PythonVehicleSimulator's description: 2.5 m/s at 1525 rpm in still water (within 3 %)."""
    traj = product_run([], [(200.0, (0.0, 0.0, 1525.0))])
    assert traj[-1][7] == pytest.approx(2.5, rel=0.03)


def test_gauss_markov_speed_statistics():
    """Stationary std sigma and one-step correlation exp(-mu dt) of the speed deviation (3 sigma of the estimators)."""
    from auv_mujoco.components.current import CurrentParams, CurrentProcess

    p = CurrentParams(speed=1.0, variation="gauss-markov", mu=0.5, sigma=0.1, speed_min=0.0, speed_max=10.0)
    proc = CurrentProcess(p, dt=0.1, seed=3)
    x = []
    for _ in range(200000):
        proc.step()
        x.append(proc.speed - 1.0)
    x = np.array(x)
    assert np.std(x) == pytest.approx(0.1, rel=0.03)
    rho = np.corrcoef(x[:-1], x[1:])[0, 1]
    assert rho == pytest.approx(math.exp(-0.05), abs=0.005)
    proc.reset()
    proc.step()
    first = proc.speed
    proc.reset()
    proc.step()
    assert proc.speed == first  # the same seed gives the same current

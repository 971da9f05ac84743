"""REMUS 100 in 6 DOF: Fossen's model as in PythonVehicleSimulator (PVS).

The reference is ``components/vehicles/remus100.py`` (PVS commit 7e1db8e, 2025-01-15)
with ``lib/gnc.py`` (commit 445c588); every modelling choice and its source
is listed in ``models/remus100/README.md``.  In Fossen's notation
(Handbook 2021, Eq. 8.1 with currents, Section 8.4.2):

    eta' = J(eta) nu                                                (2.53)
    M nu_r' + C(nu_r) nu_r + D(U_r) nu_r + g(eta) = tau + tau_liftdrag + tau_crossflow
    nu' = nu_c' + nu_r'   (nu absolute, nu_r = nu - nu_c)
    delta' = (delta_c - sat(delta)) / T_delta,   n' = (n_c - sat(n)) / T_n

State ``s`` (15): eta = (x, y, z, phi, theta, psi) NED, nu = (u, v, w, p, q,
r) body, then the actual (delta_r, delta_s, n) (rad, rad, rpm).  Commands
``cmd`` = (delta_r_c, delta_s_c, n_c).

Every function below the parameter block is plain scalar/small-array code
compiled by numba (:mod:`auv_mujoco.core.jit`); the model's constants travel as
one float array ``c`` (indices ``K_*``) and three 6x6 matrices, so a new
scenario never recompiles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...base.errors import ScenarioError
from ...base.limits import CROSSFLOW_STRIPS
from ...base.params import param
from ...core.jit import compiled


@dataclass(frozen=True)
class Remus100Params:
    """The vehicle's physical constants; every default is PVS's value."""

    rho: float = param(1026.0, gt=0, doc="water density (kg/m^3); PVS")
    g: float = param(9.81, gt=0, doc="gravity (m/s^2); PVS")
    length: float = param(1.6, gt=0, doc="hull length L (m); PVS, REMUS 100")
    diameter: float = param(0.19, gt=0, doc="hull diameter (m); PVS, REMUS 100")
    r_bg: tuple = param([0.0, 0.0, 0.02], kind="floats", length=3, doc="CG relative to the CO (m); PVS: 2 cm below")
    r_bb: tuple = param([0.0, 0.0, 0.0], kind="floats", length=3, doc="CB relative to the CO (m); PVS: at the CO")
    buoyancy_ratio: float = param(1.0, gt=0, doc="B / W; PVS: 1 (neutrally buoyant)")
    hull_cd: float = param(
        0.42, gt=0, doc="axial drag coefficient on the frontal area pi b^2; PVS after Allen et al. 2000"
    )
    wetted_fraction: float = param(0.7, gt=0, le=1, doc="S = fraction * L * D, the lift/drag reference area; PVS: 0.7")
    roll_added_ratio: float = param(0.3, ge=0, doc="A44 = ratio * I_x; PVS: 0.3")
    fin_area: float = param(0.00665, gt=0, doc="area of one fin (m^2); rudder and stern planes are two fins each; PVS")
    rudder_cl: float = param(0.5, gt=0, doc="rudder lift coefficient CL_delta_r; PVS")
    stern_cl: float = param(0.7, gt=0, doc="stern-plane lift coefficient CL_delta_s; PVS")
    t_surge: float = param(20.0, gt=0, doc="low-speed damping time constant in surge (s); PVS")
    t_sway: float = param(20.0, gt=0, doc="low-speed damping time constant in sway and heave (s); PVS")
    zeta_roll: float = param(0.3, ge=0, doc="relative damping ratio in roll; PVS")
    zeta_pitch: float = param(0.8, ge=0, doc="relative damping ratio in pitch; PVS")
    t_yaw: float = param(1.0, gt=0, doc="damping time constant in yaw (s); PVS")
    damping_fade: float = param(3.0, ge=0, doc="surge and sway linear damping times exp(-fade U_r); PVS: 3 s/m")
    propeller_diameter: float = param(0.14, gt=0, doc="propeller diameter (m); PVS: 5.5 in")
    thrust_deduction: float = param(0.1, ge=0, lt=1, doc="thrust deduction t; PVS")
    wake_factor: float = param(0.944, gt=0, doc="V_a = factor * U; PVS after Allen et al. 2000")
    ja_max: float = param(0.6632, gt=0, doc="advance number at 2.5 m/s and 1525 rpm; PVS")
    kt: tuple = param([0.4566, 0.1798], kind="floats", length=2, doc="[K_T(0), K_T(Ja_max)], Wageningen B3-71.8; PVS")
    kq: tuple = param([0.0700, 0.0312], kind="floats", length=2, doc="[K_Q(0), K_Q(Ja_max)], Wageningen B3-71.8; PVS")
    roll_moment_scale: float = param(
        0.1, ge=0, doc="propeller roll moment K_prop times this; PVS: 1/10 to match experiments"
    )
    advance_speed: str = param(
        "ground",
        kind="str",
        choices=("ground", "water"),
        doc="U in V_a = 0.944 U: PVS uses the ground speed |nu_1| ('ground'); "
        "'water' uses |nu_r1| (the physically expected reading)",
    )
    crossflow_strips: int = param(
        20, kind="int", ge=1, doc="dx = L / strips; PVS sums strips + 1 points from -L/2 to L/2"
    )


# -- constants array layout -------------------------------------------------
(
    K_RHO,
    K_L,
    K_DIAM,
    K_S,
    K_CD0,
    K_W,
    K_B,
    K_XG,
    K_YG,
    K_ZG,
    K_XB,
    K_YB,
    K_ZB,
    K_D1,
    K_D2,
    K_D3,
    K_D4,
    K_D5,
    K_D6,
    K_FADE,
    K_AR,
    K_CLR,
    K_XR,
    K_AS,
    K_CLS,
    K_XS,
    K_DPROP,
    K_TPROP,
    K_WAKE,
    K_JAMAX,
    K_KT0,
    K_KTMAX,
    K_KQ0,
    K_KQMAX,
    K_ROLLSCALE,
    K_CD2D,
    K_NSTRIPS,
    K_DMAX_R,
    K_DMAX_S,
    K_NMAX,
    K_TDELTA,
    K_TN,
    K_WATER_ADVANCE,
    K_SIZE,
) = range(44)

# Hoerner's 2-D cross-flow drag coefficient against B / (2T) (gnc.Hoerner's digitised curve)
HOERNER_B2T = (
    0.0109,
    0.1766,
    0.3530,
    0.4519,
    0.4728,
    0.4929,
    0.4933,
    0.5585,
    0.6464,
    0.8336,
    0.9880,
    1.3081,
    1.6392,
    1.8600,
    2.3129,
    2.6000,
    3.0088,
    3.4508,
    3.7379,
    4.0031,
)
HOERNER_CD = (
    1.9661,
    1.9657,
    1.8976,
    1.7872,
    1.5837,
    1.2786,
    1.2108,
    1.0836,
    0.9986,
    0.8796,
    0.8284,
    0.7599,
    0.6914,
    0.6571,
    0.6307,
    0.5962,
    0.5868,
    0.5859,
    0.5599,
    0.5593,
)


def skew(a):
    """S(a), a x b = S(a) b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def lamb_k_factors(a, b):
    """Lamb's k-factors (k1, k2, k') of a prolate spheroid with semi-axes a > b (Fossen 2021, 8.4.2)."""
    e = math.sqrt(1.0 - (b / a) ** 2)
    log = math.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e * e) / e**3 * (0.5 * log - e)
    beta0 = 1.0 / e**2 - (1.0 - e * e) / (2.0 * e**3) * log
    k1 = alpha0 / (2.0 - alpha0)
    k2 = beta0 / (2.0 - beta0)
    k_prime = e**4 * (beta0 - alpha0) / ((2.0 - e * e) * (2.0 * e * e - (2.0 - e * e) * (beta0 - alpha0)))
    return k1, k2, k_prime


@dataclass(frozen=True)
class Remus100Model:
    """Derived matrices and the packed constants of one parameter set."""

    MRB: np.ndarray  # rigid-body mass about the CO
    MA: np.ndarray  # added mass (diagonal)
    M: np.ndarray
    Minv: np.ndarray
    c: np.ndarray  # K_* constants
    mass: float
    inertia_cg: tuple  # (I_x, I_y, I_z) at the CG

    @property
    def mats(self):
        """(M_RB, M_A, M^-1) stacked, as :func:`remus_advance` takes them."""
        return np.stack([self.MRB, self.MA, self.Minv])


def build_model(p: Remus100Params, actuators) -> Remus100Model:
    """M_RB, M_A, D and the force constants of PVS's remus100.__init__, from ``p``.

    ``actuators`` supplies the fin and rpm limits and time constants
    (:class:`auv_mujoco.schema.scenario.ActuatorParams`); a time constant of 0
    makes that actuator ideal (``actuators.dynamics = "ideal"``).
    """
    a, b = 0.5 * p.length, 0.5 * p.diameter
    S = p.wetted_fraction * p.length * p.diameter
    mass = 4.0 / 3.0 * math.pi * p.rho * a * b * b  # a spheroid of sea water
    ix = 2.0 / 5.0 * mass * b * b
    iy = 1.0 / 5.0 * mass * (a * a + b * b)
    H = np.eye(6)
    H[:3, 3:] = skew(p.r_bg).T
    MRB = H.T @ np.diag([mass, mass, mass, ix, iy, iy]) @ H
    k1, k2, kp = lamb_k_factors(a, b)
    MA = np.diag([mass * k1, mass * k2, mass * k2, p.roll_added_ratio * ix, kp * iy, kp * iy])
    M = MRB + MA
    W = mass * p.g
    B = p.buoyancy_ratio * W
    bg = p.r_bg[2] - p.r_bb[2]
    w_roll = math.sqrt(max(W * bg, 0.0) / M[3, 3])
    w_pitch = math.sqrt(max(W * bg, 0.0) / M[4, 4])
    c = np.zeros(K_SIZE)
    c[K_RHO], c[K_L], c[K_DIAM], c[K_S] = p.rho, p.length, p.diameter, S
    c[K_CD0] = p.hull_cd * math.pi * b * b / S
    c[K_W], c[K_B] = W, B
    c[K_XG], c[K_YG], c[K_ZG] = p.r_bg
    c[K_XB], c[K_YB], c[K_ZB] = p.r_bb
    c[K_D1], c[K_D2], c[K_D3] = M[0, 0] / p.t_surge, M[1, 1] / p.t_sway, M[2, 2] / p.t_sway
    c[K_D4] = M[3, 3] * 2.0 * p.zeta_roll * w_roll
    c[K_D5] = M[4, 4] * 2.0 * p.zeta_pitch * w_pitch
    c[K_D6] = M[5, 5] / p.t_yaw
    c[K_FADE] = p.damping_fade
    c[K_AR], c[K_CLR], c[K_XR] = 2.0 * p.fin_area, p.rudder_cl, -a
    c[K_AS], c[K_CLS], c[K_XS] = 2.0 * p.fin_area, p.stern_cl, -a
    c[K_DPROP], c[K_TPROP], c[K_WAKE], c[K_JAMAX] = p.propeller_diameter, p.thrust_deduction, p.wake_factor, p.ja_max
    c[K_KT0], c[K_KTMAX] = p.kt
    c[K_KQ0], c[K_KQMAX] = p.kq
    c[K_ROLLSCALE] = p.roll_moment_scale
    c[K_CD2D] = float(np.interp(p.diameter / (2.0 * p.diameter), HOERNER_B2T, HOERNER_CD))
    c[K_NSTRIPS] = p.crossflow_strips
    c[K_DMAX_R], c[K_DMAX_S], c[K_NMAX] = actuators.fin_limit, actuators.fin_limit, actuators.rpm_limit
    lagged = actuators.dynamics == "lagged"
    c[K_TDELTA] = actuators.fin_time_constant if lagged else 0.0
    c[K_TN] = actuators.rpm_time_constant if lagged else 0.0
    c[K_WATER_ADVANCE] = 1.0 if p.advance_speed == "water" else 0.0
    MRB = 0.5 * (MRB + MRB.T)  # exactly symmetric, as gnc.m2c makes it
    return Remus100Model(MRB=MRB, MA=MA, M=M, Minv=np.linalg.inv(M), c=c, mass=mass, inertia_cg=(ix, iy, iy))


def check_params(p: Remus100Params, prefix="remus100"):
    # work per right-hand side grows with the strips: a named limit (auv_mujoco.base.limits), not a param range
    CROSSFLOW_STRIPS.check(p.crossflow_strips, f"{prefix}.crossflow_strips", p.crossflow_strips, "strips")
    if not p.length > p.diameter:
        raise ScenarioError(
            f"{prefix}.diameter", p.diameter, f"less than remus100.length = {p.length} (prolate spheroid)"
        )
    if p.r_bg[2] - p.r_bb[2] < 0:
        raise ScenarioError(
            f"{prefix}.r_bg", list(p.r_bg), "the CG at or below the CB (z_g >= z_b): roll and pitch stable"
        )


# -- per-sample functions (compiled) ------------------------------------------


@compiled
def saturate(x, limit):
    """x clipped to [-limit, limit]."""
    return limit if x > limit else (-limit if x < -limit else x)


@compiled
def rotation_zyx(phi, theta, psi):
    """R(Theta) of the zyx convention (Fossen 2021, Eq. 2.18): body to NED."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st
    R[1, 0], R[1, 1], R[1, 2] = sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf
    R[2, 0], R[2, 1], R[2, 2] = -st, ct * sf, ct * cf
    return R


@compiled
def current_factor(z, prof_z, prof_f):
    """(f(z), f'(z)) of the depth profile: piecewise linear, constant beyond its ends, 1 if empty."""
    n = prof_z.shape[0]
    if n == 0:
        return 1.0, 0.0
    if z <= prof_z[0]:
        return prof_f[0], 0.0
    for i in range(1, n):
        if z <= prof_z[i]:
            slope = (prof_f[i] - prof_f[i - 1]) / (prof_z[i] - prof_z[i - 1])
            return prof_f[i - 1] + slope * (z - prof_z[i - 1]), slope
    return prof_f[n - 1], 0.0


@compiled
def _put_minus_skew(C, r0, c0, v0, v1, v2):
    """C[r0:r0+3, c0:c0+3] = -S(v)."""
    C[r0 + 0, c0 + 1] = v2
    C[r0 + 0, c0 + 2] = -v1
    C[r0 + 1, c0 + 0] = -v2
    C[r0 + 1, c0 + 2] = v0
    C[r0 + 2, c0 + 0] = v1
    C[r0 + 2, c0 + 1] = -v0


@compiled
def coriolis_from_mass(M, nu):
    """C(nu) of a symmetric M by Kirchhoff's equations, Fossen 2021 Eq. 3.46
    (gnc.m2c, 6-DOF branch; :func:`build_model` symmetrises M_RB and M_A)."""
    a = np.zeros(6)  # (M nu): a = first three entries, b = last three
    for i in range(6):
        for j in range(6):
            a[i] += M[i, j] * nu[j]
    C = np.zeros((6, 6))
    # C = [[0, -S(a)], [-S(a), -S(b)]]
    _put_minus_skew(C, 0, 3, a[0], a[1], a[2])
    _put_minus_skew(C, 3, 0, a[0], a[1], a[2])
    _put_minus_skew(C, 3, 3, a[3], a[4], a[5])
    return C


@compiled
def hull_lift_drag(c, alpha, U_r):
    """(X, Z) of the hull as a wing of span D and area S at angle of attack alpha
    (gnc.forceLiftDrag, Beard and McLain 2012, linear lift, Oswald e = 0.7)."""
    b, S, cd0 = c[K_DIAM], c[K_S], c[K_CD0]
    aspect = b * b / S
    cl_alpha = math.pi * aspect / (1.0 + math.sqrt(1.0 + (0.5 * aspect) ** 2))
    CL = cl_alpha * alpha
    CD = cd0 + CL * CL / (math.pi * 0.7 * aspect)
    q_S = 0.5 * c[K_RHO] * U_r * U_r * S
    F_drag, F_lift = q_S * CD, q_S * CL
    ca, sa = math.cos(alpha), math.sin(alpha)
    return -ca * F_drag + sa * F_lift, -sa * F_drag - ca * F_lift


@compiled
def hull_cross_flow(c, v_r, r):
    """(Y, N) of Hoerner cross-flow drag by strip theory (gnc.crossFlowDrag):
    strips + 1 points x = -L/2 ... L/2, dx = L / strips, B = T = D."""
    L, T = c[K_L], c[K_DIAM]
    n = int(c[K_NSTRIPS])
    dx = L / n
    k = 0.5 * c[K_RHO] * T * c[K_CD2D] * dx
    Y = 0.0
    N = 0.0
    for i in range(n + 1):
        x = -0.5 * L + i * dx
        v = v_r + x * r
        Ucf = abs(v) * v
        Y -= k * Ucf
        N -= k * x * Ucf
    return Y, N


@compiled
def restoring(c, phi, theta):
    """g(eta) about the CO for weight W at r_bg and buoyancy B at r_bb (gnc.gvect, Fossen 2021 Eq. 4.6)."""
    W, B = c[K_W], c[K_B]
    sth, cth = math.sin(theta), math.cos(theta)
    sph, cph = math.sin(phi), math.cos(phi)
    mx = c[K_XG] * W - c[K_XB] * B
    my = c[K_YG] * W - c[K_YB] * B
    mz = c[K_ZG] * W - c[K_ZB] * B
    g = np.empty(6)
    g[0] = (W - B) * sth
    g[1] = -(W - B) * cth * sph
    g[2] = -(W - B) * cth * cph
    g[3] = -my * cth * cph + mz * cth * sph
    g[4] = mz * sth + mx * cth * cph
    g[5] = -mx * cth * sph - my * sth
    return g


@compiled
def propeller(c, n_rpm, U):
    """(X_prop, K_prop): thrust and torque with K_T, K_Q linear in the advance
    number J_a = V_a / (n D), V_a = 0.944 U (PVS after Allen et al. 2000);
    reverse rotation uses K_T(0), K_Q(0) only."""
    D = c[K_DPROP]
    n = n_rpm / 60.0
    rho = c[K_RHO]
    if n > 0.0:
        Va = c[K_WAKE] * U
        kt_slope = (c[K_KTMAX] - c[K_KT0]) / c[K_JAMAX]
        kq_slope = (c[K_KQMAX] - c[K_KQ0]) / c[K_JAMAX]
        X = rho * D**4 * (c[K_KT0] * abs(n) * n + kt_slope * (Va / D) * abs(n))
        K = rho * D**5 * (c[K_KQ0] * abs(n) * n + kq_slope * (Va / D) * abs(n))
    else:
        X = rho * D**4 * c[K_KT0] * abs(n) * n
        K = rho * D**5 * c[K_KQ0] * abs(n) * n
    return X, K


@compiled
def fin_forces(c, delta_r, delta_s, U_rh, U_rv):
    """(X_r, X_s, Y_r, Z_s): rudder and stern-plane lift -1/2 rho U^2 A CL delta
    on the horizontal / vertical relative speed, and drag with delta^2 (PVS)."""
    qr = 0.5 * c[K_RHO] * U_rh * U_rh * c[K_AR] * c[K_CLR]
    qs = 0.5 * c[K_RHO] * U_rv * U_rv * c[K_AS] * c[K_CLS]
    return -qr * delta_r * delta_r, -qs * delta_s * delta_s, -qr * delta_r, -qs * delta_s


@compiled
def control_forces(c, delta_r, delta_s, n, U, U_rh, U_rv):
    """tau (6) of the propeller and the fins (PVS's generalised force vector)."""
    X_prop, K_prop = propeller(c, n, U)
    X_r, X_s, Y_r, Z_s = fin_forces(c, delta_r, delta_s, U_rh, U_rv)
    tau = np.empty(6)
    tau[0] = (1.0 - c[K_TPROP]) * X_prop + X_r + X_s
    tau[1] = Y_r
    tau[2] = Z_s
    tau[3] = c[K_ROLLSCALE] * K_prop
    tau[4] = -c[K_XS] * Z_s
    tau[5] = c[K_XR] * Y_r
    return tau


@compiled
def actuator_values(c, s, cmd):
    """The deflections and rpm acting now: the state, saturated (PVS), or the
    saturated command itself when the actuator is ideal (time constant 0)."""
    if c[K_TDELTA] > 0.0:
        d_r, d_s = s[12], s[13]
    else:
        d_r, d_s = cmd[0], cmd[1]
    n = s[14] if c[K_TN] > 0.0 else cmd[2]
    return saturate(d_r, c[K_DMAX_R]), saturate(d_s, c[K_DMAX_S]), saturate(n, c[K_NMAX])


@compiled
def body_forces(s, cmd, c, MA, cur, prof_z, prof_f):
    """(F, nu_r, nu_c', s_z) at state s: F = tau + tau_liftdrag + tau_crossflow - C_A(nu_r) nu_r
    - D(U_r) nu_r - g(eta), everything on the right of M nu_r' except the rigid body's own
    C_RB(nu_r) nu_r; nu_c' = nu_c x omega + s_z the current's rate in the body frame, s_z =
    R^T v_c'(z) z' its depth-profile part."""
    phi, theta, psi = s[3], s[4], s[5]
    nu = s[6:12]
    R = rotation_zyx(phi, theta, psi)
    zdot = R[2, 0] * nu[0] + R[2, 1] * nu[1] + R[2, 2] * nu[2]
    p, q, r = nu[3], nu[4], nu[5]
    # current in the body frame by the full attitude, nu_c = R^T v_c(z)
    f, df = current_factor(s[2], prof_z, prof_f)
    nu_c = np.zeros(6)
    s_z = np.zeros(6)
    for i in range(3):
        body = R[0, i] * cur[0] + R[1, i] * cur[1] + R[2, i] * cur[2]
        nu_c[i] = f * body
        s_z[i] = df * zdot * body
    dnu_c = s_z.copy()
    dnu_c[0] += nu_c[1] * r - nu_c[2] * q
    dnu_c[1] += nu_c[2] * p - nu_c[0] * r
    dnu_c[2] += nu_c[0] * q - nu_c[1] * p
    nu_r = nu - nu_c
    u_r, v_r, w_r = nu_r[0], nu_r[1], nu_r[2]
    U_r = math.sqrt(u_r * u_r + v_r * v_r + w_r * w_r)
    if c[K_WATER_ADVANCE] > 0.0:
        U = U_r
    else:
        U = math.sqrt(nu[0] * nu[0] + nu[1] * nu[1] + nu[2] * nu[2])
    alpha = math.atan2(w_r, u_r)
    # C_A on the relative velocity, its Munk and pitch/yaw coupling entries zeroed (PVS)
    CA = coriolis_from_mass(MA, nu_r)
    for i, j in ((4, 0), (0, 4), (4, 2), (2, 4), (5, 0), (0, 5), (5, 1), (1, 5)):
        CA[i, j] = 0.0
    fade = math.exp(-c[K_FADE] * U_r)
    D = (c[K_D1] * fade, c[K_D2] * fade, c[K_D3], c[K_D4], c[K_D5], c[K_D6])
    d_r, d_s, n = actuator_values(c, s, cmd)
    U_rh = math.sqrt(u_r * u_r + v_r * v_r)
    U_rv = math.sqrt(u_r * u_r + w_r * w_r)
    F = control_forces(c, d_r, d_s, n, U, U_rh, U_rv)
    X_ld, Z_ld = hull_lift_drag(c, alpha, U_r)
    Y_cf, N_cf = hull_cross_flow(c, v_r, nu_r[5])
    g = restoring(c, phi, theta)
    F[0] += X_ld
    F[2] += Z_ld
    F[1] += Y_cf
    F[5] += N_cf
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += CA[i, j] * nu_r[j]
        F[i] -= acc + D[i] * nu_r[i] + g[i]
    return F, nu_r, dnu_c, s_z


@compiled
def remus_rhs(s, cmd, c, MRB, MA, Minv, cur, prof_z, prof_f):
    """s' (15) of the 6-DOF model with actuator dynamics in the NED current
    ``cur`` (m/s, north, east, down at profile factor 1):
    nu' = nu_c' + M^-1 (F - C_RB(nu_r) nu_r) (:func:`body_forces` for F)."""
    phi, theta = s[3], s[4]
    nu = s[6:12]
    R = rotation_zyx(phi, theta, s[5])
    ds = np.zeros(15)
    # eta' = J(eta) nu (Fossen 2021, Eq. 2.53)
    for i in range(3):
        ds[i] = R[i, 0] * nu[0] + R[i, 1] * nu[1] + R[i, 2] * nu[2]
    p, q, r = nu[3], nu[4], nu[5]
    cf, sf = math.cos(phi), math.sin(phi)
    ct, tt = math.cos(theta), math.tan(theta)
    ds[3] = p + sf * tt * q + cf * tt * r
    ds[4] = cf * q - sf * r
    ds[5] = (sf * q + cf * r) / ct
    F, nu_r, dnu_c, _ = body_forces(s, cmd, c, MA, cur, prof_z, prof_f)
    CRB = coriolis_from_mass(MRB, nu_r)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += CRB[i, j] * nu_r[j]
        F[i] -= acc
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += Minv[i, j] * F[j]
        ds[6 + i] = dnu_c[i] + acc
    # first-order actuators acting on the saturated state (PVS)
    d_r, d_s, n = actuator_values(c, s, cmd)
    if c[K_TDELTA] > 0.0:
        ds[12] = (cmd[0] - d_r) / c[K_TDELTA]
        ds[13] = (cmd[1] - d_s) / c[K_TDELTA]
    if c[K_TN] > 0.0:
        ds[14] = (cmd[2] - n) / c[K_TN]
    return ds


@compiled
def remus_advance(s, cmd, h, substeps, c, mats, cur, profile):
    """Advance ``s`` in place by ``substeps`` classical RK4 steps of length h
    with ``cmd`` held.  ``mats`` = (M_RB, M_A, M^-1) stacked, ``profile`` =
    (depths, factors) of the current.  The actuator states are kept within
    their limits (PVS saturates the state); an ideal actuator's state is its
    saturated command."""
    MRB, MA, Minv = mats[0], mats[1], mats[2]
    prof_z, prof_f = profile[0], profile[1]
    x = s.copy()
    for _ in range(substeps):
        k1 = remus_rhs(x, cmd, c, MRB, MA, Minv, cur, prof_z, prof_f)
        k2 = remus_rhs(x + 0.5 * h * k1, cmd, c, MRB, MA, Minv, cur, prof_z, prof_f)
        k3 = remus_rhs(x + 0.5 * h * k2, cmd, c, MRB, MA, Minv, cur, prof_z, prof_f)
        k4 = remus_rhs(x + h * k3, cmd, c, MRB, MA, Minv, cur, prof_z, prof_f)
        x = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        x[12] = saturate(x[12], c[K_DMAX_R])
        x[13] = saturate(x[13], c[K_DMAX_S])
        x[14] = saturate(x[14], c[K_NMAX])
    if c[K_TDELTA] <= 0.0:
        x[12] = saturate(cmd[0], c[K_DMAX_R])
        x[13] = saturate(cmd[1], c[K_DMAX_S])
    if c[K_TN] <= 0.0:
        x[14] = saturate(cmd[2], c[K_NMAX])
    s[:] = x


@compiled
def allocate(c, tau_u, tau_q, tau_r, u, v, w, U_floor):
    """(delta_r, delta_s, n, sat_u, sat_q, sat_r, X, M, N): the controller's surge force and
    pitch and yaw moments mapped to rudder, stern planes and propeller by inverting
    :func:`fin_forces` and :func:`propeller` at the measured velocity (u, v, w), and what the
    saturated commands deliver (X, M, N) at that velocity.

    The fins' force is 1/2 rho U^2 A CL delta: their effectiveness fades with the square of the
    speed, and at low speed the angle they need passes the limit (``sat_q``, ``sat_r``: the
    judgment mechanism's saturation).  U_floor (m/s) keeps the inversion finite at rest.  The
    surge force is the propeller's (1 - t) X_prop plus the fins' drag at the chosen angles;
    X_prop(n) is solved for n (a quadratic in n for forward thrust, K_T(0) for reverse)."""
    a_r, a_s = -c[K_XR], -c[K_XS]
    U_rh = math.sqrt(u * u + v * v)
    U_rv = math.sqrt(u * u + w * w)
    qr = 0.5 * c[K_RHO] * max(U_rh, U_floor) ** 2 * c[K_AR] * c[K_CLR]
    qs = 0.5 * c[K_RHO] * max(U_rv, U_floor) ** 2 * c[K_AS] * c[K_CLS]
    # N = x_r Y_r = a qr delta_r;  M = -x_s Z_s = -a qs delta_s
    d_r_want = tau_r / (a_r * qr)
    d_s_want = -tau_q / (a_s * qs)
    d_r = saturate(d_r_want, c[K_DMAX_R])
    d_s = saturate(d_s_want, c[K_DMAX_S])
    X_r, X_s, Y_r, Z_s = fin_forces(c, d_r, d_s, U_rh, U_rv)
    X_prop = (tau_u - X_r - X_s) / (1.0 - c[K_TPROP])
    D = c[K_DPROP]
    rho_d4 = c[K_RHO] * D**4
    U = math.sqrt(u * u + v * v + w * w)
    if X_prop > 0.0:
        kt_slope = (c[K_KTMAX] - c[K_KT0]) / c[K_JAMAX]
        b = kt_slope * c[K_WAKE] * U / D  # K_T0 n^2 + b n = X / (rho D^4)
        n_rps = (-b + math.sqrt(b * b + 4.0 * c[K_KT0] * X_prop / rho_d4)) / (2.0 * c[K_KT0])
    else:
        n_rps = -math.sqrt(-X_prop / (rho_d4 * c[K_KT0]))
    n_want = 60.0 * n_rps
    n = saturate(n_want, c[K_NMAX])
    X_p, _ = propeller(c, n, U)
    X = (1.0 - c[K_TPROP]) * X_p + X_r + X_s
    return (d_r, d_s, n, n != n_want, d_s != d_s_want, d_r != d_r_want, X, -c[K_XS] * Z_s, c[K_XR] * Y_r)

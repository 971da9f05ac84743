"""The MuJoCo plant compiled: hydrodynamics as a numba ``cfunc`` that MuJoCo calls
at every RK4 stage, and ``mj_step`` called from the compiled closed loop.

The physics is that of ``mujoco_plant.Hydrodynamics`` (exact added mass
J^T A J added to the stage's mass matrix and re-factorised, Kirchhoff's
velocity terms, damping, restoring and omega(t) as generalised forces); the
blocks below are its compiled form, on the arrays MuJoCo keeps in ``mjData``:

* :func:`set_period` -- the added mass, damping and restoring of one
  sampling period (Eq. (8) with that period's Delta) into a parameter
  vector ``hp``;
* :func:`add_added_mass` -- J^T A J into ``data.M``;
* :func:`hydrodynamic_forces` -- ``data.qfrc_applied``.

MuJoCo hands a control callback only ``(model, data)``.  The compiled
callback (:func:`compiled_callback`, one per process, compiled at first use:
the address of its address table is a constant of the machine code, so it
is not cached on disk) finds the arrays of the ``mjData`` it drives in a
table of addresses (:data:`ACTIVE`) that :meth:`Stepper.activate` fills; a
call for another ``mjData`` does nothing.  ``mjData.time`` is a field of the
struct, at an offset found once by :func:`time_offset`.

:func:`advance` is the plant block of the compiled closed loop
(``auv_mujoco.engine.kernel.run_mujoco_chunk``): it writes the held torques into
``data.ctrl``, sets the period's parameters and calls ``mj_step`` (a ctypes
function of MuJoCo's library, passed in as an argument so that the caller
can be cached) ``substeps`` times.
"""

from __future__ import annotations

import ctypes
import glob
import math
import os
from typing import NamedTuple

import numpy as np
from llvmlite import ir  # type: ignore[import-untyped]
from numba import carray, cfunc, types
from numba.extending import intrinsic

from ...core.disturbance import disturbance
from ...core.jit import compiled
from ...core.vehicle import effective_parameters

# hp: the per-period parameter vector
A12, A13, A23, A2, A4, A5, A6, D1, D2, D3, D5, D6, G, DIST_MODEL, DIST_SCALE, DIST_PHASE = range(16)
HP_WIDTH = 16
# the address table of the mjData being stepped (int64)
DATA, QPOS, QVEL, MASS, QFRC, TIME, PARAMS = range(7)
ADDRESS_WIDTH = 8


@intrinsic
def address_as_pointer(typingctx, address):
    """An int64 address as a float64 pointer (for ``numba.carray``)."""
    sig = types.CPointer(types.float64)(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.DoubleType().as_pointer())

    return sig, codegen


@intrinsic
def pointer_as_address(typingctx, pointer):
    """A void pointer as an int64 address."""
    sig = types.int64(types.voidptr)

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], ir.IntType(64))

    return sig, codegen


@compiled
def doubles_at(address, n):
    return carray(address_as_pointer(address), n)


@compiled
def set_period(hp, m_nominal, d_nominal, restoring, m44, rigid, delta):
    """The period's added mass A = m (1 + Dm) - M_RB (m44 - I_xx in roll), damping and G, Eq. (8)."""
    m, d, g = effective_parameters(m_nominal, d_nominal, restoring, delta)
    a1, a2, a3 = m[0] - rigid[0], m[1] - rigid[1], m[2] - rigid[2]
    hp[A12], hp[A13], hp[A23], hp[A2] = a1 - a2, a1 - a3, a2 - a3, a2
    hp[A4], hp[A5], hp[A6] = m44 - rigid[3], m[3] - rigid[4], m[4] - rigid[5]
    hp[D1], hp[D2], hp[D3], hp[D5], hp[D6] = d[0], d[1], d[2], d[3], d[4]
    hp[G] = g


@compiled
def add_added_mass(hp, qpos, M):
    """J^T A J into the stage's mass matrix (dense lower triangle, row-major).

    R diag(a1, a2, a3) R^T = a2 I + (a1 - a2) e_u e_u^T + (a3 - a2) e_w e_w^T for
    the slides, diag(a4 sin^2 + a6 cos^2, a5) for (psi, theta); J is block diagonal.
    """
    psi, th = qpos[3], qpos[4]
    cp, sp, ct, st = math.cos(psi), math.sin(psi), math.cos(th), math.sin(th)
    eu0, eu1 = cp * ct, sp * ct
    ew0, ew1 = cp * st, sp * st
    a12, a32, a2 = hp[A12], -hp[A23], hp[A2]
    ku0, ku1, ku2 = a12 * eu0, a12 * eu1, -a12 * st
    kw0, kw1, kw2 = a32 * ew0, a32 * ew1, a32 * ct
    M[0] += a2 + ku0 * eu0 + kw0 * ew0
    M[1] += ku1 * eu0 + kw1 * ew0
    M[2] += a2 + ku1 * eu1 + kw1 * ew1
    M[3] += ku2 * eu0 + kw2 * ew0
    M[4] += ku2 * eu1 + kw2 * ew1
    M[5] += a2 - ku2 * st + kw2 * ct
    M[9] += hp[A4] * st * st + hp[A6] * ct * ct
    M[14] += hp[A5]


@compiled
def hydrodynamic_forces(hp, qpos, qvel, t, qfrc):
    """J^T of the body wrench: omega(t), damping and restoring minus the added
    mass's A J'q' + C_A(nu) nu (Fossen 2021, Eq. 6.43), which for diagonal A
    leaves only differences of the a_j in the force lines."""
    psi, th = qpos[3], qpos[4]
    xd, yd, zd, psid, thd = qvel[0], qvel[1], qvel[2], qvel[3], qvel[4]
    cp, sp, ct, st = math.cos(psi), math.sin(psi), math.cos(th), math.sin(th)
    # body-frame velocities; R's columns e_u = (cp ct, sp ct, -st), e_v = (-sp, cp, 0), e_w = (cp st, sp st, ct)
    eu0, eu1 = cp * ct, sp * ct
    ew0, ew1 = cp * st, sp * st
    u = eu0 * xd + eu1 * yd - st * zd
    v = -sp * xd + cp * yd
    w = ew0 * xd + ew1 * yd + ct * zd
    p = -st * psid
    r = ct * psid
    q = thd
    a12, a13, a23, a4, a5, a6 = hp[A12], hp[A13], hp[A23], hp[A4], hp[A5], hp[A6]
    wu, wv, ww, wq, wr = disturbance(int(hp[DIST_MODEL]), t, hp[DIST_SCALE], hp[DIST_PHASE])
    fx = wu - hp[D1] * u - a12 * v * r + a13 * w * q
    fy = wv - hp[D2] * v - a23 * w * p - a12 * u * r
    fz = ww - hp[D3] * w + a13 * u * q - a23 * v * p
    rate = thd * psid
    mk = a4 * ct * rate - (a6 - a5) * q * r + a23 * v * w
    mm = wq - hp[D5] * q - hp[G] * st - (a4 - a6) * r * p - a13 * w * u
    mn = wr - hp[D6] * r + a6 * st * rate - (a5 - a4) * p * q + a12 * u * v
    # generalized forces J^T (wrench): slides take R f, yaw -s K + c N, pitch M
    qfrc[0] = eu0 * fx - sp * fy + ew0 * fz
    qfrc[1] = eu1 * fx + cp * fy + ew1 * fz
    qfrc[2] = -st * fx + ct * fz
    qfrc[3] = -st * mk + ct * mn
    qfrc[4] = mm


@compiled
def eta_nu(qpos, qvel):
    """(eta, nu) in the paper's order as one 10-tuple, from qpos = (x, y, z, psi, theta) and its rate."""
    x, y, z, psi, th = qpos[0], qpos[1], qpos[2], qpos[3], qpos[4]
    xd, yd, zd, psid, thd = qvel[0], qvel[1], qvel[2], qvel[3], qvel[4]
    cp, sp, ct, st = math.cos(psi), math.sin(psi), math.cos(th), math.sin(th)
    a = cp * xd + sp * yd
    return (x, y, z, th, psi, ct * a - st * zd, -sp * xd + cp * yd, st * a + ct * zd, thd, psid * ct)


class MujocoKernel(NamedTuple):
    """What the compiled MuJoCo plant reads: the model's constants and the mjData's addresses."""

    m: tuple
    d: tuple
    restoring: float
    m44: float
    rigid: tuple  # rigid-body share of (m11, m22, m33, m44, m55, m66)
    dt: float
    substeps: int
    model_address: int
    data_address: int
    qpos: int
    qvel: int
    ctrl: int
    time: int  # address of mjData.time
    warnings: int  # address of the first mjWarningStat (lastinfo, number) pair
    n_warnings: int


@compiled
def advance(mk, mj_step, hp, k, tau, delta):
    """Sample k to k + 1 on MuJoCo: ctrl = tau (ZOH), the period's parameters from
    ``delta``, ``substeps`` calls of mj_step.  Returns (state, warned)."""
    set_period(hp, mk.m, mk.d, mk.restoring, mk.m44, mk.rigid, delta)
    ctrl = doubles_at(mk.ctrl, 3)
    ctrl[0], ctrl[1], ctrl[2] = tau[0], tau[1], tau[2]
    doubles_at(mk.time, 1)[0] = k * mk.dt  # time from the sample count: no drift over 40000 samples
    for _ in range(mk.substeps):
        mj_step(mk.model_address, mk.data_address)
    warned = False
    stats = carray(address_as_pointer(mk.warnings), mk.n_warnings).view(np.int32)  # (lastinfo, number) pairs
    for i in range(mk.n_warnings):
        if stats[2 * i + 1] != 0:
            warned = True
    return eta_nu(doubles_at(mk.qpos, 5), doubles_at(mk.qvel, 5)), warned


def _library():
    import mujoco  # here, not at the top: the compiled loop (kernel.py) imports this module's blocks

    here = os.path.dirname(mujoco.__file__)
    found = sorted(
        glob.glob(os.path.join(here, "libmujoco.so*"))
        + glob.glob(os.path.join(here, "libmujoco*.dylib"))
        + glob.glob(os.path.join(here, "mujoco.dll"))
    )
    if not found:
        raise RuntimeError(f"MuJoCo's shared library not found in {here}")
    return ctypes.CDLL(found[0])


def mujoco_function(name):
    """``void name(const mjModel*, mjData*)`` of MuJoCo's library, as a ctypes function."""
    fn = getattr(_library(), name)
    fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    fn.restype = None
    return fn


def time_offset(data) -> int:
    """Byte offset of ``mjData.time`` in the struct: found by writing two marker
    values and reading them back (the struct layout differs between MuJoCo versions)."""
    saved = data.time
    markers = (1234.5678901234567, -9876.54321987654)
    base = data._address
    offset = None
    try:
        data.time = markers[0]
        size = 1 << 16
        while offset is None and size <= 1 << 24:
            words = np.ctypeslib.as_array((ctypes.c_double * (size // 8)).from_address(base))
            hits = np.nonzero(words == markers[0])[0]
            if hits.size:
                offset = int(hits[0]) * 8
            size <<= 1
        if offset is None:
            raise RuntimeError("mjData.time not found")
        data.time = markers[1]
        if ctypes.c_double.from_address(base + offset).value != markers[1]:
            raise RuntimeError("mjData.time offset not confirmed")
    finally:
        data.time = saved
    return offset


def mujoco_kernel(scenario, model, data, rigid) -> MujocoKernel:
    sim = scenario.simulation
    warnings = data.warning.number  # a view into the struct: (lastinfo, number) int pairs
    return MujocoKernel(
        tuple(float(x) for x in scenario.vehicle.m),
        tuple(float(x) for x in scenario.vehicle.d),
        float(scenario.vehicle.restoring),
        float(scenario.plant.m44),
        tuple(float(x) for x in rigid),
        float(sim.dt),
        int(sim.substeps),
        int(model._address),
        int(data._address),
        int(data.qpos.ctypes.data),
        int(data.qvel.ctypes.data),
        int(data.ctrl.ctypes.data),
        int(data._address) + time_offset(data),
        int(warnings.ctypes.data) - 4,
        int(warnings.shape[0]),
    )


ACTIVE = np.zeros(ADDRESS_WIDTH, dtype=np.int64)
"""Addresses of the mjData that the compiled callback drives (MuJoCo's callback is
process-global, and so is this table)."""
_CALLBACK: list = []


def _make_callback(active):
    factor_m = mujoco_function("mj_factorM")

    @cfunc(types.void(types.voidptr, types.voidptr))
    def callback(model, data):
        table = carray(address_as_pointer(active), ADDRESS_WIDTH).view(np.int64)
        if table[DATA] != pointer_as_address(data):
            return
        hp = doubles_at(table[PARAMS], HP_WIDTH)
        qpos = doubles_at(table[QPOS], 5)
        add_added_mass(hp, qpos, doubles_at(table[MASS], 15))
        factor_m(model, data)
        hydrodynamic_forces(
            hp, qpos, doubles_at(table[QVEL], 5), doubles_at(table[TIME], 1)[0], doubles_at(table[QFRC], 5)
        )

    return callback


def compiled_callback():
    """The compiled control callback (a numba cfunc; ``.ctypes`` for mujoco.set_mjcb_control)."""
    if not _CALLBACK:
        _CALLBACK.append(_make_callback(ACTIVE.ctypes.data))
    return _CALLBACK[0]


class Stepper:
    """One mjData driven by the compiled callback: its parameter vector and address table."""

    def __init__(self, scenario, model, data, rigid):
        self.kernel = mujoco_kernel(scenario, model, data, rigid)
        self.hp = np.zeros(HP_WIDTH)
        from ...core.disturbance import MODELS

        self.hp[DIST_MODEL] = MODELS[scenario.disturbance.model]
        self.hp[DIST_SCALE] = float(scenario.disturbance.scale)
        self.hp[DIST_PHASE] = float(scenario.disturbance.phase)
        self.data = data
        self.mj_step = mujoco_function("mj_step")
        self.callback = compiled_callback()

    def activate(self):
        """Point the compiled callback at this mjData (call before stepping it)."""
        d = self.data
        ACTIVE[DATA] = d._address
        ACTIVE[QPOS], ACTIVE[QVEL] = d.qpos.ctypes.data, d.qvel.ctypes.data
        ACTIVE[MASS], ACTIVE[QFRC] = d.M.ctypes.data, d.qfrc_applied.ctypes.data
        ACTIVE[TIME] = self.kernel.time
        ACTIVE[PARAMS] = self.hp.ctypes.data

    def set_period(self, delta):
        k = self.kernel
        set_period(self.hp, k.m, k.d, k.restoring, k.m44, k.rigid, tuple(float(x) for x in delta))

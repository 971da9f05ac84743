"""The paper's controller: Fig. 2 wired from its blocks (Section III).

    p_h ─> guidance_block: target_point / along_track_point ─> los_errors (10)-(16) ─> delta
        ─> bound_block: bound (23) (judgment: W while saturated) ─> transform (24)
        ─> virtual_control_block (36) ─> surge_block (alpha_u's lower limit)
        ─> dsc_filter (38)-(40) ─> hinf_law (47) ─> command

The trigger (48)-(51) and the saturation (6) follow in the closed loop.
:func:`paper_control` is the compiled block diagram for one sample (what
the compiled loop ``auv_mujoco.engine.kernel`` runs), one compiled function per
block; :class:`PaperController` puts it behind the
:class:`~.base.Controller` interface for the Python loop.  Every reading the
paper leaves open (NOTES.md) and every repair (``docs/diagnosis.md``) is a
parameter, in one nested table per block (:class:`GuidanceParams`,
:class:`BoundParams`, :class:`VirtualControlParams`, :class:`SurgeParams`);
the registered versions are default sets of them (``controllers/versions.py``,
``docs/versions.md``): ``paper-v0`` the paper's reading, ``paper-v1`` the
repaired set.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from auv_mujoco.base.errors import ScenarioError, SimulationFailure
from auv_mujoco.base.params import param, table, with_defaults
from auv_mujoco.core.jit import Entry, compiled, compiled_inline

from .base import Controller, ControllerKernelSpec, ControlOutput
from .dsc_filter import filter_rate
from .guidance import (
    AlongTrack,
    along_track_point,
    cross_track_ramp,
    lookahead_distance,
    reference_lead,
    reference_speed,
    reverse_mirror,
    sideslip_aim,
    speed_scheduled_lookahead,
    target_point,
)
from .hinf import drift, hinf_law, input_inverse
from .los import los_errors
from .performance import lambda3_for_initial_bound, margin_widening, transient, widening
from .predefined_time import KTerm, PredefinedTimeTerm
from .transform import transform
from .turn_sense import heading_offset, window_centre, yaw_branch
from .virtual_control import (
    capture_floor,
    damped_gain,
    feasible_climb_weight,
    gain_floor,
    horizontal_bearing_cos,
    near_path_floor,
    pitch_guard,
    rendezvous_floor,
    soft_floor,
    turn_first_command,
    turn_first_weight,
    virtual_control,
    waiting_floor,
)

INF = math.inf
_CH3 = dict(kind="floats", length=3)


@dataclass(frozen=True)
class GuidanceParams:
    """``[controller.guidance]``: Fig. 2's guidance, the LOS target point and the errors (10)-(16).

    The defaults are the paper's reading: the LOS aims at p_h itself with the printed sign.
    """

    los_sign: str = param(
        "paper", kind="str", choices=("paper", "target-ahead"), doc="e = R^T(p - p_t) as printed (10), or R^T(p_t - p)"
    )
    along_track: bool = param(
        False,
        kind="bool",
        doc="false: the LOS aims at p_h + L t and surge regulates rho_e (pursuit, the paper's structure); "
        "true: the LOS aims L ahead of the vehicle's projection on the path's tangent and surge regulates "
        "the along-track error s = (p - p_h) . t (controllers/guidance.py, along_track_point; "
        "docs/diagnosis.md, mode 10)",
    )
    lookahead: float = param(0.0, ge=0, doc="distance L(0) (m) of the LOS target ahead of p_h on its tangent")
    lookahead_final: float = param(
        0.0, ge=0, doc="L(inf) (m) of a shrinking lookahead (used when lookahead_tau is finite)"
    )
    lookahead_tau: float = param(
        INF, gt=0, doc="time constant (s) of L(t) = L_final + (L0 - L_final) e^(-t/tau); inf: constant L"
    )
    lookahead_speed_gain: float = param(
        0.0,
        ge=0,
        doc="k (s) of a speed-scheduled lookahead L = L(t) + k |alpha_c,u|: keeps "
        "the LOS target ahead of the pivot point m11 u / d22 at every speed; "
        "0: off",
    )
    first_lookahead: str = param(
        "base",
        kind="str",
        choices=("base", "measured"),
        doc="the speed-scheduled lookahead at the controller's first sample, which has no alpha_c,u of a sample "
        "before: 'base', L(t) alone (every version); 'measured': L(t) + k |u| with the measured surge speed, "
        "the same at a start at rest.  A capture's handover resets the controller at speed, so with 'base' "
        "its first sample's lookahead is 0.13 m against 0.5-0.7 m on either side and theta_e or phi_e leaves "
        "its band for that one sample (9 of the 10 held-out pt-study misses at T_c = 2 s that hand over in "
        "arrival_grace).  pt-study, T_c = 2 s, 1000 draws: 99.7 -> 99.8 % (seed 1: 98.0 -> 98.7 %), none "
        "lost; the envelope tier unchanged (docs/diagnosis.md, mode 23).  A default for a later version, not "
        "for the existing ones",
    )
    range_reference: str = param(
        "constant",
        kind="str",
        choices=("constant", "lookahead"),
        doc="regulate rho_e to the constant rho_d, or to rho_d(t) = L(t)",
    )
    rho_d: float = param(
        0.0, ge=0, doc="regulated LOS range (m) for range_reference = 'constant': delta_u = rho_e - rho_d"
    )
    along_track_cap: float = param(
        INF,
        doc="along_track: the aim point goes at most this far (m) ahead of "
        "p_h (a vehicle further ahead turns back); inf: pure path following",
    )
    along_track_cap_band: tuple = param(
        [INF, INF],
        kind="floats",
        length=2,
        doc="along_track: [inner, outer] (m): the cap shrinks with the cross-track distance, "
        "cap clip((outer - |e_perp|) / (outer - inner), 0, 1), so that near the path a vehicle a "
        "little ahead of p_h waits for it and far from it one ahead turns back at once; "
        "[inf, inf]: off (the cap everywhere)",
    )
    along_track_slope: float = param(
        0.0,
        ge=0,
        doc="along_track: c = cot(chi_max) of the lookahead "
        "sqrt(L^2 + c^2 |e_perp|^2), so that the LOS meets the path at "
        "no more than chi_max; 0: off",
    )
    along_track_slope_knee: float = param(
        INF,
        gt=0,
        doc="along_track: k (m): beyond a vertical cross-track error |h| > k the slope lengthening "
        "grows with along_track_slope_far instead of along_track_slope, L_eff^2 = L^2 + c^2 k^2 + "
        "c_far^2 (h^2 - k^2), so that a start far above or below the path aims more steeply while near "
        "the path's depth nothing changes (controllers/guidance.py, along_track_point; docs/diagnosis.md, "
        "mode 21); inf: off (c at every |h|)",
    )
    along_track_slope_far: float = param(
        0.0,
        ge=0,
        doc="along_track: c_far of the lengthening beyond along_track_slope_knee (used only with a finite knee)",
    )
    capture_lookahead_min: float = param(
        0.0,
        ge=0,
        doc="along_track: L_min (m) of the capture lookahead L^2 = L_min^2 + P^2 "
        "exp(-|e_perp|^2 / P^2) (P: the speed-scheduled lookahead): the LOS range stays "
        ">= P (pivot-safe) while far from the path the LOS meets it almost at right "
        "angles (controllers/guidance.py, capture_lookahead); 0: off (L = P)",
    )
    approach_curvature: float = param(
        0.0,
        ge=0,
        doc="along_track, 1/m: kappa of the braking-curve lookahead: beyond k L^2 of the path the lookahead is "
        "lengthened to x / sqrt(2 k x - k^2 L^2) (x the horizontal cross-track distance, k = kappa -+ the "
        "path's curvature on the vehicle's side of the turn), so that the LOS approaches the path as steeply "
        "as a turn back at curvature k allows and no steeper (controllers/guidance.py, braking_lookahead; "
        "docs/remus100.md); 0: off (the lookahead L)",
    )
    approach_curvature_min: float = param(
        0.002,
        gt=0,
        doc="along_track, 1/m: the least k the braking-curve lookahead assumes, where approach_curvature minus "
        "the path's curvature leaves less (inside a turn at least as tight as approach_curvature): keeps the "
        "lookahead finite, x / sqrt(2 k x - k^2 L^2) <= sqrt(x / k) for x >= 2 k L^2 (used only with "
        "approach_curvature > 0); the default is a tenth of remus100-tracking's approach_curvature, which "
        "itself takes 0.003 by measurement (docs/remus100.md)",
    )
    reverse_los_band: float = param(
        INF,
        gt=0,
        doc="along_track, m/s: a vehicle backing up aims its nose away from the path, the LOS "
        "target reflected across its line along the tangent (p_t - p = (a - s) t - c e_perp with "
        "c = clip(1 + 2 u / band, -1, 1) for u < 0, u the measured surge), so that reversing closes the "
        "cross-track error instead of growing it at about |u| / L (controllers/guidance.py, reverse_mirror; "
        "docs/diagnosis.md, mode 19); inf: off (c = 1, the along-track law of mode 10)",
    )
    sideslip_gain: float = param(
        0.0,
        ge=0,
        le=1,
        doc="k of the sideslip compensation: the LOS target turned about the vehicle by -k beta, "
        "beta = atan2(v, u) the measured sideslip (with a current in the ground velocity, its drift "
        "too), so that the course, not the nose, points at it; without it a vehicle slipping sideways "
        "settles about L tan(beta) off the path (controllers/guidance.py, sideslip_aim; "
        "docs/remus100.md); 0: off (the nose at the target, the paper's LOS)",
    )
    sideslip_limit: float = param(
        0.5,
        gt=0,
        lt=math.pi / 2,
        doc="|beta| (rad) is clipped to this in the sideslip compensation: on remus100-tracking's helix REMUS "
        "100's beta stays within 0.09 rad in still water and 0.30 rad in a 0.3 m/s current (the ground "
        "velocity's), so the clip only acts on a vehicle far from steady motion (sideways or barely moving)",
    )
    turn_window: tuple = param(
        [INF, INF],
        kind="floats",
        length=2,
        doc="[h_0, h_pi] (rad): the yaw channel regulates phi_r = phi_e + 2 pi n instead of phi_e, so "
        "that the target's bearing off the path's heading, Delta + phi_r (Delta = psi - chi_path, "
        "unwrapped), stays within pi + h of a centre c fixed at the start (h_0 for c = 0, h_pi for "
        "c = +-pi; turn_window_band): where the short way would leave the window the vehicle turns the "
        "long way, and keeps the branch continuous (controllers/turn_sense.py; docs/diagnosis.md, "
        "mode 14); [inf, inf]: off (phi_e, the short way always)",
    )
    turn_window_release: float = param(
        0.0,
        ge=0,
        le=math.pi,
        doc="R (rad) of turn_window: a long branch is left for the short way once the target is within R of "
        "the nose the short way and the short way's goal is within pi of the window's centre, instead of "
        "turning a full loop to a target already ahead (controllers/turn_sense.py; docs/diagnosis.md, mode 22); "
        "0: off (a long branch is continued while its goal stays in the window)",
    )
    turn_window_band: float = param(
        0.15,
        ge=0,
        lt=math.pi,
        doc="b (rad) of turn_window: the window is centred on 0 if |Delta(0)| <= b, else on pi sign(Delta(0)), "
        "so that the heading can end on the path's at 0 or 2 pi sign(Delta(0)), both within a turn of Delta(0) "
        "(b: the margin for the final misalignment)",
    )

    def check(self, prefix):
        window = list(self.turn_window)
        if any(math.isfinite(h) for h in window) and not all(0.0 <= h < math.pi for h in window):
            raise ScenarioError(f"{prefix}.turn_window", window, "[h_0, h_pi] with 0 <= h < pi, or [inf, inf] (off)")
        if math.isfinite(window[0]) and self.los_sign != "target-ahead":
            raise ScenarioError(
                f"{prefix}.turn_window",
                window,
                "inf (off) unless los_sign = 'target-ahead' (phi_e is then the target's bearing off the nose)",
            )
        check_band(self, "along_track_cap_band", prefix)
        if math.isfinite(self.reverse_los_band) and not self.along_track:
            raise ScenarioError(
                f"{prefix}.reverse_los_band",
                self.reverse_los_band,
                "inf (off) unless along_track = true (it reflects that guidance's cross-track aim)",
            )


@dataclass(frozen=True)
class BoundParams:
    """``[controller.bound]``: the performance bound (23), its judgment mechanism and the transform (24).

    The defaults are the paper's reading (NOTES 8-10), but for the symmetric transform.
    """

    transform: str = param(
        "symmetric",
        kind="str",
        choices=("symmetric", "literal"),
        doc="NOTES 8: |delta| < varpi with the odd transform, or (22)-(24) as printed",
    )
    release: str = param(
        "instant",
        kind="str",
        choices=("instant", "decay"),
        doc="NOTES 9: how the widened bound returns when saturation ends",
    )
    release_tau: float = param(0.5, gt=0, doc="time constant (s) of release = 'decay'")
    bound_rate: str = param(
        "difference",
        kind="str",
        choices=("difference", "transient"),
        doc="NOTES 10: varpi' in (36): backward difference of varpi, or the exact derivative of its transient term",
    )
    bound_init: str = param(
        "table",
        kind="str",
        choices=("table", "scaled"),
        doc="lambda3 from Table 3, or per channel so that varpi(0) = ratio |delta(0)|",
    )
    bound_init_ratio: float = param(2.0, gt=1, doc="varpi(0) / |delta(0)| for bound_init = 'scaled'")
    bound_margin: float = param(
        1.0,
        gt=0,
        le=1,
        doc="margin guard m: the widening W is lifted so that |delta| <= m varpi at "
        "every sample (the judgment mechanism generalised to every cause); "
        "1: off, the paper's (widening only while saturated)",
    )


@dataclass(frozen=True)
class VirtualControlParams:
    """``[controller.virtual_control]``: what the virtual control (36) may ask; the defaults are the paper's (36)."""

    alpha_limits: tuple = param(
        [INF, INF, INF], gt=0, doc="|alpha_u| (m/s), |alpha_q|, |alpha_r| (rad/s) limits on the virtual control", **_CH3
    )
    pitch_limit: float = param(
        INF,
        gt=0,
        doc="pitch guard (rad, Assumption 4): alpha_q is kept within [-g (limit + theta), g (limit - theta)]; inf: off",
    )
    pitch_guard_gain: float = param(2.0, gt=0, doc="g (1/s) of the pitch guard")
    gain_floor: float = param(
        0.0,
        ge=0,
        lt=1,
        doc="floor on |L_v| in (36) (the virtual control divides by it): 0: off, "
        "the paper's (a run with L_v = 0 stops)",
    )
    gain_damping: tuple = param(
        [0.0, 0.0, 0.0],
        ge=0,
        **_CH3,
        doc="[u, q, r] a: where |L_v| < a, (36) divides by a^2 / L_v instead of L_v (the damped inverse: "
        "alpha goes to 0 with L_v rather than to its limit; controllers/virtual_control.py damped_gain; "
        "docs/diagnosis.md, mode 22); 0: off (a <= gain_floor acts like 0: the floored |L_v| is never below a)",
    )
    turn_first: tuple = param(
        [-INF, -INF],
        kind="floats",
        length=2,
        doc="[c_off, c_on]: turn-first guidance for a target behind or abeam; surge and "
        "pitch follow the LOS law with weight clip((c - c_off)/(c_on - c_off), 0, 1) "
        "(c = cos(theta_e) cos(phi_e) for surge, cos(phi_e) = L_q for pitch) and "
        "otherwise hold turn_speed and level the pitch; [-inf, -inf]: off",
    )
    turn_speed: float = param(0.3, ge=0, doc="surge command (m/s) while turning first")
    turn_level_gain: float = param(2.0, gt=0, doc="g (1/s) of alpha_q = -g theta while turning first")
    # 'horizontal': a target above or below and behind, which a vehicle pitched at the guard sees at
    # phi_e = 0, turns it first too (controllers/virtual_control.py, horizontal_bearing_cos)
    turn_first_bearing: str = param(
        "body",
        kind="str",
        choices=("body", "horizontal"),
        doc=(
            "the cosines that turn_first weighs: 'body': the body-frame LOS angles only; 'horizontal': "
            "each also capped by the cosine of the target's horizontal bearing off the heading"
        ),
    )

    def check(self, prefix):
        c_off, c_on = self.turn_first
        if (math.isfinite(c_off) or math.isfinite(c_on)) and not (-1.0 < c_off < c_on <= 1.0):
            raise ScenarioError(
                f"{prefix}.turn_first",
                list(self.turn_first),
                "[c_off, c_on] with -1 < c_off < c_on <= 1, or [-inf, -inf] (off)",
            )
        if math.isfinite(self.pitch_limit) and not self.pitch_limit < math.pi / 2:
            raise ScenarioError(f"{prefix}.pitch_limit", self.pitch_limit, "0 < pitch_limit < pi/2, or inf (off)")


@dataclass(frozen=True)
class SurgeParams:
    """``[controller.surge]``: the lower limit on the surge command alpha_u; the defaults are none (the paper's)."""

    surge_min: float = param(-INF, doc="lower limit (m/s) on alpha_u; -inf: none (the paper's)")
    surge_min_scale: float = param(
        INF,
        gt=0,
        doc="along_track: the lower limit on alpha_u is surge_min "
        "clip(s / scale, 0, 1), so that only a vehicle ahead of p_h "
        "(s > 0) reverses; inf: surge_min everywhere",
    )
    surge_min_band: tuple = param(
        [INF, INF],
        kind="floats",
        length=2,
        doc="along_track: [inner, outer] (m): the negative lower limit on alpha_u is also "
        "scaled by clip((outer - |e_perp|) / (outer - inner), 0, 1), so that a vehicle "
        "reverses to wait for p_h only near the path (off it, backing off moves it away "
        "from the LOS target in front); [inf, inf]: off",
    )
    surge_rendezvous_band: tuple = param(
        [INF, INF],
        kind="floats",
        length=2,
        doc="along_track: [inner, outer] (m): off the path (the ramp clip((|e_perp| - inner) / "
        "(outer - inner), 0, 1)) the lower limit on alpha_u of a vehicle ahead of p_h blends "
        "into the rendezvous speed |p_h'| rho_e / a (a: how far the LOS target lies ahead of "
        "p_h), at which it reaches the target when p_h does, instead of backing away from the "
        "path (controllers/virtual_control.py, rendezvous_floor); needs surge_min and a finite "
        "surge_min_scale; [inf, inf]: off",
    )
    reverse_ramp: float = param(
        INF,
        gt=0,
        doc="s: reversing only during the capture (t < T_c): over [T_c - ramp, T_c] the lower limit on "
        "alpha_u moves linearly from the waiting floor to surge_creep |p_h'|, which holds from T_c on "
        "(controllers/virtual_control.py, capture_floor); inf: off (the waiting floor at every t)",
    )
    surge_creep: float = param(
        0.4,
        ge=0,
        lt=1,
        doc="the lower limit on alpha_u from T_c on with reverse_ramp, as a share of the reference's speed "
        "|p_h'|: a slow creep forward while p_h catches up (at a limit of exactly 0, u dithers about 0 "
        "under the disturbance, which reads as reversing; a fixed speed could exceed a slow reference's)",
    )
    approach_gain: float = param(
        0.0,
        ge=0,
        doc="along_track: k (1/s): the lower limit on alpha_u rises by "
        "k max(|e_perp| - approach_band, 0) off the path, so that a vehicle ahead of p_h but off "
        "the path approaches it instead of waiting; 0: off",
    )
    approach_band: float = param(
        1.0,
        ge=0,
        doc="along_track: |e_perp| (m) below which approach_gain does "
        "not act (near the path the along-track law alone sets the speed)",
    )
    surge_min_width: float = param(
        0.0, ge=0, doc="width (m/s) of the smooth lower limit on alpha_u (softplus); 0: a hard limit"
    )

    def check(self, prefix):
        check_band(self, "surge_min_band", prefix)
        check_band(self, "surge_rendezvous_band", prefix)


def check_band(params, key, prefix):
    inner, outer = getattr(params, key)
    if math.isfinite(outer) and not 0.0 <= inner < outer:
        raise ScenarioError(
            f"{prefix}.{key}", [inner, outer], "[inner, outer] with 0 <= inner < outer, or [inf, inf] (off)"
        )


GROUPS = {
    "guidance": GuidanceParams,
    "bound": BoundParams,
    "virtual_control": VirtualControlParams,
    "surge": SurgeParams,
}
"""The repairs' tables, by their place in Fig. 2."""
NESTED_ONLY = frozenset({"sideslip_gain", "sideslip_limit", "approach_curvature", "approach_curvature_min"})
"""Keys added after the split into nested tables: they never were flat keys, so none of them "moved"."""
MOVED = {
    name: (f"{group}.{name}", "")
    for group, cls in GROUPS.items()
    for name in (f.name for f in dataclasses.fields(cls))
    if name != "along_track" and name not in NESTED_ONLY
}
MOVED["guidance"] = ("guidance.along_track", "guidance = 'along-track' is along_track = true, 'pursuit' is false")
"""The flat keys of the earlier single table: old key -> (new dotted key, note)."""


@dataclass(frozen=True)
class PaperParams:
    """The controller's parameters: Table 3 at the top, the repairs in one table per block of Fig. 2.

    Every default is the paper's reading ("off"), but for the symmetric transform;
    the registered versions (``paper-v0``, ``paper-v1``) are other default sets.
    """

    MOVED: ClassVar[dict] = MOVED
    # Predefined-time term and H-infinity design (Table 3, NOTES 3, 6, 11)
    Tc: float = param(5.0, gt=0, doc="predefined time T_c (s); Table 3")
    theta: float = param(0.9, gt=0, doc="exponent theta of k(x); Table 3")
    varphi: float = param(0.65, gt=0, lt=1, doc="exponent varphi of k(x); Table 3")
    zeta: float = param(
        1.0,
        gt=0,
        doc="zeta of k(x); not in Table 3 (NOTES 11): 1 makes the gain 1/(theta (1-varphi) T_c) up to a power of 2",
    )
    ell: float = param(1.0, gt=0, doc="linear gain ell of (36); Table 3's row '1 | 1.00' (NOTES 11)")
    lambda_z1: float = param(
        1.0, gt=0, doc="weight of xi in Z (32); not in Table 3 (NOTES 11): 1 meets ell >= lambda_z1^2 / 2"
    )
    lambda_z2: float = param(1.0, gt=0, doc="weight of v_e in Z (32); Table 3's lambda_2")
    upsilon: float = param(1.0, gt=0, doc="L2-gain level Upsilon of (45)-(47); not in Table 3 (NOTES 11)")
    lambda1: tuple = param([0.5, 0.85, 0.85], gt=0, lt=1, doc="lambda_v1 of (23); Table 3", **_CH3)
    lambda2: tuple = param([0.9, 0.45, 0.45], gt=0, doc="lambda_v2 (1/s) of (23); Table 3", **_CH3)
    lambda3: tuple = param([0.05, 0.05, 0.05], gt=0, doc="lambda_v3 of (23); Table 3", **_CH3)
    lambda4: tuple = param([0.55, 0.55, 0.55], gt=0, lt=1, doc="lambda_v4 of (23); Table 3", **_CH3)
    rho_inf: tuple = param([0.68, 0.68, 0.68], gt=0, doc="rho_v_inf of (23); Table 3", **_CH3)
    kappa_c1: tuple = param([0.8, 0.8, 0.8], ge=0, doc="kappa_cv1 of (23); Table 3 (0: a fixed bound)", **_CH3)
    kappa_c2: tuple = param([3.0, 3.0, 3.0], gt=0, doc="kappa_cv2 of (23); Table 3", **_CH3)
    kappa_filter: tuple = param([0.1, 0.1, 0.1], gt=0, doc="filter constant kappa_vc (s) of (38); Table 3", **_CH3)
    velocity_error: str = param(
        "filtered",
        kind="str",
        choices=("filtered", "raw"),
        doc="NOTES 7: v_e = v - alpha_c (DSC, as (42)/(47) differentiate it) or v - alpha",
    )
    guidance: GuidanceParams = table(GuidanceParams, doc="the guidance block: LOS target point and errors (10)-(16)")
    bound: BoundParams = table(BoundParams, doc="the bound block: performance function (23), judgment, transform (24)")
    virtual_control: VirtualControlParams = table(
        VirtualControlParams, doc="the virtual-control block (36): limits, guards, gains and turn-first weights"
    )
    surge: SurgeParams = table(SurgeParams, doc="the surge block: the lower limit on alpha_u")

    def check(self, prefix):
        g, b, vc, s = self.guidance, self.bound, self.virtual_control, self.surge
        if b.bound_margin < 1.0 and b.transform != "symmetric":
            raise ScenarioError(
                f"{prefix}.bound.bound_margin",
                b.bound_margin,
                "1 (off) unless bound.transform = 'symmetric' (the guard keeps |delta| < varpi)",
            )
        if math.isfinite(vc.turn_first[1]) and g.los_sign != "target-ahead":
            raise ScenarioError(
                f"{prefix}.virtual_control.turn_first",
                list(vc.turn_first),
                "[-inf, -inf] (off) unless guidance.los_sign = 'target-ahead' (the cosines are "
                "those of the target seen from the vehicle)",
            )
        if math.isfinite(s.surge_rendezvous_band[1]) and not (
            g.along_track and s.surge_min > -INF and math.isfinite(s.surge_min_scale)
        ):
            raise ScenarioError(
                f"{prefix}.surge.surge_rendezvous_band",
                list(s.surge_rendezvous_band),
                "[inf, inf] (off) unless guidance.along_track = true with a finite surge.surge_min and "
                "surge.surge_min_scale (the rendezvous speed is blended into that limit)",
            )
        if self.ell < 0.5 * self.lambda_z1**2:
            raise ScenarioError(
                f"{prefix}.ell", self.ell, f"ell >= lambda_z1^2 / 2 = {0.5 * self.lambda_z1**2:g} (Section IV, (52))"
            )
        if not 2.0 * self.theta * (1.0 - self.varphi) < 1.0:
            raise ScenarioError(
                f"{prefix}.theta",
                self.theta,
                f"2 theta (1 - varphi) < 1 so that k(x) is continuous at 0 "
                f"(varphi = {self.varphi}: theta < {0.5 / (1 - self.varphi):.4g})",
            )


# The registered versions (docs/versions.md): the same keys, another default set each.
PaperV0Params = with_defaults(
    PaperParams,
    "PaperV0Params",
    {"bound": with_defaults(BoundParams, "BoundV0Params", {"transform": "literal"})},
    doc="paper-v0: the controller as printed (models/paper-literal.toml): every repair off, (22)-(24) as printed.",
)
GuidanceV1Params = with_defaults(
    GuidanceParams,
    "GuidanceV1Params",
    {
        "los_sign": "target-ahead",
        "along_track": True,
        "lookahead": 0.125,
        "lookahead_final": 0.125,
        "lookahead_speed_gain": 1.0,
        "range_reference": "lookahead",
        "along_track_cap": 2.0,
        "along_track_cap_band": [0.5, 1.5],
        "along_track_slope": 0.25,
        "along_track_slope_knee": 2.0,
        "along_track_slope_far": 0.15,
        "capture_lookahead_min": 0.5,
        "turn_window": [1.2, 2.1],
        "turn_window_release": math.pi / 2,
    },
)
BoundV1Params = with_defaults(
    BoundParams,
    "BoundV1Params",
    {"release": "decay", "bound_rate": "transient", "bound_init": "scaled", "bound_margin": 0.6},
)
VirtualControlV1Params = with_defaults(
    VirtualControlParams,
    "VirtualControlV1Params",
    {
        "alpha_limits": [3.0, 3.0, 3.0],
        "pitch_limit": 1.35,
        "gain_floor": 0.1,
        "gain_damping": [0.0, 0.0, 0.3],
        "turn_first": [0.0, 0.2],
        "turn_first_bearing": "horizontal",
    },
)
SurgeV1Params = with_defaults(
    SurgeParams, "SurgeV1Params", {"surge_min": -0.5, "surge_min_scale": 1.0, "reverse_ramp": 1.0}
)
PaperV1Params = with_defaults(
    PaperParams,
    "PaperV1Params",
    {
        "ell": 2.0,
        "kappa_filter": [0.05, 0.1, 0.1],
        "guidance": GuidanceV1Params,
        "bound": BoundV1Params,
        "virtual_control": VirtualControlV1Params,
        "surge": SurgeV1Params,
    },
    doc="paper-v1: the repaired controller (models/paper.toml), every repair of docs/diagnosis.md on.",
)


class GuidanceKernel(NamedTuple):
    """The guidance block's parameters (:func:`guidance_block`)."""

    sign: float  # +1: e = R^T (p - p_t) as printed (10); -1: target ahead
    along_track: bool  # the along-track point (else the pursuit of p_h + L t)
    aim: AlongTrack  # the along-track point's parameters (controllers/guidance.py)
    range_lookahead: bool  # rho_d(t) = L(t)
    rho_d: float
    lookahead: float
    lookahead_final: float
    lookahead_tau: float
    lookahead_speed_gain: float
    first_lookahead_measured: bool  # the first sample's speed term from the measured surge speed
    reverse_los_band: float  # mirror the cross-track aim when u < 0 (inf: off)
    sideslip_gain: float  # turn the LOS target by -k beta: the course at it, not the nose (0: off)
    sideslip_limit: float
    turn_sense: bool  # issue 10: the yaw error on the branch that keeps |Delta + phi_r - c| <= pi + h
    turn_window: tuple  # the half-widths pi + h_0, pi + h_pi
    turn_window_band: float
    turn_window_release: float  # leave a long branch for a target within R of the nose (0: off)


class BoundKernel(NamedTuple):
    """The bound block's parameters (:func:`bound_block`): (23) per channel, the judgment, (24)."""

    dt: float
    symmetric: bool  # NOTES 8
    decay_release: bool  # NOTES 9
    decay: float  # exp(-dt / release_tau)
    transient_rate: bool  # NOTES 10
    lambda1: tuple
    lambda2: tuple
    lambda3: tuple
    lambda4: tuple
    rho_inf: tuple
    kappa_c1: tuple
    kappa_c2: tuple
    bound_scaled: bool
    bound_init_ratio: float
    margin_guard: bool  # issue 10: |delta| <= bound_margin varpi
    bound_margin: float


class VirtualControlKernel(NamedTuple):
    """The virtual-control block's parameters (:func:`virtual_control_block`)."""

    ell: float
    alpha_limits: tuple
    pitch_guard: bool
    pitch_limit: float
    pitch_guard_gain: float
    gain_floor: float  # floor on |L_v| in (36) (0: off)
    gain_damping: tuple  # [u, q, r]: the damped inverse below |L_v| < a (0: off)
    turn_first: bool  # issue 10: turn first for a target behind or abeam
    turn_first_off: float  # c_off, c_on of the LOS weight
    turn_first_on: float
    turn_speed: float
    turn_level_gain: float
    turn_first_horizontal: bool  # the cosines are also those of the horizontal bearing


class SurgeKernel(NamedTuple):
    """The surge block's parameters (:func:`surge_block`)."""

    along_track: bool  # the floors below that need the along-track error s act only with that guidance
    surge_floor: bool  # alpha_u >= surge_min
    surge_min: float
    surge_min_scale: float  # the limit is surge_min clip(s / scale, 0, 1) (inf: surge_min)
    surge_min_band_inner: float  # ... times clip((outer - |e_perp|) / (outer - inner), 0, 1)
    surge_min_band_outer: float  # (inf: off)
    surge_rendezvous_inner: float  # ... blended into |p_h'| rho_e / a off the path
    surge_rendezvous_outer: float  # (inf: off)
    tc: float  # T_c (s)
    reverse_ramp: float  # reversing only for t < T_c: the floor ramps to surge_creep over [T_c - ramp, T_c] (inf: off)
    surge_creep: float
    approach_gain: float  # the limit rises by k max(|e_perp| - band, 0) (0: off)
    approach_band: float
    surge_min_width: float  # softplus width of the lower limit (0: a hard limit)


class PaperKernel(NamedTuple):
    """The controller's parameters as the compiled blocks read them (flags as bools), one table per block."""

    kt: KTerm  # the term k(x) of (36), (39), (47)
    dt: float
    m: tuple  # nominal m11, m22, m33, m55, m66 (Table 2)
    d: tuple
    restoring: float
    t_inverse: tuple  # T^-1 of (44)
    filtered: bool  # NOTES 7: v_e = v - alpha_c
    lambda_z2: float
    upsilon: float
    kappa_filter: tuple
    guidance: GuidanceKernel
    bound: BoundKernel
    virtual_control: VirtualControlKernel
    surge: SurgeKernel


def paper_kernel(params: PaperParams, scenario, kt: KTerm) -> PaperKernel:
    p, g, b, vc, s = params, params.guidance, params.bound, params.virtual_control, params.surge
    dt = float(scenario.simulation.dt)
    f3 = lambda v: tuple(float(x) for x in v)  # noqa: E731
    turn_first = math.isfinite(vc.turn_first[1])
    guidance = GuidanceKernel(
        sign=1.0 if g.los_sign == "paper" else -1.0,
        along_track=bool(g.along_track),
        aim=AlongTrack(
            cap=float(g.along_track_cap),
            slope_cot=float(g.along_track_slope),
            capture_min=float(g.capture_lookahead_min),
            # the ramp's "off" spelling is an outer edge < 0
            cap_inner=float(g.along_track_cap_band[0]) if math.isfinite(g.along_track_cap_band[1]) else 0.0,
            cap_outer=float(g.along_track_cap_band[1]) if math.isfinite(g.along_track_cap_band[1]) else -1.0,
            slope_knee=float(g.along_track_slope_knee),
            slope_cot_far=float(g.along_track_slope_far),
            approach_curvature=float(g.approach_curvature),
            approach_curvature_min=float(g.approach_curvature_min),
        ),
        range_lookahead=g.range_reference == "lookahead",
        rho_d=float(g.rho_d),
        lookahead=float(g.lookahead),
        lookahead_final=float(g.lookahead_final),
        lookahead_tau=float(g.lookahead_tau),
        lookahead_speed_gain=float(g.lookahead_speed_gain),
        first_lookahead_measured=g.first_lookahead == "measured",
        reverse_los_band=float(g.reverse_los_band),
        sideslip_gain=float(g.sideslip_gain),
        sideslip_limit=float(g.sideslip_limit),
        turn_sense=math.isfinite(g.turn_window[0]),
        turn_window=(math.pi + float(g.turn_window[0]), math.pi + float(g.turn_window[1])),
        turn_window_band=float(g.turn_window_band),
        turn_window_release=float(g.turn_window_release),
    )
    bound = BoundKernel(
        dt=dt,
        symmetric=b.transform == "symmetric",
        decay_release=b.release == "decay",
        decay=math.exp(-dt / b.release_tau),
        transient_rate=b.bound_rate == "transient",
        lambda1=f3(p.lambda1),
        lambda2=f3(p.lambda2),
        lambda3=f3(p.lambda3),
        lambda4=f3(p.lambda4),
        rho_inf=f3(p.rho_inf),
        kappa_c1=f3(p.kappa_c1),
        kappa_c2=f3(p.kappa_c2),
        bound_scaled=b.bound_init == "scaled",
        bound_init_ratio=float(b.bound_init_ratio),
        margin_guard=b.bound_margin < 1.0,
        bound_margin=float(b.bound_margin),
    )
    virtual = VirtualControlKernel(
        ell=float(p.ell),
        alpha_limits=f3(vc.alpha_limits),
        pitch_guard=math.isfinite(vc.pitch_limit),
        pitch_limit=float(vc.pitch_limit),
        pitch_guard_gain=float(vc.pitch_guard_gain),
        # a turning channel's LOS alpha is weighted by 0, but must stay finite where L_v = 0
        gain_floor=max(float(vc.gain_floor), 1e-6) if turn_first else float(vc.gain_floor),
        gain_damping=f3(vc.gain_damping),
        turn_first=turn_first,
        turn_first_off=float(vc.turn_first[0]),
        turn_first_on=float(vc.turn_first[1]),
        turn_speed=float(vc.turn_speed),
        turn_level_gain=float(vc.turn_level_gain),
        turn_first_horizontal=vc.turn_first_bearing == "horizontal",
    )
    surge = SurgeKernel(
        along_track=bool(g.along_track),
        surge_floor=s.surge_min > -INF,
        surge_min=float(s.surge_min),
        surge_min_scale=float(s.surge_min_scale),
        surge_min_band_inner=float(s.surge_min_band[0]),
        surge_min_band_outer=float(s.surge_min_band[1]),
        surge_rendezvous_inner=float(s.surge_rendezvous_band[0]),
        surge_rendezvous_outer=float(s.surge_rendezvous_band[1]),
        tc=float(p.Tc),
        reverse_ramp=float(s.reverse_ramp),
        surge_creep=float(s.surge_creep),
        approach_gain=float(s.approach_gain),
        approach_band=float(s.approach_band),
        surge_min_width=float(s.surge_min_width),
    )
    return PaperKernel(
        kt=kt,
        dt=dt,
        m=f3(scenario.vehicle.m),
        d=f3(scenario.vehicle.d),
        restoring=float(scenario.vehicle.restoring),
        t_inverse=f3(input_inverse(scenario.vehicle.m)),
        filtered=p.velocity_error == "filtered",
        lambda_z2=float(p.lambda_z2),
        upsilon=float(p.upsilon),
        kappa_filter=f3(p.kappa_filter),
        guidance=guidance,
        bound=bound,
        virtual_control=virtual,
        surge=surge,
    )


# Rows of the controller's state array (3 channels each); STATE_ROWS[0] of the last row counts samples.
# TURN holds the heading offset Delta and the regulated yaw error phi_r of the last sample, and the window's centre.
ALPHA_C, WIDENED, PREV_BOUND, PREV_VE, S0, LAMBDA3, MARGIN_SIGN, TURN, COUNT = range(9)
STATE_ROWS = 9

DIAGNOSTICS = (
    "los",
    "delta",
    "bound",
    "bound_rate",
    "xi",
    "alpha",
    "alpha_c",
    "velocity_error",
    "widening",
    "los_gain",
    "los_weight",
)
# Where paper_control writes in its output vector: target (3), the diagnostics (3 each), command (3).
TARGET = 0
LOS, DELTA, BOUND, BOUND_RATE, XI, ALPHA, ALPHA_C_OUT, VELOCITY_ERROR, WIDENING, LOS_GAIN, LOS_WEIGHT = (
    3 + 3 * j for j in range(len(DIAGNOSTICS))
)
COMMAND = 3 + 3 * len(DIAGNOSTICS)
OUTPUT_WIDTH = COMMAND + 3

# Failure codes of paper_control (messages: FAILURES)
OK, TRANSFORM_SINGULAR, LOS_GAIN_ZERO, NONFINITE = 0, 1, 2, 3
STAGES = (
    "guidance and LOS errors (10)-(16)",
    "bound (23)",
    "transform (24)",
    "virtual control (36)",
    "filter (38)-(40)",
    "H-infinity law (47)",
)
FAILURES = {
    TRANSFORM_SINGULAR: "transform (24) singular: the error reached the bound",
    LOS_GAIN_ZERO: "LOS gain L_v = 0: virtual control (36) singular",
}


def failure_reason(code: int) -> str:
    """The message of a failure code returned by :func:`paper_control`."""
    if code in FAILURES:
        return FAILURES[code]
    stage = STAGES[code - NONFINITE] if 0 <= code - NONFINITE < len(STAGES) else "controller"
    return f"non-finite value in the {stage}" + (" (the command)" if stage == STAGES[-1] else "")


@compiled_inline
def finite(x):
    return x - x == 0.0


@compiled_inline
def write3(out, at, values):
    out[at] = values[0]
    out[at + 1] = values[1]
    out[at + 2] = values[2]


@compiled_inline
def initialise(pb, cs, delta):
    """Quantities fixed by delta(0): sign(delta(0)) (NOTES 8), lambda3 (``bound.bound_init``)."""
    for i in range(3):
        cs[S0, i] = 1.0 if pb.symmetric or delta[i] >= 0 else -1.0
        if pb.bound_scaled:
            cs[LAMBDA3, i] = lambda3_for_initial_bound(
                abs(delta[i]), pb.bound_init_ratio, pb.lambda1[i], pb.lambda4[i], pb.rho_inf[i], cs[S0, i]
            )
        else:
            cs[LAMBDA3, i] = pb.lambda3[i]


@compiled_inline
def guidance_block(pg, cs, t, eta, nu, reference, first):
    """Guidance: the LOS target p_t, the errors (10)-(16) and the controlled errors delta.

        p_t = p_h + L t                      (pursuit; L = 0 is the paper's p_h; lookahead point, mode 5)
        p_t = p_h + (min(s, cap) + L) t      (along-track; docs/diagnosis.md, modes 10, 12, 13, 19, 21)
        rho_e, theta_e, phi_e, L_v, Phi_v    (10)-(16), e = R^T (p - p_t) or R^T (p_t - p) (mode 4)
        delta = (rho_e - rho_d, theta_e, phi_e), or (s, theta_e, phi_e) along-track

    with L speed-scheduled (modes 10 and 20; at the first sample on the measured
    surge speed with ``first_lookahead = "measured"``), and phi_e on the branch that keeps
    the heading within its window (turn sense, modes 14 and 22).
    Returns ``(p_t, (rho_e, theta_e, phi_e), delta, L_v, Phi_v, s, |e_perp|, cos_nose)``;
    cos_nose is the cosine of the LOS off the body x-axis (turn-first's), before along-track replaces L_u.
    """
    look, look_rate = lookahead_distance(t, pg.lookahead, pg.lookahead_final, pg.lookahead_tau)
    if pg.lookahead_speed_gain > 0.0 and not first:
        look = speed_scheduled_lookahead(look, pg.lookahead_speed_gain, cs[ALPHA_C, 0])
    elif pg.lookahead_speed_gain > 0.0 and pg.first_lookahead_measured:  # no alpha_c,u yet: the measured u
        look = speed_scheduled_lookahead(look, pg.lookahead_speed_gain, nu[0])
    if pg.along_track:
        mirror = reverse_mirror(nu[0], pg.reverse_los_band) if pg.reverse_los_band < INF else 1.0
        target, target_velocity, s_along, L_along, Phi_along, cross = along_track_point(
            reference, eta, nu, look, look_rate, pg.aim, mirror
        )
    else:
        target, target_velocity, speed = target_point(reference, look, look_rate)
        s_along, L_along, Phi_along, cross = 0.0, 0.0, 0.0, 0.0
    if pg.sideslip_gain > 0.0:  # the course at the target, not the nose (sideslip compensation)
        target, target_velocity = sideslip_aim(eta, nu, target, target_velocity, pg.sideslip_gain, pg.sideslip_limit)
    los, L, Phi = los_errors(eta, nu, target, target_velocity, pg.sign)
    cos_nose = pg.sign * L[0]
    if pg.along_track:
        delta = (s_along, los[1], los[2])
        L = (L_along, L[1], L[2])
        Phi = (Phi_along, Phi[1], Phi[2])
    elif pg.range_lookahead:
        # delta_u = rho_e - L(t): its derivative carries -L'(t) in the drift Phi_u
        delta = (los[0] - look, los[1], los[2])
        Phi = (Phi[0] - look_rate, Phi[1], Phi[2])
    else:
        delta = (los[0] - pg.rho_d, los[1], los[2])
    if pg.turn_sense:  # issue 10: the yaw error on the branch that keeps the heading within +-W of the path's
        offset = heading_offset(eta[4], reference.dp, cs[TURN, 0], first)
        if first:
            cs[TURN, 2] = window_centre(offset, pg.turn_window_band)
        half_width = pg.turn_window[0] if cs[TURN, 2] == 0.0 else pg.turn_window[1]
        phi_r = yaw_branch(delta[2], offset - cs[TURN, 2], cs[TURN, 1], half_width, pg.turn_window_release)
        cs[TURN, 0], cs[TURN, 1] = offset, phi_r
        delta = (delta[0], delta[1], phi_r)
    return target, los, delta, L, Phi, s_along, cross, cos_nose


@compiled_inline
def bound_block(pb, cs, i, t, delta, velocity, saturated, first, filtered):
    """Bound: the performance function (23) with the judgment mechanism, and the transform (24).

        varpi = (s0 + lambda1) / (exp(lambda2 t + lambda3) - 1) + lambda4 rho_inf + W   (23)
        W     = kappa_c1 (exp(kappa_c2 |v_e|) - 1) while saturated, else 0           (judgment, NOTES 9)
        xi    = varpi delta / (varpi - |delta|),  Gamma = 1 / (varpi - |delta|)^2     (24), (30), NOTES 8

    (s0 = 1, or sign(delta(0)) and varpi - delta for the transform as printed),

    W decays after saturation (``release = 'decay'``, mode 3), is lifted so that
    |delta| <= m varpi (margin guard, mode 9); varpi' is the backward difference
    of varpi or the exact rate of its transient part (NOTES 10, mode 2); lambda3
    is Table 3's or scaled so that varpi(0) = ratio |delta(0)| (mode 1, :func:`initialise`).
    Returns ``(code, W, varpi, varpi', xi, Gamma, s)``; code is OK, NONFINITE + 1
    (a non-finite bound) or TRANSFORM_SINGULAR (the error reached the bound).
    """
    # (raw v_e needs this sample's alpha, so the judgment uses the previous sample's v_e)
    if first:
        v_judge = 0.0
    elif filtered:
        v_judge = velocity - cs[ALPHA_C, i]
    else:
        v_judge = cs[PREV_VE, i]
    w = widening(v_judge, pb.kappa_c1[i], pb.kappa_c2[i]) if saturated else 0.0
    if pb.decay_release:
        w = max(w, cs[WIDENED, i] * pb.decay)
    trans, trans_rate = transient(t, cs[S0, i], pb.lambda1[i], pb.lambda2[i], cs[LAMBDA3, i])
    floor = pb.lambda4[i] * pb.rho_inf[i]
    bound = trans + floor + w
    if pb.margin_guard:  # issue 10: the widening lifted so that |delta| <= m varpi, whatever the cause
        w = margin_widening(w, abs(delta), trans + floor, pb.bound_margin)
        bound = trans + floor + w
    if pb.transient_rate or first:
        bound_rate = trans_rate
    else:
        bound_rate = (bound - cs[PREV_BOUND, i]) / pb.dt
    if not (finite(bound) and finite(bound_rate)):
        return NONFINITE + 1, w, bound, bound_rate, 0.0, 0.0, 0.0
    xi, gamma, s, margin = transform(delta, bound, pb.symmetric)
    if first:  # the literal transform's valid side is the one delta(0) is on
        cs[MARGIN_SIGN, i] = 1.0 if pb.symmetric or margin >= 0 else -1.0
    if margin * cs[MARGIN_SIGN, i] <= 0.0:
        return TRANSFORM_SINGULAR, w, bound, bound_rate, xi, gamma, s
    return OK, w, bound, bound_rate, xi, gamma, s


@compiled_inline
def turn_first_weights(pv, eta, target, cos_nose, cos_pitch):
    """The weights of the LOS law in surge and pitch (turn first, docs/diagnosis.md, modes 8, 13 and 18).

        w = clip((c - c_off) / (c_on - c_off), 0, 1),  c = cos(theta_e) cos(phi_e) (surge), cos(phi_e) (pitch)

    each cosine also capped by that of the horizontal bearing (``turn_first_bearing = 'horizontal'``).
    """
    if not pv.turn_first:
        return (1.0, 1.0, 1.0)
    if pv.turn_first_horizontal:  # also turn first for a target behind horizontally ("over the top")
        bearing = horizontal_bearing_cos(eta, target)
        cos_nose, cos_pitch = min(cos_nose, bearing), min(cos_pitch, bearing)
    return (
        turn_first_weight(cos_nose, pv.turn_first_off, pv.turn_first_on),
        turn_first_weight(cos_pitch, pv.turn_first_off, pv.turn_first_on),
        1.0,
    )


@compiled_inline
def virtual_control_block(pv, kt, i, eta, delta, bound, bound_rate, xi, gamma, s, L, Phi, weight):
    """Virtual control (36), alpha = L^-1 [-Phi + varpi^-2 (delta s varpi' - Gamma^-1 (k(xi) + ell xi))].

    L_v floored (gain floor: L_v = 0 never stops a run) or damped (mode 22),
    alpha clipped to its limits (``alpha_limits``, mode 6), blended with the
    turn-first command (u: turn_speed, q: -g theta; modes 8 and 18), and
    alpha_q kept inside the pitch guard (Assumption 4, mode 7).  Returns ``(code, alpha)``: OK,
    LOS_GAIN_ZERO or NONFINITE + 2 (a non-finite transform).
    """
    L_used = gain_floor(L, pv.gain_floor) if pv.gain_floor > 0.0 else L
    if pv.gain_damping[i] > 0.0:
        L_used = damped_gain(L_used, pv.gain_damping[i])
    if abs(L_used) < 1e-9:
        return LOS_GAIN_ZERO, 0.0
    if not (finite(xi) and finite(gamma)):
        return NONFINITE + 2, 0.0
    alpha = virtual_control(kt, delta, bound, bound_rate, xi, gamma, s, L_used, Phi, pv.ell, pv.alpha_limits[i])
    if pv.turn_first and i < 2:
        turn_alpha = pv.turn_speed if i == 0 else -pv.turn_level_gain * eta[3]
        alpha = turn_first_command(weight, alpha, turn_alpha)
    if i == 1 and pv.pitch_guard:
        alpha = pitch_guard(alpha, eta[3], pv.pitch_limit, pv.pitch_guard_gain)
    return OK, alpha


@compiled_inline
def surge_block(ps, pv, alpha, t, eta, reference, target, s_along, cross, rho, weight):
    """Surge: alpha_u >= the lower limit, soft (softplus of width ``surge_min_width``) or hard.

        lower = surge_min clip(s / scale, 0, 1)                 waiting for p_h ahead of it (mode 10)
              x clip((outer - |e_perp|) / (outer - inner), 0, 1) only near the path (mode 13)
              -> |p_h'| rho_e / a off the path                 rendezvous (mode 15, off)
              + k max(|e_perp| - band, 0)                      approach the path (modes 12, 15, off)
              -> surge_creep |p_h'| over [T_c - ramp, T_c]      reversing only in the capture (mode 16)

    Returns alpha_u unchanged where no limit is set (the paper's).
    """
    if not (ps.surge_floor or ps.reverse_ramp < INF):
        return alpha
    lower = ps.surge_min
    if ps.along_track and ps.surge_min_scale < INF and ps.surge_min < 0.0:
        lower = waiting_floor(lower, s_along, ps.surge_min_scale)
    if ps.along_track and ps.surge_min_band_outer < INF and ps.surge_min < 0.0:
        lower = near_path_floor(lower, cross, ps.surge_min_band_inner, ps.surge_min_band_outer)
    if ps.along_track and ps.surge_rendezvous_outer < INF:
        path_speed, target_lead = reference_lead(reference, target)
        climb_weight = feasible_climb_weight(eta, target, pv.pitch_limit) if pv.pitch_guard else 1.0
        lower = rendezvous_floor(
            lower,
            s_along,
            ps.surge_min_scale,
            cross_track_ramp(cross, ps.surge_rendezvous_inner, ps.surge_rendezvous_outer),
            weight * climb_weight,
            path_speed,
            rho,
            target_lead,
            pv.alpha_limits[0],
        )
    if ps.along_track and ps.approach_gain > 0.0:
        # off the path, approach it: waiting (or reversing) there only moves away
        lower = lower + ps.approach_gain * max(cross - ps.approach_band, 0.0)
    if ps.reverse_ramp < INF:  # reversing is part of the capture, not of tracking
        creep = ps.surge_creep * reference_speed(reference)
        lower = capture_floor(max(lower, -pv.alpha_limits[0]), t, ps.tc, ps.reverse_ramp, creep)
    if lower > -INF:
        alpha = soft_floor(alpha, lower, ps.surge_min_width)
    return alpha


@compiled
def paper_control(p, cs, t, eta, nu, reference, saturated, out):
    """Fig. 2 from the measurement to the command tau_a for one sample.

    guidance -> bound (23) and transform (24) -> virtual control (36) and the surge limit
    -> DSC filter (38)-(40) -> H-infinity law (47), one block function each.
    ``cs`` (STATE_ROWS x 3) is the controller's state, updated in place;
    ``out`` receives the target point, the diagnostics and the command
    (offsets TARGET ... COMMAND).  Returns ``(code, channel)``: OK, or the
    failure that stops the run at this sample.
    """
    first = cs[COUNT, 0] == 0.0
    target, los, delta, L, Phi, s_along, cross, cos_nose = guidance_block(p.guidance, cs, t, eta, nu, reference, first)
    if first:
        initialise(p.bound, cs, delta)
    P = drift(eta[3], nu, p.m, p.d, p.restoring)
    vel = (nu[0], nu[3], nu[4])
    write3(out, TARGET, target)
    write3(out, LOS, los)
    write3(out, DELTA, delta)
    write3(out, LOS_GAIN, L)
    weights = turn_first_weights(p.virtual_control, eta, target, cos_nose, L[1])
    write3(out, LOS_WEIGHT, weights)
    for i in range(3):
        if not (finite(delta[i]) and finite(L[i]) and finite(Phi[i])):
            return NONFINITE, i
        code, w, bound, bound_rate, xi, gamma, s = bound_block(
            p.bound, cs, i, t, delta[i], vel[i], saturated[i], first, p.filtered
        )
        if code != OK:
            return code, i
        code, alpha = virtual_control_block(
            p.virtual_control, p.kt, i, eta, delta[i], bound, bound_rate, xi, gamma, s, L[i], Phi[i], weights[i]
        )
        if code != OK:
            return code, i
        if i == 0:
            alpha = surge_block(
                p.surge, p.virtual_control, alpha, t, eta, reference, target, s_along, cross, los[0], weights[0]
            )
        if not finite(alpha):
            return NONFINITE + 3, i
        if first:
            cs[ALPHA_C, i] = alpha  # (38): alpha_c(0) = alpha(0)
        alpha_c = cs[ALPHA_C, i]
        v_e = vel[i] - (alpha_c if p.filtered else alpha)
        alpha_c_rate = filter_rate(p.kt, alpha, alpha_c, p.kappa_filter[i])
        if not (finite(v_e) and finite(alpha_c_rate)):
            return NONFINITE + 4, i
        tau = hinf_law(p.kt, p.t_inverse[i], alpha_c_rate, P[i], gamma, xi, bound, L[i], v_e, p.lambda_z2, p.upsilon)
        if not finite(tau):
            return NONFINITE + 5, i
        cs[ALPHA_C, i] = alpha_c + p.dt * alpha_c_rate
        cs[WIDENED, i] = w
        cs[PREV_BOUND, i] = bound
        cs[PREV_VE, i] = v_e
        out[BOUND + i] = bound
        out[BOUND_RATE + i] = bound_rate
        out[XI + i] = xi
        out[ALPHA + i] = alpha
        out[ALPHA_C_OUT + i] = alpha_c
        out[VELOCITY_ERROR + i] = v_e
        out[WIDENING + i] = w
        out[COMMAND + i] = tau
    cs[COUNT, 0] += 1.0
    return OK, 0


class PaperController(Controller):
    """Event-triggered predefined-time H-infinity control with self-adjusting PPC."""

    Params = PaperParams
    DIAGNOSTICS = DIAGNOSTICS

    def __init__(self, params: PaperParams, scenario):
        self.p = params
        self.k_term = self.make_k_term(params)
        self._kernel = paper_kernel(params, scenario, self.k_term.kterm())
        self._kernel_term = self.k_term
        self.out = np.zeros(OUTPUT_WIDTH)
        self._control = Entry(paper_control)
        self.reset()

    @staticmethod
    def make_k_term(params):
        """The predefined-time term used by (36), (39) and (47)."""
        return PredefinedTimeTerm(params.theta, params.varphi, params.zeta, params.Tc)

    @property
    def kernel(self) -> PaperKernel:
        """The parameters of :func:`paper_control` (with the current ``k_term``)."""
        if self.k_term is not self._kernel_term:
            self._kernel = self._kernel._replace(kt=self.k_term.kterm())
            self._kernel_term = self.k_term
        return self._kernel

    def kernel_spec(self) -> ControllerKernelSpec:
        """:func:`paper_control` with :attr:`kernel` (the compiled loop calls it directly)."""
        return ControllerKernelSpec(paper_control, self.kernel, (STATE_ROWS, 3), failure_reason)

    def reset(self):
        self.state = np.zeros((STATE_ROWS, 3))

    def compute(self, t, eta, nu, reference, saturated):
        code, channel = self._control(
            self.kernel,
            self.state,
            float(t),
            tuple(eta),
            tuple(nu),
            reference,
            tuple(bool(s) for s in saturated),
            self.out,
        )
        if code != OK:
            raise SimulationFailure("uqr"[channel], failure_reason(code))
        o = self.out.tolist()
        diagnostics = tuple(tuple(o[3 + 3 * j : 6 + 3 * j]) for j in range(len(DIAGNOSTICS)))
        return ControlOutput(tuple(o[COMMAND : COMMAND + 3]), diagnostics[7], diagnostics, tuple(o[0:3]))

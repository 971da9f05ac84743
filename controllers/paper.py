"""The paper's controller: Fig. 2 wired from its blocks (Section III).

    p_h ─> target_point ─> los_errors ─> delta ─> bound (23) ─> transform (24)
                                                     ^ judgment: v_e while saturated
           ─> virtual_control (36) ─> dsc_filter (38)-(40) ─> hinf_law (47) ─> command

The trigger (48)-(51) and the saturation (6) follow in the simulation loop.
Every reading the paper leaves open (NOTES.md) and every repair
(``docs/diagnosis.md``) is a parameter below; their defaults are the
paper's reading, and ``models/paper.toml`` selects the repaired set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from auv_mujoco.errors import ScenarioError, SimulationFailure
from auv_mujoco.params import param

from .base import ControlOutput, Controller, FailureCheck
from .dsc_filter import filter_rate
from .guidance import along_track_point, lookahead_distance, speed_scheduled_lookahead, target_point
from .hinf import drift, hinf_law, input_inverse
from .los import los_errors
from .performance import lambda3_for_initial_bound, margin_widening, transient, widening
from .predefined_time import PredefinedTimeTerm
from .transform import transform
from .virtual_control import (gain_floor, pitch_guard, soft_floor, turn_first_command, turn_first_weight,
                              virtual_control, waiting_floor)

INF = math.inf
_CH3 = dict(kind="floats", length=3)


@dataclass(frozen=True)
class PaperParams:
    # Predefined-time term and H-infinity design (Table 3, NOTES 3, 6, 11)
    Tc: float = param(5.0, gt=0, doc="predefined time T_c (s); Table 3")
    theta: float = param(0.9, gt=0, doc="exponent theta of k(x); Table 3")
    varphi: float = param(0.65, gt=0, lt=1, doc="exponent varphi of k(x); Table 3")
    zeta: float = param(1.0, gt=0, doc="zeta of k(x); not in Table 3 (NOTES 11): 1 makes the gain "
                                       "1/(theta (1-varphi) T_c) up to a power of 2")
    ell: float = param(1.0, gt=0, doc="linear gain ell of (36); Table 3's row '1 | 1.00' (NOTES 11)")
    lambda_z1: float = param(1.0, gt=0, doc="weight of xi in Z (32); not in Table 3 (NOTES 11): 1 meets "
                                            "ell >= lambda_z1^2 / 2")
    lambda_z2: float = param(1.0, gt=0, doc="weight of v_e in Z (32); Table 3's lambda_2")
    upsilon: float = param(1.0, gt=0, doc="L2-gain level Upsilon of (45)-(47); not in Table 3 (NOTES 11)")
    # Performance function (23), per channel [u, q, r]; Table 3, r shares q's column
    lambda1: tuple = param([0.5, 0.85, 0.85], gt=0, lt=1, doc="lambda_v1 of (23); Table 3", **_CH3)
    lambda2: tuple = param([0.9, 0.45, 0.45], gt=0, doc="lambda_v2 (1/s) of (23); Table 3", **_CH3)
    lambda3: tuple = param([0.05, 0.05, 0.05], gt=0, doc="lambda_v3 of (23); Table 3", **_CH3)
    lambda4: tuple = param([0.55, 0.55, 0.55], gt=0, lt=1, doc="lambda_v4 of (23); Table 3", **_CH3)
    rho_inf: tuple = param([0.68, 0.68, 0.68], gt=0, doc="rho_v_inf of (23); Table 3", **_CH3)
    kappa_c1: tuple = param([0.8, 0.8, 0.8], ge=0, doc="kappa_cv1 of (23); Table 3 (0: a fixed bound)", **_CH3)
    kappa_c2: tuple = param([3.0, 3.0, 3.0], gt=0, doc="kappa_cv2 of (23); Table 3", **_CH3)
    kappa_filter: tuple = param([0.1, 0.1, 0.1], gt=0, doc="filter constant kappa_vc (s) of (38); Table 3", **_CH3)
    # Readings the paper leaves open (NOTES 7-10)
    transform: str = param("symmetric", kind="str", choices=("symmetric", "literal"),
                           doc="NOTES 8: |delta| < varpi with the odd transform, or (22)-(24) as printed")
    velocity_error: str = param("filtered", kind="str", choices=("filtered", "raw"),
                                doc="NOTES 7: v_e = v - alpha_c (DSC, as (42)/(47) differentiate it) or v - alpha")
    release: str = param("instant", kind="str", choices=("instant", "decay"),
                         doc="NOTES 9: how the widened bound returns when saturation ends")
    release_tau: float = param(0.5, gt=0, doc="time constant (s) of release = 'decay'")
    bound_rate: str = param("difference", kind="str", choices=("difference", "transient"),
                            doc="NOTES 10: varpi' in (36): backward difference of varpi, or the exact "
                                "derivative of its transient term")
    # Repairs (docs/diagnosis.md); the defaults are the paper's reading
    los_sign: str = param("paper", kind="str", choices=("paper", "target-ahead"),
                          doc="e = R^T(p - p_t) as printed (10), or R^T(p_t - p)")
    lookahead: float = param(0.0, ge=0, doc="distance L(0) (m) of the LOS target ahead of p_h on its tangent")
    lookahead_final: float = param(0.0, ge=0, doc="L(inf) (m) of a shrinking lookahead (used when lookahead_tau "
                                                  "is finite)")
    lookahead_tau: float = param(INF, gt=0, doc="time constant (s) of L(t) = L_final + (L0 - L_final) e^(-t/tau); "
                                                "inf: constant L")
    range_reference: str = param("constant", kind="str", choices=("constant", "lookahead"),
                                 doc="regulate rho_e to the constant rho_d, or to rho_d(t) = L(t)")
    rho_d: float = param(0.0, ge=0, doc="regulated LOS range (m) for range_reference = 'constant': "
                                        "delta_u = rho_e - rho_d")
    pitch_limit: float = param(INF, gt=0,
                               doc="pitch guard (rad, Assumption 4): alpha_q is kept within "
                                   "[-g (limit + theta), g (limit - theta)]; inf: off")
    pitch_guard_gain: float = param(2.0, gt=0, doc="g (1/s) of the pitch guard")
    alpha_limits: tuple = param([INF, INF, INF], gt=0,
                                doc="|alpha_u| (m/s), |alpha_q|, |alpha_r| (rad/s) limits on the virtual control",
                                **_CH3)
    bound_init: str = param("table", kind="str", choices=("table", "scaled"),
                            doc="lambda3 from Table 3, or per channel so that varpi(0) = ratio |delta(0)|")
    bound_init_ratio: float = param(2.0, gt=1, doc="varpi(0) / |delta(0)| for bound_init = 'scaled'")
    # Never stop inside the envelope (issue 10; docs/diagnosis.md, modes 8-10); the defaults are off
    bound_margin: float = param(1.0, gt=0, le=1,
                                doc="margin guard m: the widening W is lifted so that |delta| <= m varpi at "
                                    "every sample (the judgment mechanism generalised to every cause); "
                                    "1: off, the paper's (widening only while saturated)")
    turn_first: tuple = param([-INF, -INF], kind="floats", length=2,
                              doc="[c_off, c_on]: turn-first guidance for a target behind or abeam; surge and "
                                  "pitch follow the LOS law with weight clip((c - c_off)/(c_on - c_off), 0, 1) "
                                  "(c = cos(theta_e) cos(phi_e) for surge, cos(phi_e) = L_q for pitch) and "
                                  "otherwise hold turn_speed and level the pitch; [-inf, -inf]: off")
    turn_speed: float = param(0.3, ge=0, doc="surge command (m/s) while turning first")
    turn_level_gain: float = param(2.0, gt=0, doc="g (1/s) of alpha_q = -g theta while turning first")
    guidance: str = param("pursuit", kind="str", choices=("pursuit", "along-track"),
                          doc="'pursuit': the LOS aims at p_h + L t and surge regulates rho_e (the paper's "
                              "structure); 'along-track': the LOS aims L ahead of the vehicle's projection on "
                              "the path's tangent and surge regulates the along-track error s = (p - p_h) . t "
                              "(controllers/guidance.py, along_track_point)")
    along_track_cap: float = param(INF, doc="'along-track': the aim point goes at most this far (m) ahead of "
                                            "p_h (a vehicle further ahead turns back); inf: pure path following")
    along_track_slope: float = param(0.0, ge=0, doc="'along-track': c = cot(chi_max) of the lookahead "
                                                     "sqrt(L^2 + c^2 |e_perp|^2), so that the LOS meets the path at "
                                                     "no more than chi_max; 0: off")
    surge_min: float = param(-INF, doc="lower limit (m/s) on alpha_u; -inf: none (the paper's)")
    surge_min_scale: float = param(INF, gt=0, doc="'along-track': the lower limit on alpha_u is surge_min "
                                                  "clip(s / scale, 0, 1), so that only a vehicle ahead of p_h "
                                                  "(s > 0) reverses; inf: surge_min everywhere")
    approach_gain: float = param(0.0, ge=0, doc="'along-track': k (1/s): the lower limit on alpha_u rises by "
                                                "k max(|e_perp| - approach_band, 0) off the path, so that a vehicle ahead of p_h but off "
                                                "the path approaches it instead of waiting; 0: off")
    approach_band: float = param(1.0, ge=0, doc="'along-track': |e_perp| (m) below which approach_gain does "
                                                "not act (near the path the along-track law alone sets the speed)")
    surge_min_width: float = param(0.0, ge=0, doc="width (m/s) of the smooth lower limit on alpha_u "
                                                  "(softplus); 0: a hard limit")
    lookahead_speed_gain: float = param(0.0, ge=0,
                                        doc="k (s) of a speed-scheduled lookahead L = L(t) + k |alpha_c,u|: keeps "
                                            "the LOS target ahead of the pivot point m11 u / d22 at every speed; "
                                            "0: off")
    gain_floor: float = param(0.0, ge=0, lt=1,
                              doc="floor on |L_v| in (36) (the virtual control divides by it): 0: off, "
                                  "the paper's (a run with L_v = 0 stops)")

    def check(self, prefix):
        if self.bound_margin < 1.0 and self.transform != "symmetric":
            raise ScenarioError(f"{prefix}.bound_margin", self.bound_margin,
                                "1 (off) unless transform = 'symmetric' (the guard keeps |delta| < varpi)")
        c_off, c_on = self.turn_first
        if math.isfinite(c_off) or math.isfinite(c_on):
            if not (-1.0 < c_off < c_on <= 1.0):
                raise ScenarioError(f"{prefix}.turn_first", list(self.turn_first),
                                    "[c_off, c_on] with -1 < c_off < c_on <= 1, or [-inf, -inf] (off)")
            if self.los_sign != "target-ahead":
                raise ScenarioError(f"{prefix}.turn_first", list(self.turn_first),
                                    "[-inf, -inf] (off) unless los_sign = 'target-ahead' (the cosines are "
                                    "those of the target seen from the vehicle)")
        if math.isfinite(self.pitch_limit) and not self.pitch_limit < math.pi / 2:
            raise ScenarioError(f"{prefix}.pitch_limit", self.pitch_limit, "0 < pitch_limit < pi/2, or inf (off)")
        if self.ell < 0.5 * self.lambda_z1 ** 2:
            raise ScenarioError(f"{prefix}.ell", self.ell,
                                f"ell >= lambda_z1^2 / 2 = {0.5 * self.lambda_z1 ** 2:g} (Section IV, (52))")
        if not 2.0 * self.theta * (1.0 - self.varphi) < 1.0:
            raise ScenarioError(f"{prefix}.theta", self.theta,
                                f"2 theta (1 - varphi) < 1 so that k(x) is continuous at 0 "
                                f"(varphi = {self.varphi}: theta < {0.5 / (1 - self.varphi):.4g})")


class PaperController(Controller):
    """Event-triggered predefined-time H-infinity control with self-adjusting PPC."""

    Params = PaperParams
    DIAGNOSTICS = ("los", "delta", "bound", "bound_rate", "xi", "alpha", "alpha_c", "velocity_error",
                   "widening", "los_gain", "los_weight")

    def __init__(self, params: PaperParams, scenario, xp, n_runs=None):
        self.p = params
        self.xp = xp
        self.n_runs = n_runs
        self.dt = scenario.simulation.dt
        self.m = scenario.vehicle.m
        self.d = scenario.vehicle.d
        self.restoring = scenario.vehicle.restoring
        self.k_term = self.make_k_term(params)
        self.sign = 1.0 if params.los_sign == "paper" else -1.0
        self.symmetric = params.transform == "symmetric"
        self.decay = math.exp(-self.dt / params.release_tau)
        self.t_inverse = input_inverse(self.m)
        self.pitch_guard = math.isfinite(params.pitch_limit)
        self.filtered = params.velocity_error == "filtered"
        self.decay_release = params.release == "decay"
        self.transient_rate = params.bound_rate == "transient"
        self.scalar = xp.name == "scalar"
        self.margin_guard = params.bound_margin < 1.0
        self.along_track = params.guidance == "along-track"
        self.turn_first = math.isfinite(params.turn_first[1])
        # a turning channel's LOS alpha is weighted by 0, but must stay finite where L_v = 0
        self.floor = max(params.gain_floor, 1e-6) if self.turn_first else params.gain_floor
        # Per-channel constants of the per-sample loop, looked up once.
        p = params
        self.channels = tuple(
            (ch, p.kappa_c1[i], p.kappa_c2[i], p.lambda1[i], p.lambda2[i], p.lambda4[i] * p.rho_inf[i],
             p.kappa_filter[i], p.alpha_limits[i], self.t_inverse[i])
            for i, ch in enumerate("uqr"))
        self.reset()

    @staticmethod
    def make_k_term(params):
        """The predefined-time term used by (36), (39) and (47)."""
        return PredefinedTimeTerm(params.theta, params.varphi, params.zeta, params.Tc).as_function()

    def reset(self):
        self.k = 0
        self.alpha_c = [None, None, None]
        self.widened = [0.0, 0.0, 0.0]
        self.prev_bound = [None, None, None]
        self.prev_v_e = [0.0, 0.0, 0.0]
        self.s0 = None
        self.lambda3 = None
        self.margin_sign = [None, None, None]
        self.failures = FailureCheck(self.xp, self.n_runs)

    def _initialise(self, delta):
        """Quantities fixed by delta(0): sign(delta(0)), lambda3, the literal margin sign."""
        xp, p = self.xp, self.p
        if self.symmetric:
            self.s0 = (1.0, 1.0, 1.0)
        else:
            self.s0 = tuple(xp.where(delta[i] >= 0, 1.0, -1.0) for i in range(3))
        if p.bound_init == "scaled":
            self.lambda3 = tuple(
                self._scaled_lambda3(xp.abs(delta[i]), p.lambda1[i], p.lambda4[i], p.rho_inf[i], self.s0[i])
                for i in range(3))
        else:
            self.lambda3 = p.lambda3

    def _scaled_lambda3(self, delta0_abs, lambda1, lambda4, rho_inf, s0):
        ratio = self.p.bound_init_ratio
        if self.xp.name == "array":
            import numpy as np

            s0 = np.broadcast_to(s0, np.shape(delta0_abs))
            return np.array([lambda3_for_initial_bound(float(a), ratio, lambda1, lambda4, rho_inf, float(s))
                             for a, s in zip(np.atleast_1d(delta0_abs), np.atleast_1d(s0))])
        return lambda3_for_initial_bound(delta0_abs, ratio, lambda1, lambda4, rho_inf, s0)

    def compute(self, t, eta, nu, reference, saturated):
        xp, p = self.xp, self.p
        stage = "guidance"
        try:
            look, look_rate = lookahead_distance(t, p.lookahead, p.lookahead_final, p.lookahead_tau)
            if p.lookahead_speed_gain > 0.0 and self.k > 0:
                look = speed_scheduled_lookahead(xp, look, p.lookahead_speed_gain, self.alpha_c[0])
            if self.along_track:
                target, target_velocity, s_along, L_along, Phi_along, cross = along_track_point(
                    xp, reference, eta, nu, look, look_rate, p.along_track_cap, p.along_track_slope)
            else:
                target, target_velocity, _ = target_point(xp, reference, look, look_rate)
            stage = "LOS errors"
            los, L, Phi = los_errors(xp, eta, nu, target, target_velocity, self.sign)
        except (ArithmeticError, ValueError) as err:
            raise SimulationFailure("u", f"{stage}: {type(err).__name__}: {err}") from None
        # cos of the LOS angle off the body x-axis (turn-first): the LOS's own L_u, before along-track replaces it
        cos_nose = self.sign * L[0]
        if self.along_track:
            delta = (s_along, los[1], los[2])
            L = (L_along, L[1], L[2])
            Phi = (Phi_along, Phi[1], Phi[2])
        elif p.range_reference == "lookahead":
            # delta_u = rho_e - L(t): its derivative carries -L'(t) in the drift Phi_u
            delta = (los[0] - look, los[1], los[2])
            Phi = (Phi[0] - look_rate, Phi[1], Phi[2])
        else:
            delta = (los[0] - p.rho_d, los[1], los[2])
        first = self.k == 0
        if first:
            self._initialise(delta)
        P = drift(xp, eta[3], nu, self.m, self.d, self.restoring)
        vel = (nu[0], nu[3], nu[4])
        rows = []
        # the per-channel state and flags as locals (each self.<name> lookup costs, 45 times a sample)
        alpha_cs, prev_v_e, widened, prev_bound, margin_sign = (self.alpha_c, self.prev_v_e, self.widened,
                                                                self.prev_bound, self.margin_sign)
        s0, lambda3, decay, dt, symmetric = self.s0, self.lambda3, self.decay, self.dt, self.symmetric
        decay_release, transient_rate, guard_pitch, scalar = (self.decay_release, self.transient_rate,
                                                              self.pitch_guard, self.scalar)
        fail = self.failures.fail
        k_term = self.k_term
        filtered = self.filtered
        margin_guard, bound_margin, turn_first, floor_l = self.margin_guard, p.bound_margin, self.turn_first, self.floor
        surge_floor = p.surge_min > -INF
        if turn_first:
            c_off, c_on = p.turn_first
            # cos of the LOS off the body x-axis, and cos(phi_e) = L_q
            weights = (turn_first_weight(xp, cos_nose, c_off, c_on), turn_first_weight(xp, L[1], c_off, c_on), 1.0)
            turn_alpha = (p.turn_speed, -p.turn_level_gain * eta[3])
        else:
            weights = (1.0, 1.0, 1.0)
        for i, (ch, kappa1, kappa2, lambda1, lambda2, floor, kappa_f, limit, t_inv) in enumerate(self.channels):
            stage = "bound (23)"
            try:
                # Judgment mechanism: the bound widens with v_e only while saturated
                # (raw v_e needs this sample's alpha, so it uses the previous sample's v_e).
                if first:
                    v_judge = 0.0 * vel[i]
                elif filtered:
                    v_judge = vel[i] - alpha_cs[i]
                else:
                    v_judge = prev_v_e[i]
                if saturated[i] is False:  # a single run, not saturated: no widening (skips an exp)
                    w = 0.0
                else:
                    w = widening(xp, xp.where(saturated[i], v_judge, 0.0 * v_judge), kappa1, kappa2)
                if decay_release:
                    w = xp.maximum(w, widened[i] * decay)
                trans, trans_rate = transient(xp, t, s0[i], lambda1, lambda2, lambda3[i])
                bound = trans + floor + w
                if margin_guard:
                    w = margin_widening(xp, w, xp.abs(delta[i]), trans + floor, bound_margin)
                    bound = trans + floor + w
                if transient_rate or first:
                    bound_rate = trans_rate
                else:
                    bound_rate = (bound - prev_bound[i]) / dt
                stage = "transform (24)"
                d_i = delta[i]
                xi, gamma, s, margin = transform(xp, d_i, bound, symmetric)
                if first:  # the literal transform's valid side is the one delta(0) is on
                    margin_sign[i] = 1.0 if symmetric else xp.where(margin >= 0, 1.0, -1.0)
                # (a scalar check that holds skips the call; an array one always makes it)
                bad = margin * margin_sign[i] <= 0.0
                if bad is not False:
                    fail(bad, ch, "transform (24) singular: the error reached the bound")
                L_i = L[i]
                if floor_l > 0.0 and not (scalar and abs(L_i) >= floor_l):  # (a scalar above the floor is kept)
                    L_used = gain_floor(xp, L_i, floor_l)
                else:
                    L_used = L_i
                bad = xp.abs(L_used) < 1e-9
                if bad is not False:
                    fail(bad, ch, "LOS gain L_v = 0: virtual control (36) singular")
                stage = "virtual control (36)"
                alpha = virtual_control(xp, k_term, d_i, bound, bound_rate, xi, gamma, s, L_used, Phi[i], p.ell,
                                        limit)
                if turn_first and i < 2:
                    alpha = turn_first_command(xp, weights[i], alpha, turn_alpha[i])
                if i == 0 and surge_floor:
                    lower = p.surge_min
                    if self.along_track and p.surge_min_scale < INF and p.surge_min < 0.0:
                        lower = waiting_floor(xp, lower, s_along, p.surge_min_scale)
                    if self.along_track and p.approach_gain > 0.0:
                        # off the path, approach it: waiting (or reversing) there only moves away
                        lower = lower + p.approach_gain * xp.maximum(cross - p.approach_band, 0.0)
                    alpha = soft_floor(xp, alpha, lower, p.surge_min_width)
                if i == 1 and guard_pitch:
                    alpha = pitch_guard(xp, alpha, eta[3], p.pitch_limit, p.pitch_guard_gain)
                if first:
                    alpha_cs[i] = alpha  # (38): alpha_c(0) = alpha(0)
                alpha_c = alpha_cs[i]
                v_e = vel[i] - (alpha_c if filtered else alpha)
                stage = "filter (38)-(40)"
                alpha_c_rate = filter_rate(xp, k_term, alpha, alpha_c, kappa_f)
                stage = "H-infinity law (47)"
                tau = hinf_law(xp, k_term, t_inv, alpha_c_rate, P[i], gamma, xi, bound, L_i, v_e,
                               p.lambda_z2, p.upsilon)
                bad = tau - tau != 0.0 if scalar else ~xp.isfinite(tau)
                if bad is not False:
                    fail(bad, ch, "non-finite command from the H-infinity law (47)")
            except (ArithmeticError, ValueError) as err:
                raise SimulationFailure(ch, f"{stage}: {type(err).__name__}: {err}") from None
            alpha_cs[i] = alpha_c + dt * alpha_c_rate
            widened[i] = w
            prev_bound[i] = bound
            prev_v_e[i] = v_e
            rows.append((bound, bound_rate, xi, alpha, alpha_c, v_e, tau, w))
        self.k += 1
        o_bound, o_rate, o_xi, o_alpha, o_alpha_c, o_ve, o_tau, o_wid = zip(*rows)  # per channel -> per quantity
        diagnostics = (los, delta, o_bound, o_rate, o_xi, o_alpha, o_alpha_c, o_ve, o_wid, L, weights)
        return ControlOutput(o_tau, o_ve, diagnostics, target)

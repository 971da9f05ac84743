"""Send-on-delta: a channel transmits when its command has moved by ``threshold`` since the last transmission.

    tau_bar_i(t_k) = tau_i(t_k)   if k = 0 or |tau_i(t_k) - tau_bar_i| >= threshold_i,
    tau_bar_i(t_k) = tau_bar_i    otherwise

(Miskowicz 2006; the fixed threshold of Xing et al. 2017 without its
robustifying term).  A compiled trigger plugin: :func:`send_on_delta_update`
is its kernel, and :class:`SendOnDeltaTrigger` declares it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from auv_mujoco.base.params import param
from auv_mujoco.controllers.base import KernelTrigger, TriggerKernelSpec
from auv_mujoco.core.jit import compiled


@dataclass(frozen=True)
class SendOnDeltaParams:
    threshold: tuple = param([1.0, 2.0, 2.0], kind="floats", ge=0, length=3, doc="N, N m, N m per channel")


class SendOnDeltaKernel(NamedTuple):
    threshold: tuple


@compiled
def send_on_delta_update(p, state, k, t, command, velocity_error):
    """``state[0]`` holds tau_bar per channel; returns (held, fired, internal = the threshold)."""
    fired = [False, False, False]
    for i in range(3):
        if k == 0 or abs(command[i] - state[0, i]) >= p.threshold[i]:
            state[0, i] = command[i]
            fired[i] = True
    held = (state[0, 0], state[0, 1], state[0, 2])
    return held, (fired[0], fired[1], fired[2]), p.threshold


class SendOnDeltaTrigger(KernelTrigger):
    Params = SendOnDeltaParams

    def kernel(self) -> TriggerKernelSpec:
        params = SendOnDeltaKernel(tuple(float(x) for x in self.params.threshold))
        return TriggerKernelSpec(send_on_delta_update, params, np.zeros((1, 3)))

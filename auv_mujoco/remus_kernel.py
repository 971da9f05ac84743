"""One REMUS 100 run on the compiled loop: the driver of ``kernel.remus_chunk``.

Per sample the compiled loop runs ``kernel.control_sample`` (the controller's
and the trigger's kernels and the saturation (6)), ``vehicles.remus100.allocate``
(the held torques to rudder, stern planes and propeller, with their physical
saturation, which feeds the judgment mechanism at the next sample) and
``vehicles.remus100.remus_advance`` (RK4 of the 6-DOF model).  The current's
north, east, down velocity is given per sample (the Gauss-Markov speed is drawn
in Python, ``current.CurrentProcess``).  The log row is the paper's row
followed by ``results.REMUS_SERIES`` (phi, p; the commands; the actual
actuator values), as in the Python loop (``simulation.simulate_python``).

The water-speed allocation has no compiled form (``AnalyticPlant.compiled_loop``),
nor do sensors (``simulation.python_only_stage``): they run on the Python loop.
"""

from __future__ import annotations

import numpy as np

from .kernel import CODE


def simulate_remus_compiled(scenario, module, controller, controller_spec, trigger_spec, progress=None):
    """One REMUS 100 run on the compiled loop ``module`` (``simulation.loop_for``): its ``remus_chunk``;
    the same Results as the Python loop."""
    import time

    from .current import CurrentProcess
    from .plants import ode
    from .plants.remus_ode import full_state
    from .results import REMUS_SERIES, Results, column_layout
    from .simulation import CHUNK
    from .uncertainty import UncertaintyStream
    from .vehicles.remus100 import build_model

    sim = scenario.simulation
    n, dt = sim.n_steps, sim.dt
    # the loop kernel of the paper's controller; its plant entry is unused (REMUS's own plant runs here)
    dummy = ode.plant_kernel(
        scenario.with_overrides(
            [("vehicle.model", "paper-5dof"), ("current.speed", 0.0), ("current.variation", "none")]
        )
    )
    lk = module.loop_kernel(scenario, controller_spec, trigger_spec, plant=dummy)
    vm = build_model(scenario.remus100, scenario.actuators)
    mats = vm.mats
    current = CurrentProcess(scenario.current, dt, sim.seed)
    layout = column_layout(controller.DIAGNOSTICS, REMUS_SERIES)
    log = np.zeros((n + 1, layout.width))
    s = full_state(scenario, scenario.initial.eta, scenario.initial.nu, scenario.initial.actuators)
    cs = np.zeros(tuple(controller_spec.state_shape))
    ts = np.array(trigger_spec.initial_state, dtype=float)
    saturated = np.zeros(3, dtype=np.bool_)
    status = np.zeros(3, dtype=np.int64)
    uncertainty = UncertaintyStream(scenario.uncertainty.mode, scenario.uncertainty.delta, sim.seed)
    start = time.perf_counter()
    for k0 in range(0, n + 1, CHUNK):
        k1 = min(n + 1, k0 + CHUNK)
        currents = np.empty((k1 - k0, 3))
        for i in range(k1 - k0):
            currents[i] = current.ned
            current.step()
        module.remus_chunk(
            lk,
            k0,
            k1,
            s,
            cs,
            ts,
            saturated,
            uncertainty.rows(k0, k1)[0],
            status,
            log[k0:k1],
            vm.c,
            mats,
            currents,
            current.profile,
            float(scenario.actuators.allocation_min_speed),
            dt / sim.substeps,
            int(sim.substeps),
        )
        if progress is not None:
            progress(k1, n + 1)
        if status[CODE] != 0:
            break
    wall = time.perf_counter() - start
    code, k, channel = (int(x) for x in status)
    failure = None
    done = n + 1
    if code in (module.REMUS_DIVERGED, module.REMUS_PITCH):
        done = k + 1
        reason = (
            f"non-finite (diverged) state {s.tolist()}"
            if code == module.REMUS_DIVERGED
            else f"pitch theta = {s[4]:.4f} rad reached +-pi/2 (Euler angles singular)"
        )
        failure = {"time": (k + 1) * dt, "channel": "plant", "reason": reason}
    elif code != 0:
        done = k
        failure = {"time": k * dt, "channel": "uqr"[channel], "reason": controller_spec.failure_reason(code)}
    if progress is not None:
        progress(done, n + 1)
    return Results(
        log=log[:done],
        layout=layout,
        scenario=scenario.to_dict(),
        failure=failure,
        wall_time_s=wall,
        plant="RemusAnalyticPlant",
        extra={"engine": "compiled"},
    )

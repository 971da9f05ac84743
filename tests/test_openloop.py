"""``auv-track openloop``: CSV validation (exit 2), zero-order hold, trajectory rows, failures (exit 3)."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from auv_mujoco.studies.openloop import TRAJECTORY_COLUMNS


def write(path, text):
    path.write_text(text)
    return str(path)


def read_traj(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == TRAJECTORY_COLUMNS
    return np.array(rows[1:], dtype=float)


@pytest.mark.parametrize(
    "text, field",
    [
        ("t,delta_r,delta_s\n0,0,0\n", "header"),
        ("t,delta_r,delta_s,n\n0,0,0,abc\n", "column n"),
        ("t,delta_r,delta_s,n\n0,0,0,1\n1,0,0,nan\n", "line 3, column n"),
        ("t,delta_r,delta_s,n\n0,0,0,1\n0.005,0,0,1\n", "line 3, column t"),
        ("t,delta_r,delta_s,n\n1,0,0,1\n0.5,0,0,1\n", "line 3, column t"),
        ("t,delta_r,delta_s,n\n", "at least one data row"),
        ("t,delta_r,delta_s,n\n-1,0,0,1\n", "line 2, column t"),
    ],
)
def test_bad_inputs_exit_2_before_writing(run_cli, tmp_path, text, field):
    out = tmp_path / "out"
    r = run_cli("openloop", "--scenario", "remus100", "--inputs", write(tmp_path / "in.csv", text), "--out", str(out))
    assert r.returncode == 2, r.stderr
    assert field in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_paper_vehicle_columns_are_its_torques(run_cli, tmp_path):
    r = run_cli(
        "openloop",
        "--scenario",
        "paper",
        "--inputs",
        write(tmp_path / "in.csv", "t,delta_r,delta_s,n\n0,0,0,0\n"),
        "--out",
        str(tmp_path / "o"),
    )
    assert r.returncode == 2 and "tau_u" in r.stderr


def test_zero_order_hold_rows_and_columns(run_cli, tmp_path):
    """Rows at the input times only; a held surge force on the paper vehicle (no disturbance, no
    uncertainty, theta = psi = 0) gives m11 u' = tau - d11 u: u(t) = tau/d11 (1 - exp(-d11 t / m11))."""
    text = "t,tau_u,tau_q,tau_r\n0,60,0,0\n0.5,60,0,0\n2.0,0,0,0\n2.25,0,0,0\n"
    r = run_cli(
        "openloop",
        "--scenario",
        "paper",
        "--set",
        'disturbance.model="none"',
        "--set",
        'uncertainty.mode="none"',
        "--set",
        "initial.eta=[0,0,5,0,0]",
        "--inputs",
        write(tmp_path / "in.csv", text),
        "--out",
        str(tmp_path / "o"),
    )
    assert r.returncode == 0, r.stderr
    traj = read_traj(tmp_path / "o" / "trajectory.csv")
    np.testing.assert_allclose(traj[:, 0], [0, 0.5, 2.0, 2.25])
    m11, d11 = 25.0, 30.0
    u = lambda t: 60 / d11 * (1 - math.exp(-d11 * t / m11))
    assert traj[1, 7] == pytest.approx(u(0.5), abs=1e-9)
    assert traj[2, 7] == pytest.approx(u(2.0), abs=1e-9)
    assert traj[3, 7] == pytest.approx(u(2.0) * math.exp(-d11 * 0.25 / m11), abs=1e-9)
    assert np.all(traj[:, [4, 10]] == 0.0)  # phi, p of the 5-DOF vehicle


def test_failure_exits_3_and_keeps_the_rows(run_cli, tmp_path):
    """A huge pitch torque drives theta to pi/2: exit 3, the rows before it saved."""
    text = "t,tau_u,tau_q,tau_r\n0,0,20,0\n1,0,20,0\n30,0,20,0\n"
    r = run_cli(
        "openloop",
        "--scenario",
        "paper",
        "--set",
        "vehicle.restoring=0",
        "--set",
        "vehicle.d=[30,30,30,0,20]",
        "--inputs",
        write(tmp_path / "in.csv", text),
        "--out",
        str(tmp_path / "o"),
    )
    assert r.returncode == 3, r.stderr
    assert "pi/2" in r.stderr
    traj = read_traj(tmp_path / "o" / "trajectory.csv")
    assert traj.shape[0] == 2


def test_remus_embedded_start(run_cli, tmp_path):
    r = run_cli(
        "openloop",
        "--scenario",
        "remus100",
        "--inputs",
        write(tmp_path / "in.csv", "t,delta_r,delta_s,n\n0,0,0,0\n10,0,0,0\n"),
        "--out",
        str(tmp_path / "o"),
    )
    assert r.returncode == 0, r.stderr
    traj = read_traj(tmp_path / "o" / "trajectory.csv")
    np.testing.assert_array_equal(traj[:, 1:], 0.0)  # at rest, level, no current, nothing commanded: stays put

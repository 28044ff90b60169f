"""The baseline PD law (csrc/baseline.c through cosim.controllers.baseline), against what its equations say
at chosen points: no error, a horizontal error, a height error, a velocity spread, and the clip."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.controllers.baseline import BaselineGains, baseline_command

RING = np.array([[3.0, 0.0], [-1.5, 2.598076211353316], [-1.5, -2.598076211353316]])
GAINS = BaselineGains(kp=0.05, kd=0.3, kz=0.1, kdz=0.3, kv=0.5, a_max=0.1)


def command(reference, payload=(0.0, 0.0, 0.5), payload_velocity=(0.0, 0.0, 0.0), velocities=None):
    velocities = np.zeros((3, 2)) if velocities is None else np.asarray(velocities, dtype=float)
    return baseline_command(GAINS, np.asarray(reference, dtype=float), np.asarray(payload, dtype=float),
                            np.asarray(payload_velocity, dtype=float), RING, velocities)


def test_at_the_reference_at_rest_nothing_moves():
    assert np.all(command([0.0, 0.0, 0.5]) == 0.0)


def test_a_horizontal_error_moves_the_formation_alike():
    """0.4 m in x: a_x = kp 0.4 = 0.02 m/s^2 for every robot, no y, no yaw."""
    a = command([0.4, 0.0, 0.5])
    np.testing.assert_allclose(a, np.tile([0.02, 0.0, 0.0], (3, 1)), atol=1e-15)


def test_a_payload_too_low_draws_the_robots_inwards():
    """0.2 m too low: each robot accelerates towards the centroid by kz 0.2 = 0.02 m/s^2 (inwards raises it)."""
    a = command([0.0, 0.0, 0.7])
    radial = RING / np.linalg.norm(RING, axis=1, keepdims=True)
    np.testing.assert_allclose(a[:, 0:2], -0.02 * radial, atol=1e-15)


def test_a_robot_faster_than_the_formation_is_damped_and_the_clip_holds():
    """Robot 1 at 0.1 m/s in x, the others still: robot 1 gets -kv (0.1 - 0.1/3), the others +kv 0.1/3; a 10 m
    error is clipped to a_max on each axis."""
    a = command([0.0, 0.0, 0.5], velocities=[[0.1, 0.0], [0.0, 0.0], [0.0, 0.0]])
    assert a[0, 0] == pytest.approx(-0.5 * (0.1 - 0.1 / 3), rel=1e-12)
    assert a[1, 0] == pytest.approx(0.5 * 0.1 / 3, rel=1e-12) and a[2, 0] == pytest.approx(0.5 * 0.1 / 3, rel=1e-12)
    assert np.all(np.abs(command([10.0, -10.0, 0.5])[:, 0:2]) == 0.1)

# SPDX-License-Identifier: BSD-3-Clause
# CurvatureSpeedLimiter from Python: a flat map allows the planner's speed, a bump lowers the
# profile over it (and only near it), the (M, 2) path's heading follows the path, and bad input
# raises with the C++ message.
import numpy as np
import pytest

import undergrowth as ug


def maps(bump):
    geometry = ug.GridGeometry((0.0, -3.0), 0.1, 60, 300)  # 30 m x 6 m
    x = (np.arange(300) + 0.5) * 0.1
    height = np.zeros((60, 300), dtype=np.float32)
    if bump:  # a 0.15 m high, 1 m long cosine bump across the track at x = 15 m
        profile = np.where(np.abs(x - 15.0) < 0.5, 0.075 * (1 + np.cos(2 * np.pi * (x - 15.0))), 0)
        height += profile.astype(np.float32)[None, :]
    return height, geometry


def test_flat_map_allows_the_planner_speed_and_a_bump_slows_down():
    limiter = ug.CurvatureSpeedLimiter(ug.example_vehicle(), {"v_cap": 4.0})
    path = np.stack([np.linspace(2.0, 26.0, 241), np.zeros(241)], axis=1)
    flat = limiter.limit(path, *maps(False), planner_speed=3.0)
    assert flat["command"] == pytest.approx(3.0)
    assert np.all(flat["profile"] <= 3.0 + 1e-9)
    assert np.allclose(flat["yaw"], 0.0)  # heading along +x
    bumpy = limiter.limit(path, *maps(True), planner_speed=3.0)
    s, v = bumpy["s"], bumpy["profile"]
    assert v.min() < 2.0  # slows down for the bump ...
    # ... where a wheel meets it (front wheels 1.9 m ahead of the base), not far from it
    assert s[np.argmin(v)] + 2.0 == pytest.approx(15.0 - 1.9, abs=2.5)
    assert bumpy["wheel_v_max"].shape == (len(s), 4)


def test_limiter_inputs_are_checked():
    with pytest.raises(RuntimeError, match="unknown key 'a_maxx'"):
        ug.CurvatureSpeedLimiter(ug.example_vehicle(), {"a_maxx": 1.0})
    limiter = ug.CurvatureSpeedLimiter(ug.example_vehicle(), "a_max: 2.0\n")
    height, geometry = maps(False)
    with pytest.raises(ValueError, match="path: expected an \\(M, 2\\)"):
        limiter.limit(np.zeros((5, 4)), height, geometry, 3.0)
    with pytest.raises(ValueError, match="height: expected a \\(60, 300\\) array"):
        limiter.limit(np.zeros((5, 2)), height[:, :10], geometry, 3.0)

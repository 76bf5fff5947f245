# SPDX-License-Identifier: BSD-3-Clause
# The Python module against the C++ library: the same frames give a bit-identical map, points are
# read in place whatever their layout, update() releases the GIL, and bad input raises with the
# C++ message.
import struct
import subprocess
import threading
import time

import numpy as np
import pytest

import undergrowth as ug

CONFIG = "grid:\n  seed: 7\n  threads: 1\n"


def run_python(ds, points_of=lambda p: p, config=CONFIG):
    est = ug.OnlineGroundEstimator(ds.vehicle, ug.EstimatorParams(config))
    for k in range(len(ds)):
        f = ds[k]
        est.update(points_of(f["points"]), f["T_world_sensor"], f["T_world_base"], f["time"])
    return est


def test_python_loop_is_bit_identical_to_cpp(tiny, estimator_loop, tmp_path):
    config = tmp_path / "config.yaml"
    config.write_text(CONFIG)
    out = tmp_path / "cpp.bin"
    subprocess.run([estimator_loop, str(tiny), str(config), str(out)], check=True)
    raw = out.read_bytes()
    rows, cols = struct.unpack("<ii", raw[:8])
    cpp = np.frombuffer(raw[8:], dtype=np.float32).reshape(2, rows, cols)

    est = run_python(ug.Dataset(tiny))
    height, std = est.height(), est.height_std()
    assert height.shape == (rows, cols) and height.dtype == np.float32
    assert np.isfinite(height).sum() > 1000  # the run estimated something
    assert height.tobytes() == cpp[0].tobytes()  # bit-identical, NaN included
    assert std.tobytes() == cpp[1].tobytes()


def test_strided_and_structured_points_give_the_same_map(tiny):
    ds = ug.Dataset(tiny)
    reference = run_python(ds).height()

    def padded_rows(p):  # an (N, 3) view into wider float64 rows: row stride 48 bytes
        wide = np.zeros((len(p), 6))
        wide[:, 2:5] = p
        view = wide[:, 2:5]
        assert not view.flags["C_CONTIGUOUS"] and view.strides == (48, 8)
        return view

    def cloud2(p):  # a PointCloud2-like record: intensity first, float32 x y z, padding, ring
        dt = np.dtype({"names": ["intensity", "x", "y", "z", "ring"],
                       "formats": ["<f4", "<f4", "<f4", "<f4", "<u2"],
                       "offsets": [0, 4, 8, 12, 20], "itemsize": 32})
        rec = np.zeros(len(p), dtype=dt)
        rec["x"], rec["y"], rec["z"] = p[:, 0], p[:, 1], p[:, 2]
        return rec

    def every_other(p):  # a strided 1-D structured array (step 2 over a doubled buffer)
        rec = np.zeros(2 * len(p), dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("t", "<f8")])
        rec["x"][::2], rec["y"][::2], rec["z"][::2] = p[:, 0], p[:, 1], p[:, 2]
        return rec[::2]

    for layout in (padded_rows, cloud2, every_other):
        assert run_python(ds, layout).height().tobytes() == reference.tobytes(), layout.__name__


def test_update_releases_the_gil():
    est = ug.OnlineGroundEstimator(ug.example_vehicle(), ug.EstimatorParams(CONFIG))
    xs, ys = np.meshgrid(np.arange(0.0, 9.0, 0.005), np.arange(-4.0, 4.0, 0.005))
    points = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, -1.5)], axis=1)  # 2.9 M points
    T_ws = np.eye(4)
    T_ws[2, 3] = 1.5
    ticks = [0]
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            ticks[0] += 1

    t = threading.Thread(target=spin)
    t.start()
    try:
        time.sleep(0.05)
        before = ticks[0]
        start = time.perf_counter()
        est.update(points, T_ws, np.eye(4), 0.0)
        elapsed = time.perf_counter() - start
        during = ticks[0] - before
    finally:
        stop.set()
        t.join()
    # Holding the GIL, the other thread could run only at the few switch points before and after
    # the call (a few thousand ticks at most); released, it spins for the whole update.
    assert elapsed > 0.05
    assert during > 100000 * elapsed


def test_bad_inputs_raise_with_the_cpp_message(tiny):
    est = ug.OnlineGroundEstimator(ug.example_vehicle())
    pts = np.zeros((10, 3))
    eye = np.eye(4)
    with pytest.raises(ValueError, match="points: expected an \\(N, 3\\) array"):
        est.update(np.zeros((10, 4)), eye, eye, 0.0)
    with pytest.raises(ValueError, match="expected float32 or float64, got dtype int32"):
        est.update(pts.astype(np.int32), eye, eye, 0.0)
    with pytest.raises(ValueError, match="column-major"):
        est.update(np.asfortranarray(np.ones((10, 3))), eye, eye, 0.0)
    with pytest.raises(ValueError, match="no field 'z'"):
        est.update(np.zeros(5, dtype=[("x", "f4"), ("y", "f4")]), eye, eye, 0.0)
    with pytest.raises(ValueError, match="same type"):
        est.update(np.zeros(5, dtype=[("x", "f4"), ("y", "f4"), ("z", "f8")]), eye, eye, 0.0)
    with pytest.raises(ValueError, match="T_world_sensor: expected a 4x4 array"):
        est.update(pts, np.eye(3), eye, 0.0)
    bad = eye.copy()
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="T_world_base is not finite"):
        est.update(pts, eye, bad, 0.0)
    est.update(pts, eye, eye, 1.0)
    with pytest.raises(ValueError, match="time went backwards"):
        est.update(pts, eye, eye, 0.5)
    with pytest.raises(RuntimeError, match="unknown key 'grid.sigma_gg'"):
        ug.EstimatorParams({"grid": {"sigma_gg": 1.0}})
    with pytest.raises(RuntimeError, match="grid.sigma_g"):
        ug.EstimatorParams({"grid": {"sigma_g": "wide"}})
    with pytest.raises(ValueError, match="wheels"):
        ug.VehicleGeometry(np.zeros((0, 2)))
    with pytest.raises(RuntimeError, match="no_such_folder"):
        ug.Dataset(tiny.parent / "no_such_folder")
    with pytest.raises(IndexError):
        ug.Dataset(tiny)[10**6]


def test_params_from_dict_and_yaml_agree():
    a = ug.EstimatorParams({"grid": {"sigma_g": 0.05, "seed": 3}, "grid_anchor": [0.5, 0.25]})
    b = ug.EstimatorParams("grid:\n  sigma_g: 0.05\n  seed: 3\ngrid_anchor: [0.5, 0.25]\n")
    assert a.yaml() == b.yaml()
    assert "sigma_g: 0.05" in a.yaml() and a.yaml() != ug.EstimatorParams().yaml()
    assert ug.EstimatorParams(a.yaml()).yaml() == a.yaml()  # round trip


def test_model_save_load_and_metrics(tiny, tmp_path):
    ds = ug.Dataset(tiny)
    est = run_python(ds)
    model = est.model
    assert model.sample_weight > 0 and model.counts.shape == model.bin_centers.shape
    model.save(tmp_path / "model.txt")
    loaded = ug.HeightModel.load(tmp_path / "model.txt")
    assert np.array_equal(loaded.counts, model.counts)
    warm = ug.OnlineGroundEstimator(ds.vehicle, ug.EstimatorParams(CONFIG), warm_start=loaded)
    assert warm.model.sample_weight > 0
    truth = np.array([[0.0, 1.0], [np.nan, 2.0]], dtype=np.float32)
    estimate = np.array([[0.1, 1.0], [5.0, np.nan]], dtype=np.float32)
    cells = ug.common_cells(truth, [estimate])
    assert cells.tolist() == [[True, True], [False, False]]
    m = ug.error_metrics(estimate, truth, cells)
    assert m["cells"] == 2 and m["mean_error"] == pytest.approx(0.05, abs=1e-6)
    assert m["rmse"] == pytest.approx(np.sqrt(0.01 / 2), abs=1e-6)

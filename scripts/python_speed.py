#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""The Python loop over OnlineGroundEstimator.update against the C++ loop on the same frames.

    PYTHONPATH=build/release/apps/python python3 scripts/python_speed.py DATASET \
        [--loop build/release/tests/estimator_loop] [--runs 5] [--threads 1]

Both read every frame first and time only the update loop (same frames, parameters, seed and
threads; the C++ side is tests/python/estimator_loop). Runs alternate C++ and Python; prints each
pair and the median ratio Python / C++.
"""
import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import undergrowth as ug


def python_loop(dataset, config):
    est = ug.OnlineGroundEstimator(dataset.vehicle, ug.EstimatorParams(config))
    frames = [dataset[k] for k in range(len(dataset))]
    start = time.perf_counter()
    for f in frames:
        est.update(f["points"], f["T_world_sensor"], f["T_world_base"], f["time"])
    return 1000.0 * (time.perf_counter() - start), est.height()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--loop", default="build/release/tests/estimator_loop")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    config = f"grid:\n  seed: 1\n  threads: {args.threads}\n"
    dataset = ug.Dataset(args.dataset)
    ratios = []
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "config.yaml"
        cfg.write_text(config)
        for run in range(args.runs):
            out = subprocess.run([args.loop, args.dataset, str(cfg), str(Path(tmp) / "h.bin")],
                                 check=True, capture_output=True, text=True).stdout
            cpp_ms = float(out.split()[-1])
            py_ms, _ = python_loop(dataset, config)
            ratios.append(py_ms / cpp_ms)
            print(f"run {run + 1}: C++ {cpp_ms:.1f} ms, Python {py_ms:.1f} ms "
                  f"({len(dataset)} updates), ratio {ratios[-1]:.3f}")
    print(f"median ratio Python / C++ over {args.runs} runs: {statistics.median(ratios):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

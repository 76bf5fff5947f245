#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""The Python loop over OnlineGroundEstimator.update against the C++ loop on the same frames.

    PYTHONPATH=build/release/apps/python python3 scripts/python_speed.py DATASET \
        [--loop build/release/tests/estimator_loop] [--runs 5] [--threads 1]

Both read every frame first and time only the update loop (same frames, parameters, seed and
threads; the C++ side is tests/python/estimator_loop). Runs alternate C++ and Python; prints each
pair and the median ratios Python / C++ of wall time and of process CPU time (with --threads 1 the
loop's own work, which load from other processes on the machine disturbs far less).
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
    cpu_start = time.process_time()
    for f in frames:
        est.update(f["points"], f["T_world_sensor"], f["T_world_base"], f["time"])
    cpu_ms = 1000.0 * (time.process_time() - cpu_start)
    return 1000.0 * (time.perf_counter() - start), cpu_ms, est.height()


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
    cpu_ratios = []
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "config.yaml"
        cfg.write_text(config)
        for run in range(args.runs):
            out = subprocess.run([args.loop, args.dataset, str(cfg), str(Path(tmp) / "h.bin")],
                                 check=True, capture_output=True, text=True).stdout
            fields = dict(line.split() for line in out.splitlines() if line.startswith("update_"))
            cpp_ms = float(fields["update_loop_ms"])
            cpp_cpu_ms = float(fields["update_loop_cpu_ms"])
            py_ms, py_cpu_ms, _ = python_loop(dataset, config)
            ratios.append(py_ms / cpp_ms)
            cpu_ratios.append(py_cpu_ms / cpp_cpu_ms)
            print(f"run {run + 1}: C++ {cpp_ms:.1f} ms ({cpp_cpu_ms:.1f} CPU), Python "
                  f"{py_ms:.1f} ms ({py_cpu_ms:.1f} CPU), {len(dataset)} updates; ratio wall "
                  f"{ratios[-1]:.3f}, CPU {cpu_ratios[-1]:.3f}")
    print(f"median ratio Python / C++ over {args.runs} runs: wall {statistics.median(ratios):.3f}, "
          f"CPU {statistics.median(cpu_ratios):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Per-cell ground estimates against the truth, without the grid: why a map can lose to the median.

    PYTHONPATH=build/release/apps/python python3 scripts/cell_location_study.py DATASET RUN_OUT \
        [--every 5]

DATASET is a dataset folder with ground truth, RUN_OUT the folder `undergrowth run` wrote for it
(its height_model.txt is the model learned over the drive). On every N-th row and column of the
truth raster it takes each cell's points (all frames, world frame) and estimates the cell's
ground as: their median; their mean; and the maximum-likelihood shift of the learned model
(each point counted once, no smoothing, no bounds: the data term of Eq. 3 alone, on a 1 mm grid,
with the model interpolated between bin centres as the estimator does). It prints ME, RMSE and
the spread (SD) of each against the truth [mm], and where the wheels' contact plane lies against
the truth near cell centres, with the model's mean, median and mode; and how far the base plane
misses the truth under each wheel, in all and in the part no plane through the wheels explains
(the terrain's twist under a rigid chassis).
"""
import argparse

import numpy as np

import undergrowth as ug


def read_model(path):
    """Bin centres [m] and normalised density of a height_model.txt (floor included)."""
    text = open(path).read()
    head, tail = text.split("counts")
    values = {}
    for line in head.splitlines():
        parts = line.split()
        if len(parts) == 2:
            values[parts[0]] = parts[1]
    bins = int(values["num_bins"])
    bin_size = float(values["bin_size"])
    floor = float(values["floor_fraction"])
    counts = np.array([float(x) for x in tail.split()[:bins]])
    centres = float(values["min_offset"]) + (np.arange(bins) + 0.5) * bin_size
    density = (1.0 - floor) * counts / counts.sum() + floor / bins
    return centres, density


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("run_out")
    parser.add_argument("--every", type=int, default=5, help="every N-th row and column")
    args = parser.parse_args()

    ds = ug.Dataset(args.dataset)
    truth, g = ds.ground_truth()
    ox, oy, res = g.origin[0], g.origin[1], g.resolution
    centres, density = read_model(f"{args.run_out}/height_model.txt")
    log_m = np.log(density)

    points = {}
    contact = []
    wheels = np.array(ds.vehicle.wheels)
    # Residual space of the least-squares plane through the wheel positions (I - H): the part of
    # the wheels' offsets from the base plane that no plane (no pose) explains.
    A = np.column_stack([np.ones(len(wheels)), wheels[:, 0], wheels[:, 1]])
    residual_maker = np.eye(len(wheels)) - A @ np.linalg.pinv(A)
    plane_offsets = []

    def truth_at(x, y):  # bilinear between cell centres; NaN outside
        u, v = (x - ox) / res - 0.5, (y - oy) / res - 0.5
        c0, r0 = int(np.floor(u)), int(np.floor(v))
        if c0 < 0 or r0 < 0 or c0 + 1 >= g.cols or r0 + 1 >= g.rows:
            return np.nan
        fu, fv = u - c0, v - r0
        return ((1 - fu) * (1 - fv) * truth[r0, c0] + fu * (1 - fv) * truth[r0, c0 + 1] +
                (1 - fu) * fv * truth[r0 + 1, c0] + fu * fv * truth[r0 + 1, c0 + 1])
    for k in range(len(ds)):
        frame = ds[k]
        T = frame["T_world_sensor"]
        p = frame["points"] @ T[:3, :3].T + T[:3, 3]
        c = np.floor((p[:, 0] - ox) / res).astype(int)
        r = np.floor((p[:, 1] - oy) / res).astype(int)
        keep = (c >= 0) & (c < g.cols) & (r >= 0) & (r < g.rows)
        keep &= (r % args.every == 0) & (c % args.every == 0)
        for cell, z in zip((r * g.cols + c)[keep], p[keep, 2]):
            points.setdefault(int(cell), []).append(z)
        Tb = frame["T_world_base"]
        offsets = []  # the base plane against the truth under each wheel
        for w in wheels:
            q = Tb[:3, :3] @ np.array([w[0], w[1], 0.0]) + Tb[:3, 3]
            offsets.append(q[2] - truth_at(q[0], q[1]))
            # The contact plane at the wheel, where it lies near a cell centre.
            cc, rr = int(np.floor((q[0] - ox) / res)), int(np.floor((q[1] - oy) / res))
            if 0 <= cc < g.cols and 0 <= rr < g.rows:
                dx, dy = q[0] - (ox + (cc + 0.5) * res), q[1] - (oy + (rr + 0.5) * res)
                if abs(dx) < 0.02 and abs(dy) < 0.02:
                    contact.append(q[2] - truth[rr, cc])
        if np.all(np.isfinite(offsets)):
            plane_offsets.append(offsets)

    shifts = np.arange(-0.08, 0.08, 0.001)
    errors = {"median": [], "mean": [], "learned model, maximum likelihood": []}
    for cell, z in points.items():
        if len(z) < 5:
            continue
        z = np.array(z)
        t = truth.flat[cell]
        errors["median"].append(np.median(z) - t)
        errors["mean"].append(z.mean() - t)
        ll = np.interp(z[None, :] - (t + shifts)[:, None], centres, log_m).sum(axis=1)
        errors["learned model, maximum likelihood"].append(shifts[ll.argmax()])
    print(f"{len(errors['median'])} cells (every {args.every}th row and column, >= 5 points)")
    for name, e in errors.items():
        e = 1e3 * np.array(e)
        print(f"  {name:36s} ME {e.mean():6.1f}  RMSE {np.sqrt((e ** 2).mean()):6.1f}  "
              f"SD {e.std():6.1f} mm")
    contact = 1e3 * np.array(contact)
    m = density / density.sum()
    cdf = np.cumsum(m)
    print(f"contact plane - truth near cell centres ({len(contact)} wheel positions): "
          f"median {np.median(contact):.1f} mm, mean {contact.mean():.1f} mm")
    if plane_offsets:
        o = 1e3 * np.array(plane_offsets)
        r = o @ residual_maker.T
        print(f"base plane - truth at the wheels ({len(o)} poses with every wheel on the truth): "
              f"mean {o.mean():.1f} mm, SD {o.std():.1f} mm; the part no plane explains "
              f"(twist): SD {r.std():.1f} mm")
    print(f"learned model: mean {1e3 * (m * centres).sum():.1f} mm, median bin "
          f"{1e3 * centres[np.searchsorted(cdf, 0.5)]:.1f} mm, mode bin "
          f"{1e3 * centres[m.argmax()]:.1f} mm")


if __name__ == "__main__":
    main()

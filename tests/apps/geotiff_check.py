#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Checks a run's GeoTIFF rasters with GDAL's own tools (gdal-bin), as a GIS would read them.

    geotiff_check.py OUT EPSG

For OUT/ground.tif and the other rasters: gdalinfo -json reports the EPSG code, a positive y
pixel size, and the extent of OUT/ground.yaml (origin, resolution, rows, cols). For one finite
cell of ground.tif, gdallocationinfo -geoloc at the cell centre's world position returns the
same value as reading that pixel directly, and the pixel is the one ground.yaml puts there.
Exit 0 when all hold; 1 with a message naming the file otherwise.
"""
import json
import math
import re
import subprocess
import sys
from pathlib import Path


def fail(message):
    print(f"geotiff_check: {message}", file=sys.stderr)
    sys.exit(1)


def gdal(*args):
    out = subprocess.run(args, capture_output=True, text=True)
    if out.returncode != 0:
        fail(f"{' '.join(args)}: {out.stderr.strip()}")
    return out.stdout


def main():
    out, epsg = Path(sys.argv[1]), int(sys.argv[2])
    text = (out / "ground.yaml").read_text()
    number = lambda key: float(re.search(rf"^{key}:\s*([-+0-9.eE]+)", text, re.M).group(1))
    ox, oy = map(float, re.search(r"^origin:\s*\[([^,]+),([^\]]+)\]", text, re.M).groups())
    res, rows, cols = number("resolution"), int(number("rows")), int(number("cols"))
    for name in ["ground.tif", "ground_std.tif", "ground_state.tif", "baseline_median.tif"]:
        info = json.loads(gdal("gdalinfo", "-json", str(out / name)))
        wkt = info.get("coordinateSystem", {}).get("wkt", "")
        if f'ID["EPSG",{epsg}]' not in wkt:
            fail(f"{out / name}: gdalinfo does not report EPSG:{epsg}")
        gt = info["geoTransform"]  # x0, dx, rx, y0, ry, dy
        if not (math.isclose(gt[0], ox, abs_tol=1e-6) and math.isclose(gt[3], oy, abs_tol=1e-6)):
            fail(f"{out / name}: origin {gt[0]}, {gt[3]} is not ground.yaml's {ox}, {oy}")
        if not (math.isclose(gt[1], res) and math.isclose(gt[5], res) and gt[2] == gt[4] == 0):
            fail(f"{out / name}: pixel size {gt[1]} x {gt[5]}: expected {res} x +{res}")
        if info["size"] != [cols, rows]:
            fail(f"{out / name}: size {info['size']} is not ground.yaml's {cols} x {rows}")
    ground = str(out / "ground.tif")
    for row in range(rows // 2, rows):
        for col in range(cols // 2, cols):
            value = gdal("gdallocationinfo", "-valonly", ground, str(col), str(row)).strip()
            if value and value.lower() != "nan":
                x, y = ox + (col + 0.5) * res, oy + (row + 0.5) * res
                at = gdal("gdallocationinfo", "-valonly", "-geoloc", ground, repr(x), repr(y))
                if at.strip() != value:
                    fail(f"{ground}: {at.strip()} at world ({x}, {y}), but pixel ({col}, {row}) "
                         f"holds {value}")
                print(f"{ground}: EPSG:{epsg}, +y pixels; world ({x:.3f}, {y:.3f}) -> {value}")
                return 0
    fail(f"{ground}: no finite cell found")


if __name__ == "__main__":
    sys.exit(main())

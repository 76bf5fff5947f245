#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Writes the seed corpus of fuzz_las (tests/fuzz/corpus/las/): three tiny valid LAS files.

Run from the repository root: python3 tests/fuzz/las_seeds.py
"""
import struct
from pathlib import Path

RECORD = [20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67]
HEADER = {0: 227, 1: 227, 2: 227, 3: 235, 4: 375}


def las(minor, fmt, points, extra=0, vlr=b"", legacy=True, tail=b"", evlr_at_end=False):
    """LAS 1.<minor> bytes; points are (x, y, z) in metres, scale 0.01 around a UTM offset."""
    header = HEADER[minor]
    stride = RECORD[fmt] + extra
    scale = (0.01, 0.01, 0.01)
    offset = (500000.0, 5400000.0, 0.0)
    raw = [tuple(round((p[k] - offset[k]) / scale[k]) for k in range(3)) for p in points]
    stored = [tuple(offset[k] + scale[k] * r[k] for k in range(3)) for r in raw]
    h = bytearray(header)
    h[0:4] = b"LASF"
    h[24], h[25] = 1, minor
    h[26:26 + 16] = b"undergrowth seed"
    struct.pack_into("<HIIBHI", h, 94, header, header + len(vlr), 1 if vlr else 0, fmt, stride,
                     len(points) if (legacy or minor < 4) else 0)
    struct.pack_into("<3d3d", h, 131, *scale, *offset)
    for k in range(3):
        struct.pack_into("<2d", h, 179 + 16 * k, max(s[k] for s in stored),
                         min(s[k] for s in stored))
    body = b"".join(struct.pack("<3i", *r) + bytes([0x41 + i]) * (stride - 12)
                    for i, r in enumerate(raw))
    end = header + len(vlr) + len(body)
    if minor >= 4:
        struct.pack_into("<QIQ", h, 235, end if evlr_at_end else 0, 1 if evlr_at_end else 0,
                         len(points))
    return bytes(h) + vlr + body + tail


def main():
    out = Path("tests/fuzz/corpus/las")
    out.mkdir(parents=True, exist_ok=True)
    pts = [(512345.67, 5412345.89, 301.23), (512346.5, 5412340.25, 300.75)]
    (out / "v12_format1.las").write_bytes(las(2, 1, pts))
    vlr = struct.pack("<H16sHH32s", 0, b"undergrowth", 1, 4, b"seed vlr") + b"abcd"
    (out / "v13_format3_extra_vlr.las").write_bytes(las(3, 3, pts[:1], extra=4, vlr=vlr))
    evlr = struct.pack("<H16sHQ32s", 0, b"undergrowth", 2, 2, b"seed evlr") + b"ev"
    (out / "v14_format6_count64_evlr.las").write_bytes(
        las(4, 6, pts, legacy=False, tail=evlr, evlr_at_end=True))


if __name__ == "__main__":
    main()

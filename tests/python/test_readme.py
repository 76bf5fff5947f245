# SPDX-License-Identifier: BSD-3-Clause
# README.md's Python example, run as written (in a scratch folder that sees the repository's
# data/): it must run, score the proposed map and the median on the same cells, and write its
# figure.
import os
import re
import subprocess
import sys


def test_readme_python_example_runs(repo, tmp_path):
    readme = (repo / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, re.S)
    assert len(blocks) == 1, "README.md should hold exactly one python block"
    (tmp_path / "data").symlink_to(repo / "data")
    script = tmp_path / "example.py"
    script.write_text(blocks[0])
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, env=dict(os.environ, MPLBACKEND="Agg"), timeout=300)
    assert out.returncode == 0, out.stderr
    lines = dict(line.split(" ", 1) for line in out.stdout.strip().splitlines())
    proposed, median = eval(lines["proposed"]), eval(lines["median"])  # printed dicts
    assert proposed["cells"] == median["cells"] > 1000
    assert proposed["rmse"] < median["rmse"]  # the stubble's median sits on the canopy
    assert (tmp_path / "ground_python.png").stat().st_size > 10000

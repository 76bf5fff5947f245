# SPDX-License-Identifier: BSD-3-Clause
# pytest fixtures for the `undergrowth` module's tests (run by ctest: tests/cmake/python.cmake
# puts the built module on PYTHONPATH and names the C++ reference loop and the repository).
import os
import pathlib

import pytest


@pytest.fixture(scope="session")
def repo():
    return pathlib.Path(os.environ.get("UNDERGROWTH_SOURCE_DIR", pathlib.Path(__file__).parents[2]))


@pytest.fixture(scope="session")
def tiny(repo):
    return repo / "data" / "tiny_stubble"


@pytest.fixture(scope="session")
def estimator_loop():
    path = os.environ.get("UNDERGROWTH_ESTIMATOR_LOOP")
    if not path:
        pytest.fail("UNDERGROWTH_ESTIMATOR_LOOP is not set (run the tests through ctest)")
    return path

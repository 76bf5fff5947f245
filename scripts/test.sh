#!/usr/bin/env bash
# Set-up (packages, configure, build with warnings as errors) and the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh build/test -DUNDERGROWTH_WERROR=ON
ctest --test-dir build/test --output-on-failure -j"$(nproc)"

#!/usr/bin/env bash
# Set-up (packages, configure, build) and the main job: `undergrowth demo`.
# Usage: bash scripts/demo.sh [demo flags...], e.g. --out demo_out
set -euo pipefail
cd "$(dirname "$0")/.."
# Only what the demo needs: the libraries and the CLI (no tests, no micro-benchmarks).
bash scripts/setup.sh build/release -DUNDERGROWTH_BUILD_TESTS=OFF -DUNDERGROWTH_BUILD_BENCHMARKS=OFF >&2
./build/release/apps/cli/undergrowth demo "$@"

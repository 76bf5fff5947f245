#!/usr/bin/env bash
# Set-up (packages, configure, build) and the main job: `undergrowth demo`.
# Usage: bash scripts/demo.sh [demo flags...], e.g. --out demo_out
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh build/release >&2
./build/release/apps/cli/undergrowth demo "$@"

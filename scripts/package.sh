#!/usr/bin/env bash
# Debian packages from a configured and built tree (default build/test, as scripts/test.sh makes):
#   scripts/package.sh OUTDIR [BUILD_DIR]
# writes libundergrowth-dev_<version>_amd64.deb, undergrowth_<version>_amd64.deb and
# python3-undergrowth_<version>_amd64.deb into OUTDIR (dpkg-shlibdeps from dpkg-dev computes the
# shared-library Depends). Install them with `apt-get install ./OUTDIR/*.deb`.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: scripts/package.sh OUTDIR [BUILD_DIR]}
build=${2:-build/test}
[ -f "$build/CPackConfig.cmake" ] || { echo "package.sh: $build is not configured (run scripts/test.sh or scripts/setup.sh first)" >&2; exit 1; }
command -v dpkg-shlibdeps >/dev/null || { echo "package.sh: dpkg-shlibdeps missing: apt-get install dpkg-dev" >&2; exit 1; }
cmake --build "$build" -j"$(nproc)"
mkdir -p "$out"
out=$(cd "$out" && pwd)
(cd "$build" && cpack -G DEB -B "$out/_cpack" >/dev/null)
mv "$out"/_cpack/*.deb "$out"/
rm -rf "$out/_cpack"
ls -1 "$out"/*.deb

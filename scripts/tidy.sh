#!/usr/bin/env bash
# clang-tidy (.clang-tidy's checks, warnings as errors) on the C++ files a change touches.
#   scripts/tidy.sh BUILD_DIR [BASE]   files changed between BASE (default HEAD~1) and the work tree
#   scripts/tidy.sh BUILD_DIR --all    every translation unit of BUILD_DIR
# BUILD_DIR must be configured with the tests and the header check (compile_commands.json): a
# changed public header is checked through its header-check translation unit, a changed apps/ or
# src/ header through the .cpp files next to it that include it.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?usage: scripts/tidy.sh BUILD_DIR [BASE|--all]}
base=${2:-HEAD~1}
db="$build/compile_commands.json"
[ -f "$db" ] || { echo "tidy: $db not found (configure $build first)" >&2; exit 1; }
tidy=$(command -v clang-tidy-14 || command -v clang-tidy) || { echo "tidy: clang-tidy-14 not installed" >&2; exit 1; }

# Every translation unit the build knows, as absolute paths.
mapfile -t units < <(python3 -c 'import json,sys; [print(e["file"]) for e in json.load(open(sys.argv[1]))]' "$db" | sort -u)

if [ "$base" = "--all" ]; then
  files=(); for f in "${units[@]}"; do case "$f" in */headers/*_b.cpp) ;; *) files+=("$f") ;; esac; done
else
  if ! git rev-parse -q --verify "$base^{commit}" >/dev/null; then
    echo "tidy: no revision $base; nothing to compare with, checking nothing"; exit 0
  fi
  files=()
  while IFS= read -r f; do
    [ -f "$f" ] || continue
    case "$f" in
      *.cpp) files+=("$PWD/$f") ;;
      include/undergrowth/*.hpp)
        ident=$(python3 -c 'import re,sys; print(re.sub(r"[^A-Za-z0-9_]", "_", sys.argv[1]))' "${f#include/}")
        tu="$PWD/$build/tests/headers/${ident}_a.cpp"
        [ -f "$tu" ] && files+=("$tu") ;;
      *.hpp)
        name=$(basename "$f")
        while IFS= read -r user; do files+=("$PWD/$user"); done \
          < <(grep -l "#include \".*$name\"" "$(dirname "$f")"/*.cpp 2>/dev/null || true) ;;
    esac
  done < <(git diff --name-only "$base" -- '*.cpp' '*.hpp')
  # Only files the build compiles (tests/fuzz without the fuzzers, OpenCV parts when off, ...).
  known=()
  for f in "${files[@]+"${files[@]}"}"; do
    printf '%s\n' "${units[@]}" | grep -qxF "$f" && known+=("$f")
  done
  files=("${known[@]+"${known[@]}"}")
fi

if [ ${#files[@]} -eq 0 ]; then echo "tidy: no C++ file to check"; exit 0; fi
printf '%s\n' "${files[@]}" | sort -u > "$build/tidy_files.txt"
echo "tidy: $(wc -l < "$build/tidy_files.txt") translation units"
status=0
while IFS= read -r f; do
  # pybind11 compiles the module with gcc's -fno-fat-lto-objects, which clang does not know.
  "$tidy" -p "$build" --quiet --extra-arg=-Wno-ignored-optimization-argument "$f" 2> >(grep -v "warnings generated" >&2) || { status=1; echo "tidy: findings in $f" >&2; }
done < "$build/tidy_files.txt"
exit $status

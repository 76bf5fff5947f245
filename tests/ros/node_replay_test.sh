#!/usr/bin/env bash
# undergrowth_node in paced mode on a simulated bag gives `run`'s map on the same bag (issue 15):
# a private rosmaster on a free port, the node, and replay_check (plays the bag, compares the
# node's maps with run's ground.tif, publishes a path and waits for a speed command).
# With `live`: the node in live mode with updates slower than the clouds drops and counts clouds.
# Every process is stopped on exit, failure included.
# Usage: node_replay_test.sh UNDERGROWTH UNDERGROWTH_NODE REPLAY_CHECK [live]
set -euo pipefail
ug=$1
node=$2
check=$3
mode=${4:-paced}
work=$(mktemp -d "${TMPDIR:-/tmp}/ug_node_replay.XXXXXX")
pids=()
cleanup() {
  local rc=$?
  # The node first (SIGINT: roscpp shuts down cleanly), then the master (SIGTERM: background jobs
  # of a script ignore SIGINT, and Python keeps that); SIGKILL for anything left 2.5 s later.
  local pid
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    pid=${pids[i]}
    for sig in INT TERM KILL; do
      kill -"$sig" "$pid" 2>/dev/null || break
      for _ in $(seq 25); do kill -0 "$pid" 2>/dev/null || break 2; sleep 0.1; done
    done
    wait "$pid" 2>/dev/null || true
  done
  if [ "$rc" -ne 0 ]; then
    echo "--- node log ---"; tail -n 40 "$work/node.log" 2>/dev/null || true
    echo "--- master log ---"; tail -n 10 "$work/master.log" 2>/dev/null || true
  fi
  rm -rf "$work"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

cd "$work"
"$ug" simulate drive.bag --bag --frames 40 --seed 5 -q
if [ "$mode" = live ]; then
  # Updates far slower than the clouds arrive.
  printf 'grid:\n  sweeps_per_update: 400\n' > config.yaml
  paced=false
else
  "$ug" run drive.bag --cloud-topic /points --out run --seed 1 -q
  # The node's lattice is run's (ground.yaml's origin, a world x, y; docs/ros.md); --seed 1 is
  # grid.seed and builder.seed.
  origin=$(sed -n 's/^origin: *//p' run/ground.yaml)
  [ -n "$origin" ] || { echo "no origin in run/ground.yaml"; exit 1; }
  printf 'grid_anchor: %s\ngrid:\n  seed: 1\nbuilder:\n  seed: 1\n' "$origin" > config.yaml
  paced=true
fi

port=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port"
export ROS_HOSTNAME=127.0.0.1
export ROS_HOME="$work/ros_home"
export ROS_LOG_DIR="$work/ros_log"
mkdir -p "$ROS_HOME" "$ROS_LOG_DIR"
rosmaster --core -p "$port" > master.log 2>&1 &
pids+=($!)
"$node" __name:=undergrowth_node _paced:=$paced _publish_images:=$paced _config:="$work/config.yaml" \
  > node.log 2>&1 &
pids+=($!)
if [ "$mode" = live ]; then
  "$check" drive.bag run /undergrowth_node live
else
  "$check" drive.bag run /undergrowth_node
fi

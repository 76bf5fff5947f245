#!/usr/bin/env bash
# `run` on `simulate --bag` gives the same rasters as `run` on the same simulated dataset folder
# without its ground truth (issue 15). Usage: bag_vs_folder.sh UNDERGROWTH WORKDIR
set -euo pipefail
ug=$1
work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work"
"$ug" simulate drive.bag --bag --frames 60 --seed 5 -q
"$ug" simulate folder --frames 60 --seed 5 -q
# The folder without its ground truth: the output raster then covers the drive, as for the bag.
rm folder/ground_truth.tif
sed -i '/^ground_truth:/,/^  resolution:/d' folder/dataset.yaml
if grep -q ground_truth folder/dataset.yaml; then echo "could not strip the ground truth"; exit 1; fi
"$ug" run folder --out out_folder --seed 1 -q
"$ug" run drive.bag --cloud-topic /points --out out_bag --seed 1 -q
for raster in ground ground_std ground_state baseline_median; do
  cmp "out_folder/$raster.tif" "out_bag/$raster.tif"
done
cmp out_folder/ground.yaml out_bag/ground.yaml
# A bag's errors: a topic it lacks (its topics listed), no --cloud-topic.
set +e
"$ug" run drive.bag --cloud-topic /velodyne --out out_x -q 2> err.txt
rc=$?
set -e
[ "$rc" -eq 1 ] || { echo "expected exit 1, got $rc"; exit 1; }
grep -q "drive.bag: no topic '/velodyne' (--cloud-topic) in the bag; its topics: /points" err.txt
set +e
"$ug" run drive.bag --out out_y -q 2> err2.txt
rc=$?
set -e
[ "$rc" -eq 1 ] || { echo "expected exit 1, got $rc"; exit 1; }
grep -q "drive.bag: a ROS bag needs --cloud-topic" err2.txt
echo "bag and folder: identical ground, ground_std, ground_state, baseline_median, ground.yaml"

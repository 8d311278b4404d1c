#!/usr/bin/env bash
# The perception experiment of docs/PERCEPTION.md ("Trained on Town02, tested on four
# towns"): the SegFormer teacher on its source set, three ERFNet students (all labels with
# distillation, the shipped one; 10 % labels distilled; the same 10 % labels alone), the BEV
# network, then every network on every test set (mIoU JSON under RUNS/eval).
# Usage: tools/perception_train.sh [RUNS] [DATA] [THREADS]
#   (defaults runs/perception, data/perception, 1; the data from tools/perception_data.sh)
set -euo pipefail
RUNS=${1:-runs/perception}
DATA=${2:-data/perception}
TH=${3:-1}
mkdir -p "$RUNS/eval"
set_data() {  # the configs name data/perception and runs/perception; point them elsewhere
  echo --set "data.root=$DATA/town02$1" --set "val.root=$DATA/town02-val$2"
}
[ -d "$RUNS/teacher" ] || drlth perception train-teacher configs/perception/teacher.yaml \
    --set "data.root=$DATA/town02-teacher/camera" --set "val.root=$DATA/town02-val/camera" \
    --out "$RUNS/teacher" --threads "$TH"
for s in student student_10pct student_10pct_labels_only; do
  run=$RUNS/${s//_/-}
  extra=()
  [ "$s" = student_10pct_labels_only ] || extra=(--set "teacher=$RUNS/teacher")
  [ -d "$run" ] || drlth perception train-student "configs/perception/$s.yaml" \
      $(set_data /camera /camera) "${extra[@]}" --out "$run" --threads "$TH"
done
[ -d "$RUNS/bev" ] || drlth perception train-bev configs/perception/bev.yaml \
    $(set_data /lidar /lidar) --out "$RUNS/bev" --threads "$TH"
for set in "$DATA"/test/*; do
  name=$(basename "$set")
  for net in teacher student student-10pct student-10pct-labels-only; do
    drlth perception eval --checkpoint "$RUNS/$net" --data "$set/camera" --split test \
        --threads "$TH" --json --out "$RUNS/eval/$net-$name.json" > /dev/null
  done
  drlth perception eval --checkpoint "$RUNS/bev" --data "$set/lidar" --threads "$TH" \
      --json --out "$RUNS/eval/bev-$name.json" > /dev/null
done

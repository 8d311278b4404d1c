#!/usr/bin/env bash
# The perception data sets of docs/PERCEPTION.md ("Trained on Town02, tested on four towns"):
# teacher-driven frames, each rendered turned by up to +-45 deg (--yaw-jitter), so that a
# fixed mask cannot score well. Training and validation: Town02, random weather (drawn per
# episode). The teacher's own labelled source set (town02-teacher: other seeds, the stand-in
# for the paper's Cityscapes pretraining). Test: Town01, Town02 (other seeds), Town03,
# Town07, one set per weather.
# Usage: tools/perception_data.sh [OUT]   (default data/perception; about 4 minutes on 2 cores)
set -euo pipefail
OUT=${1:-data/perception}
J=45
mkdir -p "$OUT/test"
drlth data export --town Town02 --task 2 --frames 640 --every 8 --envs 16 --weather random \
    --seed 0 --split train --yaw-jitter $J --no-progress --out "$OUT/town02"
drlth data export --town Town02 --task 2 --frames 160 --every 8 --envs 8 --weather random \
    --seed 1000 --split val --yaw-jitter $J --no-progress --out "$OUT/town02-val"
drlth data export --town Town02 --task 2 --frames 640 --every 8 --envs 16 --weather random \
    --seed 3000 --split train --yaw-jitter $J --no-progress --out "$OUT/town02-teacher"
seed=2000
for town in Town01 Town02 Town03 Town07; do
  for w in sunny night fog rain; do
    t=$(echo "$town" | tr 'A-Z' 'a-z')
    drlth data export --town "$town" --task 2 --frames 40 --every 8 --envs 4 --weather "$w" \
        --seed $seed --split test --yaw-jitter $J --no-progress --out "$OUT/test/$t-$w"
    seed=$((seed + 100))
  done
done

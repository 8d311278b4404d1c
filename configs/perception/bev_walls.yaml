# drlth perception train-bev configs/perception/bev_walls.yaml --out runs/perception/bev-walls
# The shipped BEV network's config (bev.yaml) with the walls augmentation: in half the scans
# of an epoch the other-ground returns (sidewalk, kerb) are raised into wall returns, so that
# walls stand flush with the road as along Town07's roads (docs/PERCEPTION.md, "Why the BEV
# network fails off Town02"). Measured: Town07 0.55-0.59 -> 0.62-0.65, Town03 +0.01-0.03,
# Town01 and Town02 unchanged; not shipped.
data:
  root: data/perception/town02/lidar         # tools/perception_data.sh
  target: maps
val:
  root: data/perception/town02-val/lidar
  target: maps
mirror: true
walls: 0.5                                  # decision: half the scans keep Town02's look
optim:
  epochs: 24
  batch_size: 8
  lr: 1.0e-3
seed: 0
log: {progress: false}

# drlth perception train-bev configs/perception/bev.yaml --out runs/perception/bev
# Our CADNet stand-in (the default, narrow network: U-Net 16/32/64, per-point MLP 16/32) on
# a SemanticKITTI-format folder: the shipped BEV network (checkpoints/perception/bevnet).
# With drlth's export, train on the simulator's BEV maps (target: maps); on real
# SemanticKITTI scans the target is rasterised from the labelled points (target: points,
# empty cells ignored).
data:
  root: data/perception/town02/lidar         # tools/perception_data.sh
  target: maps
val:
  root: data/perception/town02-val/lidar
  target: maps
mirror: true
optim:
  epochs: 24
  batch_size: 8
  lr: 1.0e-3
seed: 0
log: {progress: false}

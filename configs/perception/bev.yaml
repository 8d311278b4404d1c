# drlth perception train-bev configs/perception/bev.yaml --out runs/bev
# Our CADNet stand-in on a SemanticKITTI-format folder. With drlth's export, train on the
# simulator's BEV maps (target: maps); on real SemanticKITTI scans the target is rasterised
# from the labelled points (target: points, empty cells ignored).
data:
  root: data/perception/town02-lidar
  sequences: ["00", "01", "02", "03"]
  target: maps
val:
  root: data/perception/town02-lidar
  sequences: ["04"]
  target: maps
mirror: true
optim:
  epochs: 20
  batch_size: 8
  lr: 1.0e-3
seed: 0

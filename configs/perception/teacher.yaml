# drlth perception train-teacher configs/perception/teacher.yaml --out runs/perception/teacher
# SegFormer MiT-b0 (built from the config, nothing downloaded) on a Cityscapes-format folder.
# Here the teacher learns on its own labelled source set (tools/perception_data.sh:
# town02-teacher, seeds the students never see), the stand-in for the paper's Cityscapes
# pretraining; the students then learn on their own set, with few or all labels.
# Keys: drlth/perception/trainconfig.py.
data:
  root: data/perception/town02-teacher/camera
  split: train
val:
  root: data/perception/town02-val/camera
  split: val
image_size: [168, 168]        # the teacher works at twice the 84x84 student's resolution
labels: traversable           # or cityscapes (19 trainIds; network.num_labels: 19)
# init: /path/to/segformer-b0-cityscapes   # a local save_pretrained folder (safetensors)
optim:
  epochs: 10
  batch_size: 8
  lr: 4.0e-4
seed: 0
log: {progress: false}

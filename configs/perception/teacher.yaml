# drlth perception train-teacher configs/perception/teacher.yaml --out runs/teacher
# SegFormer MiT-b0 (built from the config, nothing downloaded) on a Cityscapes-format folder,
# e.g. one written by drlth data export (town = city). Keys: drlth/perception/trainconfig.py.
data:
  root: data/perception/town02
  split: train
val:
  root: data/perception/town02
  split: val
image_size: [256, 256]        # the teacher sees more pixels than the 84x84 student
labels: traversable           # or cityscapes (19 trainIds; network.num_labels: 19)
# init: /path/to/segformer-b0-cityscapes   # a local save_pretrained folder (safetensors)
optim:
  epochs: 20
  batch_size: 8
  lr: 2.0e-4
seed: 0

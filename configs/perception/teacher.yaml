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
image_size: [128, 128]        # the teacher sees more pixels than the 84x84 student (168: 1.7x slower)
labels: traversable           # or cityscapes (19 trainIds; network.num_labels: 19)
# init: /path/to/segformer-b0-cityscapes   # a local save_pretrained folder (safetensors)
optim:
  epochs: 6
  batch_size: 8
  lr: 4.0e-4
seed: 0
log: {progress: false}

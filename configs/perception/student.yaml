# drlth perception train-student configs/perception/student.yaml --out runs/perception/student
# ERFNet at 84x84 from every label plus the teacher's soft targets: the shipped student
# (checkpoints/perception/erfnet).
data:
  root: data/perception/town02/camera        # tools/perception_data.sh
  split: train
val:
  root: data/perception/town02-val/camera
  split: val
teacher: runs/perception/teacher   # a train-teacher run (its newest checkpoint) or a SegFormer folder
label_fraction: 1.0
distill:
  temperature: 2.0
  ce_weight: 1.0
  kd_weight: 1.0
optim:
  epochs: 8
  batch_size: 16
  lr: 5.0e-4
seed: 0
log: {progress: false}

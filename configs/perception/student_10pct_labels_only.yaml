# The baseline of the few-labels experiment: the same 10 % of the frames as
# student_10pct.yaml (the same seeded draw), labels only, no teacher. With 64 frames instead
# of 640 per epoch, 80 epochs give it the same number of optimizer steps (320) as the
# distilled student's 8.
# drlth perception train-student configs/perception/student_10pct_labels_only.yaml
#   --out runs/perception/student-10pct-labels-only
data:
  root: data/perception/town02/camera        # tools/perception_data.sh
  split: train
val:
  root: data/perception/town02-val/camera
  split: val
teacher: null
label_fraction: 0.1
optim:
  epochs: 80
  batch_size: 16
  lr: 5.0e-4
seed: 0
log: {progress: false, checkpoint_every: 10}

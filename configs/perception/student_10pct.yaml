# The few-labels regime of issue 15: 10 % of the frames labelled (64 of 640), all of them
# distilled from the teacher. drlth perception train-student configs/perception/student_10pct.yaml
#   --out runs/perception/student-10pct
# Its baseline: configs/perception/student_10pct_labels_only.yaml (the same 64 frames, labels
# only, as many optimizer steps).
data:
  root: data/perception/town02/camera        # tools/perception_data.sh
  split: train
val:
  root: data/perception/town02-val/camera
  split: val
teacher: runs/perception/teacher
label_fraction: 0.1
optim:
  epochs: 8
  batch_size: 16
  lr: 5.0e-4
seed: 0
log: {progress: false}

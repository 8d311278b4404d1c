# The few-labels regime of issue 15: 10 % of the frames labelled, all of them distilled.
# Its baseline is the same file with `teacher: null` (the student then trains on the same
# 10 % of frames, labels only): drlth perception train-student configs/perception/student_10pct.yaml
#   --set teacher=null --out runs/student-10pct-labels-only
data:
  root: data/perception/town02
  split: train
val:
  root: data/perception/town02
  split: val
teacher: runs/teacher
label_fraction: 0.1
optim:
  epochs: 30
  batch_size: 16
  lr: 5.0e-4
seed: 0

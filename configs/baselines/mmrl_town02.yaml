# MMRL baseline on Town02: the same PPO hyperparameters, curriculum and budget as
# configs/drlth_town02_paper.yaml; only the model (and, for MMRL, the single-frame history) differs.
# Run: drlth train configs/baselines/mmrl_town02.yaml --out runs/mmrl
# (plain "drlth train" once drlth.models imports drlth.models.baselines).
seed: 0
total_timesteps: 2000000
num_envs: 8
history: 1                      # MMRL sees the current frame only
model:
  name: mmrl
  history: 1
ppo:
  learning_rate: 1.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  minibatch_size: 256
  ent_coef: 0.01
  clip_range: 0.1
  n_steps: 256
  n_epochs: 4
  chunk_len: 32
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
  normalize_advantage: true
curriculum:
  stages: [DRLTH/Town02-Stage1-v0, DRLTH/Town02-Stage2-v0]
  promote_sr: 0.8
  window: 100
  min_steps: 200000
  max_steps: 1000000
checkpoint_every: 10
keep_checkpoints: 3
torch_threads: 0
log:
  csv: true
  tensorboard: true
  progress_bar: true

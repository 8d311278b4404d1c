# Short ALVO run of the baseline comparison in docs/BASELINES.md: the same budget
# for every baseline (40960 env steps, 20 PPO updates of 8 x 256 steps), stage 1 of the
# curriculum only (the budget is far below curriculum.min_steps of the full config).
# Run: drlth train configs/baselines/alvo_short.yaml --out runs/baselines/alvo_short
seed: 0
total_timesteps: 40960
num_envs: 8
history: 6
model:
  name: alvo
  history: 6
ppo:
  n_steps: 256
  n_epochs: 4
  chunk_len: 32
  minibatch_size: 256
curriculum:
  stages: [DRLTH/Town02-Stage1-v0, DRLTH/Town02-Stage2-v0]
  min_steps: 200000
checkpoint_every: 5
torch_threads: 1
log:
  csv: true
  tensorboard: false
  progress_bar: false

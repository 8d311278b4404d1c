# A few minutes on a laptop: checks that training runs end to end.
# Run: drlth train configs/quick.yaml --out runs/quick
seed: 0
total_timesteps: 8192
num_envs: 4
model:
  name: drlth
ppo:
  n_steps: 128
  n_epochs: 2
  chunk_len: 32
  minibatch_size: 256
curriculum:
  stages: [DRLTH/Town02-Stage1-v0, DRLTH/Town02-Stage2-v0]
  min_steps: 4096
  window: 10
  promote_sr: 0.0
checkpoint_every: 4

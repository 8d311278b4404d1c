# PPO from scratch on Town02 (no warm start): the first attempt of docs/TRAINING.md, which
# did not leave the "drive off the road" regime within its budget on a shared 2-core CPU.
# Run: drlth train configs/drlth_town02_scratch.yaml --out runs/drlth-town02-scratch
seed: 0
total_timesteps: 400000
num_envs: 8
history: 6
model:
  name: drlth
  log_std_init: -1.0            # decision: std 0.37 (default 0.61 left the road sooner)
ppo:
  learning_rate: 3.0e-4         # decision: paper 1e-4, raised for the budget
  n_steps: 128
  n_epochs: 4
  chunk_len: 32
curriculum:
  stages: [DRLTH/Town02-Stage1-v0, DRLTH/Town02-Stage2-v0]
  promote_sr: 0.8
  window: 50
  min_steps: 200000
checkpoint_every: 5
torch_threads: 1
collect_threads: 1

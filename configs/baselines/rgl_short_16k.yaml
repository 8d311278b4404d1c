# Reduced short RGL run actually measured in docs/BASELINES.md: 2000 control steps of DWA
# demonstrations + 14000 control steps of value learning = 16000 env steps, i.e. 39 % of the
# 40960 of the MMRL / ALVO short runs. The shared machine left this run about 7 env steps/s,
# so rgl_short.yaml (the same-budget config, 40960 in all) could not finish in the session.
# Run: drlth train configs/baselines/rgl_short_16k.yaml --out runs/baselines/rgl_short_16k
algo: rgl
seed: 0
env_id: DRLTH/Town02-Stage1-v0
num_envs: 8
act:
  speeds: 5                 # RGL: 5 exponentially spaced speeds
  rotations: 16             # RGL: 16 headings, here angular rates in [-1, 1] rad/s
  gamma: 0.9                # RGL
  v_pref: 2.0
  action_repeat: 2          # decision every 0.2 s
  propagation: constant_velocity
  edge_rays: 16             # departure: road-edge points from the BEV
imitation:
  planner: dwa
  env_steps: 2000
  epochs: 20
  learning_rate: 1.0e-3     # RGL
  batch_size: 100           # RGL
rl:
  env_steps: 14000           # 16000 - 2000 demonstration steps
  learning_rate: 1.0e-3
  batch_size: 100           # RGL
  replay_size: 50000
  gradient_steps: 1
  target_update: 250
  epsilon_start: 0.5        # RGL
  epsilon_end: 0.1          # RGL
  epsilon_decay_fraction: 0.4
  warmup: 500
torch_threads: 1
log_every: 50

# Short RGL run of the baseline comparison in docs/BASELINES.md, with the same budget of env
# steps as the PPO short runs (40960, summed over the 8 envs): 2000 control steps of DWA
# demonstrations for the imitation warm start + 38960 control steps of value learning, on
# Town02 stage 1 (= the Task 1 layout), like the stage-1-only PPO short runs.
# Run: drlth train configs/baselines/rgl_short.yaml --out runs/baselines/rgl_short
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
  env_steps: 38960           # 40960 - 2000 demonstration steps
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

# The one-command recipe in miniature (tests/rl/test_recipe.py; well under a minute on 2 cores):
# every phase runs (teacher demonstrations, BC, one DAgger round, PPO stage 1 until the
# promotion, PPO stage 2 with the imitation term) on a tiny network and short routes.
# Run: drlth train configs/recipe_tiny.yaml --out runs/recipe-tiny
seed: 0
total_timesteps: 128            # unused by a recipe: each PPO phase has its own timesteps
num_envs: 2
history: 2
model:
  name: drlth
  history: 2
  feature_dim: 32
  fusion_hidden: 32
  latent_dim: 16
env_kwargs:
  scenario: {route_length_m: 20.0, pedestrians: 2, cyclists: 0, vehicles: 1}
init_log_std: -3.0
ppo:
  n_steps: 32
  n_epochs: 1
  chunk_len: 32
  minibatch_size: 64
curriculum:
  stages: [DRLTH/Town02-Stage1-v0, DRLTH/Town02-Stage2-v0]
  min_steps: 64                 # validate after the first update...
  promote_sr: 0.0               # ... and promote: stage 1 ends after one update
  validation_episodes: 2
  validation_every: 1
critic_warmup_updates: 1
checkpoint_every: 1
torch_threads: 1
log:
  tensorboard: false
  progress_bar: true            # the tests check that each phase names its bar
recipe:
  demos: {steps: 64, env_ids: [DRLTH/Town02-Stage1-v0, DRLTH/Town02-Stage2-v0]}  # 1 env each
  bc: {epochs: 1, mirror: 0.25}
  dagger: {rounds: 1, steps: [32], epochs: 1, env_ids: [DRLTH/Town02-Stage2-v0], mirror: 0.75}
  ppo_stage1: {timesteps: 192}
  ppo_stage2:
    timesteps: 128
    overrides: {ppo: {imitation_coef: 0.1}}
  selection: {episodes: 2, every_updates: 2}

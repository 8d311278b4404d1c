# DRL-TH on Town02 in one command, sized to 90 minutes of wall time on the project's 2-core
# CPU (docs/TRAINING.md, "The one-command recipe"): teacher demonstrations, behaviour cloning,
# DAgger, PPO on stage 1 (Task 1), PPO on stage 2 (the crowded task, with a Task 1 share and a
# decaying imitation term). Every phase's budget below is a decision; the estimate of each
# phase's wall time (in the comments) comes from the per-phase rates measured on that machine.
# Run:    drlth train configs/drlth_town02.yaml --out runs/drlth-recipe
# Resume: drlth train configs/drlth_town02.yaml --resume runs/drlth-recipe
# The first shipped policy was trained by separate commands: configs/drlth_town02_90min.yaml.
# PPO alone at the paper's budget: configs/drlth_town02_paper.yaml.
seed: 2                         # the shipped checkpoint's run (rule10ev-s2, TRAINING.md)
total_timesteps: 2000000        # unused with a recipe: each PPO phase has its own timesteps
num_envs: 8
history: 6                      # frames t-5..t (paper)
env_kwargs:
  scenario:
    subgoal_max_deviation_m: null   # decision: train on subgoals every 10 m only (no extra
                                    # subgoals in curves; evaluation keeps them): students
                                    # trained with them left the road on Town03 (TRAINING.md)
teacher:                        # decision: the teacher that gets out of the way (DECISIONS.md)
  evade_s: 1.5
  vehicle_lateral_m: 1.2
init_log_std: -3.0              # decision: std 0.05 at the start of each PPO phase; std 0.22
                                # drowned the reward in the acceleration penalty (TRAINING.md)
model:
  name: drlth
  log_std_init: -1.5
ppo:
  learning_rate: 3.0e-5         # decision: paper 1e-4; fine-tuning a cloned policy
  gamma: 0.99                   # paper
  gae_lambda: 0.95              # paper
  minibatch_size: 256           # paper
  ent_coef: 0.01                # paper
  clip_range: 0.1               # paper
  n_steps: 128                  # decision: 8 x 128 = 1024 samples per update
  n_epochs: 4                   # decision
  chunk_len: 32                 # decision
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: 0.02               # decision: stop an update's epochs past this KL
  normalize_advantage: true
curriculum:
  stages: [DRLTH/Town02-Stage1-v0, DRLTH/Town02-Stage2-v0]
  promote_sr: 0.8               # deterministic SR on 20 validation episodes
  min_steps: 50000
  validation_episodes: 20
  validation_every: 20          # decision: a validation costs about 10 updates' env steps
checkpoint_every: 10
keep_checkpoints: 5
torch_threads: 1                # measured: 1 thread beats 2 on a shared 2-core CPU
collect_threads: 1
log:
  csv: true
  tensorboard: true
  progress_bar: true
recipe:
  max_minutes: 90               # split by time_share; unused time passes to later phases
  demos:                        # 98,304 samples at ~1,000 steps/s: ~2 min
    steps: 12288
    noise_std: [0.2, 0.2]
    env_ids: [DRLTH/Town02-Stage1-v0, DRLTH/Town02-Stage2-v0]   # decision: 4 envs each
    time_share: 0.04
  bc:                           # 4 x 98,304 sample-epochs at ~440 samples/s: ~15 min
    epochs: 4
    learning_rate: 5.0e-4
    log_std: -1.5
    time_share: 0.17
  dagger:                       # 2 rounds, refit on 131k then 196k samples: ~11 + ~17 min
    rounds: 2
    steps: [4096, 8192]
    epochs: 2
    learning_rate: 2.0e-4
    noise_std: [0.05, 0.05]
    env_ids: [DRLTH/Town02-Stage1-v0, DRLTH/Town02-Stage2-v0]
    time_share: 0.33
  ppo_stage1:                   # ends at the promotion (>= 50k steps) or 150k steps / ~13 min
    timesteps: 150000
    time_share: 0.15
  ppo_stage2:                   # the rest of the 90 minutes (~30 min, ~500k steps at 300/s)
    timesteps: 1000000
    time_share: 0.33
    overrides:
      ppo:
        imitation_coef: 0.5     # decision: kickstarting towards the teacher, fading ...
        imitation_decay: 0.97   # ... by 3 % an update ...
        imitation_min: 0.1      # ... to a floor it keeps (after ~53 updates); without it
                                # run v2-s0 drifted off the road (TRAINING.md)
  selection:
    episodes: 30                # validation seeds 990,000-990,029 on each env id; 20
                                # resolved only +-0.2 in run v2-s0
    env_ids: [DRLTH/Town02-Stage1-v0, DRLTH/Town02-Stage2-v0]   # decision: SR averaged
    every_updates: 80           # about 2.5 min a validation of both tasks

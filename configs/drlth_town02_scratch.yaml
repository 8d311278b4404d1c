# PPO from scratch on Town02 (no teacher, no warm start): issue 13's "from scratch" check,
# SR >= 0.5 on Town02 Task 1 within 3 M env steps. The paper's PPO hyperparameters (Sec.
# IV-A) with the training fixes of issue 13 on (return normalisation, per-action std,
# validation promotion; docs/TRAINING.md). Values marked "decision" are not given by the
# paper. At 250-400 env steps/s on one core of the project's CPU, 3 M steps take 2-3.5 h:
# run it, then resume it across sessions.
# Run:    drlth train configs/drlth_town02_scratch.yaml --out runs/scratch-s0
# Resume: drlth train configs/drlth_town02_scratch.yaml --resume runs/scratch-s0
seed: 0
total_timesteps: 3000000
num_envs: 8
history: 6                      # frames t-5..t (paper)
init_log_std: [-1.0, -1.0]      # decision: std 0.37 on v and w (default 0.61 left the road sooner)
model:
  name: drlth
  encoder_channels: [8, 16, 16]  # decision: time to competence (docs/DECISIONS.md); the
                                 # fourth session's three seeds ran at [16, 32, 32]
ppo:
  learning_rate: 1.0e-4         # paper
  gamma: 0.99                   # paper
  gae_lambda: 0.95              # paper
  minibatch_size: 256           # paper
  ent_coef: 0.01                # paper
  clip_range: 0.1               # paper
  n_steps: 256                  # decision: 8 x 256 = 2048 samples per update
  n_epochs: 4                   # decision
  chunk_len: 32                 # decision
  vf_coef: 0.5                  # decision (SB3 default)
  max_grad_norm: 0.5            # decision (SB3 default)
  normalize_returns: true       # decision (issue 13)
  normalize_advantage: true
curriculum:
  stages: [DRLTH/Town02-Stage1-v0, DRLTH/Town02-Stage2-v0]
  promote_on: validation        # deterministic SR on validation seeds 990,000+
  promote_sr: 0.8
  validation_episodes: 20
  validation_every: 20          # decision: every 41k env steps
  min_steps: 200000
checkpoint_every: 10
keep_checkpoints: 3
torch_threads: 1                # measured: 1 thread beats 2 on a shared 2-core CPU
collect_threads: 1
precision: fp32                 # decision: this CPU (AVX2, no AVX-512 BF16) ran bf16 at 14-16 env steps/s
log:
  csv: true
  tensorboard: true
  progress_bar: true

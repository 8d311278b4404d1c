# DRL-TH on Town02 with the paper's PPO hyperparameters (Sec. IV-A) and its
# two-stage curriculum (conventional, then crowded), PPO alone from a random init at the
# paper's budget (2M env steps; this was configs/drlth_town02.yaml before the one-command
# recipe took that name). Values marked "decision" are not given by the paper.
# Run: drlth train configs/drlth_town02_paper.yaml
seed: 0
total_timesteps: 2000000
num_envs: 8
history: 6                      # frames t-5..t (paper)
model:
  name: drlth
ppo:
  learning_rate: 1.0e-4         # paper
  gamma: 0.99                   # paper
  gae_lambda: 0.95              # paper
  minibatch_size: 256           # paper ("batch size 256")
  ent_coef: 0.01                # paper
  clip_range: 0.1               # paper, Eq. 1
  n_steps: 256                  # decision: 8 envs x 256 = 2048 samples per update
  n_epochs: 4                   # decision
  chunk_len: 32                 # decision: frame-aware minibatch chunks
  vf_coef: 0.5                  # decision (SB3 default)
  max_grad_norm: 0.5            # decision (SB3 default)
  target_kl: null
  normalize_advantage: true
curriculum:
  stages: [DRLTH/Town02-Stage1-v0, DRLTH/Town02-Stage2-v0]
  promote_sr: 0.8               # decision: rolling SR over the last `window` episodes
  window: 100
  min_steps: 200000
  max_steps: 1000000            # decision: leave stage 1 after 1M steps whatever the SR
checkpoint_every: 10
keep_checkpoints: 3
torch_threads: 0
log:
  csv: true
  tensorboard: true
  progress_bar: true

# The first shipped DRL-TH policy (checkpoints/drlth-town02): Town02, trained on a
# shared 2-core CPU in under 90 minutes of wall time, both steps together (docs/TRAINING.md).
# Step 1 (decision, not in the paper): behaviour-cloning warm start from a privileged
#   teacher (drlth/rl/teacher.py: follows the route polyline, yields to agents), DART noise:
#   .venv/bin/python -m drlth.rl.bc --env DRLTH/Town02-Stage1-v0 --num-envs 8 --steps 12288 \
#       --epochs 5 --threads 2 --out runs/bc-town02
# Step 2: PPO with the paper's hyperparameters (Adam 1e-4, gamma 0.99, GAE 0.95, batch 256,
#   entropy 0.01, clip 0.1) on the paper's reward, curriculum stage 1 (conventional, the
#   Task 1 scenario) then stage 2 (crowded) once the rolling SR reaches 0.8:
#   drlth train configs/drlth_town02_90min.yaml --out runs/drlth-town02 --max-minutes 55
seed: 0
total_timesteps: 2000000        # upper bound; the wall-time limit (--max-minutes) ends the run
num_envs: 8
history: 6                      # frames t-5..t (paper)
init_weights: runs/bc-town02/model
init_log_std: -3.0              # decision: std 0.05; std 0.22 drowned the reward in the
                                # acceleration penalty (Eq. 10) and collapsed (TRAINING.md)
model:
  name: drlth
  log_std_init: -1.5            # replaced by init_log_std after loading init_weights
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
  promote_sr: 0.8
  window: 50
  min_steps: 50000
  max_steps: null
checkpoint_every: 10
keep_checkpoints: 20
torch_threads: 1                # measured: 1 thread beats 2 on a shared 2-core CPU
collect_threads: 1
log:
  csv: true
  tensorboard: true
  progress_bar: true

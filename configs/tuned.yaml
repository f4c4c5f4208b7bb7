# The best settings we found: paper.yaml with five changes (README, "Tuned preset", has the
# measurements). Everything not listed here is Table II.
seed: 0
device: cpu
env:
  world: circular
  width: 160
  height: 120
  downsample_mode: min
  noise: false
  max_episode_steps: 1000
model:
  hidden: [256, 128, 64]
collector:
  iterations: 3000           # was 15000: the tuned learner is done long before
  frames_per_iteration: 1
  updates_per_iteration: 1
exploration:
  eps_init: 1.0
  eps_end: 0.1
  annealing_iterations: 2000 # was 10000: anneal within the shorter run
buffer:
  size: 5000
  batch_size: 32
optim:
  optimizer: adam            # was SGD + momentum 0.9: per-weight step sizes, no lr hunt
  lr: 1.0e-4                 # was 1e-6, which barely moves 19200-input layers
  momentum: 0.9              # unused by Adam
  lr_step: 10000
  lr_gamma: 1.0              # was 0.1: no decay in a 3000-iteration run
loss:
  gamma: 0.85
  loss_function: l2          # was euclidean (Caffe's, half of l2): the scale Adam ignores
  target_update: none
eval:
  checkpoint_interval: 300
  resume_interval: 1000
  interval: 1000
  episodes: 5
  max_steps: 1000
  start_jitter_xy: 0.1
  start_jitter_yaw: 0.1
  start_jitter_along: 0.0
logger:
  backend: csv

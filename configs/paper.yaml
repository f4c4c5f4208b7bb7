# Table II of Tai & Liu (2016), exactly. Sections follow TorchRL's examples.
seed: 0
device: cpu
env:
  world: straight
  width: 160                 # renders the CNN's 120 x 160 input directly
  height: 120
  downsample_mode: min       # as the shipped CNN's training data
  noise: false               # the paper adds no noise
  max_episode_steps: 1000
model:
  hidden: [256, 128, 64]     # three fully connected hidden layers (Fig. 2; sizes not given)
collector:
  iterations: 15000          # max iteration
  frames_per_iteration: 1    # Algorithm 1: one step ...
  updates_per_iteration: 1   # ... and one gradient step per iteration
exploration:
  eps_init: 1.0
  eps_end: 0.1
  annealing_iterations: 10000
buffer:
  size: 5000                 # replay memory size
  batch_size: 32             # batch size
optim:
  optimizer: sgd
  lr: 1.0e-6                 # learning rate
  momentum: 0.9              # gradient momentum
  lr_step: 10000             # step size
  lr_gamma: 0.1              # gamma (lr x 0.1 after 10000 iterations)
loss:
  gamma: 0.85                # discount factor
  loss_function: euclidean   # Caffe's Euclidean loss, 1/(2N) sum (Q - y)^2 (Sec. III.A)
  target_update: none        # Algorithm 1 bootstraps from the online network
eval:
  checkpoint_interval: 300   # weights saved every 300 iterations (Fig. 5)
  resume_interval: 1000      # resume points (not in the paper): replay buffer included
  interval: 1000        # 5 test episodes every 1000 iterations (Fig. 6)
  episodes: 5
  max_steps: 1000
  start_jitter_xy: 0.1       # test starts jittered (the simulator itself is deterministic) ...
  start_jitter_yaw: 0.1
  start_jitter_along: 0.0    # ... across the corridor and in heading only: Algorithm 1 tests
                             # from "the start position", so the end wall is as far every time
logger:
  backend: csv

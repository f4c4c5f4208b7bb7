# The policies of the README's comparison table (`qexplore compare --plan configs/plans/compare.yaml`).
# Each policy is trained once per seed into <out>/runs/<label>_seed<seed> (finished runs are
# reused; a folder trained with another config is refused), then every policy is evaluated on
# every world below, with clean and with noisy depth. `extends: other` starts from the policy
# `other` (its preset, world and overrides); the policy's own overrides come after and win.
seeds: [0, 1, 2]
worlds:
  - straight
  - circular
  - heldout:20                      # the first 20 held-out procedural networks
  - qexplore/envs/maps/junctions.map
  - configs/maps/long_loop.map
  - configs/maps/wide_grid.map
policies:
  paper:                            # Table II exactly
    preset: paper
    world: circular
  tuned:                            # configs/tuned.yaml; tests every 250 iterations, 200-step cap
    preset: tuned
    world: circular
    overrides: [eval.interval=250, eval.max_steps=200]
  end_to_end:                       # the CNN trained with the Q-network, from scratch
    extends: tuned
    overrides: [model=end_to_end]
  double_dueling:                   # double DQN + dueling head, soft target updates
    extends: tuned
    overrides: [model.dueling=true, loss.double_dqn=true, loss.target_update=soft, loss.tau=0.01]
  procedural_dd:                    # double + dueling trained on procedural corridors
    preset: tuned
    world: procedural
    overrides: [model.dueling=true, loss.double_dqn=true, loss.target_update=soft, loss.tau=0.01,
                collector.iterations=6000, exploration.annealing_iterations=4000,
                eval.interval=1500]
  # procedural_hard spells out its list: extending procedural_dd would inherit loss.tau=0.01
  # (unused by hard updates but part of the config), and its trained folders would be refused.
  procedural_hard:                  # procedural_dd with hard target updates every 500 steps,
    preset: tuned                   # half the learning rate, 4x the replay memory, 1.5x longer
    world: procedural
    overrides: [model.dueling=true, loss.double_dqn=true, loss.target_update=hard,
                loss.target_update_interval=500, optim.lr=5.0e-5, buffer.size=20000,
                collector.iterations=9000, exploration.annealing_iterations=6000,
                eval.interval=1500]
  procedural_cnn:                   # procedural_hard on the CNN pre-trained with procedural
    extends: procedural_hard        # corridors too (shipped weights `procedural`)
    overrides: [env.cnn_weights=procedural]
  procedural_cnn_val:               # procedural_cnn, tested every 500 iterations on 10 validation
    extends: procedural_cnn         # networks: the same training, more checkpoints to choose
    overrides: [eval.interval=500, eval.episodes=10]   # from (compare --checkpoint best)
  procedural_decay:                 # procedural_cnn with the learning rate x 0.2 after 4500
    extends: procedural_cnn         # iterations, tested every 750 on 10 validation networks
    overrides: [optim.lr_step=4500, optim.lr_gamma=0.2, eval.interval=750,
                eval.episodes=10]
  procedural_noise:                 # procedural_decay trained (and validated) on noisy depth:
    extends: procedural_decay       # DepthNoise at its default strength in every training step
    overrides: [env.noise=true]
  procedural_nstep:                 # procedural_decay with 3-step returns (TorchRL's
    extends: procedural_decay       # MultiStepTransform): a collision's penalty reaches
    overrides: [loss.n_steps=3]     # the states 3 steps before it in one update
  procedural_mixnoise:              # procedural_decay with Kinect noise in half of the episodes
    extends: procedural_decay       # (drawn at each reset, training and validation rounds):
    overrides: [env.noise=true, env.noise_probability=0.5]   # clean and noisy depth both seen
  procedural_gamma:                 # procedural_decay with discount 0.95 (the paper's 0.85 looks
    extends: procedural_decay       # about 7 steps ahead, 1 m of corridor) and the target copied
    overrides: [loss.gamma=0.95, loss.target_update_interval=250]   # twice as often: 36 copies
                                    # shrink the error by 0.95^36 = 0.16, as 18 did by 0.85^18
  procedural_gamma_noise:           # procedural_gamma trained (and validated) on noisy depth,
    extends: procedural_gamma       # as procedural_noise is procedural_decay on noisy depth
    overrides: [env.noise=true]
  procedural_short:                 # procedural_decay with training episodes cut at 200 steps
    extends: procedural_decay       # (truncated, so they bootstrap): late in training, when
    overrides: [env.max_episode_steps=200]   # episodes last, more networks and more starts
                                    # per transition; test rounds keep the 1000-step cap
  procedural_batch64:               # procedural_decay with 64 transitions per gradient step
    extends: procedural_decay       # instead of 32: half the gradient noise's variance,
    overrides: [buffer.batch_size=64]   # against the swings between validation rounds
  procedural_clearance:             # procedural_decay with a clearance penalty: up to 0.5 off a
    extends: procedural_decay       # step's reward as the base nears a wall within 0.6 m (the
    overrides: [env.clearance_penalty=0.5, env.clearance_margin=0.6]   # centre of a 1.5 m
                                    # corridor is 0.57 m away); held-out failures end 0.38-0.49 m
                                    # from the nearest wall, turning late into a wall ahead
  procedural_clearance_x2:          # procedural_clearance with twice the penalty (1 at contact)
    extends: procedural_clearance
    overrides: [env.clearance_penalty=1.0]
  procedural_eps30:                 # procedural_decay still exploring at the end: epsilon falls
    extends: procedural_decay       # to 0.3 instead of 0.1 (at iteration 6000); validation
    overrides: [exploration.eps_end=0.3]   # rounds peak while epsilon is still 0.66-0.8 and
                                    # fall as it nears 0.1
  procedural_eps50:                 # the same with epsilon falling to 0.5 only
    extends: procedural_decay
    overrides: [exploration.eps_end=0.5]
  procedural_eps30_b64:             # the two settings whose noisy held-out survival fell least
    extends: procedural_eps30       # (eps30 -3 points, batch64 +12), together: epsilon to 0.3
    overrides: [buffer.batch_size=64]   # and 64 transitions per gradient step
  procedural_stack2:                # procedural_decay seeing its last 2 observations (CatFrames):
    extends: procedural_decay       # held-out failures turn 3-5 steps in a row into a wall ahead
    overrides: [model.frame_stack=2]   # that one 57-degree frame shows only late; two frames
                                    # show how the view moves while turning
  procedural_eps30_b64_vnoise:      # procedural_eps30_b64 validated on clean and noisy depth:
    extends: procedural_eps30_b64   # each test round also drives its 10 networks with Kinect
    overrides: [eval.noisy_too=true]   # noise, and the best round is best on both (the same
                                    # training, number for number: only the choice changes)
  procedural_progress:              # procedural_eps30_b64_vnoise trained on the progress reward:
    extends: procedural_eps30_b64_vnoise   # a step pays its displacement along the local corridor
    overrides: [env.reward=progress]       # axis (speed x cos of the heading error), so driving on
                                    # along a corridor pays more than weaving or turning where
                                    # it opens out; scored, validated and compared on the paper's
                                    # reward, as every policy is
  procedural_widths:                # procedural_eps30_b64_vnoise trained (and validated) on
    extends: procedural_eps30_b64_vnoise   # corridors from 1.3 m wide instead of 1.5 m: held-out
    overrides: ["env.procedural_widths=[1.3, 2.0]"]   # failures turn late into the wall ahead,
                                    # and a narrower corridor leaves less room to turn late in,
                                    # so training there asks for earlier turns; the held-out
                                    # networks keep the default 1.5-2.0 m
  procedural_small:                 # procedural_eps30_b64_vnoise with a quarter of the hidden
    extends: procedural_eps30_b64_vnoise   # units (64, 64, 64 instead of 256, 128, 64): the first
    overrides: ["model.hidden=[64, 64, 64]"]   # layer holds 1.2 M of the weights instead of 4.9 M
                                    # for 9000 transitions, and the validation rounds that generalise
                                    # come early in two seeds, before the larger layer has fitted
                                    # the networks it saw
  procedural_slow_target:           # procedural_eps30_b64_vnoise with the target network copied
    extends: procedural_eps30_b64_vnoise   # every 1000 gradient steps instead of 500: the rounds
    overrides: [loss.target_update_interval=1000]   # that generalise come while the Q-values are
                                    # still small (mean 0.0-2.3 against the 6.7 of a step reward
                                    # that never ends), and a slower target keeps them growing
                                    # slowly and the bootstrapped targets steadier
  procedural_sarsa:                 # procedural_eps30_b64_vnoise bootstrapping with epsilon-greedy
    extends: procedural_eps30_b64_vnoise   # values (expected SARSA, epsilon 0.3, the behaviour's
    overrides: [loss.target_epsilon=0.3]   # at the end): Q-learning's max values a command that
                                    # keeps no margin from a wall as much as one that does, and
                                    # held-out failures turn late into the wall ahead; a share
                                    # of random commands in the target makes nearness to a wall
                                    # cost (the cliff walk of Sutton and Barto), and the rounds
                                    # that generalise come while epsilon is still high
  procedural_expert:                # procedural_eps30_b64_vnoise with DQfD's large-margin loss on
    extends: procedural_eps30_b64_vnoise   # the scripted expert's command at every state the
    overrides: [loss.expert_margin_weight=1.0]   # learner visits (DAgger's labels, weight 1 and
                                    # margin 0.8 as in DQfD): the expert survives every held-out
                                    # network, the CNN's imitation of it alone 30 % (its errors
                                    # compound on states it never saw), and the TD loss alone
                                    # leaves which command comes first open where the values
                                    # are close; the policy still sees only depth
  procedural_expert10:              # procedural_expert with 10 times the weight: with weight 1 the
    extends: procedural_expert      # margin term stayed at 0.5-0.9 (no command ranked by it)
    overrides: [loss.expert_margin_weight=10.0]   # beside a TD loss of about 20 (the -50
                                    # collisions' squared errors), so its gradient was lost
  procedural_prev:                  # procedural_eps30_b64_vnoise reading its last command too
    extends: procedural_eps30_b64_vnoise   # (one-hot beside the features): before most held-out
    overrides: [model.previous_action=true]   # collisions the policies flipped between the two
                                    # turns for 10 steps while the scripted expert turned one
                                    # way all along; the last command lets a memoryless
                                    # policy go on with the turn it began
  procedural_flip:                  # procedural_prev with 0.5 off every step that turns the other
    extends: procedural_prev        # way than the step before it: reading its last command,
    overrides: [env.flip_penalty=0.5]   # procedural_prev flipped between the turns even more
                                    # (the other turn in 72 % of turns after a turn, 59 % for
                                    # procedural_expert10, which had no memory);
                                    # the memory makes the penalty a function of the state,
                                    # and a turn the other way is still free through straight
  procedural_b128:                  # procedural_eps30_b64_vnoise with 128 transitions per
    extends: procedural_eps30_b64_vnoise   # gradient step: batch 64 was the one change that
    overrides: [buffer.batch_size=128]   # cut the noisy held-out loss (+12 points for
                                    # procedural_batch64, 82 % clean with eps30), and the
                                    # validation rounds still swing from round to round
  procedural_short_vn:              # procedural_eps30_b64_vnoise with training episodes cut at 200
    extends: procedural_eps30_b64_vnoise   # steps (truncated, so they bootstrap): a policy that
    overrides: [env.max_episode_steps=200]   # drives stays up to 1000 steps in one network, so
                                    # late in training few networks fill the replay memory
  procedural_lr25:                  # procedural_eps30_b64_vnoise with half the learning rate
    extends: procedural_eps30_b64_vnoise   # (2.5e-5, then 5e-6 after the decay at 4500): its
    overrides: [optim.lr=2.5e-5]    # validation rounds swing by hundreds of points from round
                                    # to round, weights that wander around a good region, and
                                    # halving the rate (with the target network and the larger
                                    # memory) made procedural_hard the first to generalise

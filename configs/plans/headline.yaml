# The headline comparison of the results page, sized so its intervals can tell policies apart:
#   qexplore compare --plan configs/plans/headline.yaml --checkpoint best --workers N
# Three Q-learners, each trained at five seeds (the shipped zoo policies are their seed 0),
# and the baselines, all driven on the same episodes: 40 held-out procedural networks and
# the hand-drawn maps (loops without dead ends, loops with spurs), 2 episodes per world,
# clean and noisy depth. Training the procedural policy takes 60-90 min of CPU per seed.
seeds: [0, 1, 2, 3, 4]
worlds:
  - heldout:40                      # the first 40 held-out procedural networks
  - configs/maps/loops              # hand-drawn loops, 1.5-2 m wide, no dead ends
  - configs/maps/spurs              # hand-drawn loops with dead-end spurs
  - circular                        # the paper's world (no procedural policy trained in it)
policies:
  paper:                            # Table II exactly: zoo:paper-circular at seed 0
    preset: paper
    world: circular
  tuned:                            # the tuned preset: zoo:circular at seed 0
    preset: tuned
    world: circular
  procedural:                       # zoo:procedural at seed 0 (its card's command)
    preset: tuned
    world: procedural
    overrides: [env.cnn_weights=procedural, model.dueling=true, collector.iterations=9000,
                exploration.eps_end=0.3, exploration.annealing_iterations=6000,
                buffer.size=20000, buffer.batch_size=64, optim.lr=5e-05, optim.lr_step=4500,
                optim.lr_gamma=0.2, loss.double_dqn=true, loss.target_update=hard,
                loss.target_update_interval=500, eval.interval=750, eval.episodes=10,
                eval.noisy_too=true]
  expert: {baseline: expert}        # reads the exact walls: what the worlds allow
  bc: {baseline: bc}                # the stage-1 CNN's command head (pretrain weights)
  bc-procedural: {baseline: bc-procedural}   # the same with the procedural CNN
  straight: {baseline: straight}
  random: {baseline: random}

# The policies shipped in qexplore/zoo/policies. `qexplore zoo build configs/zoo.yaml` trains
# each (finished runs in out/runs are reused, stopped ones resumed), scores the chosen
# checkpoint with `qexplore compare` on the worlds below, clean and noisy depth, and packs it
# with its model card (the card names both commands). Three float16 policies fill the wheel's
# 30 MB budget for the zoo (9.9 MB each); `qexplore reproduce` trains the paper's straight run.
out: runs/zoo
worlds:                             # every policy is scored here (compare's world tokens)
  - heldout:20                      # the first 20 held-out procedural networks
  - straight
  - circular
  - qexplore/envs/maps/junctions.map
  - configs/maps/long_loop.map
  - configs/maps/wide_grid.map
episodes: 3                         # per world and depth: 60 on the held-out networks
max_steps: 1000
noise: both
policies:
  procedural:                       # the one to try on a map of one's own
    plan: configs/plans/compare.yaml
    entry: procedural_eps30_b64_vnoise
    seed: 0
    checkpoint: best                # best test round, on clean and noisy validation networks
    summary: "trained on procedural corridor networks (clean depth, chosen on clean and noisy): try it on your map"
    limits:
      - "Chosen on validation networks (1.5-2.0 m corridors, right-angled junctions); narrower corridors and curves it has not seen."
  circular:
    preset: tuned
    world: circular
    seed: 0
    checkpoint: best
    summary: "the tuned preset on circular: drives its loop to the 1000-step cap"
    limits:
      - "Trained in one world (circular): elsewhere it has not learned to turn the other way."
  paper-circular:
    preset: paper
    world: circular
    seed: 0
    checkpoint: best
    summary: "Table II exactly, on circular (the paper's reproduction)"
    limits:
      - "The paper's settings, trained in one world: for checking the reproduction, not for driving elsewhere."

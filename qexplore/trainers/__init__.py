"""Training only: the labelled dataset and CNN pre-training (stage 1), Q-learning (stage 2)."""

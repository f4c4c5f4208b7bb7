"""Training stages: dataset collection and CNN pre-training (stage 1)."""

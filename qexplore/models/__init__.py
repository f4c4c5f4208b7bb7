"""Networks: the depth CNN of Fig. 1 (and, with the trainer, the Q-network of Fig. 2)."""

from qexplore.models.cnn import CLASSES, DepthCNN, default_weights_path, load_cnn, save_cnn

__all__ = ["CLASSES", "DepthCNN", "default_weights_path", "load_cnn", "save_cnn"]

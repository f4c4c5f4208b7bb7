"""Networks: the depth CNN of Fig. 1 and the Q-network of Fig. 2."""

from qexplore.models.cnn import CLASSES, DepthCNN, default_weights_path, load_cnn, save_cnn
from qexplore.models.qnet import QNetwork, make_qvalue_actor

__all__ = [
    "CLASSES",
    "DepthCNN",
    "QNetwork",
    "default_weights_path",
    "load_cnn",
    "make_qvalue_actor",
    "save_cnn",
]

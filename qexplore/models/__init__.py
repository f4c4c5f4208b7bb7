"""Networks: the depth CNN of Fig. 1, the Q-network of Fig. 2 and an end-to-end Q-network."""

from qexplore.models.cnn import (
    CLASSES,
    SHIPPED_WEIGHTS,
    DepthCNN,
    default_weights_path,
    load_cnn,
    save_cnn,
)
from qexplore.models.exploration import EGreedyPolicy
from qexplore.models.qnet import (
    DepthQNetwork,
    MirrorAveragedQ,
    QEnsemble,
    QNetwork,
    ensemble_qvalue_actor,
    make_depth_qvalue_actor,
    make_qvalue_actor,
    mirrored_qvalue_actor,
)

__all__ = [
    "CLASSES",
    "DepthCNN",
    "DepthQNetwork",
    "EGreedyPolicy",
    "MirrorAveragedQ",
    "QEnsemble",
    "QNetwork",
    "SHIPPED_WEIGHTS",
    "default_weights_path",
    "ensemble_qvalue_actor",
    "load_cnn",
    "make_depth_qvalue_actor",
    "make_qvalue_actor",
    "mirrored_qvalue_actor",
    "save_cnn",
]

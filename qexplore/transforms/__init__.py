"""TorchRL transforms for depth images, usable on their own in other projects."""

from qexplore.transforms.depth_downsample import DepthDownsample
from qexplore.transforms.depth_noise import DepthNoise, axial_sigma
from qexplore.transforms.frozen_cnn import FrozenCNNFeatures
from qexplore.transforms.gym_features import FeatureObservation

__all__ = ["DepthDownsample", "DepthNoise", "FeatureObservation", "FrozenCNNFeatures",
           "axial_sigma"]

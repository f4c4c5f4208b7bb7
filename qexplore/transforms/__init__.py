"""TorchRL transforms, usable on their own in other projects.

Depth downsampling, Kinect noise and frozen-CNN features for depth images, and the last
command as an observation. They read floating-point depth in metres with invalid pixels at 0.0,
as the simulator renders it; [`DepthToMetres`][qexplore.transforms.DepthToMetres] converts the
``uint16`` millimetres of depth cameras.
"""

from qexplore.transforms.depth_downsample import DepthDownsample
from qexplore.transforms.depth_noise import DepthNoise, axial_sigma
from qexplore.transforms.depth_units import DepthToMetres
from qexplore.transforms.frozen_cnn import FrozenCNNFeatures
from qexplore.transforms.gym_features import FeatureObservation
from qexplore.transforms.previous_action import PREVIOUS_ACTION_KEY, PreviousAction

__all__ = [
    "PREVIOUS_ACTION_KEY",
    "DepthDownsample",
    "DepthNoise",
    "DepthToMetres",
    "FeatureObservation",
    "FrozenCNNFeatures",
    "PreviousAction",
    "axial_sigma",
]

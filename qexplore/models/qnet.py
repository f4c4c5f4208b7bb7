"""Q-networks: Fig. 2 of the paper on frozen CNN features, and an end-to-end one on depth.

[`QNetwork`][qexplore.models.QNetwork] is the paper's head: flattened 64 x 15 x 20 features, three
fully connected hidden layers, one Q-value per command; ``dueling=True`` splits it into TorchRL's
``DuelingMlpDQNet`` (value and advantage streams after the second hidden layer).
[`DepthQNetwork`][qexplore.models.DepthQNetwork] puts the depth CNN's three convolution blocks in
front of the same head and trains them too (the paper's future work: the whole DQN on raw depth),
from scratch or starting from the pre-trained CNN (fine-tuning).
[`QEnsemble`][qexplore.models.QEnsemble] averages the Q-values of several trained networks (a
snapshot ensemble of one run's checkpoints). [`MirrorAveragedQ`][qexplore.models.MirrorAveragedQ]
makes a trained network left-right symmetric at test time: it averages its Q-values with those of
the mirrored view, left and right swapped.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import torch
from torch import nn
from torchrl.data import TensorSpec
from torchrl.modules import QValueActor
from torchrl.modules.models import DuelingMlpDQNet

from qexplore.models.cnn import CLASSES, DepthCNN, load_cnn

#: The observation entry that holds the command of the step before (int64, a class index),
#: which a network built with ``previous_action=True`` reads beside its view.
PREVIOUS_ACTION_KEY = "previous_action"


class QNetwork(nn.Module):
    """Fig. 2 of the paper: features (..., C, H, W) or (..., C*H*W) -> one Q-value per command.

    Args:
        in_features: Size of the flattened feature map (64 * 15 * 20 for the default CNN).
        hidden: Widths of the three fully connected hidden layers (ReLU).
        num_actions: Number of moving commands.
        dueling: Share the first two hidden layers, then a value stream and an advantage
            stream of ``hidden[2]`` units each (TorchRL's ``DuelingMlpDQNet``):
            Q = V + A - mean(A).
        previous_action: Also read the command taken last (a class index), one-hot beside
            the features in the first layer's input
            ([`PreviousAction`][qexplore.transforms.PreviousAction]).

    Raises:
        ValueError: If ``hidden`` is not three positive widths.

    Examples:
        >>> QNetwork()(torch.zeros(4, 64, 15, 20)).shape
        torch.Size([4, 3])
        >>> QNetwork(previous_action=True)(torch.zeros(4, 64, 15, 20), torch.ones(4)).shape
        torch.Size([4, 3])
    """

    def __init__(
        self,
        in_features: int = 64 * 15 * 20,
        hidden: Sequence[int] = (256, 128, 64),
        num_actions: int = len(CLASSES),
        dueling: bool = False,
        previous_action: bool = False,
    ) -> None:
        super().__init__()
        if len(hidden) != 3 or any(int(h) < 1 for h in hidden):
            raise ValueError(
                f"hidden must be three positive layer widths (Fig. 2), got {tuple(hidden)}."
            )
        self.in_features = int(in_features)
        self.num_actions = int(num_actions)
        self.previous_action = bool(previous_action)
        inputs = self.in_features + (self.num_actions if self.previous_action else 0)
        widths = [int(h) for h in hidden]
        self.mlp: nn.Module
        if dueling:
            self.mlp = DuelingMlpDQNet(
                num_actions,
                mlp_kwargs_feature={
                    "in_features": inputs,
                    "num_cells": widths[:1],
                    "out_features": widths[1],
                    "activation_class": nn.ReLU,
                    "activate_last_layer": True,
                },
                mlp_kwargs_output={
                    "in_features": widths[1],
                    "depth": 1,
                    "num_cells": widths[2],
                    "activation_class": nn.ReLU,
                },
            )
        else:
            layers: list[nn.Module] = []
            previous = inputs
            for width in widths:
                layers += [nn.Linear(previous, width), nn.ReLU()]
                previous = width
            layers.append(nn.Linear(previous, num_actions))
            self.mlp = nn.Sequential(*layers)

    def forward(
        self, features: torch.Tensor, previous_action: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Q-values of feature maps or flattened features.

        Args:
            features: Feature maps (..., C, H, W) or flattened features (..., in_features).
            previous_action: The command taken last (..., class indices); needed, and only
                read, with ``previous_action=True``.

        Returns:
            Q-values (..., num_actions).

        Raises:
            ValueError: If the features have another size, or ``previous_action`` is
                missing where it is read.
        """
        if features.shape[-1] != self.in_features and features.ndim >= 3:
            features = features.flatten(-3)  # (..., C, H, W) maps
        if features.shape[-1] != self.in_features:
            raise ValueError(
                f"QNetwork expects {self.in_features} features per state, got "
                f"shape {tuple(features.shape)}."
            )
        if self.previous_action:
            if previous_action is None:
                raise ValueError(
                    "This QNetwork reads the previous command too "
                    "(model.previous_action=true): pass previous_action."
                )
            one_hot = nn.functional.one_hot(previous_action.long(), self.num_actions)
            features = torch.cat([features, one_hot.to(features.dtype)], -1)
        return self.mlp(features)


class DepthQNetwork(nn.Module):
    """End-to-end Q-network: the depth CNN's convolutions, then the `QNetwork` head.

    Args:
        hidden: Widths of the head's three hidden layers.
        num_actions: Number of moving commands.
        dueling: Dueling head (see [`QNetwork`][qexplore.models.QNetwork]).
        in_channels: Depth images stacked on the channel axis (frame stacking).
        pretrained: Start the convolutions from these CNN weights (a path, or ``True`` for
            the shipped ones); ``None`` trains them from scratch. Needs ``in_channels=1``.
        previous_action: The head also reads the command taken last (see
            [`QNetwork`][qexplore.models.QNetwork]).

    Raises:
        ValueError: If ``pretrained`` is set with ``in_channels`` other than 1, or the weights
            cannot be loaded.

    Examples:
        >>> DepthQNetwork()(torch.zeros(2, 1, 120, 160)).shape
        torch.Size([2, 3])
    """

    def __init__(
        self,
        hidden: Sequence[int] = (256, 128, 64),
        num_actions: int = len(CLASSES),
        dueling: bool = False,
        in_channels: int = 1,
        pretrained: str | Path | bool | None = None,
        previous_action: bool = False,
    ) -> None:
        super().__init__()
        if pretrained is not None and pretrained is not False:
            if in_channels != 1:
                raise ValueError(
                    "Fine-tuning starts from the pre-trained CNN, which reads one "
                    f"depth image; got in_channels={in_channels} (frame stacking). "
                    "Use model.frame_stack=1 with model.kind=fine_tune."
                )
            cnn, _ = load_cnn(None if pretrained is True else pretrained)
        else:
            cnn = DepthCNN(in_channels=in_channels)
        self.cnn = cnn.train()
        # The classifier is not part of the Q-network: drop it so the optimizer and the
        # target network only hold what is trained.
        del self.cnn.classifier
        channels, height, width = cnn.feature_shape
        self.head = QNetwork(
            channels * height * width, hidden, num_actions, dueling, previous_action
        )

    def forward(
        self, depth: torch.Tensor, previous_action: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Q-values of depth images.

        Args:
            depth: Depth (..., in_channels, H, W) in metres, any leading dimensions.
            previous_action: The command taken last (see
                [`QNetwork.forward()`][qexplore.models.QNetwork.forward]).

        Returns:
            Q-values (..., num_actions).
        """
        return _q_of_depth(self.cnn, self.head, depth, previous_action)


def _q_of_depth(
    cnn: DepthCNN, head: nn.Module, depth: torch.Tensor, previous_action: torch.Tensor | None = None
) -> torch.Tensor:
    """``head``'s Q-values of ``cnn``'s features of depth (..., C, H, W), any leading dims."""
    batch = depth.shape[:-3]
    features = cnn.features(depth.reshape(-1, *depth.shape[-3:]))
    if previous_action is not None:
        previous_action = previous_action.reshape(-1)
    return head(features, previous_action).reshape(*batch, -1)


def _in_keys(in_key: str, previous_action: bool) -> list[str]:
    return [in_key, PREVIOUS_ACTION_KEY] if previous_action else [in_key]


def make_qvalue_actor(
    action_spec: TensorSpec,
    hidden: Sequence[int] = (256, 128, 64),
    in_features: int = 64 * 15 * 20,
    in_key: str = "features",
    dueling: bool = False,
    previous_action: bool = False,
) -> QValueActor:
    """A TorchRL ``QValueActor`` (argmax head) around a [`QNetwork`][qexplore.models.QNetwork].

    It reads ``in_key`` (and ``previous_action`` with ``previous_action=True``) and writes
    ``action_value``, ``chosen_action_value`` and ``action``.

    Args:
        action_spec: The env's action spec (``Categorical`` or ``OneHot``); its size is the
            number of Q-values.
        hidden: Widths of the three hidden layers.
        in_features: Size of the flattened features read.
        in_key: The observation entry read.
        dueling: Dueling head (see [`QNetwork`][qexplore.models.QNetwork]).
        previous_action: Also read ``previous_action``.

    Returns:
        The greedy actor.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Categorical
        >>> from qexplore.models import make_qvalue_actor
        >>> actor = make_qvalue_actor(Categorical(3))
        >>> td = actor(TensorDict({"features": torch.zeros(64, 15, 20)}, []))
        >>> td["action_value"].shape
        torch.Size([3])
    """
    return QValueActor(
        QNetwork(in_features, hidden, action_spec.space.n, dueling, previous_action),
        in_keys=_in_keys(in_key, previous_action),
        spec=action_spec,
    )


def make_depth_qvalue_actor(
    action_spec: TensorSpec,
    hidden: Sequence[int] = (256, 128, 64),
    dueling: bool = False,
    in_channels: int = 1,
    pretrained: str | Path | bool | None = None,
    in_key: str = "depth",
    previous_action: bool = False,
) -> QValueActor:
    """A TorchRL ``QValueActor`` around a `DepthQNetwork` reading downsampled depth.

    Args:
        action_spec: The env's action spec; its size is the number of Q-values.
        hidden: Widths of the head's three hidden layers.
        dueling: Dueling head.
        in_channels: Depth images stacked on the channel axis.
        pretrained: Start the convolutions from these CNN weights (see
            [`DepthQNetwork`][qexplore.models.DepthQNetwork]).
        in_key: The observation entry read, depth (..., in_channels, 120, 160).
        previous_action: Also read ``previous_action``.

    Returns:
        The greedy actor.
    """
    return QValueActor(
        DepthQNetwork(
            hidden, action_spec.space.n, dueling, in_channels, pretrained, previous_action
        ),
        in_keys=_in_keys(in_key, previous_action),
        spec=action_spec,
    )


class QEnsemble(nn.Module):
    """The mean Q-values of several Q-networks of one architecture.

    Greedy on the mean, an ensemble of checkpoints of one run (a snapshot ensemble) acts
    where its members agree on average, which evens out the errors of any one checkpoint.

    Args:
        networks: Q-networks mapping the same observation to the same commands.

    Examples:
        >>> QEnsemble([QNetwork(10), QNetwork(10)])(torch.zeros(4, 10)).shape
        torch.Size([4, 3])
    """

    def __init__(self, networks: Sequence[nn.Module]) -> None:
        super().__init__()
        if not networks:
            raise ValueError("QEnsemble needs at least one Q-network.")
        self.networks = nn.ModuleList(networks)

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        """The members' mean Q-values (..., num_actions).

        Args:
            *inputs: What each member reads.

        Returns:
            The mean of the members' Q-values.
        """
        return torch.stack([net(*inputs) for net in self.networks]).mean(0)


def ensemble_qvalue_actor(actors: Sequence[QValueActor], action_spec: TensorSpec) -> QValueActor:
    """A ``QValueActor`` acting greedily on the mean Q-values of several actors.

    Args:
        actors: Actors built alike (e.g. checkpoints of one run), reading the same keys.
        action_spec: The env's action spec.

    Returns:
        An actor around a [`QEnsemble`][qexplore.models.QEnsemble] of their Q-networks.

    Raises:
        ValueError: If the actors read different keys.
    """
    keys = {tuple(actor.in_keys) for actor in actors}
    if len(keys) != 1:
        raise ValueError(f"An ensemble's actors must read the same keys, got {sorted(keys)}.")
    # A QValueActor is [TensorDictModule(Q-network), QValueModule]: take each Q-network.
    return QValueActor(
        QEnsemble([actor.module[0].module for actor in actors]),
        in_keys=list(keys.pop()),
        spec=action_spec,
    )


#: What each command becomes in the mirror image: turning left mirrors to turning right.
MIRRORED = {"left": "right", "straight": "straight", "right": "left"}


class MirrorAveragedQ(nn.Module):
    """Q-values averaged with those of the mirrored view, left and right swapped.

    A corridor mirrored left-right is a corridor too, and the robot (camera on its axis,
    turning equally fast either way) is its own mirror image, so the best command in a view
    is the mirror of the best command in the mirrored view. A trained network only
    approximately knows that; this one holds it exactly:
    ``Q(s) = (q(s) + swap(q(mirror(s)))) / 2``. It changes no weight and needs no training.
    Measured on qexplore's procedural policies it costs most of their held-out survival
    (docs/beyond.md#what-we-learned): a policy with no memory breaks the tie between two
    turns at a wall ahead with a bias of its own, and an exactly symmetric one has none.

    Args:
        qnetwork: The trained Q-network, reading the policy's observation.
        cnn: For a two-stage network (reading frozen CNN features), the CNN that made
            them, which turns the mirrored depth into features; ``None`` when the network
            reads the depth itself (end-to-end).

    Examples:
        >>> net = MirrorAveragedQ(QNetwork(), DepthCNN())
        >>> net(torch.zeros(2, 64, 15, 20), torch.ones(2, 1, 120, 160)).shape
        torch.Size([2, 3])
    """

    def __init__(self, qnetwork: nn.Module, cnn: DepthCNN | None = None) -> None:
        super().__init__()
        self.qnetwork, self.cnn = qnetwork, cnn
        self.swap = [CLASSES.index(MIRRORED[name]) for name in CLASSES]

    def forward(self, observation: torch.Tensor, depth: torch.Tensor | None = None) -> torch.Tensor:
        """Q-values (..., num_actions) of an observation and its depth (..., 1, H, W).

        Args:
            observation: What the Q-network reads (features or depth).
            depth: The depth (..., 1, H, W) a two-stage network's features were computed from;
                not read for an end-to-end network, whose observation is the depth itself.

        Returns:
            The averaged Q-values (..., num_actions).

        Raises:
            ValueError: If a two-stage network is given no ``depth``.
        """
        if self.cnn is None:
            mirrored = self.qnetwork(observation.flip(-1))
        elif depth is None:
            raise ValueError(
                "A two-stage MirrorAveragedQ needs the depth behind the features "
                "(build the env with keep_depth=True)."
            )
        else:
            mirrored = _q_of_depth(self.cnn, self.qnetwork, depth.flip(-1))
        return (self.qnetwork(observation) + mirrored[..., self.swap]) / 2


def mirrored_qvalue_actor(
    actor: QValueActor,
    action_spec: TensorSpec,
    cnn: DepthCNN | None = None,
    depth_key: str = "depth",
) -> QValueActor:
    """A ``QValueActor`` greedy on `MirrorAveragedQ` of ``actor``'s Q-network.

    Args:
        actor: A trained actor (not one that reads ``previous_action``).
        action_spec: The env's action spec (left, straight, right).
        cnn: The frozen CNN of a two-stage actor (the new actor also reads ``depth_key``);
            ``None`` for an actor that reads the depth itself.
        depth_key: The depth entry a two-stage actor's mirror reads.

    Returns:
        The mirror-averaged greedy actor.

    Raises:
        ValueError: If the commands are not the three mirror-image commands, or the actor
            reads the previous command.
    """
    if action_spec.space.n != len(CLASSES):
        raise ValueError(
            f"Mirroring swaps the commands {CLASSES}; this action spec has {action_spec.space.n}."
        )
    if PREVIOUS_ACTION_KEY in actor.in_keys:
        raise ValueError(
            "Mirroring averages a view with its mirror image and does not swap "
            "the previous command; it is not built for model.previous_action=true "
            "policies. Drive them as trained (without --mirror)."
        )
    in_keys = list(actor.in_keys)
    if cnn is not None:
        in_keys.append(depth_key)
    return QValueActor(
        MirrorAveragedQ(actor.module[0].module, cnn), in_keys=in_keys, spec=action_spec
    )

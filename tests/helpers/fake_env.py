"""A tiny seeded EnvBase emitting random depth with invalid pixels, for transform tests."""

import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase


class FakeDepthEnv(EnvBase):
    """Depth (1, H, W) in [0, 4] with ~10% invalid (0.0) pixels, plus an untouched key.

    Args:
        height: Rows of the depth image.
        width: Columns of the depth image.
        seed: Seed of the generator the depth is drawn from.
        millimetres: An integer dtype (``torch.uint16``) for depth in millimetres of that
            dtype, as depth cameras give it; ``None`` for float32 metres.
    """

    def __init__(self, height=120, width=160, seed=0, millimetres=None):
        super().__init__(device="cpu", batch_size=torch.Size([]))
        self.depth_shape = (1, height, width)
        self.millimetres = millimetres
        depth = (
            Bounded(0, 4000, shape=self.depth_shape, dtype=millimetres)
            if millimetres
            else Bounded(0.0, 4.0, shape=self.depth_shape, dtype=torch.float32)
        )
        self.observation_spec = Composite(
            depth=depth, other=Unbounded(shape=(2,), dtype=torch.float32)
        )
        self.action_spec = Categorical(3, shape=())
        self.reward_spec = Unbounded(shape=(1,))
        self.set_seed(seed)

    def _obs(self):
        depth = torch.rand(self.depth_shape, generator=self.gen) * 3.5 + 0.5
        depth[torch.rand(self.depth_shape, generator=self.gen) < 0.1] = 0.0
        if self.millimetres:
            depth = (depth * 1000).round().to(self.millimetres)
        return {"depth": depth, "other": torch.tensor([1.0, 2.0])}

    def _reset(self, tensordict=None, **kwargs):
        return TensorDict(self._obs(), batch_size=())

    def _step(self, tensordict):
        out = self._obs()
        out.update(
            reward=torch.ones(1),
            done=torch.zeros(1, dtype=torch.bool),
            terminated=torch.zeros(1, dtype=torch.bool),
        )
        return TensorDict(out, batch_size=())

    def _set_seed(self, seed):
        self.gen = torch.Generator().manual_seed(seed if seed is not None else 0)

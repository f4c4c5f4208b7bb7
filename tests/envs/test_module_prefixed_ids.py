"""``gym.make("qexplore:qexplore/...")`` works in a fresh interpreter, without importing torch."""

import subprocess
import sys

SCRIPT = """
import sys
import gymnasium as gym
try:
    gym.make("qexplore/Corridor-v0")
except gym.error.NamespaceNotFound:
    print("bare id: NamespaceNotFound")
env = gym.make("qexplore:qexplore/CircularCorridor-v0", width=80, height=60)
obs, info = env.reset(seed=0)
obs, reward, terminated, truncated, info = env.step(1)
print(obs.shape, obs.dtype, "torch" in sys.modules)
"""


def test_the_module_prefixed_id_imports_qexplore_and_no_torch(tmp_path):
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, cwd=tmp_path, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["bare id: NamespaceNotFound", "(1, 60, 80) float32 False"]

"""Greedy episodes driven step by step, keeping what the policy saw and commanded."""

import torch
from torchrl.envs import ExplorationType, set_exploration_type


def greedy_states(env, actor, steps):
    """Drive ``actor`` greedily for ``steps`` steps, starting again after each episode's end.

    Args:
        env: A driving env (TorchRL), reset first.
        actor: The policy, called on each state's tensordict.
        steps: How many steps to drive.

    Returns:
        ``(states, commands)``: the observations the actor was given (without its outputs),
        and the command it took at each, as ints.
    """
    states, commands = [], []
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        td = env.reset()
        for _ in range(steps):
            td = actor(td)
            states.append(td.exclude("action", "action_value", "chosen_action_value").clone())
            commands.append(int(td["action"]))
            td = env.step(td)["next"]
            if td["done"].item():
                td = env.reset()
    return states, commands

"""The training loops. Each calls the student's ``update_rule`` once per epoch."""

from .ppo import ppo
from .vpg import vpg

ALGOS = {"ppo": ppo, "vpg": vpg}

__all__ = ["ALGOS", "ppo", "vpg"]

"""spinup_lite: a small, fast Spinning-Up-style lab for policy-gradient methods (VPG, REINFORCE,
PPO, adaptive-KL PPO, TRPO, A2C, and PPO for continuous control)."""

__version__ = "0.1.0"

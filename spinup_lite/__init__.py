"""spinup_lite: a small, fast Spinning-Up-style lab for PPO and VPG."""

__version__ = "0.1.0"

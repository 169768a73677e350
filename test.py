"""Watch a trained policy: run it for a few new episodes and print the returns.

model.pt is the policy that collected the last epoch of training, so the last
row of progress.txt measured it (on that epoch's episodes; these are new ones);
model_best.pt (``--best``) is the one of the row with the highest AverageEpRet.
A policy trained with --norm_obs sees observations normalised by the statistics
saved with it, frozen.

python test.py --exp_name first_exp_ppo
python test.py --exp_name first_exp_ppo --episodes 10 --deterministic
python test.py --exp_name first_exp_ppo --best            # the epoch with the best AverageEpRet
python test.py --exp_name first_exp_ppo --render          # opens a window
python test.py --exp_name first_exp_ppo --video           # one .mp4 per episode, into <run>/videos/
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from spinup_lite.cli import add_bool_flag
from spinup_lite.runs import (
    describe_policy,
    find_run,
    load_policy,
    play_episode,
    require_moviepy,
)


def run_episodes(ac, env, episodes: int, deterministic: bool, seed: int):
    """Returns and lengths of ``episodes`` episodes; the first reset is seeded."""
    returns, lengths = [], []
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed if episode == 0 else None)
        ep_ret, ep_len = play_episode(ac, env, obs, deterministic)
        returns.append(ep_ret)
        lengths.append(ep_len)
    return returns, lengths


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Run a trained policy and print its returns.")
    parser.add_argument("--exp_name", required=True, help="the experiment to load")
    parser.add_argument(
        "--seed",
        type=int,
        default=None,
        help="which run of the experiment: the one trained with this --seed (default: the lowest)",
    )
    parser.add_argument(
        "--test_seed", type=int, default=0, help="seeds the test episodes and their actions"
    )
    parser.add_argument("--episodes", type=int, default=5, help="how many episodes")
    add_bool_flag(
        parser,
        "--best",
        False,
        "load model_best.pt, the policy of the epoch with the highest AverageEpRet",
    )
    add_bool_flag(
        parser,
        "--deterministic",
        False,
        "take the most likely action (the mean, for Gaussian policies)",
    )
    add_bool_flag(parser, "--render", False, "show the episodes in a window")
    add_bool_flag(
        parser, "--video", False, "record the episodes as .mp4 into <run>/videos (needs moviepy)"
    )
    parser.add_argument("--data_dir", default="data", help="where experiment folders are")
    args = parser.parse_args(argv)

    run = find_run(args.data_dir, args.exp_name, args.seed)

    import torch

    from spinup_lite.checkpoint import policy_env
    from spinup_lite.pixels import frames_per_action

    torch.set_num_threads(1)
    ac, ckpt, _ = load_policy(run, args.best)
    render_mode = "human" if args.render else "rgb_array" if args.video else None
    env = policy_env(ckpt, render_mode=render_mode)
    if args.video:
        require_moviepy()
        from gymnasium.wrappers import RecordVideo

        video_dir = os.path.join(run, "videos")
        # One frame per action: an action held for k frames plays at 1/k of the env's rate.
        fps = round(env.metadata.get("render_fps", 30) / frames_per_action(ckpt.get("wrappers")))
        env = RecordVideo(
            env, video_dir, episode_trigger=lambda _: True, disable_logger=True, fps=fps
        )
    seed = args.test_seed
    torch.manual_seed(seed)
    env.action_space.seed(seed)

    mode = "deterministic" if args.deterministic else "sampled"
    print(f"Testing {run} on {ckpt['env_id']}: {describe_policy(ckpt)}")
    print(f"{args.episodes} new episodes (--test_seed {seed}), {mode} actions")
    returns, lengths = run_episodes(ac, env, args.episodes, args.deterministic, seed)
    env.close()
    for i, (ret, length) in enumerate(zip(returns, lengths)):
        print(f"Episode {i}\tEpRet {ret:.2f}\tEpLen {length}")
    print(f"EpRet {np.mean(returns):.2f} ± {np.std(returns):.2f} over {len(returns)} episodes")
    if args.video:
        print(f"Videos in {video_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

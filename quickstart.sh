#!/usr/bin/env bash
# Set everything up, then train the reference PPO on CartPole-v1 (about 30 s; the table scrolls).
set -euo pipefail
cd "$(dirname "$0")"
scripts/setup.sh
.venv/bin/python train.py --env CartPole-v1 --algo ppo --exp_name quickstart --impl solutions --overwrite "$@"

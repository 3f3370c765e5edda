#!/usr/bin/env bash
# The controlled screen on Block (docs/block_env.md, "Which configuration, and why"): one seed of
# every configuration at the default budget (1 worker, 5e4 env steps), SCAPE and position control,
# each factor alone and together, through scape-sweep (resumable: run it again after an interrupt).
#
#   bash analysis/block_screen.sh [OUT] [SEEDS...]      # default: runs/block-screen, seed 0
#   scape-report OUT --out docs/figures/block_screen --into docs/block_env.md --name block_screen
set -euo pipefail
out=${1:-runs/block-screen}
shift || true
seeds=${*:-0}
authors="--env-kwargs goal_includes_force=true force_estimate=commanded"

.venv/bin/scape-sweep --netns --out "$out" --envs block --methods scape --seeds $seeds --variants \
  "held0.4-never:--demo-stiffness 0.4 --regulator never" \
  "paper:" \
  "held0.4-sil-successful:--demo-stiffness 0.4 --self-imitation successful" \
  "authors:$authors" \
  "held0.4:--demo-stiffness 0.4" \
  "no-stiffness-cloning:--no-stiffness-cloning" \
  "goal-force:--env-kwargs goal_includes_force=true" \
  "commanded-force:--env-kwargs force_estimate=commanded" \
  "never:--regulator never" \
  "td3:--algorithm td3"
# position control beside it, under the paper's and the authors' env
.venv/bin/scape-sweep --netns --out "$out" --envs block --methods position --seeds $seeds \
  --variants "paper:" "authors:$authors"

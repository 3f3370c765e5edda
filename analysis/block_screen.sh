#!/usr/bin/env bash
# The controlled screen on Block (docs/block_env.md, "Which configuration, and why"): Block at the
# default budget (1 worker, 5e4 env steps per run), SCAPE under each configuration and position
# control beside it, through scape-sweep. Resumable: run it again after an interrupt and every
# finished trial is skipped, every started one continues from its checkpoint.
#
#   bash analysis/block_screen.sh [OUT]          # default OUT: runs/block-screen
#   scape-report OUT --out docs/figures/block_screen --into docs/block_env.md --name block_screen
#
# The sweeps run in this order, so that the configuration that leads gets its three seeds first.
set -euo pipefail
out=${1:-runs/block-screen}
authors="--env-kwargs goal_includes_force=true force_estimate=commanded"
sweep() { .venv/bin/scape-sweep --netns --out "$out" --envs block "$@"; }

# demonstrations recorded at a held k = 0.4 k_max, the regulator never switching: seeds 0-2
sweep --methods scape --seeds 0 1 2 --variants "held0.4-never:--demo-stiffness 0.4 --regulator never"
# the paper's configuration, the authors' env, and position control beside them
sweep --methods scape position --seeds 0 --variants "paper:--paper" "authors:--paper $authors"
# each factor alone, on the paper's method (--paper: none of the task's own defaults)
sweep --methods scape --seeds 0 --variants \
  "held0.4:--paper --demo-stiffness 0.4" \
  "held0.4-sil-successful:--paper --demo-stiffness 0.4 --self-imitation successful" \
  "no-stiffness-cloning:--paper --no-stiffness-cloning" \
  "goal-force:--paper --env-kwargs goal_includes_force=true" \
  "commanded-force:--paper --env-kwargs force_estimate=commanded" \
  "never:--paper --regulator never" \
  "td3:--paper --algorithm td3"

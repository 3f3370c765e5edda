#!/usr/bin/env bash
# The controlled screen on Block (docs/block_env.md, "What the toolkit trains, and why"): Block at
# the default budget (1 worker, 5e4 env steps per run), SCAPE under each configuration and position
# control beside it, through scape-sweep. Resumable: run it again after an interrupt and every
# finished trial is skipped, every started one continues from its checkpoint.
#
#   bash analysis/block_screen.sh [OUT]          # default OUT: runs/block-screen
#   scape-report OUT --out docs/figures/block_screen --into docs/block_env.md --name block_screen
#
# The sweeps run in this order: the configurations in the table first, then the factors not yet
# measured. Every variant but the first names --paper (none of the task's own defaults), so it
# is the paper's method plus what the variant says.
set -euo pipefail
out=${1:-runs/block-screen}
authors="--env-kwargs goal_includes_force=true force_estimate=commanded"
sweep() { .venv/bin/scape-sweep --netns --out "$out" --envs block "$@"; }

# demonstrations recorded at a held k = 0.4 k_max, with and without the regulator's switch
sweep --methods scape --seeds 0 1 2 --variants \
  "held0.4-never:--paper --demo-stiffness 0.4 --regulator never" \
  "held0.4:--paper --demo-stiffness 0.4"
# the paper's configuration, and position control under the paper's and the never-switching regulator
sweep --methods scape --seeds 0 --variants "paper:--paper"
sweep --methods position --seeds 0 --variants "never:--paper --regulator never" "paper:--paper"
# the authors' env, and each factor alone
sweep --methods scape position --seeds 0 --variants "authors:--paper $authors"
sweep --methods scape --seeds 0 --variants \
  "held0.4-sil-successful:--paper --demo-stiffness 0.4 --self-imitation successful" \
  "no-stiffness-cloning:--paper --no-stiffness-cloning" \
  "goal-force:--paper --env-kwargs goal_includes_force=true" \
  "commanded-force:--paper --env-kwargs force_estimate=commanded" \
  "never:--paper --regulator never" \
  "td3:--paper --algorithm td3"

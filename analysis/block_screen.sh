#!/usr/bin/env bash
# The controlled screen on Block (docs/block_env.md, "What the toolkit trains, and why"): Block at
# the default budget (1 worker, 5e4 env steps per run), SCAPE under each configuration and position
# control beside it, through scape-sweep. Resumable: run it again after an interrupt and every
# finished trial is skipped, every started one continues from its checkpoint.
#
#   bash analysis/block_screen.sh [OUT]          # default OUT: runs/block-screen
#   scape-report OUT --out docs/figures/block_screen --into docs/block_env.md --name block_screen
#
# The sweeps are in the order they ran: the demonstrations at a held stiffness, the paper's
# configuration, each factor alone, then the best of them on more seeds. Every variant names
# --paper (none of the task's own defaults), so each is the paper's method plus what it says.
set -euo pipefail
out=${1:-runs/block-screen}
authors="--env-kwargs goal_includes_force=true force_estimate=commanded"
sweep() { .venv/bin/scape-sweep --netns --out "$out" --envs block "$@"; }

# demonstrations recorded at a held k = 0.4 k_max, with and without the regulator's switch
sweep --methods scape --seeds 0 1 2 --variants \
  "held0.4-never:--paper --demo-stiffness 0.4 --regulator never" \
  "held0.4:--paper --demo-stiffness 0.4"
# the paper's configuration, and position control (the regulator never switching: on this budget
# the paper's regulator does not switch either)
sweep --methods scape --seeds 0 --variants "paper:--paper"
sweep --methods position --seeds 0 --variants "never:--paper --regulator never"
# the authors' env (goal layout and force estimate together), SCAPE and position control
sweep --methods scape position --seeds 0 --variants "authors:--paper $authors"
# each factor alone on the paper's method, and the method options on the held-stiffness demos.
# The regulator never switched in any run above (the report's regulator column), so
# "--regulator never" and "--self-imitation successful" would repeat those runs step for step.
sweep --methods scape --seeds 0 --variants \
  "goal-force:--paper --env-kwargs goal_includes_force=true" \
  "commanded-force:--paper --env-kwargs force_estimate=commanded" \
  "no-stiffness-cloning:--paper --no-stiffness-cloning" \
  "td3:--paper --algorithm td3" \
  "held0.4-td3:--paper --demo-stiffness 0.4 --algorithm td3" \
  "held0.4-no-stiffness-cloning:--paper --demo-stiffness 0.4 --no-stiffness-cloning"
# the best of those, TD3 on the held-stiffness demonstrations: seeds 1 and 2, position control
# with TD3 beside it, and the regulator's part (it switches under TD3)
td3="--paper --demo-stiffness 0.4 --algorithm td3"
sweep --methods scape --seeds 1 2 --variants "held0.4-td3:$td3"
sweep --methods position --seeds 0 1 --variants "td3:--paper --algorithm td3"
sweep --methods scape --seeds 0 --variants "held0.4-td3-never:$td3 --regulator never" \
  "held0.4-td3-sil-successful:$td3 --self-imitation successful"
sweep --methods position --seeds 2 --variants "td3:--paper --algorithm td3"
sweep --methods scape --seeds 1 2 --variants "held0.4-td3-never:$td3 --regulator never"

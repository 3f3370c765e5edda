"""``scape-demos``: write scripted position-control demonstrations to an ``.npz`` file.

    scape-demos --env nufingers --n 25 --out demos/nufingers_position.npz [--augment]
"""
from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="scape-demos", description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="nufingers", choices=["nufingers"])
    parser.add_argument("--n", type=int, default=25, help="number of successful demos (default 25)")
    parser.add_argument("--out", required=True, help="output .npz file")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first attempt (default 0)")
    parser.add_argument("--uncertainties", action="store_true",
                        help="record with observation noise, kicks and control failures (default off)")
    parser.add_argument("--augment", action="store_true",
                        help="write the stiffness-control augmentation (k = k_lim = k_max) instead")
    args = parser.parse_args(argv)

    import scape  # noqa: F401  (registers the environment)
    from scape.demos import augment_to_stiffness, record_demos, save_demos

    demos = record_demos(n=args.n, seed=args.seed, uncertainties=args.uncertainties)
    if args.augment:
        demos = augment_to_stiffness(demos)
    path = save_demos(args.out, demos)
    attempts = demos.metadata["attempts"]
    safe = float(np.mean(demos.info["is_safe"]))
    print(f"wrote {len(demos)} {demos.metadata['control']}-control demos to {path} "
          f"({len(demos)}/{attempts} scripted attempts succeeded; safe steps {safe:.0%})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

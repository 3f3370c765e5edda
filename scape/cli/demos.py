"""``scape-demos``: write scripted position-control demonstrations to an ``.npz`` file.

    scape-demos --env nufingers --n 25 --out demos/nufingers_position.npz [--augment]
    scape-demos --env nufingers-stiff --n 25 --out demos/nufingers-stiff_position.npz
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

TRANSMISSION_OF_ENV = {"nufingers": "series_spring", "nufingers-stiff": "stiff_servo"}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="scape-demos", description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="nufingers", choices=sorted(TRANSMISSION_OF_ENV),
                        help="nufingers (series springs) or nufingers-stiff (stiff servo)")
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

    try:
        demos = record_demos(n=args.n, seed=args.seed, uncertainties=args.uncertainties,
                             transmission=TRANSMISSION_OF_ENV[args.env], max_attempts=10 * args.n)
    except RuntimeError as error:
        print(f"scape-demos: error: {error}", file=sys.stderr)
        return 2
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

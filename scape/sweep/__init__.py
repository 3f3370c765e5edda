"""Sweeps over envs x methods x seeds on Ray (``scape-sweep``, docs/sweeps.md).

- ``trials``: the grid, one run directory per trial, its state on disk, the commands of a trial;
- ``cluster``: the embedded or existing Ray cluster, a trial as a Ray task;
- ``netns``: a private network namespace with only loopback, for an embedded cluster;
- ``progress``: one line per trial;
- ``run``: the sweep itself (skip finished trials, resume unfinished ones).
"""

"""The SCAPE learner: DDPG + HER with behaviour cloning (Q-filter) and the imitation regulator.

Modules, in the order data flows through them:

- ``normalizer``  running mean/std of observations and goals (clip 5, std floor 0.01) and the one
                  normalisation formula of training, acting and export
- ``networks``    3x256 ReLU actor (tanh) and critic
- ``her_replay``  episode buffer with vectorised 'future' goal relabelling
- ``demo_data``   loading (and making) demonstrations; the stiffness augmentation step
- ``ddpg_bc``     the update: critic, actor, Q-filtered cloning, polyak targets
- ``presets``     the paper's conditions (scape, position, rl, il, il-ir, il-qf, hybrid) and envs
- ``rollout``     episodes and the task / safety / overall success metrics
- ``workers``     N exploration workers (own env and seed stream each), stepped on threads
- ``regulator``   the imitation regulator's decision rule (Wilson bound, or the authors' latest)
- ``trainer``     epochs x cycles x workers, the regulator switch, metrics, TensorBoard, checkpoints
- ``export``      TorchScript policy with normalisation and metadata inside
"""

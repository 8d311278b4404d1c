"""drlth: DRL-TH crowd navigation on the CARLA town layouts.

The package is laid out by pipeline stage (see ``docs/ARCHITECTURE.md``):
``maps -> sim -> envs -> history -> models -> rl -> eval -> deploy``.
Importing :mod:`drlth` is cheap and never imports torch.
"""

__version__ = "0.1.0"

"""PPO for DRL-TH: frame-aware rollout storage, curriculum, safe checkpoints.

Phases (importable, each tested): :func:`~drlth.rl.ppo.collect`,
:func:`~drlth.rl.storage.compute_gae`, :func:`~drlth.rl.ppo.update`, and the
logging of :class:`~drlth.rl.trainer.Trainer`. Importing this package is cheap;
the submodules import torch.
"""

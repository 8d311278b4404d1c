"""RGL (Chen et al., IROS 2020) on the drlth environment: graph state, lookahead, training.

- :mod:`.state`: observations -> robot / node features in the robot frame; unicycle motion.
- :mod:`.lookahead`: the 81-action unicycle set and argmax r_hat + gamma_bar V(s').
- :mod:`.trainer`: demonstrations (DWA / ORCA), imitation warm start, DQN-style value learning.
- :mod:`.policy`: :class:`RGLPolicy` (the evaluation protocol) and :func:`load_rgl_policy`.

Command line: ``drlth train CONFIG --out RUN`` with ``algo: rgl`` in CONFIG (the algorithm
registry, :mod:`drlth.rl.algorithms`) and ``drlth eval --checkpoint RUN --task 1 2``
(:func:`drlth.policies.load_policy` knows RGL checkpoints).
"""

from drlth.rl.rgl.config import (
    RGLActConfig,
    RGLConfig,
    RGLImitationConfig,
    RGLValueLearningConfig,
)
from drlth.rl.rgl.lookahead import action_set, lookahead, select_actions
from drlth.rl.rgl.policy import RGLPolicy, is_rgl_checkpoint, load_rgl_policy

__all__ = [
    "RGLActConfig",
    "RGLConfig",
    "RGLImitationConfig",
    "RGLPolicy",
    "RGLValueLearningConfig",
    "action_set",
    "is_rgl_checkpoint",
    "load_rgl_policy",
    "lookahead",
    "select_actions",
]

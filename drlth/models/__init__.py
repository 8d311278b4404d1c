"""Policy networks (torch only): DRL-TH, its ablations DRL-T / DRL-H, and the shared parts.

Paper to code (the project's equation numbers; the LaTeX source in ``shared/paper`` numbers
each one lower, docs/DECISIONS.md "Equation numbers" maps all of them):

====================  ===================================================
Eq. 11 (cosine edges) :func:`drlth.models.graph.cosine_adjacency`
Eq. 12-15 (TG-GAT)    :class:`drlth.models.tggat.TGGAT`
Eq. 16-21 (pooling)   :meth:`drlth.models.gham.GHAM.pool`, :func:`~drlth.models.gham.diff_pool`
Eq. 22-25 (fusion)    :meth:`drlth.models.gham.GHAM.forward`
Sec. III-B (CNNs)     :mod:`drlth.models.encoders`
Sec. III-B (head)     :class:`drlth.models.heads.ActorCriticHead`
====================  ===================================================
"""

from drlth.models.cache import FrameCache
from drlth.models.config import ModelConfig
from drlth.models.network import DRLH, DRLT, DRLTH, ActorCriticOutput
from drlth.models.registry import MODELS, build_model, register_model

__all__ = [
    "MODELS",
    "DRLH",
    "DRLT",
    "DRLTH",
    "ActorCriticOutput",
    "FrameCache",
    "ModelConfig",
    "build_model",
    "register_model",
]

# Registers the paper's baselines (mmrl, alvo, rgl) in MODELS; after the core names on purpose.
import drlth.models.baselines  # noqa: E402, F401

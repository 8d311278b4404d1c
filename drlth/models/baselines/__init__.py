"""The paper's baselines as model classes (torch only), registered in ``drlth.models.MODELS``.

====== ====================================================  ==========================
name   what                                                  trained by
====== ====================================================  ==========================
mmrl   single-frame FPV-CNN + BEV-CNN concatenation (MMRL)   PPO (``drlth train``)
alvo   BEV-only temporal policy, TG-GAT (ALVO reconstr.)     PPO (``drlth train``)
rgl    relational graph value network + motion predictor     :mod:`drlth.rl.rgl`
====== ====================================================  ==========================

Importing this package registers the names; docs/BASELINES.md has the details.
"""

from drlth.models.baselines.alvo import ALVO
from drlth.models.baselines.mmrl import MMRL
from drlth.models.baselines.rgl import RGLNetConfig, RGLNetwork, RGLOutput

__all__ = ["ALVO", "MMRL", "RGLNetConfig", "RGLNetwork", "RGLOutput"]

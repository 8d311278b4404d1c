"""Mirror augmentation of imitation minibatches (*decision*, not in the paper).

The robot's sensors are symmetric about its heading: the FPV camera looks straight
ahead with a centred field of view, and the robot sits on the corner shared by BEV
columns 31 and 32 (docs/ARCHITECTURE.md), so reflecting the world in the robot's
heading line reflects both images left to right. The observation's other parts and
the action change sign in their lateral component:

- ``goal`` (distance, cos bearing, sin bearing) -> (distance, cos, -sin);
- ``velocity`` and the actions (v, w) -> (v, -w).

A mirrored sample is therefore the observation of the mirrored scene, and the mirrored
teacher label is the label a mirror-symmetric teacher would give there. Town02, the
training town, drives on the right and turns more often one way at its T-junctions;
the mirrored copies show the student the other hand of every turn and lane position
(``tests/rl/test_augment.py`` checks the symmetry against the simulator's own sensors).

Returns of the demonstrations (the value's targets) are unchanged: the reward
(Eq. 2-10) depends on distances and speeds only.
"""

from __future__ import annotations

import numpy as np

__all__ = ["mirror_batch"]

#: Per-sample arrays of a minibatch whose second component is lateral (changes sign).
_LATERAL_1 = ("velocity", "actions", "teacher_actions")


def mirror_batch(batch: dict[str, np.ndarray], flip: np.ndarray) -> dict[str, np.ndarray]:
    """Mirror the chunks of a minibatch where ``flip`` is true, in place.

    :param batch: a minibatch of :meth:`drlth.rl.storage.FrameRolloutStorage.chunk_batch`:
        frames ``fpv`` [C*F, 84, 84] and ``bev`` [C*F, 64, 64] (F = chunk length plus
        the history prefix, chunk-major), and per-sample arrays [C*L, ...] (chunk-major).
        Its arrays must be its own (``chunk_batch`` copies them out of the storage).
    :param flip: bool [C]: the chunks to mirror. Frames are shared between the samples
        of one chunk only, so a chunk is mirrored whole.
    :returns: ``batch``.
    """
    flip = np.asarray(flip, dtype=bool)
    C = flip.shape[0]
    if not flip.any():
        return batch
    n_frames = batch["fpv"].shape[0]
    n_samples = batch["goal"].shape[0]
    if n_frames % C or n_samples % C:
        raise ValueError(
            f"mirror_batch: {C} chunks do not divide {n_frames} frames and {n_samples} samples"
        )
    frames = np.repeat(flip, n_frames // C)
    samples = np.repeat(flip, n_samples // C)
    for key in ("fpv", "bev"):
        x = batch[key]
        x[frames] = x[frames][..., ::-1]
    batch["goal"][samples, 2] *= -1.0
    for key in _LATERAL_1:
        if key in batch:
            batch[key][samples, 1] *= -1.0
    return batch

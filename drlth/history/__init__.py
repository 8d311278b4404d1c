"""Frame history shared by training and deployment.

DRL-TH looks at the last ``T = 6`` frames of each modality (paper, Sec. III-B).
At the start of an episode there are fewer than ``T`` frames; the missing
older ones are filled by repeating the episode's first frame (DESIGN.md
section 3, *decision*).

* :func:`window_offsets` gives, for a frame's age in its episode, how far back
  each of the ``T`` window slots reaches; the frame-aware rollout storage of
  :mod:`drlth.rl` uses it to index stored single frames.
* :class:`FrameHistory` keeps the last ``T`` items (raw frames or their
  embeddings; numpy arrays or torch tensors) per environment; trainers, the
  evaluation code and the deployment runtime all use it.
* :func:`stack_history` is the slow, obvious reference: it stacks the windows
  of one environment's frame sequence.

This package never imports torch at module level; torch tensors are handled
when they are passed in.
"""

from drlth.history.frames import FrameHistory, stack_history, window_offsets

__all__ = ["FrameHistory", "stack_history", "window_offsets"]

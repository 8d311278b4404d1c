"""Frame history shared by training and deployment.

DRL-TH looks at the last ``T = 6`` frames of each modality (paper, Sec. III-B).
At the start of an episode there are fewer than ``T`` frames; the missing
older ones are filled by repeating the episode's first frame (DESIGN.md
section 3, *decision*).

One implementation of the window, used by the env's observation stacks, PPO's embedding
windows, the evaluation policy, the model's incremental cache and the ONNX acting step:

* :func:`shift_in` is the window step (drop the oldest slot, append the newest item,
  restart where an episode starts), numpy or torch;
* :func:`window_offsets` gives, for a frame's age in its episode, how far back
  each of the ``T`` window slots reaches; the frame-aware rollout storage of
  :mod:`drlth.rl` uses it to index stored single frames.
* :class:`FrameHistory` keeps the last ``T`` items (raw frames or their
  embeddings; numpy arrays or torch tensors) per environment, on top of :func:`shift_in`
  (and in place for the env's preallocated stacks).
* :func:`stack_history` is the slow, obvious reference: it stacks the windows
  of one environment's frame sequence.

This package never imports torch at module level; torch tensors are handled
when they are passed in.
"""

from drlth.history.frames import FrameHistory, shift_in, stack_history, window_offsets

__all__ = ["FrameHistory", "shift_in", "stack_history", "window_offsets"]

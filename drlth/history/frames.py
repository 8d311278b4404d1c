"""Windows of the last ``T`` frames, padded by repeating an episode's first frame."""

from __future__ import annotations

from typing import Any

import numpy as np

#: Default history length of DRL-TH (frames t-5..t).
DEFAULT_HISTORY = 6


def window_offsets(age: np.ndarray, length: int = DEFAULT_HISTORY) -> np.ndarray:
    """How far back each slot of a window reaches, oldest slot first.

    A frame of age ``a`` (0 for the first frame of an episode) sees the frames
    ``a - o`` steps old for ``o = T-1, ..., 0``, clamped at the episode's first
    frame: ``offset[j] = min(T - 1 - j, a)``.

    :param age: int array [...], frames since the episode's first frame.
    :param length: T, the window length.
    :returns: int64 array [..., T]; subtract from the frame's index to get the
        index of each slot's frame.
    """
    age = np.asarray(age, dtype=np.int64)
    back = np.arange(length - 1, -1, -1, dtype=np.int64)  # [T]: T-1 .. 0
    return np.minimum(back, age[..., None])


def stack_history(
    frames: np.ndarray, episode_start: np.ndarray, length: int = DEFAULT_HISTORY
) -> np.ndarray:
    """Reference stacking of one environment's frame sequence (slow, obvious).

    :param frames: array [N, ...], the frames of consecutive steps.
    :param episode_start: bool [N], True where a frame is an episode's first.
    :param length: T.
    :returns: array [N, T, ...], window of each step, oldest first.
    """
    out = []
    start = 0
    for i in range(len(frames)):
        if episode_start[i]:
            start = i
        out.append(np.stack([frames[max(i - k, start)] for k in range(length - 1, -1, -1)]))
    return np.stack(out)


def _is_torch(x: Any) -> bool:
    return type(x).__module__.startswith("torch")


def shift_in(window: Any, item: Any, restart: Any = None) -> Any:
    """The window after ``item`` arrives: the oldest slot drops out, ``item`` becomes the
    newest; where ``restart`` is True the window is ``T`` copies of ``item`` (the padding rule).

    The one implementation of the window step (numpy or torch; a new array, ``window`` is not
    changed). Its torch form is a concatenation and a select, so it traces into the ONNX
    acting step (:mod:`drlth.deploy.onnx_export`).

    :param window: [E, T, *S], oldest first.
    :param item: [E, *S], the newest item per environment.
    :param restart: bool [E] (numpy, or a torch tensor with a torch ``window``) or None: True
        where ``item`` is the first frame of an episode.
    :returns: [E, T, *S].
    """
    if _is_torch(item):
        import torch

        shifted = torch.cat([window[:, 1:], item.unsqueeze(1)], dim=1)  # [E, T, *S]
        if restart is None:
            return shifted
        if not isinstance(restart, torch.Tensor):  # (a tensor passes as is: ONNX tracing)
            restart = torch.as_tensor(restart, dtype=torch.bool, device=item.device)
        repeated = item.unsqueeze(1).expand_as(window)  # [E, T, *S]
        return torch.where(restart.view(-1, *([1] * item.dim())), repeated, shifted)
    item = np.asarray(item)
    shifted = np.concatenate([window[:, 1:], item[:, None]], axis=1)
    if restart is not None:
        rows = np.flatnonzero(restart)
        shifted[rows] = item[rows][:, None]
    return shifted


class FrameHistory:
    """The last ``T`` items of each of ``E`` environments (frames or embeddings).

    Items are numpy arrays or torch tensors ``[E, ...]``; the window is
    ``[E, T, ...]``, oldest first. :meth:`push` with ``new_episode[e] = True``
    restarts environment ``e``: all its slots become the new item, which is
    the padding rule of DRL-TH (repeat the first frame).

    Users: the env's observation stacks (:mod:`drlth.envs.core`, in place:
    :meth:`allocate`, :meth:`push_inplace`, :meth:`restart_inplace`), PPO's embedding windows
    while collecting (:mod:`drlth.rl.ppo`), the evaluation policy
    (:class:`drlth.rl.policy.TrainedPolicy`), the model's incremental cache
    (:class:`drlth.models.FrameCache`) and the ONNX acting step, the last two through
    :func:`shift_in`.

    Shapes: item ``[E, *S]`` -> :attr:`window` ``[E, T, *S]``.
    """

    def __init__(self, length: int = DEFAULT_HISTORY) -> None:
        if length < 1:
            raise ValueError(f"history length must be >= 1, got {length}")
        self.length = length
        self.window: Any = None  #: [E, T, *S] or None before the first push

    @classmethod
    def allocate(
        cls, num_envs: int, length: int, shape: tuple[int, ...], dtype: Any
    ) -> FrameHistory:
        """A history whose window is a zeroed numpy buffer [E, T, *S], for the in-place
        methods (no allocation per step)."""
        h = cls(length)
        h.window = np.zeros((num_envs, length, *shape), dtype)
        return h

    def reset(self, first: Any) -> Any:
        """Start every environment from ``first`` [E, *S]; returns the window."""
        if _is_torch(first):
            self.window = first.unsqueeze(1).repeat(1, self.length, *([1] * (first.dim() - 1)))
        else:
            self.window = np.repeat(np.asarray(first)[:, None], self.length, axis=1)
        return self.window

    def push(self, item: Any, new_episode: Any = None) -> Any:
        """Append ``item`` [E, *S]; envs where ``new_episode`` is True restart.

        :param item: newest item per environment.
        :param new_episode: bool [E] (numpy) or None; True where ``item`` is
            the first frame of an episode.
        :returns: the window [E, T, *S] (a new array; earlier windows stay valid).
        """
        if self.window is None:
            return self.reset(item)
        if new_episode is not None and not np.any(new_episode):
            new_episode = None
        self.window = shift_in(self.window, item, new_episode)
        return self.window

    def peek(self, item: Any, rows: np.ndarray, new_episode: Any = None) -> Any:
        """The windows that pushing ``item`` into environments ``rows`` would give.

        Nothing is stored; used for the value of a final observation before an
        autoreset replaces it, and of the observation after a rollout.

        :param item: [R, *S], one item per row.
        :param rows: int [R], environment indices.
        :param new_episode: bool [R] or None; True where ``item`` starts an episode.
        :returns: [R, T, *S].
        """
        if new_episode is not None and not np.any(new_episode):
            new_episode = None
        if _is_torch(item):
            import torch

            rows = torch.as_tensor(rows, device=item.device, dtype=torch.long)
        return shift_in(self.window[rows], item, new_episode)

    def push_inplace(self, item: np.ndarray) -> np.ndarray:
        """Append ``item`` [E, *S] into the numpy window itself (see :meth:`allocate`)."""
        self.window[:, :-1] = self.window[:, 1:]
        self.window[:, -1] = item
        return self.window

    def restart_inplace(self, rows: np.ndarray, first: np.ndarray) -> None:
        """Make the windows of environments ``rows`` ``T`` copies of ``first`` [R, *S]
        (in the numpy window itself)."""
        self.window[rows] = first[:, None]

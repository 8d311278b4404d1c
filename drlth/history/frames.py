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


class FrameHistory:
    """The last ``T`` items of each of ``E`` environments (frames or embeddings).

    Items are numpy arrays or torch tensors ``[E, ...]``; the window is
    ``[E, T, ...]``, oldest first. :meth:`push` with ``new_episode[e] = True``
    restarts environment ``e``: all its slots become the new item, which is
    the padding rule of DRL-TH (repeat the first frame).

    Shapes: item ``[E, *S]`` -> :attr:`window` ``[E, T, *S]``.
    """

    def __init__(self, length: int = DEFAULT_HISTORY) -> None:
        if length < 1:
            raise ValueError(f"history length must be >= 1, got {length}")
        self.length = length
        self.window: Any = None  #: [E, T, *S] or None before the first push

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
        if _is_torch(item):
            import torch

            win = torch.cat([self.window[:, 1:], item.unsqueeze(1)], dim=1)
            if new_episode is not None and bool(np.any(new_episode)):
                idx = torch.as_tensor(np.flatnonzero(new_episode), device=item.device)
                win[idx] = item[idx].unsqueeze(1).expand_as(win[idx])
        else:
            item = np.asarray(item)
            win = np.concatenate([self.window[:, 1:], item[:, None]], axis=1)
            if new_episode is not None:
                rows = np.flatnonzero(new_episode)
                win[rows] = item[rows][:, None]
        self.window = win
        return win

    def peek(self, item: Any, rows: np.ndarray) -> Any:
        """The windows that pushing ``item`` into environments ``rows`` would give.

        Nothing is stored; used for the value of a final observation before an
        autoreset replaces it.

        :param item: [R, *S], one item per row.
        :param rows: int [R], environment indices.
        :returns: [R, T, *S].
        """
        if _is_torch(item):
            import torch

            idx = torch.as_tensor(rows, device=item.device, dtype=torch.long)
            return torch.cat([self.window[idx, 1:], item.unsqueeze(1)], dim=1)
        return np.concatenate([self.window[rows, 1:], np.asarray(item)[:, None]], axis=1)

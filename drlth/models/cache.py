"""Incremental acting: keep the last T frame embeddings per environment (DESIGN.md section 5).

Consecutive observations share T-1 of their T frames, so an acting step encodes only the
newest frame and rolls it into the cached window with :func:`drlth.history.shift_in`, the one
window step of the env's stacks, PPO and the ONNX export. History padding at an episode start
repeats the first frame, exactly as the environment pads its stacks.
"""

from __future__ import annotations

import torch

from drlth.history import shift_in


class FrameCache:
    """Per-environment windows of FPV and BEV frame embeddings for incremental inference.

    Every environment starts empty: its first pushed frame fills the whole window.

    :param num_envs: E, number of environments.
    :param history: T, window length (6).
    :param dim: F, embedding width (256).
    """

    def __init__(
        self,
        num_envs: int,
        history: int = 6,
        dim: int = 256,
        device: torch.device | str | None = None,
    ) -> None:
        self.fr = torch.zeros(num_envs, history, dim, device=device)  # [E, T, F]
        self.fl = torch.zeros(num_envs, history, dim, device=device)  # [E, T, F]
        self.filled = torch.zeros(num_envs, dtype=torch.bool, device=device)  # [E]

    @property
    def num_envs(self) -> int:
        """E, number of environments."""
        return self.fr.shape[0]

    def reset(self, env_ids: torch.Tensor | list[int] | None = None) -> None:
        """Empty the windows of ``env_ids`` (all when None): their next frame is repeated."""
        if env_ids is None:
            self.filled.zero_()
        else:
            self.filled[torch.as_tensor(env_ids, dtype=torch.long)] = False

    def push(
        self, fr_new: torch.Tensor, fl_new: torch.Tensor, reset: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Roll the newest embeddings in and return the windows.

        :param fr_new: [E, F] FPV embedding of the newest frame. :param fl_new: [E, F] BEV.
        :param reset: optional bool [E]: the newest frame starts a new episode.
        :returns: (fr_seq [E, T, F], fl_seq [E, T, F]), oldest first.
        """
        first = ~self.filled
        if reset is not None:
            first = first | torch.as_tensor(reset, dtype=torch.bool, device=first.device)
        self.fr = shift_in(self.fr, fr_new, first)
        self.fl = shift_in(self.fl, fl_new, first)
        self.filled = torch.ones_like(self.filled)
        return self.fr, self.fl

"""Seeded, local random inputs for the model tests (no global RNG state)."""

from __future__ import annotations

import torch


def similar_stack(g: torch.Generator, b: int, t: int, size: int, flip: float = 0.05):
    """[B, T, size, size] uint8 masks: one random mask per sample with a few cells flipped per
    frame, so consecutive frames are similar (as in a real episode) and graphs have edges."""
    base = torch.rand(b, 1, size, size, generator=g) < 0.5
    flips = torch.rand(b, t, size, size, generator=g) < flip
    return (base ^ flips).to(torch.uint8)


def make_obs(seed: int, b: int = 3, t: int = 6, flip: float = 0.05) -> dict[str, torch.Tensor]:
    """A batch of observation stacks with similar consecutive frames."""
    g = torch.Generator().manual_seed(seed)
    return {
        "fpv": similar_stack(g, b, t, 84, flip),
        "bev": similar_stack(g, b, t, 64, flip),
        "velocity": torch.rand(b, 2, generator=g) * torch.tensor([2.0, 2.0]) - torch.tensor([0, 1]),
        "goal": torch.cat(
            [torch.rand(b, 1, generator=g) * 30, torch.randn(b, 2, generator=g)], dim=-1
        ),
    }

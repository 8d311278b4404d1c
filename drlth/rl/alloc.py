"""Keep freed memory in the process heap (glibc ``mallopt``), for the trainer's big tensors.

A training minibatch allocates activations of several MB per layer (the L-CNN's first map
is 296 x 16 x 32 x 32 floats, 19 MB). glibc serves blocks above ``M_MMAP_THRESHOLD`` with a
fresh ``mmap`` and returns them on free, so every such tensor costs thousands of page faults
when first written: about 105,000 minor faults per PPO update of the ``drlth bench train``
configuration. Raising the thresholds keeps those blocks in the heap for reuse: about 1,200
faults per update and an update about 8 % faster on the 2-core machine of docs/TRAINING.md.
Peak memory is unchanged; up to ``trim`` bytes of freed memory stay reserved.

A no-op where glibc is not the C library (macOS, musl, Windows).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_done = False


def keep_freed_memory(mmap_threshold: int = 32 << 20, trim: int = 256 << 20) -> bool:
    """Serve blocks up to ``mmap_threshold`` bytes from the heap and keep up to ``trim``
    bytes of freed memory (glibc only; once per process).

    :returns: whether the settings were applied (now or by an earlier call).
    """
    global _done
    if _done:
        return True
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    _done = bool(mallopt(_M_MMAP_THRESHOLD, mmap_threshold)) and bool(
        mallopt(_M_TRIM_THRESHOLD, trim)
    )
    return _done

"""The batched simulator (world, crowd, traffic, sensors).

A step runs one serial Numba kernel per chunk of consecutive environments, the
chunks side by side on Python threads (the kernel releases the GIL;
:func:`drlth.sim.physics.run_chunks`). The raw sensors' renderer
(:mod:`drlth.sim.sensors.raw`) is the one ``prange`` kernel left. Numba's OpenMP
threading layer lets idle worker threads spin-wait between parallel regions by
default; on a machine whose cores are shared with other work (a trainer, other
simulations) the spinning threads steal the cores the simulator itself needs.
Unless the user chose otherwise, OpenMP threads therefore wait passively
(``OMP_WAIT_POLICY``). The variable is read when the OpenMP runtime loads, so it
only reaches runtimes loaded after this import.

The kernels' Numba cache entries also carry a digest of all of the package's kernel
sources (:mod:`drlth.sim.kernel_cache`): Numba's own stamp covers a function's file only,
so an edited callee in another file would leave its callers' cached machine code running
the old callee.
"""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from drlth.sim import kernel_cache  # noqa: E402  (after the OpenMP setting)

kernel_cache.install()


def set_numba_threads(n: int) -> int:
    """Set the Numba threads of the kernels called from this thread to ``n`` (clamped to
    1..NUMBA_NUM_THREADS; 0 means all); returns the previous count."""
    import numba

    prev = numba.get_num_threads()
    top = numba.config.NUMBA_NUM_THREADS
    numba.set_num_threads(top if n == 0 else max(1, min(int(n), top)))
    return prev

"""The batched simulator (world, crowd, traffic, sensors).

Its Numba kernels run ``prange`` over environments. Numba's OpenMP threading
layer lets idle worker threads spin-wait between parallel regions by default;
on a machine whose cores are shared with other work (a trainer, other
simulations) the spinning threads steal the cores the simulator itself needs
and a step gets several times slower than on one thread. Unless the user chose
otherwise, OpenMP threads therefore wait passively (``OMP_WAIT_POLICY``). The
variable is read when the OpenMP runtime loads, so it only reaches runtimes
loaded after this import.
"""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

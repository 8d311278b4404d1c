import resource
import subprocess
import sys

import pytest

# Four 16 MiB blocks alive at once, then freed, ten times over: with glibc's defaults the
# freed top of the heap (64 MiB) exceeds the trim threshold and is given back, so every
# cycle faults its pages in again (about 2,000 faults per cycle here, fewer than one per 4 KiB
# page where the kernel backs the heap with huge pages).
_SCRIPT = """
import resource, sys
import numpy as np
if sys.argv[1] == "keep":
    from drlth.rl.alloc import keep_freed_memory
    assert keep_freed_memory() and keep_freed_memory()
def cycle():
    xs = [np.ones(16 << 20, np.uint8) for _ in range(4)]
    del xs
cycle()
f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(10):
    cycle()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
"""


def _faults(mode: str) -> int:
    out = subprocess.run([sys.executable, "-c", _SCRIPT, mode], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return int(out.stdout.strip())


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt only")
def test_freed_blocks_stay_in_the_heap_without_page_faults():
    pages = 10 * 4 * (16 << 20) // resource.getpagesize()
    default, kept = _faults("default"), _faults("keep")
    assert default > pages // 100  # the pattern really faults without the setting ...
    assert kept * 20 < default  # ... and hardly at all with it

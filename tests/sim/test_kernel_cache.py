"""The kernels' Numba cache entries notice edits of the kernels they call (kernel_cache)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import drlth.sim  # noqa: F401  (installs the locators)
from drlth.sim import kernel_cache
from drlth.sim.kernel_cache import kernel_sources_digest


def test_digest_follows_the_kernel_files_only(tmp_path):
    kernel = "from numba import njit\n\n\n@njit\ndef f():\n    return {}\n"
    (tmp_path / "kern.py").write_text(kernel.format(1))
    (tmp_path / "plain.py").write_text("x = 1  # njit in a comment only\n")
    d0 = kernel_sources_digest(tmp_path)
    (tmp_path / "plain.py").write_text("x = 2  # njit in a comment only\n")
    assert kernel_sources_digest(tmp_path) == d0
    (tmp_path / "kern.py").write_text(kernel.format(2))
    assert kernel_sources_digest(tmp_path) != d0


def test_the_fused_step_is_stamped_with_the_package_digest():
    from drlth.sim.physics import physics_step

    digest = kernel_cache.install()  # the digest taken when drlth.sim was imported
    assert digest is not None and len(digest) == 64
    stamp = physics_step._cache._impl.locator.get_source_stamp()
    assert stamp[1] == digest


_CALLER = """\
import sys
sys.path.insert(0, {root!r})
if {install}:
    from drlth.sim import kernel_cache
    kernel_cache.install({pkg!r})
from pkg.caller import g
print(g())
"""


def _run(tmp_path, install: bool) -> str:
    script = _CALLER.format(root=str(tmp_path), pkg=str(tmp_path / "pkg"), install=install)
    env = dict(os.environ, NUMBA_DISABLE_JIT="0")
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, check=True
    )
    return out.stdout.strip()


def test_an_edited_callee_reaches_its_cached_caller(tmp_path):
    # Numba stamps a cache entry with its own file only: after an edit of callee.py alone,
    # caller.py's cached g would still return the old f (the stale physics_step that ran
    # the ORCA division fixed in 1d79ce2). With the package digest in the stamp it does not.
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    callee = textwrap.dedent(
        """\
        from numba import njit

        @njit(cache=True)
        def f():
            return {value}
        """
    )
    (pkg / "callee.py").write_text(callee.format(value=1))
    (pkg / "caller.py").write_text(
        "from numba import njit\nfrom pkg.callee import f\n\n"
        "@njit(cache=True)\ndef g():\n    return f()\n"
    )
    assert _run(tmp_path, install=True) == "1"
    (pkg / "callee.py").write_text(callee.format(value=2))
    assert _run(tmp_path, install=True) == "2"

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


_NOTICE = """\
import sys
sys.path.insert(0, {root!r})
from drlth.sim import kernel_cache
from pkg.kern import f
print("cached", kernel_cache.kernels_cached([f]))
kernel_cache.announce_compile(sys.stdout, [f])
kernel_cache.announce_compile(sys.stdout, [f])  # once only
print("value", f())
print("cached", kernel_cache.kernels_cached([f]))
"""


def _notice_run(tmp_path, cache_dir, **env) -> list[str]:
    script = _NOTICE.format(root=str(tmp_path))
    full = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    full.pop(kernel_cache.NOTICE_ENV, None)
    full.update(env)
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=full, check=True
    )
    return out.stdout.strip().splitlines()


def test_the_compile_notice_is_printed_on_a_cold_cache_only(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    kern = "from numba import njit\n\n\n@njit(cache=True)\ndef f():\n    return 7\n"
    (pkg / "kern.py").write_text(kern)
    cache = tmp_path / "cache"
    cold = _notice_run(tmp_path, cache)
    assert cold == ["cached False", kernel_cache.COMPILE_NOTICE, "value 7", "cached True"]
    assert any(cache.rglob("*.nbi"))  # NUMBA_CACHE_DIR is where the entries went
    assert _notice_run(tmp_path, cache) == ["cached True", "value 7", "cached True"]
    # silenced (and how a worker process started after the notice sees it)
    quiet = _notice_run(tmp_path, tmp_path / "other", **{kernel_cache.NOTICE_ENV: "0"})
    assert quiet == ["cached False", "value 7", "cached True"]


def test_the_simulator_kernels_read_numba_cache_dir(tmp_path):
    # an empty NUMBA_CACHE_DIR: the package's entries are looked up there, and found cold
    script = (
        "from drlth.sim import kernel_cache\n"
        "from drlth.sim.physics import physics_step\n"
        "print(physics_step._cache.cache_path)\n"
        "print(kernel_cache.kernels_cached())\n"
    )
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, check=True
    ).stdout.split()
    assert out[0].startswith(str(tmp_path)) and out[1] == "False"


def test_a_stepped_env_leaves_its_kernels_cached():
    # the default dispatchers are the ones a single env compiles: once it has run, a later
    # process finds them and prints nothing
    from drlth.envs import make

    env = make("DRLTH/Town02-Task1-v0")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert kernel_cache.kernels_cached() is True

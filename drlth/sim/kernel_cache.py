"""Numba cache entries of drlth's kernels that notice edits of the kernels they call.

Numba's on-disk cache (``cache=True``) stamps a compiled function with the content of
its own file only, yet the machine code it stores includes every kernel the function
calls, from other files too. An edit of a callee, or a checkout that changes only the
callee's file, leaves the caller's entry valid, and the caller keeps running the old
callee. That happened: a worktree whose caches were compiled before the fix of ORCA's
zero-length-edge division (commit 1d79ce2) was moved past the fix; ``physics.py`` had not
changed, so the cached ``physics_step`` kept the old ORCA query and raised
``ZeroDivisionError`` again, 87 minutes into a training run (the "second" crash of
docs/TRAINING.md).

:func:`install` (called when :mod:`drlth.sim` is imported) stamps every cache entry of a
function defined under ``drlth/`` with its own file's hash and the digest of all of the
package's kernel files (the ``.py`` files with an ``@njit`` decorator), so any edit of any
kernel invalidates every entry and each kernel compiles once from the current sources.
The digest is taken when :func:`install` runs, so entries written by a process that
started before an edit carry the digest of the sources it runs and do not pass for the
new ones either. Functions outside the package keep Numba's own stamps; with
``NUMBA_CACHE_LOCATOR_CLASSES`` set, Numba's choice of locators is left alone.

Where the entries live: in ``$NUMBA_CACHE_DIR`` when that is set (Numba's user-provided
locator, checked first), else in the ``__pycache__`` folders beside the kernel files.

The first run of a checkout (or the first after an edit of a kernel) compiles the
simulator's kernels before its first step, which takes a while and shows nothing: a
progress bar sits at 0. :func:`announce_compile` (called when a
:class:`~drlth.sim.world.World` is built, and by ``drlth eval`` before its progress bar)
prints one line on stderr when the cache holds no entry of the fused step for the
current sources (:func:`kernels_cached`: one small file read, no compilation).
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

#: The drlth package directory.
PACKAGE_ROOT = Path(__file__).resolve().parent.parent

_DECORATOR = re.compile(rb"^[ \t]*@(numba\.)?njit\b", re.MULTILINE)
_INSTALLED: dict[Path, str] = {}  # root -> the digest its entries carry

#: The line :func:`announce_compile` prints. A cold 1-episode ``drlth eval`` spends about
#: 100 s of CPU time compiling (``tools/numba_compiles.py``), on one core.
COMPILE_NOTICE = (
    "drlth: compiling the simulator kernels (first run only: a minute or two, longer on a "
    "busy machine)..."
)

#: Environment variable: ``0`` silences :func:`announce_compile`. Set to ``0`` once the
#: line is printed, so that worker processes started afterwards do not print it again.
NOTICE_ENV = "DRLTH_COMPILE_NOTICE"


def kernel_sources_digest(root: str | Path = PACKAGE_ROOT) -> str:
    """Hex SHA-256 over the relative paths and contents of the ``.py`` files under ``root``
    with an ``@njit`` decorator (the files that define Numba kernels)."""
    root = Path(root)
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        data = path.read_bytes()
        if _DECORATOR.search(data):
            h.update(path.relative_to(root).as_posix().encode())
            h.update(b"\0")
            h.update(hashlib.sha256(data).digest())
    return h.hexdigest()


def _package_locators(root: Path, digest: str) -> list[type]:
    """Numba's user-provided-dir and in-tree locators, restricted to files under ``root``,
    whose source stamp also holds ``digest``."""
    from numba.core import caching

    prefix = str(root) + os.sep

    def inside(py_file: str) -> bool:
        return os.path.realpath(py_file).startswith(prefix)

    class PackageUserProvidedCacheLocator(caching.UserProvidedCacheLocator):
        @classmethod
        def from_function(cls, py_func, py_file):
            return super().from_function(py_func, py_file) if inside(py_file) else None

        def get_source_stamp(self):
            return super().get_source_stamp(), digest

    class PackageInTreeCacheLocator(caching.InTreeCacheLocator):
        @classmethod
        def from_function(cls, py_func, py_file):
            return super().from_function(py_func, py_file) if inside(py_file) else None

        def get_source_stamp(self):
            return super().get_source_stamp(), digest

    return [PackageUserProvidedCacheLocator, PackageInTreeCacheLocator]


def install(root: str | Path = PACKAGE_ROOT) -> str | None:
    """Stamp the Numba cache entries of the functions defined under ``root`` (default: the
    drlth package) with the digest of its kernel sources (module docstring). Takes effect
    for the functions decorated after the first call; later calls change nothing. Returns
    the digest the entries carry, or None when this Numba has no locator list to extend
    (nothing changes then)."""
    from numba.core import caching

    root = Path(root).resolve()
    if root in _INSTALLED:
        return _INSTALLED[root]
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    classes = getattr(impl, "_locator_classes", None)
    if not isinstance(classes, list):
        return None
    digest = kernel_sources_digest(root)
    classes[0:0] = _package_locators(root, digest)
    _INSTALLED[root] = digest
    return digest


def kernels_cached(dispatchers=None) -> bool | None:
    """Whether every one of ``dispatchers`` (default: the fused step
    :func:`~drlth.sim.physics.physics_step` and the sensors' reset kernel) has an entry in
    Numba's cache for the current sources: its index file exists and carries the current
    stamp (for the package's kernels, the digest of :func:`install`). Reads one small file
    each and compiles nothing. ``None`` when it cannot tell (caching off, or a Numba whose
    cache internals differ)."""
    if dispatchers is None:
        from drlth.sim.physics import physics_step
        from drlth.sim.sensors.rig import observe_batch

        dispatchers = (physics_step, observe_batch)
    try:
        return all(bool(d._cache._cache_file._load_index()) for d in dispatchers)
    except Exception:  # noqa: BLE001 (private Numba API: unknown means no notice)
        return None


def announce_compile(file=None, dispatchers=None) -> bool:
    """Print :data:`COMPILE_NOTICE` on ``file`` (default stderr) when the kernels are not
    cached (:func:`kernels_cached` is False), once per process and its later children
    (:data:`NOTICE_ENV`). Returns whether it printed."""
    import sys

    if os.environ.get(NOTICE_ENV) == "0":
        return False
    if kernels_cached(dispatchers) is not False:
        return False
    os.environ[NOTICE_ENV] = "0"
    print(COMPILE_NOTICE, file=file or sys.stderr, flush=True)
    return True

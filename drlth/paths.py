"""Output paths checked before a command does its work (a typo in ``--out`` must not cost a
simulation, a training phase or an evaluation first).

:func:`output_dir` and :func:`output_file` create the missing folders and raise
:class:`~drlth.errors.ConfigError` (exit code 2, one line) when the path cannot be written:
a file where a folder must be, a folder where a file must be, no write permission, or a
file suffix the command cannot write.
"""

from __future__ import annotations

import os
from pathlib import Path

from drlth.errors import ConfigError

__all__ = ["output_dir", "output_file"]


def _make_dir(p: Path, what: str) -> None:
    for q in (p, *p.parents):  # the nearest existing ancestor must be a folder
        if q.exists():
            if not q.is_dir():
                where = "" if q == p else f" (in {what} {p})"
                raise ConfigError(f"{q} is a file, not a folder{where}")
            break
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create {what} {p}: {exc.strerror or exc}") from None
    if not os.access(p, os.W_OK | os.X_OK):
        raise ConfigError(f"{what} {p} is not writable")


def output_dir(path: str | Path, what: str = "output folder") -> Path:
    """Create folder ``path`` (and its parents) or raise a clear :class:`ConfigError`."""
    p = Path(path)
    _make_dir(p, what)
    return p


def output_file(
    path: str | Path, suffixes: tuple[str, ...] | None = None, what: str = "output file"
) -> Path:
    """Check that file ``path`` can be written (creating its folder), before the work.

    :param suffixes: allowed suffixes, lower case with the dot (None: any).
    """
    p = Path(path)
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise ConfigError(f"{what} {p} must end in one of {', '.join(suffixes)}")
    if p.is_dir():
        raise ConfigError(f"{what} {p} is a folder, not a file")
    _make_dir(p.parent if str(p.parent) else Path("."), f"folder of {what}")
    if p.exists() and not os.access(p, os.W_OK):
        raise ConfigError(f"{what} {p} is not writable")
    return p

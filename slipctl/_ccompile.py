"""Small C kernels compiled on first use: the one place that finds the compiler, builds a
shared library, caches it and loads it.

The simulator (:mod:`slipctl.multibody._ckernel`) and the torque-sharing QP
(:mod:`slipctl.control.torque_sharing`) keep their C source next to the Python they speed up
and call :func:`load_library`. A library is compiled with the system C compiler (``$CC``,
``cc``, ``gcc`` or ``clang``) into ``<cache root>/<name>/<hash>/<filename>``, where the hash
covers the source, the flags and the platform, so a changed source never loads a stale build.
The cache root is ``$SLIPCTL_CACHE_DIR``, else ``$XDG_CACHE_HOME/slipctl``, else
``~/.cache/slipctl``, else (no home directory) a folder in the temp directory. The build is
written to a temporary file and renamed into place, so concurrent processes see either no
library or a whole one.

The default flags keep IEEE arithmetic in the written order (``-ffp-contract=off``, no
fast-math): a kernel then gives the same numbers as its pure-Python twin.

``SLIPCTL_NO_CKERNEL`` set to anything but ``""`` or ``"0"`` disables every kernel, as does a
missing compiler or a failed build: :func:`load_library` returns None and the callers run their
pure-Python paths.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

#: Compiler flags of every kernel.
FLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math", "-std=c99")
#: Environment variable that disables the kernels.
DISABLE_ENV = "SLIPCTL_NO_CKERNEL"
#: Environment variable that sets the cache root.
CACHE_ENV = "SLIPCTL_CACHE_DIR"


def disabled() -> bool:
    """True when ``SLIPCTL_NO_CKERNEL`` asks for the pure-Python paths."""
    return os.environ.get(DISABLE_ENV, "") not in ("", "0")


def cache_root() -> Path:
    """The folder the kernels are built into (module docstring)."""
    root = os.environ.get(CACHE_ENV)
    if root:
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache")
    if base.startswith("~"):  # no home directory
        base = tempfile.gettempdir()
    return Path(base) / "slipctl"


def source_hash(source: str, flags: tuple[str, ...] = FLAGS) -> str:
    """First 16 hex digits of the SHA-256 of the source, the flags and the platform."""
    key = "\0".join((source, *flags, sys.platform, platform.machine()))
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def library_path(source: str, name: str, filename: str, flags: tuple[str, ...] = FLAGS) -> Path:
    """Where the library of ``source`` lives: ``<cache root>/<name>/<hash>/<filename>``."""
    return cache_root() / name / source_hash(source, flags) / filename


def compiler() -> str | None:
    """Path of the C compiler, or None."""
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which(
        "clang"
    )


def _build(source: str, lib: Path, flags: tuple[str, ...]) -> bool:
    cc = compiler()
    if cc is None:
        return False
    lib.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        src = Path(tmp) / (lib.stem + ".c")
        src.write_text(source)
        out = Path(tmp) / lib.name
        try:
            subprocess.run(
                [cc, *flags, "-o", str(out), str(src), "-lm"],
                check=True,
                capture_output=True,
                timeout=120,
            )
        except (OSError, subprocess.SubprocessError):
            return False
        os.replace(out, lib)  # atomic
    return True


def load_library(
    source: str, name: str, filename: str, flags: tuple[str, ...] = FLAGS
) -> ctypes.PyDLL | None:
    """The compiled ``source`` as a :class:`ctypes.PyDLL` (calls keep the GIL: the kernels are
    short and call no Python), building it on first use; None when disabled, without a
    compiler, or if building or loading fails."""
    if disabled():
        return None
    try:
        lib = library_path(source, name, filename, flags)
        if not lib.exists() and not _build(source, lib, flags):
            return None
        return ctypes.PyDLL(str(lib))
    except OSError:
        return None

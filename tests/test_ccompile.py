"""The shared build-and-cache helper of the C kernels (slipctl._ccompile)."""

from __future__ import annotations

import ctypes

import pytest

from slipctl import _ccompile

SRC = "int twice(int x) { return 2 * x; }\n"


@pytest.mark.parametrize(
    "value, off", [("", False), ("0", False), ("1", True), ("yes", True), ("true", True)]
)
def test_disable_switch(monkeypatch, value, off):
    monkeypatch.setenv(_ccompile.DISABLE_ENV, value)
    assert _ccompile.disabled() is off
    if off:
        assert _ccompile.load_library(SRC, "probe", "libtwice.so") is None


def test_builds_once_into_a_hashed_folder_and_loads(monkeypatch, tmp_path):
    monkeypatch.delenv(_ccompile.DISABLE_ENV, raising=False)
    monkeypatch.setenv(_ccompile.CACHE_ENV, str(tmp_path))
    if _ccompile.compiler() is None:
        pytest.skip("no C compiler on this machine")
    lib = _ccompile.library_path(SRC, "probe", "libtwice.so")
    assert lib.parent.parent == tmp_path / "probe"
    dll = _ccompile.load_library(SRC, "probe", "libtwice.so")
    assert dll is not None and lib.exists()
    fn = dll.twice
    fn.argtypes, fn.restype = (ctypes.c_int,), ctypes.c_int
    assert fn(21) == 42
    # a changed source (or flags) gets its own folder: a stale build is never loaded
    other = _ccompile.library_path(SRC + "\n", "probe", "libtwice.so")
    assert other.parent != lib.parent
    assert _ccompile.library_path(SRC, "probe", "libtwice.so", ("-O0", "-shared")) != lib
    # only the library is left behind (the build folder is temporary)
    assert sorted(p.name for p in lib.parent.iterdir()) == ["libtwice.so"]


def test_no_compiler_or_broken_source_gives_none(monkeypatch, tmp_path):
    monkeypatch.delenv(_ccompile.DISABLE_ENV, raising=False)
    monkeypatch.setenv(_ccompile.CACHE_ENV, str(tmp_path))
    if _ccompile.compiler() is not None:
        assert _ccompile.load_library("this is not C", "probe", "libbroken.so") is None
    monkeypatch.setattr(_ccompile, "compiler", lambda: None)
    assert _ccompile.load_library(SRC + "/* new */", "probe", "libtwice.so") is None


def test_cache_root_without_home(monkeypatch, tmp_path):
    monkeypatch.delenv(_ccompile.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert _ccompile.cache_root() == tmp_path / "slipctl"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setattr(_ccompile.os.path, "expanduser", lambda p: p)  # no home directory
    assert str(_ccompile.cache_root()).startswith(_ccompile.tempfile.gettempdir())

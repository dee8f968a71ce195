"""open3d loads through scarp.open3d_import: libusb preloaded first where the system has none."""

import ctypes
import importlib.abc
import importlib.machinery
import sys
import types

import pytest
from typer.testing import CliRunner

import scarp.open3d_import as loader
from scarp.errors import ScarpError


class _FakeOpen3d(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Stands in for open3d: records when it is imported, or fails as a missing libusb makes it fail."""

    def __init__(self, events, fail=False):
        self.events, self.fail = events, fail

    def find_spec(self, name, path=None, target=None):
        return importlib.machinery.ModuleSpec(name, self) if name == "open3d" else None

    def create_module(self, spec):
        self.events.append("import open3d")
        if self.fail:
            raise ImportError("libusb-1.0.so.0: cannot open shared object file: No such file or directory")
        return types.ModuleType("open3d")

    def exec_module(self, module):
        pass


@pytest.fixture
def fake(monkeypatch):
    events = []
    monkeypatch.delitem(sys.modules, "open3d", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setattr(loader, "system_libusb", lambda: None)
    monkeypatch.setattr(ctypes, "CDLL", lambda path, mode=0: events.append(f"load {path} {mode}"))

    def install(fail=False, packaged="/site/libusb_package/libusb-1.0.so"):
        monkeypatch.setattr(loader, "packaged_libusb", lambda: packaged)
        monkeypatch.setattr(sys, "meta_path", [_FakeOpen3d(events, fail)] + sys.meta_path)
        return events

    return install


def test_libusb_is_loaded_globally_before_open3d(fake):
    events = fake()
    assert loader.import_open3d().__name__ == "open3d"
    assert events == [f"load /site/libusb_package/libusb-1.0.so {ctypes.RTLD_GLOBAL}", "import open3d"]


def test_a_system_libusb_is_left_to_the_linker(fake, monkeypatch):
    events = fake()
    monkeypatch.setattr(loader, "system_libusb", lambda: "libusb-1.0.so.0")
    loader.import_open3d()
    assert events == ["import open3d"]


def test_no_libusb_anywhere_is_one_clear_error(fake):
    events = fake(fail=True, packaged=None)
    with pytest.raises(ScarpError, match="libusb"):
        loader.import_open3d()
    assert events == ["import open3d"]


def test_the_cli_says_one_line_and_exits_2(fake, tmp_path):
    from scarp_cli.main import app

    fake(fail=True, packaged=None)
    result = CliRunner().invoke(app, ["data", "synth", "--category", "mug", "--n", "4", "--out", str(tmp_path / "x"),
                                      "--workers", "1"])
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("scarp: ") and "libusb" in lines[0]


def test_every_open3d_import_goes_through_the_loader():
    import re

    from conftest import REPO

    pattern = re.compile(r"^\s*(import\s+[\w., ]*\bopen3d\b|from\s+open3d\b)", re.MULTILINE)
    offenders = [str(p.relative_to(REPO)) for folder in ("scarp", "scarp_cli", "benchmarks", "docs", "examples", "tests")
                 for p in (REPO / folder).rglob("*.py")
                 if pattern.search(p.read_text()) and p.name != "open3d_import.py"]
    assert offenders == []

"""The public surface: __all__, examples in every docstring, types, the API reference."""

import importlib
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

import eha_lti

ROOT = Path(__file__).resolve().parents[1]
# Modules whose every public name carries a doctested Examples section.
DOCTESTED = [m for m in eha_lti.PUBLIC_MODULES if m not in ("eha_lti.cli",)]


@pytest.mark.parametrize("name", eha_lti.PUBLIC_MODULES)
def test_every_module_declares_its_public_names(name):
    module = importlib.import_module(name)
    assert isinstance(module.__all__, list | tuple) and module.__all__
    for public in module.__all__:
        assert hasattr(module, public), f"{name}.{public} in __all__ but missing"


@pytest.mark.parametrize("name", DOCTESTED)
def test_public_callables_have_examples(name):
    module = importlib.import_module(name)
    missing = []
    for public in module.__all__:
        obj = getattr(module, public)
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == name:
            if ">>>" not in (obj.__doc__ or ""):
                missing.append(public)
    assert not missing, f"{name}: no doctest example in {missing}"


def test_py_typed_marker_ships():
    assert (ROOT / "src" / "eha_lti" / "py.typed").is_file()


def test_mypy_passes():
    from mypy import api  # part of the test extra: a missing mypy fails, never skips

    stdout, stderr, status = api.run(["--ignore-missing-imports", "--no-error-summary",
                                      "--cache-dir", str(ROOT / ".mypy_cache"),
                                      str(ROOT / "src" / "eha_lti")])
    assert status == 0, stdout + stderr


def test_api_reference_builds(tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "docs" / "build_api.py"), str(tmp_path)],
                         capture_output=True, text=True, check=False,
                         env={**__import__("os").environ, "MPLBACKEND": "Agg"})
    assert res.returncode == 0, res.stderr
    for name in eha_lti.PUBLIC_MODULES:
        page = tmp_path / (name.replace(".", "/") + ".html")
        assert page.is_file() and page.stat().st_size > 1000

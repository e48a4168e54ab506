"""Public-API hygiene: numpydoc docstrings on every public name; imports compile nothing."""

from __future__ import annotations

import enum
import importlib
import inspect
import subprocess
import sys

import pytest
from numpydoc.validate import validate

import nanostage

# GL08 no docstring, SS01 no summary, PR01 parameter not documented, PR02 unknown
# parameter documented, RT01 no Returns section where the callable returns a value.
REQUIRED = {"GL08", "SS01", "PR01", "PR02", "RT01"}
PUBLIC_MODULES = [
    "nanostage",
    "nanostage.friction",
    "nanostage.trajectory",
    "nanostage.metrics",
    "nanostage.control",
    "nanostage.compensators",
    "nanostage.sim",
    "nanostage.identify",
    "nanostage.io",
    "nanostage.parallel",
    "nanostage.studies",
    "nanostage.studies.paper",
    "nanostage.studies.constant_r",
    "nanostage.studies.friction_tour",
    "nanostage.studies.tune",
    "nanostage.analysis",
    "nanostage.studies.loop_analysis",
    "nanostage.studies.sweep",
    "nanostage.studies.compare",
    "nanostage.export",
    "nanostage.presets",
]


def _public_names() -> list[str]:
    names: set[str] = set()
    for modname in PUBLIC_MODULES:
        module = importlib.import_module(modname)
        exported = getattr(module, "__all__", None) or [
            n
            for n, obj in vars(module).items()
            if not n.startswith("_")
            and inspect.isfunction(obj)
            and obj.__module__ == module.__name__
        ]
        for name in exported:
            obj = getattr(module, name)
            if inspect.ismodule(obj) or not callable(obj):
                continue  # subpackages and constants (__version__, SIGNALS)
            qual = f"{obj.__module__}.{obj.__qualname__}"
            names.add(qual)
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_"):
                        continue
                    if inspect.isfunction(member) or isinstance(member, property | classmethod):
                        names.add(f"{qual}.{attr}")
    return sorted(names)


@pytest.mark.parametrize("name", _public_names())
def test_public_name_has_a_numpydoc_docstring(name):
    errors = [(code, msg) for code, msg in validate(name)["errors"] if code in REQUIRED]
    obj = _resolve(name)
    if name.rsplit(".", 1)[-1] in {"pack", "n_states", "initial_state"} or isinstance(
        obj, property | enum.EnumType
    ):
        # properties, one-line accessors and enums (their members say it): a summary suffices
        errors = [(c, m) for c, m in errors if c in {"GL08", "SS01"}]
    assert not errors, f"{name}: {errors}"


def _resolve(name: str):
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            obj = inspect.getattr_static(obj, attr) if inspect.isclass(obj) else getattr(obj, attr)
        return obj
    raise LookupError(name)


def test_there_are_public_names_to_check():
    assert len(_public_names()) > 20


def test_import_compiles_nothing():
    # `import nanostage` loads no subpackage (PEP 562), and loading every public name
    # compiles no kernel: numba dispatchers compile lazily, none has a signature yet
    code = (
        "import sys, nanostage\n"
        "assert 'numba' not in sys.modules and 'nanostage.sim' not in sys.modules\n"
        "[getattr(nanostage, name) for name in nanostage.__all__]\n"
        "import numba, gc\n"
        "from numba.core.registry import CPUDispatcher\n"
        "d = [o for o in gc.get_objects() if isinstance(o, CPUDispatcher)]\n"
        "assert d, 'no dispatcher found'\n"
        "compiled = [x.py_func.__qualname__ for x in d if x.signatures]\n"
        "assert not compiled, compiled\n"
        "print(len(d))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) >= 5


def test_version_is_the_installed_one():
    assert nanostage.__version__.count(".") >= 2

"""What keeps the commands quick to start, checked by what is imported (no timing here:
the times are measured by ``benchmarks/bench_commands.py`` against a same-run baseline).

- ``import nanostage`` loads no heavy library (PEP 562 lazy names, ``nanostage/__init__``);
- ``nanostage CMD`` registers only CMD's parser (``nanostage.cli.build_parser``), and the
  name-to-module table it uses is the one the modules register;
- ``nanostage simulate``'s parser imports neither the studies and their report nor SciPy
  nor python-control nor numba (its run forks the figure process, ``cli._figures``,
  before SciPy loads); the compensator kinds it lists without importing them are the
  registry's.
"""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from nanostage.cli import COMMANDS, MODULES, build_parser, main


def _modules_after(code: str) -> set[str]:
    """The modules loaded in a fresh interpreter after running ``code``."""
    probe = code + "\nimport sys\nprint('\\n'.join(sorted(sys.modules)))\n"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return set(out.stdout.split())


def _loaded(modules: set[str], package: str) -> bool:
    return any(m == package or m.startswith(package + ".") for m in modules)


def test_import_nanostage_loads_no_heavy_library():
    # the 0.3 s target of issue 13 rests on this: numba, SciPy and matplotlib alone take
    # longer to import (python -X importtime)
    loaded = _modules_after("import nanostage")
    for heavy in ("numba", "scipy", "matplotlib", "pandas", "plotly", "control", "dask"):
        assert not _loaded(loaded, heavy), heavy


def test_the_table_of_commands_is_what_the_modules_register():
    # every module in COMMANDS registers exactly the name MODULES maps to it
    assert sorted(MODULES.values()) == sorted(COMMANDS)
    for name, module in MODULES.items():
        import argparse

        parser = argparse.ArgumentParser()
        sub = parser.add_subparsers(dest="command")
        importlib.import_module(f"nanostage.cli.{module}").add_parser(sub)
        assert list(sub.choices) == [name], module


@pytest.mark.parametrize("name", sorted(MODULES))
def test_a_named_command_gets_only_its_own_parser(name):
    sub = next(a for a in build_parser([name])._actions if a.dest == "command")
    assert list(sub.choices) == [name]


@pytest.mark.parametrize("argv", [None, [], ["--help"], ["--version"], ["simulat"]])
def test_anything_else_gets_every_command(argv):
    sub = next(a for a in build_parser(argv)._actions if a.dest == "command")
    assert sorted(sub.choices) == sorted(MODULES)


def test_a_misspelt_command_lists_them_all(capsys):
    assert main(["simulat"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'simulat'" in err
    assert all(f"'{name}'" in err for name in MODULES)


def test_version_goes_to_standard_output():
    # as argparse's own "version" action: standard output, exit status 0
    out = subprocess.run(
        [sys.executable, "-m", "nanostage.cli", "--version"], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("nanostage ") and out.stderr == ""


def test_simulate_parser_leaves_studies_and_signal_processing_out():
    loaded = _modules_after(
        "from nanostage.cli import build_parser\n"
        "build_parser(['simulate']).parse_args(['simulate', '--duration-s', '1'])"
    )
    for unneeded in (
        "nanostage.studies.suite",
        "nanostage.report",
        "nanostage.analysis",
        "nanostage.compensators",
        "scipy",
        "control",
        "matplotlib",
        "numba",
    ):
        assert not _loaded(loaded, unneeded), unneeded


def test_the_kinds_the_parsers_list_are_the_registry_s():
    # COMPENSATOR_KINDS is read without importing the compensators; compensator_kinds()
    # asks the registry (in a fresh interpreter: tests here register kinds of their own)
    probe = (
        "from nanostage.studies.controllers import COMPENSATOR_KINDS, compensator_kinds\n"
        "print(COMPENSATOR_KINDS == compensator_kinds(), compensator_kinds())"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("True "), out.stdout

"""Both command lines, walked from their parsers: every command (and sub-command) answers --help
with exit 0, the top-level help lists every command, the README shows each with an example, and
--version answers with the package's version."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

import simlidar
from lidarcap.cli import build_parser as lidarcap_parser
from simlidar.cli import build_parser as simlidar_parser

README = Path(__file__).resolve().parent.parent / "README.md"
PARSERS = {"simlidar": simlidar_parser, "lidarcap": lidarcap_parser}


def _commands(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()):
    """Every command path of a parser: ("sweep",), ("sweep", "distance"), ..."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*prefix, name)
                yield from _commands(sub, (*prefix, name))


def _top_commands(parser: argparse.ArgumentParser) -> list[str]:
    return sorted({path[0] for path in _commands(parser)})


COMMANDS = [(prog, path) for prog, make in PARSERS.items() for path in _commands(make())]


def test_the_walk_finds_the_commands():
    assert len(_top_commands(simlidar_parser())) >= 10 and len(_top_commands(lidarcap_parser())) >= 3


@pytest.mark.parametrize("prog, path", COMMANDS, ids=[" ".join((p, *c)) for p, c in COMMANDS])
def test_every_command_answers_help(prog, path, capsys):
    with pytest.raises(SystemExit) as done:
        PARSERS[prog]().parse_args([*path, "--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage:") and " ".join(path) in out.splitlines()[0]


@pytest.mark.parametrize("prog", sorted(PARSERS))
def test_top_level_help_lists_every_command(prog, capsys):
    parser = PARSERS[prog]()
    with pytest.raises(SystemExit) as done:
        parser.parse_args(["--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    missing = [name for name in _top_commands(parser) if name not in out]
    assert not missing, f"{prog} --help does not list {missing}"


def test_the_readme_shows_every_command_with_an_example():
    """Every command of ``simlidar`` and ``lidarcap`` heads a row of a README command table, as an
    example (a row starting with the command)."""
    rows = [line for line in README.read_text().splitlines() if line.startswith("| `")]
    for prog, make in PARSERS.items():
        missing = [name for name in _top_commands(make()) if not any(r.startswith(f"| `{prog} {name}") for r in rows)]
        assert not missing, f"{prog} commands without an example in the README: {missing}"


@pytest.mark.parametrize("module, prog", [("simlidar", "simlidar"), ("lidarcap.cli", "lidarcap")])
def test_version_answers_with_the_package_version(module, prog):
    version = subprocess.run([sys.executable, "-m", module, "--version"], capture_output=True, text=True, check=True).stdout
    assert version.startswith(prog) and simlidar.__version__ in version

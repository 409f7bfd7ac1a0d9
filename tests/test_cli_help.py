"""Both command lines open their --help with one sentence for a user and answer --version."""

from __future__ import annotations

import subprocess
import sys

import pytest

import simlidar


@pytest.mark.parametrize("module, prog", [("simlidar", "simlidar"), ("lidarcap.cli", "lidarcap")])
def test_help_opens_with_a_user_sentence_and_version_answers(module, prog):
    help_text = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True, check=True).stdout
    # argparse: usage block, blank line, then the description
    description = help_text.split("\n\n")[1].replace("\n", " ")
    assert description.endswith(".") and description.count(". ") == 0, description
    assert "register" not in description and "module" not in description
    for word in ("LiDAR", "human"):
        assert word in description
    version = subprocess.run([sys.executable, "-m", module, "--version"], capture_output=True, text=True, check=True).stdout
    assert version.startswith(prog) and simlidar.__version__ in version


def test_new_commands_are_listed():
    help_text = subprocess.run([sys.executable, "-m", "simlidar", "--help"], capture_output=True, text=True, check=True).stdout
    for name in ("view", "export", "report"):
        assert name in help_text.split("\n\n")[0]


def test_the_readme_shows_every_command_with_an_example():
    """Every sub-command of ``simlidar`` and ``lidarcap`` appears in the README's command table as
    an example (a row starting with the command)."""
    import argparse
    from pathlib import Path

    from lidarcap.cli import build_parser as lidarcap_parser
    from simlidar.cli import build_parser as simlidar_parser

    rows = [line for line in (Path(__file__).parent.parent / "README.md").read_text().splitlines() if line.startswith("| `")]
    for prog, parser in (("simlidar", simlidar_parser()), ("lidarcap", lidarcap_parser())):
        (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        missing = [name for name in sub.choices if not any(f"`{prog} {name}" in r for r in rows)]
        assert not missing, f"{prog} commands without an example in the README: {missing}"

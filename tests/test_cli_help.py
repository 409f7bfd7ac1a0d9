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

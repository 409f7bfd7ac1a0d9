"""`simlidar bench raycast` prints the Open3D column where Open3D loads (the bench/test extras
and the system's libusb-1.0-0, which .ci/run installs)."""

from __future__ import annotations

import pytest

from simlidar.bench.raycast import open3d_status
from simlidar.cli import main

SMALL = ["bench", "raycast", "--rays-cols", "64", "--beams", "8", "--triangles", "3000", "--repeat", "1", "--body-rays", "100"]


def test_open3d_column(capsys):
    status = open3d_status()
    if status is not None:
        pytest.skip(f"open3d {status}")
    assert main(SMALL) == 0
    rows = {line.split()[0]: line.split()[1:] for line in capsys.readouterr().out.splitlines() if line.strip()}
    assert "open3d" in rows and float(rows["open3d"][0]) > 0 and "embree" in rows

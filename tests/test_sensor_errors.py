"""Bad sensor input: one-line SimlidarError naming the file and the field; the CLI exits 2."""

from __future__ import annotations

import numpy as np
import pytest

from simlidar.cli import main
from simlidar.errors import SimlidarError
from simlidar.sensor import list_presets, load_sensor, with_overrides

GOOD = "elevation_deg: [-10, 0, 10]\ncolumns: 512\nrate_hz: 10\nmax_range_m: 100\n"
CASES = {
    "negative range": (GOOD + "min_range_m: -1\n", "min_range_m"),
    "max below min": (GOOD + "min_range_m: 500\n", "max_range_m"),
    "zero beams": (GOOD.replace("[-10, 0, 10]", "[]"), "elevation_deg"),
    "mismatched azimuth": (GOOD + "azimuth_offset_deg: [0, 1]\n", "azimuth_offset_deg"),
    "mismatched firing": (GOOD + "firing_offset_us: [0, 1, 2, 3]\n", "firing_offset_us"),
    "firing past column": (GOOD + "firing_offset_us: [0, 1, 500]\n", "firing_offset_us"),
    "bad direction": (GOOD + "direction: up\n", "direction"),
    "text columns": (GOOD.replace("512", "many"), "columns"),
    "zero columns": (GOOD.replace("512", "0"), "columns"),
    "unknown field": (GOOD + "colums: 5\n", "colums"),
    "missing field": (GOOD.replace("rate_hz: 10\n", ""), "rate_hz"),
    "mount in a sensor file": (GOOD + "mount: {z_m: 5.0}\n", "mount: not a field here; a sensor file describes the device"),
    "unknown base": ("base: os9-999\n", "os9-999"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_file_names_file_and_field(tmp_path, case, capsys):
    text, field = CASES[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(SimlidarError) as e:
        load_sensor(path)
    msg = str(e.value)
    assert str(path) in msg or case == "unknown base"
    assert field in msg and "\n" not in msg
    assert main(["sensors", str(path)]) == 2
    err = capsys.readouterr().err
    assert field in err and err.count("\n") == 1


def test_malformed_yaml(tmp_path, capsys):
    path = tmp_path / "broken.yaml"
    path.write_text("elevation_deg: [1, 2\ncolumns: 5\n")
    with pytest.raises(SimlidarError, match="malformed YAML") as e:
        load_sensor(path)
    assert str(path) in str(e.value)
    assert main(["sensors", str(path)]) == 2
    path.write_text("- just\n- a list\n")
    with pytest.raises(SimlidarError, match="mapping"):
        load_sensor(path)


def test_unknown_preset_lists_known_names(capsys):
    with pytest.raises(SimlidarError) as e:
        load_sensor("os9-999")
    assert "os9-999" in str(e.value) and all(n in str(e.value) for n in list_presets())
    assert main(["sensors", "os9-999"]) == 2
    assert main(["sensors", "/no/such/sensor.yaml"]) == 2
    assert "/no/such/sensor.yaml" in capsys.readouterr().err


def test_bad_overrides_name_the_field():
    s = load_sensor("vlp-16")
    with pytest.raises(SimlidarError, match="columns"):
        with_overrides(s, columns=0)
    with pytest.raises(SimlidarError, match="firing_offset_us"):  # VLP-16 offsets do not fit 16384 columns
        with_overrides(s, columns=16384)
    with pytest.raises(SimlidarError, match="max_range_m"):
        with_overrides(s, return_model={"max_range_m": -3.0})
    with pytest.raises(SimlidarError, match="elevation_deg"):
        with_overrides(s, elevation_rad=np.array([]), azimuth_offset_rad=np.array([]), firing_offset_s=np.array([]))
    with pytest.raises(SimlidarError, match="colums"):
        with_overrides(s, colums=5)
    with pytest.raises(SimlidarError, match="beam.model"):
        with_overrides(s, beam={"model": "fat"})


def test_cli_lists_presets_and_prints_yaml(capsys):
    assert main(["sensors"]) == 0
    out = capsys.readouterr().out
    assert all(n in out for n in list_presets())
    assert "2,621,440" in out and "points/s" in out  # lidarhuman26m: 128 x 2048 x 10
    assert main(["sensors", "hdl-64e"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("name: hdl-64e") and "elevation_deg:" in out and "columns: 2083" in out

"""The beam models are registry kinds (``simlidar.sensor.beams``) and the scan pattern is a typed
part of the sensor (``Sensor.pattern``, a ``Firing``): what the sensor file selects, what each
kind owns, the rules it adds to the file, and the pattern's fields seen through the sensor."""

from __future__ import annotations

import numpy as np
import pytest

from simlidar.errors import SimlidarError
from simlidar.sensor import Firing, load_sensor, with_overrides
from simlidar.sensor.beams import BEAM_MODELS, BeamShape, EdgeBeam, SubrayBeam, ThinBeam
from simlidar.sensor.footprint import REACH
from simlidar.sensor.patterns.raster import RasterSection
from simlidar.sensor.patterns.rotating import RotatingSection


def test_the_file_selects_the_kind():
    assert BEAM_MODELS.types[:3] == ("thin", "edge", "subrays")
    edge = load_sensor("vlp-16")
    assert type(edge.beam) is EdgeBeam and edge.beam.model == "edge"
    thin = load_sensor("vlp-16", yaml_overrides={"beam": "thin"})
    assert type(thin.beam) is ThinBeam and thin.beam.divergence_rad == edge.beam.divergence_rad
    sub = with_overrides(edge, beam={"subrays": 7})  # more than one sub-ray: the sub-ray reference
    assert type(sub.beam) is SubrayBeam and sub.beam.subrays == 7
    assert type(with_overrides(sub, beam={"model": "edge", "subrays": 1}).beam) is EdgeBeam


def test_each_kind_owns_its_scene_grids_people_beam_and_reach():
    edge = load_sensor("vlp-16")
    thin, sub = with_overrides(edge, beam={"model": "thin"}), with_overrides(edge, beam={"subrays": 19})
    assert thin.beam.scene_grids(thin) == [] and thin.beam.people_beam() is None and thin.beam.reach_half_widths == 0
    assert edge.beam.scene_grids(edge) == [] and edge.beam.reach_half_widths == REACH
    assert edge.beam.people_beam() == BeamShape(edge.beam.divergence_rad)
    grids = sub.beam.scene_grids(sub)
    assert len(grids) == 18 and sub.beam.people_beam() is None and 0 < sub.beam.reach_half_widths < REACH
    assert not thin.beam.reports_return_fields and edge.beam.reports_return_fields and sub.beam.reports_return_fields


def test_a_kind_adds_its_rules_to_the_file():
    with pytest.raises(SimlidarError, match=r"beam\.divergence_mrad: expected both divergences above 0 with model: edge"):
        load_sensor("vlp-16", yaml_overrides={"beam": {"divergence_mrad": [0.0, 1.0]}})
    with pytest.raises(SimlidarError, match=r"beam\.subrays: expected more than 1 with model: subrays"):
        load_sensor("vlp-16", yaml_overrides={"beam": {"model": "subrays", "subrays": 1}})
    with pytest.raises(SimlidarError, match=r"beam: expected a thin ray with the raster pattern"):
        load_sensor("mems-raster", yaml_overrides={"beam": "edge"})


def test_the_pattern_is_typed_and_owns_the_firing():
    s = load_sensor("hdl-64e")
    assert isinstance(s.pattern, Firing) and isinstance(s.pattern.section, RotatingSection)
    assert (s.columns, s.rate_hz, s.direction) == (s.pattern.columns, s.pattern.rate_hz, s.pattern.direction)
    assert s.firing_offset_s is s.pattern.firing_offset_s and s.start_azimuth_rad == s.pattern.start_azimuth_rad
    assert s.column_period_s == 1.0 / (s.rate_hz * s.columns)
    changed = with_overrides(s, columns=1024, start_azimuth_rad=0.25)
    assert (changed.pattern.columns, changed.pattern.start_azimuth_rad) == (1024, 0.25)
    np.testing.assert_array_equal(changed.firing_offset_s, s.firing_offset_s)
    raster = load_sensor("mems-raster")
    assert raster.pattern_type == "raster" and isinstance(raster.pattern.section, RasterSection)
    assert raster.pattern.section.lines == 100 and raster.columns == 15000  # its shots per frame


def test_the_scan_cache_tells_firing_offsets_apart():
    from simlidar.scene import load_scene
    from simlidar.simulate.scene_scan import _scan_key

    s = load_sensor("vlp-16")
    nudged = with_overrides(s, firing_offset_s=s.firing_offset_s + 1e-12)
    scene = load_scene("patio")
    assert _scan_key(s, scene, None, "default", 0) != _scan_key(nudged, scene, None, "default", 0)

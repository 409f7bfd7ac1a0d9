"""The sub-ray beam model (``subrays``, the reference): N thin sub-ray grids per pulse.

Sub-ray j is the same rotating grid with the beam table shifted by the footprint offset
(``simlidar.sensor.footprint.subray_sensors``), so the static scene is cast once per grid
(``scene_grids``, kept with the scan), each person over every grid through the ordinary casters
(``simlidar.simulate.subrays.SubrayCaster`` numbers sub-ray s of ray r as s x R + r), and each
pulse's sub-ray hits become a waveform resolved into returns (``pulse_returns``: the footprint's
weights, the mixed pixel, the return mode). One sub-ray is the thin model's cast.
"""

from __future__ import annotations

from dataclasses import dataclass

from simlidar.schema import field_error
from simlidar.sensor.beams import BEAM_MODELS
from simlidar.sensor.beams.thin import ThinBeam
from simlidar.sensor.footprint import REACH, rings, subray_sensors
from simlidar.sensor.model import SUBRAY_COUNTS


@BEAM_MODELS.register
@dataclass(frozen=True)
class SubrayBeam(ThinBeam):
    """``subrays`` thin sub-rays per pulse sampling the Gaussian footprint of ``divergence_rad``."""

    type = "subrays"
    any_pattern = False
    reports_return_fields = True

    @classmethod
    def check(cls, section) -> None:
        subrays = section.get("subrays")
        if subrays == 1:
            raise field_error("beam.subrays", f"expected more than 1 with model: subrays ({', '.join(map(str, SUBRAY_COUNTS[1:]))})")
        if not any(section.get("divergence_mrad")):
            raise field_error("beam.divergence_mrad", f"expected a divergence above 0 with {subrays} subrays, "
                                                      f"found {section.divergence_mrad}")  # fmt: skip

    @property
    def reach_half_widths(self) -> float:
        k_rings = rings(self.subrays)
        return k_rings * REACH / (k_rings + 0.5)  # the outer ring's sub-rays

    def scene_grids(self, sensor) -> list:
        return subray_sensors(sensor)[1:] if self.subrays > 1 else []

"""Distance and density sweeps: points on a person per sensor setting, simulated and analytic.

    from simlidar.studies import SweepSetup, distance_sweep, expected_points
    distance_sweep("lidarhuman26m", [12, 16, 20, 24, 28], SweepSetup(), "out/sweep")

See docs/SWEEP.md (usage) and docs/VALIDATION.md (our numbers beside the LiDARCap paper's).
"""

from simlidar.studies.analytic import (
    Silhouette,
    beams_on_body,
    elevation_interval,
    expected_points,
    fit_power_law,
    silhouette,
)
from simlidar.studies.counts import CountSweep, SettingResult, SweepSetup
from simlidar.studies.run import SensorSetting, density_sweep, distance_sweep, run_settings

__all__ = [
    "CountSweep", "SensorSetting", "SettingResult", "Silhouette", "SweepSetup", "beams_on_body", "density_sweep",
    "distance_sweep", "elevation_interval", "expected_points", "fit_power_law", "run_settings", "silhouette",
]

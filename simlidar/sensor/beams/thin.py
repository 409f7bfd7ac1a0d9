"""The thin-ray beam model (``thin``): one ray per pulse, every hit its own return.

Each person is cast over the sweep's grid and its hits replace the static ones where nearer
(``Sweep.keep_nearer``); every pulse that hit something goes through
``simlidar.sensor.waveform.pulse_returns`` (one entry per pulse: ``noisy_returns``'s draws, the
weak-drop probabilities cached with the scan). ``simlidar.sensor.beams.subrays`` is the same
cast over N grids.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simlidar.sensor.beams import BEAM_MODELS, BeamModel, ReturnPart, Sweep
from simlidar.sensor.waveform import pulse_returns


@BEAM_MODELS.register
@dataclass(frozen=True)
class ThinBeam(BeamModel):
    """One thin ray per pulse (its divergence recorded, unused)."""

    type = "thin"
    any_pattern = True
    reports_return_fields = False

    def sweep_returns(self, sweep: Sweep, caster, rng: np.random.Generator) -> list[ReturnPart]:
        """Every person cast over every grid, the nearest hit of each entry kept, then each pulse's
        entries resolved (``pulse_returns``: one grid, each hit its own return)."""
        for k, body, plan in sweep.people:
            sweep.keep_nearer(sweep.person_hits(caster, body, plan), caster, body, plan, k)
        grids = len(sweep.scans)
        pulse_hit = sweep.geom >= 0 if grids == 1 else (sweep.geom.reshape(grids, -1) >= 0).any(axis=0)
        ret = pulse_returns(sweep.sensor, sweep.t, sweep.strength, sweep.geom, np.flatnonzero(pulse_hit), rng,
                            p_weak=sweep.p_weak)
        return [ReturnPart(ret, ret.ray, sweep.tables)]

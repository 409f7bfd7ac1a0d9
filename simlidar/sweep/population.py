"""Moved to ``simlidar.body.population``: who stands in front of the sensor is a body concept, and
``generate`` draws its bodies from it without importing the sweep studies (docs/ARCHITECTURE.md,
"Layers").

Pending: ``simlidar/fidelity/match.py`` and ``lidarcap/eval_real.py`` (being edited in parallel)
still import it from here; this alias goes once they name ``simlidar.body.population``.
"""

from simlidar.body.population import *  # noqa: F403

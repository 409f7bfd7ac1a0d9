"""Moved to ``simlidar.safe_pickle``: the restricted unpickler is a base module (``simlidar.body``
reads SMPL pickles with it and sits below ``formats``; docs/ARCHITECTURE.md, "Layers").

Pending: ``simlidar/realscan/nuscenes.py`` (being edited in parallel) still imports it from here;
this alias goes once that import names ``simlidar.safe_pickle``.
"""

from simlidar.safe_pickle import PickledObject, RestrictedUnpickler, load_pickle, placeholder  # noqa: F401

"""Fidelity against real scans: every annotated real person simulated where it stood
(``match``), and the real and simulated people compared (``compare``, ``report``)."""

from simlidar.fidelity.compare import aggregate, person_record
from simlidar.fidelity.match import MatchSetup, MatchedPerson, match_people, real_people

__all__ = ["MatchSetup", "MatchedPerson", "aggregate", "match_people", "person_record", "real_people"]

"""Benchmarks (``simlidar bench NAME``). Each module defines ``add_arguments(parser)`` and ``run(args)``.

Benchmarks print ratios measured in one run (ours vs a raw baseline), never bare absolute times.
"""

BENCHMARKS = ["raycast", "body", "pipeline"]

"""Test configuration: hypothesis profiles.

``default`` keeps the suite fast (a few seconds per property) and
deterministic: the same examples on every run, so CI cannot turn red on a
draw nobody can reproduce.  Set ``HYPOTHESIS_PROFILE=thorough`` for a long,
random hunt before a release (failures it finds become fixtures or
``@example``s).
No deadline: the first call of a test warms caches and numpy, and timings
belong in bench/, not in tests.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from hypothesis import HealthCheck, settings

# The shared helpers (reference.py, fixtures.py) live next to the tests.
sys.path.insert(0, str(Path(__file__).parent))

settings.register_profile(
    "default",
    deadline=None,
    max_examples=12,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "thorough",
    deadline=None,
    max_examples=300,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))

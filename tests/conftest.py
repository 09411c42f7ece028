"""Test configuration: hypothesis profiles.

The shared helpers (the brute-force reference, hand-made problems, hypothesis
strategies) are the public package :mod:`gough_design.testing`.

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
from collections.abc import Iterator

import pytest
from hypothesis import HealthCheck, settings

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
    # Said outright: a profile registered after "default" inherits its settings
    # (hypothesis 6.177 builds on the loaded default), derandomize=True included,
    # which made every thorough run the same 300 examples.
    derandomize=False,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


@pytest.fixture(autouse=True)
def _default_sigint() -> Iterator[None]:
    """Each test starts with Python's own SIGINT handler, whatever an earlier one left.

    Under pytest-xdist a worker runs many files in one process; a test that
    starts a dask cluster or the CLI's interrupt guard could leave another
    handler (or SIG_IGN, which child processes inherit) behind, and the
    Ctrl-C tests would then see a signal ignored.
    """
    import signal

    signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, signal.default_int_handler)

"""Helpers for testing gough-design, and for testing code built on it.

The truth in a test comes from a computation independent of the engine, so
nothing here calls the engine's closed forms:

* :mod:`gough_design.testing.reference`: a brute-force evaluator of the
  problem-file contract (dense sampling refined by golden-section search and
  SciPy), written from ``docs/format.md``'s formulas alone; it imports no
  module of ``gough_design`` and reads only a problem's validated input values.
* :mod:`gough_design.testing.problems`: hand-made problems, one feature each,
  built through the public problem classes.
* :mod:`gough_design.testing.strategies`: hypothesis strategies for random
  problems, and helpers to judge an answer (slivers) or to write a drawn
  problem as a problem file.  It imports hypothesis, a test dependency
  (``pip install gough-design[test]``); the two modules above do not.

Importing this package imports none of its modules.
"""

from __future__ import annotations

__all__: list[str] = []

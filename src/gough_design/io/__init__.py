"""Answers going out and coming back: files, GeoJSON, tables, numbers in words.

============================  ===================================================
:mod:`~gough_design.io.atomic`   atomic writes (temporary file, then rename), JSON
:mod:`~gough_design.io.geojson`  the region's and the paving's GeoJSON, both ways
:mod:`~gough_design.io.table`    one row model, rendered as text, HTML or CSV
:mod:`~gough_design.io.fmt`      one number formatter and one pose formatter
============================  ===================================================

The package imports none of its modules: ``check`` imports the two it uses
(start-up, ``bench/bench_startup.py``).  Inside ``gough_design`` the name
``io`` is this package only in a relative import (``from ..io import fmt``);
``import io`` is the standard library's, as everywhere.
"""

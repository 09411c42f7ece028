"""The figures: matplotlib at the package's edge, one module per figure.

- :mod:`.style`: colours, sizes, resolution, axis labels and legend labels,
  shared by every figure (the report's too); no matplotlib.
- :mod:`.plane`: the design plane's axes (one per plane), the rectangle's
  frame, regions as compound paths.
- :mod:`.region`: the correct region (``plot``, ``demo``, ``region_figure``),
  with the curves, each constraint's outline and a paving (:mod:`.paving`).
- :mod:`.levels`: one constraint's nested regions at several bounds
  (``plot --levels``).
- :mod:`.workspace`: the path, boxes and robot in 3D (``plot --workspace``).
- :mod:`.sweep`: a sweep's small multiples and curves (``DIR/sweep.png``).

``choose``'s figures are :mod:`gough_design.report`'s, in the same style.
Each figure is a bare :class:`matplotlib.figure.Figure` (no pyplot state);
the command line saves it (:func:`gough_design.figures.save.save_figure`).
Importing this package imports no matplotlib: each module does.

To add a figure: a module here with one public function returning a
``Figure``, its colours and sizes from :mod:`.style`, its tests in
``tests/test_figures_NAME.py`` asserting on the drawn artists.
"""

"""Figures of tdcr_sys: simulation (the paper's Fig. 4/5), stability and studies.

Every result type answers :class:`tdcr_sys.protocol.Result`: its
``figures()`` computes nothing new and hands its numbers to the functions
here, and its ``save(folder, formats, dpi)`` writes the figures through
:func:`tdcr_sys.plotting.style.save_formats`.  Nothing here forces a
matplotlib backend.

The layer rule of this package (a leaf over the numerics):

* a module of ``tdcr_sys.plotting`` imports only the standard library,
  numpy (array handling), matplotlib (inside functions, so that the
  command line's ``--help`` stays light), other ``tdcr_sys.plotting``
  modules and the plain modules :mod:`tdcr_sys.errors` and
  :mod:`tdcr_sys.validation` (argument checks); never python-control,
  scipy, the model (``robot``, ``blocks``, ``loop``, ``scenarios``), the
  simulation, the stability analysis or the studies;
* it draws the numbers it is given (arrays, result attributes, the data
  objects of :mod:`tdcr_sys.traces` and :mod:`tdcr_sys.study.aggregate`)
  and calls no model: a number a figure needs is computed by the result;
* ``draw_<thing>(ax, ...)`` draws into given axes (or a given figure),
  ``<thing>_figure(...)`` returns a new :class:`matplotlib.figure.Figure`,
  ``<thing>_figures(...)`` a dict of them by file stem; no function here
  writes a file except :func:`tdcr_sys.plotting.style.save_figure` and
  :func:`~tdcr_sys.plotting.style.save_formats`, which ``Result.save`` calls.
"""

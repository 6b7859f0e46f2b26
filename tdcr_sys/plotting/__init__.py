"""Figures of tdcr_sys: simulation (the paper's Fig. 4/5), stability and studies.

Result objects hand off to these modules through their ``.plot()`` methods,
as python-control's ``TimeResponseData.plot()`` hands off to its
``timeplot`` module.  Nothing here forces a matplotlib backend.
"""

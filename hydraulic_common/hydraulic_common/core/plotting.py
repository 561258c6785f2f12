"""Figures without a display (ROS-free): every plot of the project is written to a file.

matplotlib picks an interactive backend where a display exists and fails where none does (a
CI runner, a rig's headless computer); the project's figures are files, so they use Agg
everywhere. matplotlib is imported only when a figure is made.
"""

from __future__ import annotations

__all__ = ['headless_pyplot']


def headless_pyplot():
    """``matplotlib.pyplot`` on the Agg backend (files only, no display needed)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt

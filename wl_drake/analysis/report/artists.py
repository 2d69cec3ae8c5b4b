"""What the axes-level plotting functions return, and the figure they draw on by default."""

from __future__ import annotations

from dataclasses import dataclass, field

from matplotlib.axes import Axes
from matplotlib.figure import Figure


@dataclass
class Artists:
    """What an axes-level plotting function drew, so callers can restyle or test it."""

    ax: Axes
    lines: list = field(default_factory=list)
    patches: list = field(default_factory=list)
    texts: list = field(default_factory=list)

    @property
    def figure(self) -> Figure:
        return self.ax.figure

    def extend(self, other: Artists) -> Artists:
        self.lines += other.lines
        self.patches += other.patches
        self.texts += other.texts
        return self


def _new_axes(ax: Axes | None, figsize=(7.0, 6.0)) -> Axes:
    """``ax``, or the axes of a new Figure (pyplot's figure manager is never involved)."""
    if ax is not None:
        return ax
    return Figure(figsize=figsize, layout="constrained").add_subplot()

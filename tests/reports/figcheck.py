"""Layout checks of a figure, read back from the matplotlib objects (and pixels) before saving.

A figure is wrong to look at when a text runs off the canvas (a clipped title), two texts overlap
(tick labels running together, an offset text on an axis label), or a large band of the image is
empty (a half-disc polar panel in a square slot). These helpers find each case and say where.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.text import Text
from matplotlib.transforms import Bbox

#: Most of an image's rows (or columns) that may hold only background: margins and gaps, not a
#: third of the picture (the old polar cuts: 50% of their rows; the old static lobes: 36%).
MAX_EMPTY = 0.3
#: Pixels a text may reach beyond the canvas (anti-aliasing) or into another text (glyph padding).
SLACK_PX = 1.5


def _tick_labels(axis) -> list[Text]:
    """Tick labels actually drawn: visible, non-empty, at a tick inside the view interval."""
    lo, hi = sorted(axis.get_view_interval())
    eps = 1e-9 * max(abs(lo), abs(hi), 1.0)
    out = []
    for tick in axis.get_major_ticks():
        if lo - eps <= tick.get_loc() <= hi + eps:
            for label in (tick.label1, tick.label2):
                if label.get_visible() and label.get_text().strip():
                    out.append(label)
    return out


def texts(fig: Figure) -> list[tuple[str, Text]]:
    """(where, text) for every text drawn in the figure."""
    found: list[tuple[str, Text]] = []
    if fig._suptitle is not None:
        found.append(("suptitle", fig._suptitle))
    found += [("figure text", t) for t in fig.texts]
    for legend in fig.legends:
        found += [("legend", t) for t in legend.get_texts()]
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible() or (not ax.axison and not ax.get_title()):
            continue
        where = f"axes {k}"
        found += [(f"{where} title", t) for t in (ax.title, ax._left_title, ax._right_title)]
        found += [(f"{where} text", t) for t in ax.texts]
        if ax.get_legend() is not None:
            found += [(f"{where} legend", t) for t in ax.get_legend().get_texts()]
        if not ax.axison:
            continue
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            found += [(f"{where} {name} label", axis.label),
                      (f"{where} {name} offset", axis.get_offset_text())]
            found += [(f"{where} {name} tick", t) for t in _tick_labels(axis)]
    seen: set[int] = set()
    out = []
    for w, t in found:
        if t.get_visible() and t.get_text().strip() and id(t) not in seen:
            seen.add(id(t))
            out.append((w, t))
    return out


def _extent(fig: Figure, t: Text) -> Bbox:
    return t.get_window_extent(renderer=fig.canvas.get_renderer())


def clipped(fig: Figure) -> list[str]:
    """Texts that reach outside the figure canvas."""
    fig.canvas.draw()
    w, h = fig.canvas.get_width_height()
    out = []
    for where, t in texts(fig):
        b = _extent(fig, t)
        if b.x0 < -SLACK_PX or b.y0 < -SLACK_PX or b.x1 > w + SLACK_PX or b.y1 > h + SLACK_PX:
            out.append(f"{where} {t.get_text()!r} at {b.bounds} outside {w}x{h}")
    return out


def overlapping(fig: Figure) -> list[str]:
    """Pairs of texts whose boxes overlap."""
    fig.canvas.draw()
    items = [(w, t, _extent(fig, t)) for w, t in texts(fig)]
    out = []
    for i, (wa, ta, a) in enumerate(items):
        for wb, tb, b in items[i + 1:]:
            dx = min(a.x1, b.x1) - max(a.x0, b.x0)
            dy = min(a.y1, b.y1) - max(a.y0, b.y0)
            if dx > SLACK_PX and dy > SLACK_PX:
                out.append(f"{wa} {ta.get_text()!r} overlaps {wb} {tb.get_text()!r}")
    return out


def empty_share(rgb: np.ndarray, background: np.ndarray | None = None) -> tuple[float, float]:
    """Shares of the rows and of the columns of an image that hold only background."""
    img = np.asarray(rgb, dtype=np.float64)[..., :3]
    if img.max() > 1.5:
        img = img / 255.0
    bg = img[0, 0] if background is None else np.asarray(background, dtype=np.float64)
    blank = np.all(np.abs(img - bg) < 2 / 255, axis=-1)
    return float(blank.all(axis=1).mean()), float(blank.all(axis=0).mean())


def figure_pixels(fig: Figure) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3]


def problems(fig: Figure, max_empty: float = MAX_EMPTY) -> list[str]:
    """Every layout problem of a figure: clipped or overlapping texts, much empty space."""
    out = clipped(fig) + overlapping(fig)
    rows, cols = empty_share(figure_pixels(fig))
    if rows > max_empty or cols > max_empty:
        out.append(f"empty: {rows:.0%} of the rows, {cols:.0%} of the columns hold only background")
    return out

"""Where each model parameter lives in the fitter's vectors, and its search coordinate.

Per-channel parameters get one entry per fitted channel (named ``kd[550nm]``), shared ones a
single entry. Parameters flagged ``log_scale`` are searched and sampled as log10(x), so a
log-uniform prior is flat in that coordinate; a lower bound of 0 on such a parameter is raised
to ``LOG_FLOOR_DECADES`` decades below its upper bound (log 0 does not exist).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brdfdb.models.base import Model, Param
from brdfdb.safemath import FloatArray

#: Decades below the upper bound that stand in for a lower bound of 0 in log space.
LOG_FLOOR_DECADES = 9.0


@dataclass(frozen=True)
class Entry:
    """One scalar of the parameter vector."""

    param: Param
    channel: int | None  # None for a shared parameter
    label: str

    @property
    def log(self) -> bool:
        return self.param.log_scale

    @property
    def bounds(self) -> tuple[float, float]:
        """Bounds in natural units, the log-space floor applied."""
        lo, hi = self.param.lower, self.param.upper
        if self.log and lo <= 0:
            lo = hi * 10.0 ** (-LOG_FLOOR_DECADES)
        return lo, hi

    @property
    def search_bounds(self) -> tuple[float, float]:
        lo, hi = self.bounds
        return (float(np.log10(lo)), float(np.log10(hi))) if self.log else (lo, hi)


class Layout:
    """The parameter vector of one model on C channels.

    ``linear`` names the parameters solved by projection (linear and per channel);
    ``searched`` are the entries a shape search moves (everything else). A linear parameter
    shared across channels couples the channels, so it is searched like a shape parameter.
    """

    def __init__(self, model: Model, channels: tuple[str, ...]) -> None:
        self.model = model
        self.channels = channels
        self.entries: list[Entry] = []
        for p in model.params:
            if p.per_channel:
                self.entries += [Entry(p, c, f"{p.name}[{ch}]") for c, ch in enumerate(channels)]
            else:
                self.entries.append(Entry(p, None, p.name))
        self.linear = [p.name for p in model.params if p.linear and p.per_channel]
        self.searched = [i for i, e in enumerate(self.entries) if e.param.name not in self.linear]
        self.linear_lo = tuple(model.param(n).lower for n in self.linear)
        self.linear_hi = tuple(model.param(n).upper for n in self.linear)

    @property
    def size(self) -> int:
        return len(self.entries)

    @property
    def labels(self) -> list[str]:
        return [e.label for e in self.entries]

    def to_params(self, x: FloatArray) -> dict[str, float | FloatArray]:
        """Natural-unit vector -> the dict ``Model.lobes`` takes (per-channel values as (C,))."""
        out: dict[str, float | FloatArray] = {}
        for p in self.model.params:
            idx = [i for i, e in enumerate(self.entries) if e.param.name == p.name]
            out[p.name] = np.array(x[idx], dtype=np.float64) if p.per_channel else float(x[idx[0]])
        return out

    def channel_pairs(self, first: str, second: str) -> list[tuple[int, int]]:
        """Vector positions (of ``first``, of ``second``) per channel, for two per-channel parameters
        that act together (a conductor's eta and kappa); empty if the model lacks either."""
        a, b = self.linear_index(first), self.linear_index(second)
        if not (a and b) or len(a) != len(b):
            return []
        return list(zip(a, b, strict=True))

    def linear_index(self, name: str) -> list[int]:
        """Vector positions of a per-channel linear parameter, in channel order."""
        return [i for i, e in enumerate(self.entries) if e.param.name == name]

    def to_search(self, x: FloatArray) -> FloatArray:
        """Natural units -> search coordinates (log10 for log-scale entries)."""
        u = np.array(x, dtype=np.float64)
        for i, e in enumerate(self.entries):
            if e.log:
                u[i] = np.log10(np.clip(u[i], *e.bounds))
        return u

    def from_search(self, u: FloatArray) -> FloatArray:
        x = np.array(u, dtype=np.float64)
        for i, e in enumerate(self.entries):
            if e.log:
                x[i] = 10.0 ** x[i]
        return x

    def search_bounds(self, idx: list[int] | None = None) -> tuple[FloatArray, FloatArray]:
        idx = list(range(self.size)) if idx is None else idx
        b = np.array([self.entries[i].search_bounds for i in idx], dtype=np.float64).reshape(-1, 2)
        return b[:, 0], b[:, 1]

    def defaults(self) -> FloatArray:
        """Defaults in natural units, clipped into the (floored) bounds."""
        return np.array([np.clip(e.param.default, *e.bounds) for e in self.entries], dtype=np.float64)

"""The report's 2D figures (matplotlib, Agg): coverage, polar cuts, residual maps, cost, corner plots.

Every function writes one PNG and returns nothing; labels carry units (degrees, sr^-1) and each
model keeps one colour (its index in the page's fit list) across figures.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import Formatter, MaxNLocator

from brdfdb.geometry import above_horizon, from_half_diff, isotropic_embedding, spherical_to_vector
from brdfdb.records import ParamEstimate
from brdfdb.reports.anisotropy import AZIMUTHS_DEG, frame_text, shows_anisotropy
from brdfdb.reports.data import FitView, Material, luminance
from brdfdb.reports.lobes import MODEL_COLOURS
from brdfdb.safemath import FloatArray

DPI = 100
#: Most points drawn in a scatter (coverage); more only blur into each other.
MAX_SCATTER = 3000
#: A measured sample belongs to a cut when its azimuth is this close to the cut's plane, degrees.
CUT_TOL_DEG = 4.0
#: ... and its incidence this close to the cut's theta_i, degrees.
INC_TOL_DEG = 1.0
#: Residual-map pixels farther than this from every sample (radians, half/diff embedding) are blank.
COVERAGE_RAD = 0.12
#: Floor, relative to the measured peak, of the ratio in residual maps (avoids log of 0).
RATIO_FLOOR_REL = 1e-3
#: Most parameters in a corner plot (the plot grows as the square).
CORNER_MAX = 5
#: Samples of a chain drawn in a corner plot.
CORNER_SAMPLES = 3000
#: Angular samples of a model curve in a polar cut.
CURVE_POINTS = 181

plt.rcParams.update({"font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "legend.fontsize": 8,
                     "figure.dpi": DPI, "savefig.dpi": DPI})


def colour(k: int) -> str:
    return MODEL_COLOURS[k % len(MODEL_COLOURS)]


def _save(fig, path: Path) -> None:
    fig.savefig(path, format="png")
    plt.close(fig)


def _thin(n: int, limit: int, seed: int = 0) -> np.ndarray:
    if n <= limit:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, limit, replace=False))


def coverage(mat: Material, path: Path) -> None:
    _save(coverage_figure(mat), path)


def masked_samples(mat: Material) -> int:
    """Samples with at least one channel masked (the store's count may be per channel value)."""
    return int((~mat.measurement.valid.all(axis=1)).sum())


def coverage_figure(mat: Material) -> Figure:
    """Measured directions: theta_o against relative azimuth (polar), coloured by theta_i."""
    a = np.degrees(mat.measurement.angles)
    keep = mat.measurement.valid.any(axis=1)
    idx = _thin(int(keep.sum()), MAX_SCATTER)
    a = a[keep][idx]
    dphi = np.mod(a[:, 3] - a[:, 1], 360.0)
    panels = 2 if mat.measurement.isotropic else 3  # anisotropic data: which light azimuths, too
    fig = plt.figure(figsize=(7.2 if panels == 2 else 10.8, 3.8))
    ax = fig.add_subplot(1, panels, 1, projection="polar")
    sc = ax.scatter(np.radians(dphi), a[:, 2], c=a[:, 0], s=4, cmap="plasma", vmin=0, vmax=90)
    ax.set_rlim(0, 90)
    ax.set_rticks([30, 60, 90])
    ax.set_yticklabels(["30°", "60°", ""])  # the rim is 90°; its label would sit on the angle's 90°
    ax.set_rlabel_position(112)  # between the angle labels, clear of the points
    ax.set_title("θo (radius) against φo − φi (angle)", pad=16)
    fig.colorbar(sc, ax=ax, pad=0.12, shrink=0.85, label="θi (degrees)")
    ax2 = fig.add_subplot(1, panels, 2)
    ax2.hist(np.degrees(mat.measurement.angles[:, 0]), bins=np.arange(0, 92, 2), color="#555")
    ax2.set_xlabel("θi (degrees)")
    ax2.set_ylabel("samples")
    n, masked = mat.measurement.n_samples, masked_samples(mat)
    ax2.set_title(f"{n:,} samples\n{masked:,} masked ({masked / max(n, 1):.0%})")
    if panels == 3:
        _light_azimuths(fig.add_subplot(1, 3, 3), mat)
    fig.tight_layout()
    return fig


#: Width of the light-azimuth histogram's bins, degrees.
AZIMUTH_BIN = 2.5


def _light_azimuths(ax, mat: Material) -> None:
    """Histogram of the light's azimuth from the tangent, over samples lit off the normal (at the
    normal the light has no azimuth)."""
    m = mat.measurement
    a = np.degrees(m.angles)
    lit = a[:, 0] > AXIS_DEG
    # bins centred on multiples of 2.5° (grids step phi by 7.5°, 15°, 45°...: each azimuth in its own bin)
    phi = np.mod(a[lit, 1] - np.degrees(m.tangent_phi) + AZIMUTH_BIN / 2, 360.0) - AZIMUTH_BIN / 2
    ax.hist(phi, bins=np.arange(-AZIMUTH_BIN / 2, 360.0, AZIMUTH_BIN), color="#555")
    ax.set_xlim(-AZIMUTH_BIN / 2, 360.0)
    ax.set_xticks([0, 90, 180, 270, 360])
    ax.set_xlabel("φi from the tangent (degrees)")
    ax.set_ylabel("samples")
    ax.set_title(f"light azimuths\n{int(lit.sum()):,} samples lit at θi > {AXIS_DEG:g}°")


def _cut_directions(ti_deg: float, perpendicular: bool,
                    phi_i: float = 0.0) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(signed theta_o degrees, wi, wo) along a cut with the light at azimuth ``phi_i`` (radians): +
    toward the mirror side (or +90° azimuth from the light)."""
    # geometric steps down to 0.001° round the mirror direction (the normal in the perpendicular
    # plane), where a needle lobe peaks: a uniform 1° grid steps over it
    near = np.logspace(-3, 0.5, 40)
    centre = 0.0 if perpendicular else ti_deg
    s = np.linspace(-89.0, 89.0, CURVE_POINTS)
    s = np.unique(np.clip(np.concatenate([s, [centre], centre + near, centre - near]), -89.0, 89.0))
    side = np.where(s >= 0, np.pi / 2 if perpendicular else np.pi, -np.pi / 2 if perpendicular else 0.0)
    phi = side + phi_i
    wo = spherical_to_vector(np.radians(np.abs(s)), phi)
    wi = np.broadcast_to(spherical_to_vector(np.radians(ti_deg), phi_i), wo.shape)
    return s, wi, wo


def _cut_samples(mat: Material, ti_deg: float, perpendicular: bool) -> tuple[FloatArray, FloatArray]:
    """Measured samples on a cut: (signed theta_o degrees, luminance sr^-1)."""
    m = mat.colour
    a = np.degrees(m.angles)
    dphi = np.mod(a[:, 3] - a[:, 1] + 180.0, 360.0) - 180.0  # (-180, 180]
    near_inc = np.abs(a[:, 0] - ti_deg) <= INC_TOL_DEG
    valid = m.valid.all(axis=1)
    if perpendicular:
        pos, neg = np.abs(dphi - 90) <= CUT_TOL_DEG, np.abs(dphi + 90) <= CUT_TOL_DEG
    else:
        pos, neg = np.abs(np.abs(dphi) - 180) <= CUT_TOL_DEG, np.abs(dphi) <= CUT_TOL_DEG
    on_axis = a[:, 2] <= 1.0  # theta_o ~ 0 lies in every plane
    sel = near_inc & valid & (pos | neg | on_axis)
    signed = np.where(pos[sel], a[sel, 2], -a[sel, 2])
    return signed, luminance(m.values[sel], None, m.channels.rgb_space)


#: Below this theta (degrees) a direction's azimuth has no meaning: it lies in every plane.
AXIS_DEG = 1.0


def _azimuth_gap_deg(a: FloatArray, b: float) -> FloatArray:
    """|a - b| of azimuths in degrees, wrapped to [0, 180]."""
    return np.abs(np.mod(a - b + 180.0, 360.0) - 180.0)


def cut_samples_absolute(mat: Material, ti_deg: float, phi_i: float) -> tuple[FloatArray, FloatArray]:
    """Measured samples on the plane of incidence of light at azimuth ``phi_i`` (radians, in the
    measurement's angles): (signed theta_o degrees, + on the mirror side; luminance sr^-1).

    Anisotropic data depends on both azimuths, so each is matched on its own: the sample's phi_i
    near the cut's and its phi_o near the plane (phi_i + 180° on the mirror side, phi_i behind
    the light), not phi_o - phi_i, which would take light from any azimuth.
    """
    m = mat.colour
    a = np.degrees(m.angles)
    cut = float(np.degrees(phi_i))
    near_inc = np.abs(a[:, 0] - ti_deg) <= INC_TOL_DEG
    light_in_plane = (_azimuth_gap_deg(a[:, 1], cut) <= CUT_TOL_DEG) | (a[:, 0] <= AXIS_DEG)
    pos = _azimuth_gap_deg(a[:, 3], cut + 180.0) <= CUT_TOL_DEG
    neg = _azimuth_gap_deg(a[:, 3], cut) <= CUT_TOL_DEG
    on_axis = a[:, 2] <= AXIS_DEG
    sel = near_inc & light_in_plane & m.valid.all(axis=1) & (pos | neg | on_axis)
    signed = np.where(pos[sel], a[sel, 2], -a[sel, 2])
    return signed, luminance(m.values[sel], None, m.channels.rgb_space)


@dataclass(frozen=True)
class Cut:
    """One panel of the polar cuts: the light (theta_i degrees, azimuth radians in the measurement's
    angles), which plane through it, and the panel's words for it."""

    theta_deg: float
    phi_i: float
    perpendicular: bool
    words: str
    absolute: bool = False  # samples matched by both azimuths (anisotropic pages)

    def directions(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        return _cut_directions(self.theta_deg, self.perpendicular, self.phi_i)

    def samples(self, mat: Material) -> tuple[FloatArray, FloatArray]:
        if self.absolute:
            return cut_samples_absolute(mat, self.theta_deg, self.phi_i)
        return _cut_samples(mat, self.theta_deg, self.perpendicular)


def polar_cut_rows(mat: Material) -> list[tuple[Cut, Cut]]:
    """Two panels per incidence: the plane of incidence and the perpendicular plane (isotropic
    pages), or the planes of incidence along the tangent and across it (anisotropic pages)."""
    if not shows_anisotropy(mat):
        return [(Cut(ti, 0.0, False, "plane of incidence (+: mirror side)"),
                 Cut(ti, 0.0, True, "perpendicular plane (φo − φi = ±90°)")) for ti in mat.incidence_deg]
    tp = mat.measurement.tangent_phi
    return [(Cut(ti, tp, False, "along the tangent (φi = 0°)", absolute=True),
             Cut(ti, tp + np.pi / 2, False, "across the tangent (φi = 90°)", absolute=True))
            for ti in mat.incidence_deg]


def polar_cuts(mat: Material, log_path: Path, linear_path: Path) -> None:
    """Plane of incidence and perpendicular plane at each incidence: samples and model curves.

    One figure is drawn and saved twice, with a log and a linear radial scale.
    """
    fig = polar_figure(mat, log=True)
    fig.savefig(log_path, format="png")
    set_polar_scale(fig, log=False)
    _save(fig, linear_path)


#: Layout of the polar cuts (inches): width of a half-disc panel, its column origins, and the
#: space above it (theta labels and title) and below it (radial tick labels).
POLAR_W, POLAR_X0, POLAR_ABOVE, POLAR_BELOW = 3.4, (0.45, 4.7), 0.75, 0.3


def polar_figure(mat: Material, log: bool = True) -> Figure:
    """The polar cuts as a figure (radial scale log or linear; :func:`set_polar_scale` switches).

    A polar axes with a 180° theta range keeps a square box and draws its half disc across the
    middle of it, so each box is placed by hand: the box's empty quarters lie over the title and
    the neighbouring rows, and the figure holds no empty half panels.
    """
    cuts = polar_cut_rows(mat)
    rows = len(cuts)
    legend_in = 0.2 + 0.2 * -(-(2 + len(mat.fits)) // 3)  # inches below the panels for the legend
    frame = _frame_lines(mat)
    frame_in = FRAME_LINE_IN * len(frame) + (0.1 if frame else 0.0)  # the frame's words, above the legend
    row_in = POLAR_ABOVE + POLAR_W / 2 + POLAR_BELOW
    width, height = 8.4, rows * row_in + legend_in + frame_in
    fig = plt.figure(figsize=(width, height))
    fig._brdfdb_polar = {"peaks": {}, "arrow": {}, "axes": {}}
    for row, pair in enumerate(cuts):
        y0 = height - (row + 1) * row_in + POLAR_BELOW  # bottom of the half disc, inches
        for col, cut in enumerate(pair):
            ax = fig.add_axes((POLAR_X0[col] / width, (y0 - POLAR_W / 4) / height, POLAR_W / width,
                               POLAR_W / height),
                              projection="polar")
            fig._brdfdb_polar["axes"][row, col] = ax
            fig._brdfdb_polar["peaks"][row, col] = _polar_panel(ax, mat, cut)
            # the light's arrow where the panel is a plane of incidence (not in the perpendicular one)
            fig._brdfdb_polar["arrow"][row, col] = None if cut.perpendicular else cut.theta_deg
    if frame:
        fig.text(0.5, (legend_in + 0.05) / height, "\n".join(frame), ha="center", va="bottom", fontsize=8)
    handles, labels = fig._brdfdb_polar["axes"][0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, frameon=False)
    set_polar_scale(fig, log)
    return fig


#: Height of one line of the frame's words under the anisotropic cuts (inches), and its width in
#: characters at that size across the figure.
FRAME_LINE_IN, FRAME_LINE_CHARS = 0.17, 120


def _frame_lines(mat: Material) -> list[str]:
    """The frame of the anisotropic cuts in words (the measurement's tangent, each fit's u axis)."""
    return textwrap.wrap(frame_text(mat), FRAME_LINE_CHARS) if shows_anisotropy(mat) else []


def set_polar_scale(fig: Figure, log: bool) -> None:
    info = fig._brdfdb_polar
    for (row, col), peak in info["peaks"].items():
        _radial_scale(info["axes"][row, col], peak, log, arrow_ti=info["arrow"][row, col])


def _polar_panel(ax, mat: Material, cut: Cut) -> float:
    """Draw one cut; returns the peak value the radial scale is set from."""
    s, wi, wo = cut.directions()
    meas = luminance(mat.measured(wi, wo), None)
    xs, ys = cut.samples(mat)
    # the scale holds every curve: a fit that overshoots the measurement is shown doing so
    peak = max(float(meas.max()), float(ys.max()) if ys.size else 0.0, 1e-6)
    if xs.size:
        ax.plot(np.radians(xs), ys, "o", ms=3, color="black", label="measured samples", zorder=5)
    ax.plot(np.radians(s), meas, "--", color="#888", lw=1, label="measured (interpolated)")
    for k, f in enumerate(mat.fits):
        val = luminance(f.eval(wi, wo), f.bands)
        peak = max(peak, float(val.max()))
        ax.plot(np.radians(s), val, color=colour(k), lw=1.4, label=f.short)
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    ax.set_thetamin(-90)
    ax.set_thetamax(90)
    ax.set_xticks(np.radians([-90, -60, -30, 0, 30, 60, 90]))
    ax.tick_params(axis="y", labelsize=7)
    # the half disc fills the middle half of the (square) axes box: a title at the box's top would
    # float far above it
    ax.text(0.5, 0.75 + 0.36 / POLAR_W, f"θi = {cut.theta_deg:g}°, {cut.words}", ha="center", va="bottom",
            fontsize=plt.rcParams["axes.titlesize"], transform=ax.transAxes)
    ax.text(0.5, 0.56, "radius: f (sr⁻¹)", fontsize=7, ha="center", va="bottom", color="#444",
            transform=ax.transAxes)
    return peak


def _radial_scale(ax, peak: float, log: bool, arrow_ti: float | None) -> None:
    """Log (symlog, three decades) or linear radial axis, two labelled ticks, and the light's arrow."""
    if log:
        ax.set_rscale("symlog", linthresh=peak * 1e-3)
        ax.set_rlim(0, peak * 1.6)
        ticks = peak * np.array([1e-2, 1.0])  # two labels: more overlap on the short radial axis
    else:
        ax.set_rscale("linear")
        ax.set_rlim(0, peak * 1.1)
        ticks = peak * np.array([0.5, 1.0])
    ax.set_rticks(ticks)
    ax.set_yticklabels([f"{t:.2g}" for t in ticks])
    for old in getattr(ax, "_light_arrows", []):  # drawn for the previous scale's radius
        old.remove()
    ax._light_arrows = []
    if arrow_ti is not None:
        ax._light_arrows = [ax.annotate("", xy=(np.radians(-arrow_ti), ax.get_rmax() * 0.95), xytext=(0, 0),
                                        arrowprops={"arrowstyle": "<-", "color": "#c00", "lw": 1})]


#: Most samples the coverage test looks up (a k-d tree of more is slow to build and adds nothing).
COVERAGE_MAX_SAMPLES = 400_000
#: For anisotropic data, pairs farther than this from every sample in (wi, wo) (R^6, unit vectors)
#: are not covered: about half the diagonal of a 15° x 15° cell in both directions at once (UTIA's
#: theta step is 15°, its phi step 7.5°), so a grid's own gaps are covered and an azimuth of the
#: light that was never measured is not.
COVERAGE_4D = 0.2


def _embedding(m, wi: FloatArray, wo: FloatArray) -> FloatArray:
    """Isotropic data: the half/diff embedding (phi_o - phi_i is all it depends on). Anisotropic
    data: the direction pair itself, since the embedding would count a sample at one light
    azimuth as covering every other."""
    return isotropic_embedding(wi, wo) if m.isotropic else np.hstack([wi, wo])


def coverage_mask(mat: Material, wi: FloatArray, wo: FloatArray) -> np.ndarray:
    """True where (wi, wo) is near a valid measured sample: in the half/diff embedding for isotropic
    data (the empirical model's, so "covered" means what the interpolation has to go on), in the
    4D direction pair for anisotropic data. Dense grids are not thinned below
    COVERAGE_MAX_SAMPLES: random thinning left holes, isolated no-data pixels."""
    from scipy.spatial import cKDTree

    m = mat.measurement
    keep = m.valid.any(axis=1)
    mi, mo = m.directions()
    pts = _embedding(m, mi[keep], mo[keep])
    idx = _thin(len(pts), COVERAGE_MAX_SAMPLES)
    dist, _ = cKDTree(pts[idx]).query(_embedding(m, wi, wo), k=1)
    return (dist <= (COVERAGE_RAD if m.isotropic else COVERAGE_4D)) & above_horizon(wi, wo)


def residual_maps(mat: Material, path: Path, n: int = 90) -> None:
    _save(residual_figure(mat, n), path)


def _half_diff_slice(mat: Material, n: int, phi_h: float) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """(wi, wo, covered) over theta_h x theta_d (rows: theta_d) at phi_d = 90° and this phi_h."""
    th = np.radians((np.arange(n) + 0.5) * 90.0 / n)
    td = np.radians((np.arange(n) + 0.5) * 90.0 / n)
    TH, TD = np.meshgrid(th, td, indexing="xy")  # rows: theta_d, columns: theta_h
    wi, wo = from_half_diff(TH.ravel(), phi_h, TD.ravel(), np.pi / 2)
    return wi, wo, coverage_mask(mat, wi, wo)


def _residual_panels(fig: Figure, axes: list, mat: Material, n: int, phi_h: float, suffix: str = "") -> None:
    """Measured log10 f on ``axes[0]``, each fit's log2(fit / measured) on the next, at ``phi_h``."""
    wi, wo, mask = _half_diff_slice(mat, n, phi_h)
    meas = luminance(mat.measured(wi, wo), None)
    peak = max(float(meas[mask].max()) if mask.any() else 0.0, 1e-12)
    ext = (0, 90, 0, 90)
    img = np.where(mask, np.log10(np.maximum(meas, peak * 1e-4)), np.nan).reshape(n, n)
    ax = axes[0]
    im = ax.imshow(img, origin="lower", extent=ext, cmap="viridis", aspect="equal")
    fig.colorbar(im, ax=ax, shrink=0.85, label="log10 f (f in sr⁻¹)")
    ax.set_title("measured" + suffix)
    for k, f in enumerate(mat.fits):
        ax = axes[k + 1]
        ref = meas if f.bands is None else luminance(mat.measured(wi, wo, f.bands), f.bands)
        val = luminance(f.eval(wi, wo), f.bands)
        floor = peak * RATIO_FLOOR_REL
        ratio = np.log2((val + floor) / (ref + floor))
        im = ax.imshow(np.where(mask, ratio, np.nan).reshape(n, n), origin="lower", extent=ext,
                       cmap="RdBu_r", vmin=-2, vmax=2, aspect="equal")
        fig.colorbar(im, ax=ax, shrink=0.85, label="log2(fit / measured)")
        ax.set_title(f.short + suffix, color=colour(k))


def _residual_axes_labels(axes: np.ndarray, panels: int, cols: int) -> None:
    for k in range(panels, axes.size):
        axes.ravel()[k].axis("off")
    for k, ax in enumerate(axes.ravel()[:panels]):
        ax.set_xlabel("θh (degrees)")
        if k % cols == 0:  # one y label per row: beside a colour bar it would collide with its label
            ax.set_ylabel("θd (degrees)")
        ax.set_facecolor("#eeeeee")


def residual_figure(mat: Material, n: int = 90) -> Figure:
    """Measured log10 f and each fit's log2(fit / measured) over theta_h x theta_d at phi_d = 90°:
    at phi_h = 0 (isotropic pages), or one row per azimuth of the half vector from the tangent
    (anisotropic pages, :data:`~brdfdb.reports.anisotropy.AZIMUTHS_DEG`)."""
    if shows_anisotropy(mat):
        return _residual_figure_per_azimuth(mat, n)
    panels = 1 + len(mat.fits)
    cols = min(panels, 3)
    rows = -(-panels // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.8 * cols, 3.0 * rows), squeeze=False)
    _residual_panels(fig, [axes[k // cols, k % cols] for k in range(panels)], mat, n, 0.0)
    _residual_axes_labels(axes, panels, cols)
    fig.tight_layout()
    return fig


def _residual_figure_per_azimuth(mat: Material, n: int) -> Figure:
    """One row per phi_h from the tangent: measured, then each fit (no picture averages over azimuth)."""
    cols = 1 + len(mat.fits)
    fig, axes = plt.subplots(len(AZIMUTHS_DEG), cols, figsize=(3.8 * cols, 3.2 * len(AZIMUTHS_DEG)),
                             squeeze=False)
    tp = mat.measurement.tangent_phi
    for row, a in enumerate(AZIMUTHS_DEG):
        _residual_panels(fig, list(axes[row]), mat, n, tp + np.radians(a), f"\nφh = {a:g}° from the tangent")
    _residual_axes_labels(axes, axes.size, cols)
    fig.tight_layout()
    return fig


def convergence(fits: list[FitView], path: Path) -> None:
    _save(convergence_figure(fits), path)


def convergence_figure(fits: list[FitView]) -> Figure:
    """Best error so far against elapsed wall time, one step line per fit."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    metrics = set()
    positive = False  # a log error axis needs a positive error somewhere (a perfect fit has 0)
    for k, f in enumerate(fits):
        tr = f.trace
        if tr is None or len(tr) == 0:
            continue
        positive = positive or bool(np.any(tr[:, 2] > 0))
        t = np.maximum(tr[:, 0], 1e-4)
        ax.step(t, tr[:, 2], where="post", color=colour(k), lw=1.5, label=f.short,
                marker="o" if len(tr) < 3 else None, ms=4)
        metrics.add(f.record.metric)
    ax.set_xlabel("elapsed wall time (s)")
    if not metrics:  # no fit recorded a trace: say so rather than draw empty log axes
        ax.text(0.5, 0.5, "no convergence trace recorded", ha="center", va="center", transform=ax.transAxes)
        fig.tight_layout()
        return fig
    ax.set_xscale("log")
    if positive:
        ax.set_yscale("log")
    ax.set_ylabel(f"best error so far ({', '.join(sorted(metrics)) or 'fit metric'})")
    ax.grid(True, which="both", alpha=0.3)
    _log_ticks(ax)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=2, frameon=False)
    fig.tight_layout()
    return fig


def _log_ticks(ax) -> None:
    """Label only the decades of log axes: minor labels overlap."""
    from matplotlib.ticker import NullFormatter

    for axis in (ax.xaxis, ax.yaxis):
        if axis.get_scale() == "log":
            axis.set_minor_formatter(NullFormatter())


def error_vs_cost(fits: list[FitView], path: Path, metric: str) -> None:
    _save(cost_figure(fits, metric), path)


def cost_figure(fits: list[FitView], metric: str) -> Figure:
    """Final error against fit time and against evaluation cost (ns per sample), log axes."""
    fig, axes = plt.subplots(1, 2, figsize=(7.6, 4.0), sharey=True)
    for k, f in enumerate(fits):
        err = f.record.errors.get(metric, f.record.error)
        if err is None or err <= 0:
            continue
        for ax, x in zip(axes, (f.record.wall_time_s, f.record.ns_per_sample), strict=True):
            if x:
                ax.scatter([x], [err], s=46, color=colour(k), label=f.short, edgecolor="black", lw=0.5)
    axes[0].set_xlabel("fit wall time (s)")
    axes[1].set_xlabel("evaluation cost (ns per sample)")
    axes[0].set_ylabel(f"final error ({metric})")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        _log_ticks(ax)
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=2, frameon=False)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    return fig


def _corner_columns(estimates: list[ParamEstimate]) -> list[int]:
    """Shared (shape) parameters first, then one channel's colour parameters, at most CORNER_MAX."""
    if len(estimates) <= CORNER_MAX:
        return list(range(len(estimates)))
    channels = [e.channel for e in estimates if e.channel is not None]
    middle = channels[len(channels) // 2] if channels else None  # G of RGB, a mid band of spectra
    shared = [i for i, e in enumerate(estimates) if e.channel is None]
    one = [i for i, e in enumerate(estimates) if e.channel == middle]
    return sorted((one + shared)[-CORNER_MAX:])


def corner(fit: FitView, path: Path) -> bool:
    """Corner plot of a fit's chain (marginals and pair scatter); False when there is no chain."""
    fig = corner_figure(fit)
    if fig is None:
        return False
    _save(fig, path)
    return True


def _axis_label(estimate: ParamEstimate, column: FloatArray) -> str:
    """The parameter's label and unit, saying log10 only if the chain column holds log10 values.

    The chain's coordinates are decided from the numbers: a column whose median matches the
    recorded median (plain units) is plain; one that matches its log10 is log10.
    """
    label, unit = estimate.label, estimate.unit
    unit_text = "" if unit in ("", "1", None) else f" ({unit.replace('sr^-1', 'sr⁻¹')})"
    p50 = (estimate.percentiles or {}).get("50", estimate.value)
    med = float(np.median(column))
    plain = p50 is None or float(p50) <= 0 or np.isclose(med, float(p50), rtol=0.5)
    if not plain and np.isclose(med, np.log10(float(p50)), rtol=0.05, atol=0.05):
        return f"log10 {label}{unit_text}"
    return f"{label}{unit_text}"


class DistinctFormatter(Formatter):
    """Tick labels in plain numbers with just enough significant digits to tell them apart.

    No offset or scale text ("1e-3", "+9.9e-1"): on small panels it lands on the axis label, and
    a reader has to combine two texts to get one number.
    """

    def __call__(self, x: float, pos: int | None = None) -> str:
        return _plain(x, 4)

    def format_ticks(self, values) -> list[str]:
        for digits in range(2, 10):
            labels = [_plain(v, digits) for v in values]
            if len(set(labels)) == len(labels):
                return labels
        return [_plain(v, 10) for v in values]


def _plain(v: float, digits: int) -> str:
    """``digits`` significant digits, positional between 1e-3 and 1e6 (no "1e+04"), else scientific."""
    if v == 0 or not np.isfinite(v):
        return f"{v:g}"
    mag = int(np.floor(np.log10(abs(v))))
    if -3 <= mag < 6:
        text = f"{v:.{max(0, digits - 1 - mag)}f}"
        return text.rstrip("0").rstrip(".") if "." in text else text
    return f"{v:.{digits - 1}e}"


def _corner_ticks(axis) -> None:
    """Three ticks, plain labels with no offset text, small enough not to run together."""
    axis.set_major_locator(MaxNLocator(nbins=3, min_n_ticks=2))
    axis.set_major_formatter(DistinctFormatter())


def corner_figure(fit: FitView) -> Figure | None:
    """Corner plot of a fit's chain (marginals and pair scatter); None when there is no chain."""
    chain = fit.chain
    estimates = fit.record.estimates
    if chain is None or chain.size == 0 or not estimates:
        return None
    flat = np.asarray(chain, dtype=np.float64).reshape(-1, chain.shape[-1])[:, : len(estimates)]
    flat = flat[np.all(np.isfinite(flat), axis=1)]
    if len(flat) < 2:
        return None
    flat = flat[_thin(len(flat), CORNER_SAMPLES)]
    cols = _corner_columns(estimates)
    flat = flat[:, cols]
    labels = [_axis_label(estimates[c], flat[:, k]) for k, c in enumerate(cols)]
    p = len(cols)
    size = max(1.9 * p + 0.8, 3.6)  # one parameter still leaves room for the title
    fig, axes = plt.subplots(p, p, figsize=(size, size * (0.95 if p > 1 else 0.8)), squeeze=False)
    for i in range(p):
        for j in range(p):
            _corner_panel(axes[i, j], flat, labels, i, j, p)
    title = f"{fit.short}: posterior samples" + (" (one channel shown)" if p < len(estimates) else "")
    fig.suptitle("\n".join(textwrap.wrap(title, width=int(size * 12))), fontsize=9)
    fig.tight_layout()
    return fig


def _corner_panel(ax, flat: FloatArray, labels: list[str], i: int, j: int, p: int) -> None:
    if j > i:
        ax.axis("off")
        return
    if i == j:
        ax.hist(flat[:, i], bins=30, color="#4c72b0", histtype="stepfilled", alpha=0.8)
        ax.set_yticks([])
    else:
        ax.plot(flat[:, j], flat[:, i], ".", ms=1, color="#4c72b0", alpha=0.3)
        _corner_ticks(ax.yaxis)
    _corner_ticks(ax.xaxis)
    ax.tick_params(labelsize=6.5)
    if i == p - 1:
        ax.set_xlabel(labels[j], fontsize=8)
        ax.tick_params(axis="x", labelrotation=35)
    else:
        ax.set_xticklabels([])
    if j == 0 and i > 0:
        ax.set_ylabel(labels[i], fontsize=8)
    elif j > 0 and i != j:
        ax.set_yticklabels([])

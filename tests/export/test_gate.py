"""The export gate and Fresnel that keeps its behaviour, on a synthetic "Cornell cayman" case.

The measurement is made from ``walter2007:beckmann_schlick`` with Schlick F0 = 0: the whole lobe
is carried by the grazing term (1 - c)^5, as in the cayman fit of the issue. Mapping F0 to a
conductor gives eta = 1, k = 0, which reflects nothing (the old export: error = data RMS, exit
0). The references are analytic (the model that made the data: the source fit's error is 0) and
Mitsuba 3's own evaluation of the written file (``mi.load_file`` + ``bsdf.eval``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brdfdb.cli.main import main
from brdfdb.export import GATE_FACTOR, ExportGateError, Samples, export_material
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.models import get_model as resolve_model
from brdfdb.store import Store
from tests.export.conftest import record

#: The lobe of the issue's cayman fit, in the Walter form: F0 ~ 0, the lobe on the grazing term.
GRAZING = {"kd": [0.0, 0.03, 0.055], "ks": [0.23, 0.235, 0.24], "m": 0.05, "F0": [0.0, 0.0, 0.0]}
MODEL = "walter2007:beckmann_schlick"


def grazing_measurement(name: str = "grazing_paint") -> Measurement:
    """A Cornell-like scattered set: incidence 10-80 degrees, outgoing over the hemisphere."""
    ti, to, po = np.meshgrid(np.radians([10, 30, 50, 65, 75, 80]), np.radians(np.arange(2, 81, 3)),
                             np.radians([180, 170, 150, 120, 90, 0]), indexing="ij")
    angles = np.column_stack([ti.ravel(), np.zeros(ti.size), to.ravel(), po.ravel()])
    source = SourceInfo(file_name=f"{name}.astm", format="astm")
    m = Measurement(name=name, angles=angles, values=np.zeros((ti.size, 3)),
                    valid=np.ones((ti.size, 3), bool),
                    channels=Channels.rgb(), source=source, metadata={"SAMPLE_NAME": name})
    wi, wo = m.directions()
    m.values = resolve_model(MODEL).eval(GRAZING, wi, wo)
    return m


@pytest.fixture(scope="module")
def grazing_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("gate") / "brdfdb.sqlite"
    with Store(path) as store:
        store.ingest(grazing_measurement())
        store.save_fit("grazing_paint", record(MODEL, GRAZING, 0.0), {"trace": np.zeros((1, 3))})
        blinn = {"kd": [0.0, 0.03, 0.055], "ks": [20.0] * 3, "n": 13000.0}  # a needle, as on acryl_blue
        store.save_fit("grazing_paint", record("blinn1977:classic", blinn, 1.0), {"trace": np.zeros((1, 3))})
    return path


def _mitsuba_error(path: Path, samples: Samples) -> float:
    """The error of the written file as Mitsuba 3 evaluates it (f cos theta_o, divided back)."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    bsdf, ctx = mi.load_file(str(path)), mi.BSDFContext()
    d = samples.data
    f = np.zeros_like(d.y)
    for j in range(len(d.wi)):
        si = mi.SurfaceInteraction3f()
        si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
        si.wi = mi.Vector3f(*d.wi[j])
        f[j] = np.array(bsdf.eval(ctx, si, mi.Vector3f(*d.wo[j]))) / d.wo[j, 2]
    return samples.error(f)


def test_schlick_grazing_lobe_survives_mitsuba(grazing_store: Path, tmp_path: Path) -> None:
    """Before: roughconductor eta 1, k 0 and 'exported = data RMS', exit 0. Now the conductor keeps
    the grazing lobe, and Mitsuba's own evaluation of the file gives the stated error."""
    with Store(grazing_store, read_only=True) as store:
        mat, (path,) = export_material(store, "grazing_paint", "mitsuba", tmp_path / "g.xml", model=MODEL)
        samples = Samples(store.load("grazing_paint"))
    assert mat.source_error == pytest.approx(0.0, abs=1e-12)  # the data is the model
    assert mat.error < 0.1 * mat.data_rms, mat.summary_lines()
    assert mat.lobe.fresnel == "conductor" and max(mat.lobe.k) + max(mat.lobe.eta) > 1.0 + 1e-3
    assert _mitsuba_error(path, samples) == pytest.approx(mat.error, rel=2e-3)
    assert f"exported {mat.error:.6g}" in path.read_text()


def test_direct_worse_than_black_is_refused(grazing_store: Path, tmp_path: Path,
                                            capsys: pytest.CaptureFixture) -> None:
    """A Blinn-Phong needle mapped by formula (F = 1): the gate refuses it, names the better option,
    writes nothing, exit 1; --force writes it with the warning on stderr and in the file."""
    out = tmp_path / "b.xml"
    argv = ["export", "grazing_paint", "--model", "blinn1977", "--direct", "--to", "mitsuba", "-o", str(out),
            "--store", str(grazing_store)]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("brdfdb: ") and "\n" not in err and "better: " in err and "--force" in err
    assert not out.exists()
    assert main([*argv, "--force"]) == 0
    err = capsys.readouterr().err
    assert "brdfdb: warning: " in err and "no better than black" in err
    assert "WARNING (written with - -force)" in out.read_text()


def test_gate_applies_to_every_target(grazing_store: Path, tmp_path: Path) -> None:
    """Each target either keeps the lobe within the gate or is refused; none passes silently."""
    with Store(grazing_store, read_only=True) as store:
        for target in ("mitsuba", "pbrt", "gltf", "materialx", "usd", "json"):
            try:
                mat, _ = export_material(store, "grazing_paint", target, tmp_path / f"g.{target}",
                                         model=MODEL)
            except ExportGateError as exc:
                assert "better: " in str(exc) or "no better option" in str(exc)
                continue
            assert mat.error <= GATE_FACTOR * mat.source_error or mat.error - mat.source_error <= \
                0.02 * mat.data_rms, (target, mat.error)


def test_gltf_fits_its_own_parameters(tmp_path: Path) -> None:
    """Per-channel ks (0.2, 0.5, 0.9) over a diffuse base: the glTF mapping puts max ks into
    specularFactor (before: the file's error was the mapping's); glTF's own parameters fitted
    through its reference BRDF do better, and never worse."""
    lobe = {"kd": [0.3, 0.2, 0.1], "ks": [0.2, 0.5, 0.9], "m": 0.15, "F0": [0.04] * 3}
    model = "walter2007:ggx_schlick"
    m = grazing_measurement("coloured_coat")
    wi, wo = m.directions()
    m.values = resolve_model(model).eval(lobe, wi, wo)
    path = tmp_path / "c.sqlite"
    with Store(path) as store:
        store.ingest(m)
        store.save_fit("coloured_coat", record(model, lobe, 0.0), {"trace": np.zeros((1, 3))})
    with Store(path, read_only=True) as store:
        mat, _ = export_material(store, "coloured_coat", "gltf", tmp_path / "c.gltf", force=True)
    (note,) = [a for a in mat.approximations if "fitted to the measurement" in a]
    mapped = float(note.split("error ")[1].split(" as mapped")[0])
    assert mat.error < 0.8 * mapped, note


def test_pbrt_file_gives_its_stated_error(grazing_store: Path, tmp_path: Path) -> None:
    """The pbrt-v4 statements parsed back (mix amount, diffuse reflectance, conductor) and evaluated
    with pbrt-v4's height-correlated masking give the error the file states."""
    from brdfdb.export import Lobe
    from tests.export.pbrt_reader import parse_named_materials

    with Store(grazing_store, read_only=True) as store:
        # GGX cannot be the Beckmann lobe exactly: 3 % of the RMS above a perfect fit fails the gate
        mat, (path,) = export_material(store, "grazing_paint", "pbrt", tmp_path / "g.pbrt", model=MODEL,
                                       force=True)
        samples = Samples(store.load("grazing_paint"))
    mats = parse_named_materials(path.read_text())
    spec, a = mats["grazing_paint.specular"], mats["grazing_paint"]["amount"][0]
    kd = (1 - a) * np.asarray(mats["grazing_paint.diffuse"]["reflectance"])
    back = Lobe(kd=tuple(kd), ks=(a,) * 3, alpha=spec["roughness"][0], distribution="ggx",
                fresnel="conductor", eta=tuple(spec["eta"]), k=tuple(spec["k"]), masking="height_correlated")
    assert samples.error_of(back.eval) == pytest.approx(mat.error, rel=1e-9)
    assert f"exported {mat.error:.6g}" in path.read_text()

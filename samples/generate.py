"""Generate the bundled sample measurements from documented ground-truth parameters.

Each file is rendered from a model of the registry at goniometer-like angles, with
measurement-like noise (2% multiplicative plus an additive floor of 0.002 sr^-1; a value that
comes out negative, as real instruments report them near their noise floor, is masked), and the
ground truth is written beside the files in ``ground_truth.json``. The random generator is
seeded, so the files are the same on every machine.

    python samples/generate.py              # (re)write every sample
    python samples/generate.py --if-missing # only what is not there yet (make demo)
"""

from __future__ import annotations

import argparse
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brdfdb.geometry import angles_to_directions, directions_to_angles
from brdfdb.grids import merl_directions, merl_solid_angle_weights
from brdfdb.measurement import Channels, Measurement, SourceInfo, mask_invalid
from brdfdb.models import get_model

HERE = Path(__file__).resolve().parent
SEED = 1998
REL_NOISE = 0.02
ABS_NOISE = 0.002
WAVELENGTHS = tuple(float(w) for w in range(400, 701, 10))


@dataclass(frozen=True)
class Sample:
    file: str
    fmt: str
    model: str
    params: dict
    channels: Channels
    description: str


def _smooth_spectrum(peak_nm: float, width_nm: float, low: float, high: float) -> list[float]:
    """A smooth reflectance spectrum: a Gaussian bump of albedo over a floor."""
    wl = np.array(WAVELENGTHS)
    return list(low + (high - low) * np.exp(-0.5 * ((wl - peak_nm) / width_nm) ** 2))


SAMPLES = (
    Sample("matte_clay.astm", "astm", "lambert1760", {"kd": [0.42, 0.27, 0.18]}, Channels.rgb(),
           "Matte clay tile (synthetic, Lambertian)"),
    Sample("blue_plastic.astm", "astm", "blinn1977:normalized",
           {"kd": _smooth_spectrum(460, 40, 0.05, 0.55), "ks": [0.04] * len(WAVELENGTHS), "n": 180.0},
           Channels.spectral(WAVELENGTHS), "Blue plastic (synthetic, spectral, Blinn-Phong)"),
    # ks 1/4: the published Cook-Torrance D integrates to pi, so its specular term is 4 times the
    # energy-normalised (Walter 2007) one; 1/4 makes the lacquer's coat physically plausible
    Sample("red_lacquer.csv", "csv", "cook_torrance1982:beckmann_schlick",
           {"kd": [0.35, 0.04, 0.03], "ks": [0.25, 0.25, 0.25], "m": 0.12, "F0": [0.04, 0.04, 0.04]},
           Channels.rgb(), "Red lacquer (synthetic, Cook-Torrance, Beckmann D, Schlick F)"),
    # gold's complex index at about 650, 550 and 450 nm (Johnson & Christy 1972)
    Sample("rough_gold.binary", "merl", "walter2007:ggx_conductor",
           {"kd": [0.0, 0.0, 0.0], "ks": [1.0, 1.0, 1.0], "m": 0.25,
            "eta": [0.166, 0.43, 1.38], "kappa": [3.15, 2.46, 1.87]},
           Channels.rgb(), "Rough gold (synthetic, GGX conductor, MERL grid)"),
    Sample("satin_paint.bsdf", "rgl", "walter2007:beckmann_schlick",
           {"kd": [0.30, 0.45, 0.20], "ks": [1.0, 1.0, 1.0], "m": 0.3, "F0": [0.04, 0.04, 0.04]},
           Channels.rgb(), "Green satin paint (synthetic, Beckmann microfacet, RGL tensor file)"),
)

#: Incidence angles of the RGL sample, like the database's (which are denser near grazing).
RGL_THETA_I_DEG = (0.0, 20.0, 35.0, 50.0, 62.0, 72.0, 80.0, 86.0)


def goniometer_angles() -> np.ndarray:
    """In-plane and out-of-plane samples like a four-axis gonioreflectometer's (radians)."""
    theta_i = np.radians(np.arange(10, 81, 10))
    theta_o = np.radians(np.arange(0, 81, 5))
    phi_o = np.radians(np.arange(0, 181, 15))
    ti, to, po = np.meshgrid(theta_i, theta_o, phi_o, indexing="ij")
    ti, to, po = ti.ravel(), to.ravel(), po.ravel()
    keep = ~((to == 0) & (po > 0))  # theta_o = 0 is one direction whatever phi_o says
    return np.column_stack([ti[keep], np.zeros(keep.sum()), to[keep], po[keep]])


def model_params(model_key: str, given: dict) -> dict:
    """The model's defaults overridden by the sample's ground truth (only names it knows)."""
    model = get_model(model_key)
    params = {p.name: p.default for p in model.params}
    params.update({k: v for k, v in given.items() if k in params})
    return params


def render_rgl(sample: Sample, rng: np.random.Generator) -> tuple[bytes, dict]:
    """An RGL tensor file tabulating the model with noise; what the reader reads back is the sample."""
    from brdfdb.io import rgl

    model = get_model(sample.model)
    params = model_params(sample.model, sample.params)

    def noisy(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
        clean = model.eval(params, wi, wo)
        return np.maximum(clean * (1 + REL_NOISE * rng.standard_normal(clean.shape)), 0.0)

    data = rgl.tabulate(noisy, RGL_THETA_I_DEG, sample.description)
    truth = {"model": model.key, "params": params, "noise": {"relative": REL_NOISE},
             "description": sample.description, "format": sample.fmt,
             "samples": rgl.read(data, sample.file).n_samples, "channels": sample.channels.describe()}
    return data, truth


def render(sample: Sample, rng: np.random.Generator) -> tuple[Measurement, dict]:
    model = get_model(sample.model)
    params = model_params(sample.model, sample.params)
    if sample.fmt == "merl":
        wi, wo = merl_directions()
        angles, grid, weights = directions_to_angles(wi, wo), "merl", merl_solid_angle_weights()
    else:
        angles, grid, weights = goniometer_angles(), "scattered", None
        wi, wo = angles_to_directions(angles)
    clean = model.eval(params, wi, wo)
    noise = REL_NOISE * rng.standard_normal(clean.shape)
    noisy = clean * (1 + noise) + ABS_NOISE * rng.standard_normal(clean.shape)
    values, valid = mask_invalid(noisy)
    source = SourceInfo(file_name=sample.file, format=sample.fmt)
    meta = {"SAMPLE_NAME": sample.description, "brdfdb.ground_truth_model": model.key}
    m = Measurement(name=Path(sample.file).stem, angles=angles, values=values, valid=valid,
                    channels=sample.channels, source=source, metadata=meta, description=sample.description,
                    grid=grid, weights=weights)
    noise_spec = {"relative": REL_NOISE, "absolute_sr^-1": ABS_NOISE}
    truth = {"model": model.key, "params": params, "noise": noise_spec,
             "description": sample.description, "format": sample.fmt, "samples": m.n_samples,
             "channels": sample.channels.describe()}
    return m, truth


def write(sample: Sample, m: Measurement) -> bytes:
    if sample.fmt == "astm":
        from brdfdb.io import astm

        return astm.write(m)
    if sample.fmt == "csv":
        from brdfdb.io import gonio_csv

        return gonio_csv.write(m, degrees=True)
    from brdfdb.io import merl

    return merl.write(m)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--if-missing", action="store_true", help="keep files that exist already")
    parser.add_argument("-o", "--out", type=Path, default=HERE, help="output folder")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    truth_path = args.out / "ground_truth.json"
    truths = json.loads(truth_path.read_text()) if truth_path.exists() else {}
    truths = {k: v for k, v in truths.items() if any(k == s.file for s in SAMPLES)}
    for index, sample in enumerate(SAMPLES):
        path = args.out / sample.file
        if args.if_missing and path.exists() and sample.file in truths:
            continue
        rng = np.random.default_rng([SEED, index])
        if sample.fmt == "rgl":
            data, truth = render_rgl(sample, rng)
        else:
            m, truth = render(sample, rng)
            data = write(sample, m)
        path.write_bytes(data)
        truth["sha256"] = hashlib.sha256(data).hexdigest()
        truths[sample.file] = truth
        print(f"wrote {path.relative_to(Path.cwd()) if path.is_relative_to(Path.cwd()) else path} "
              f"({truth['samples']:,} samples, {sample.channels.describe()}, ground truth {truth['model']})")
    truth_path.write_text(json.dumps(truths, indent=2, default=float) + "\n")


if __name__ == "__main__":
    main()

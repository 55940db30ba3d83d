#!/usr/bin/env python3
"""Regenerate tintlab's colour data (data/color/*.json) and the colour crate's test fixtures
(crates/color/tests/fixtures/*.json) from the colour-science package.

    pip install colour-science==0.4.7 numpy
    python3 data/color/make_data.py

Everything is sampled on the CIE 015:2018 abridged grid, 380-780 nm every 5 nm (81 samples).
The arrays are the published tables as colour-science carries them (CIE 015:2018 / CIE S 014),
taken at the grid wavelengths without interpolation, except where stated.

The reflectance basis (basis_rawtoaces190.json) is the mean and the principal components
of the RAW to ACES v1 training reflectances (190 patches, Dyer et al. 2017), fluorescent
patches (any value > 1) excluded. The Rust trainer `ReflectanceBasis::train` computes the same
basis; a test compares the two.
"""
import json
import os
import warnings

import numpy as np
import colour
from colour.characterisation import read_training_data_rawtoaces_v1

warnings.filterwarnings("ignore")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
FIXTURES = os.path.join(ROOT, "crates", "color", "tests", "fixtures")
SHAPE = colour.SpectralShape(380, 780, 5)
WL = np.arange(380, 781, 5)
N_COMPONENTS = 10
COLOUR_VERSION = colour.__version__


def on_grid(sd):
    """Values of a spectral distribution at the grid wavelengths (exact table entries)."""
    values = np.array([sd[w] for w in WL], dtype=float)
    return values


def rounded(values, digits):
    return [float(round(float(v), digits)) for v in values]


def dump(path, obj):
    with open(path, "w") as f:
        json.dump(obj, f, separators=(",", ":"))
        f.write("\n")
    print("wrote", os.path.relpath(path, ROOT), os.path.getsize(path), "bytes")


def cmfs():
    out = {
        "version": 1,
        "start_nm": 380, "step_nm": 5, "count": 81,
        "source": "CIE 015:2018 Colorimetry, 4th ed. (doi:10.25039/TR.015.2018), Tables 1-2 "
                  "(CIE 1931 2-degree and CIE 1964 10-degree standard observers, 1 nm tables "
                  "sampled at 5 nm), as carried by colour-science " + COLOUR_VERSION +
                  " (colour.MSDS_CMFS).",
        "observers": {},
    }
    for key, name in [("cie1931_2deg", "CIE 1931 2 Degree Standard Observer"),
                      ("cie1964_10deg", "CIE 1964 10 Degree Standard Observer")]:
        m = colour.MSDS_CMFS[name]
        vals = np.array([m[w] for w in WL])
        out["observers"][key] = {"name": name, "x": list(map(float, vals[:, 0])),
                                 "y": list(map(float, vals[:, 1])), "z": list(map(float, vals[:, 2]))}
    dump(os.path.join(HERE, "cie_cmfs.json"), out)


def illuminants():
    out = {
        "version": 1,
        "start_nm": 380, "step_nm": 5, "count": 81,
        "source": "CIE 015:2018 Table 5 / CIE S 014-2 (D65), CIE 015:2018 (D50, computed from the "
                  "daylight basis functions), CIE S 014-2 (A): relative spectral power, as carried "
                  "by colour-science " + COLOUR_VERSION + " (colour.SDS_ILLUMINANTS).",
        "illuminants": {},
    }
    for key in ["D65", "D50", "A"]:
        out["illuminants"][key] = list(map(float, on_grid(colour.SDS_ILLUMINANTS[key])))
    dump(os.path.join(HERE, "illuminants.json"), out)


def reflectances():
    t = read_training_data_rawtoaces_v1()
    labels = list(t.labels)
    vals = np.array([[t[w][i] for w in WL] for i in range(len(labels))])
    keep = vals.max(axis=1) <= 1.0
    spectra = {labels[i]: rounded(np.clip(vals[i], 0.0, None), 5) for i in range(len(labels)) if keep[i]}
    dump(os.path.join(HERE, "reflectance_rawtoaces190.json"), {
        "version": 1,
        "start_nm": 380, "step_nm": 5, "count": 81,
        "units": "reflectance factor (0-1)",
        "source": "RAW to ACES v1 training data, 190 reflectance patches (Dyer, Forsythe, Irons, "
                  "Mansencal & Zhu 2017, RAW to ACES v1.0, Academy of Motion Picture Arts and "
                  "Sciences), as carried by colour-science " + COLOUR_VERSION +
                  " (colour.characterisation.read_training_data_rawtoaces_v1). The %d fluorescent "
                  "patches with a value above 1 are left out; values rounded to 5 decimals."
                  % int((~keep).sum()),
        "spectra": spectra,
    })
    return np.array(list(spectra.values()))


def basis(spectra):
    mean = spectra.mean(axis=0)
    u, s, vt = np.linalg.svd(spectra - mean, full_matrices=False)
    variances = s ** 2 / (len(spectra) - 1)
    comps = vt[:N_COMPONENTS]
    # Sign convention (also in the Rust trainer): each component's largest-magnitude entry is positive.
    for c in comps:
        if c[np.argmax(np.abs(c))] < 0:
            c *= -1
    dump(os.path.join(HERE, "basis_rawtoaces190.json"), {
        "version": 1,
        "start_nm": 380, "step_nm": 5, "count": 81,
        "name": "rawtoaces190",
        "source": "Principal components of the %d non-fluorescent RAW to ACES v1 training "
                  "reflectances (data/color/reflectance_rawtoaces190.json), computed by "
                  "data/color/make_data.py (numpy SVD of the mean-centred spectra)." % len(spectra),
        "mean": rounded(mean, 8),
        "components": [rounded(c, 8) for c in comps],
        "variances": [float(v) for v in variances[:N_COMPONENTS]],
        "explained_variance_fraction": float(variances[:N_COMPONENTS].sum() / variances.sum()),
    })


def colorchecker_reference():
    """Lab / XYZ / sRGB of ColorChecker patches computed by colour-science (a second,
    independent implementation) with the same method: plain summation on the 5 nm grid."""
    sds = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
    # sRGB's matrix derived from its primaries and white (not the 4-decimal print of
    # IEC 61966-2-1, which maps D65 white to 1.0001): tintlab uses the derived matrix.
    global SRGB_DERIVED
    SRGB_DERIVED = colour.RGB_COLOURSPACES["sRGB"].copy()
    SRGB_DERIVED.use_derived_transformation_matrices(True)
    cases = [("D50", "cie1931_2deg", "CIE 1931 2 Degree Standard Observer", None),
             ("D65", "cie1964_10deg", "CIE 1964 10 Degree Standard Observer", None),
             ("A", "cie1931_2deg", "CIE 1931 2 Degree Standard Observer", None),
             ("blackbody:4700", "cie1931_2deg", "CIE 1931 2 Degree Standard Observer", 4700.0)]
    out = {"version": 1, "start_nm": 380, "step_nm": 5,
           "source": "Spectra: ColorChecker measured by Ohta (1997), identical to ISO 17321-1 "
                     "(colour.SDS_COLOURCHECKERS['ColorChecker N Ohta']). Reference values: "
                     "colour-science " + COLOUR_VERSION + " sd_to_XYZ(method='Integration') on the "
                     "380-780/5 nm grid, XYZ_to_Lab with the illuminant's computed white, "
                     "XYZ_to_RGB(sRGB with matrices derived from its primaries, Bradford adaptation from that "
                     "white to sRGB's D65, IEC 61966-2-1 encoding).",
           "spectra": {n: list(map(float, on_grid(sd))) for n, sd in sds.items()},
           "cases": []}
    for ill, obs_key, obs_name, kelvin in cases:
        cm = colour.MSDS_CMFS[obs_name].copy().align(SHAPE)
        if kelvin is None:
            illum = colour.SDS_ILLUMINANTS[ill].copy().align(SHAPE)
        else:
            illum = colour.sd_blackbody(kelvin, SHAPE)
        white = colour.sd_to_XYZ(colour.sd_ones(SHAPE), cm, illum, method="Integration")
        w_xy = colour.XYZ_to_xy(white)
        rows = {}
        for n, sd in sds.items():
            xyz = colour.sd_to_XYZ(sd.copy().align(SHAPE), cm, illum, method="Integration")
            lab = colour.XYZ_to_Lab(xyz / 100, w_xy)
            rgb = colour.XYZ_to_RGB(xyz / 100, SRGB_DERIVED, illuminant=w_xy,
                                    chromatic_adaptation_transform="Bradford", apply_cctf_encoding=True)
            rows[n] = {"xyz": list(map(float, xyz)), "lab": list(map(float, lab)), "srgb": list(map(float, rgb))}
        out["cases"].append({"illuminant": ill, "observer": obs_key,
                             "white_xyz": list(map(float, white)), "patches": rows})
    dump(os.path.join(FIXTURES, "colorchecker_ohta_reference.json"), out)


def babelcolor():
    """BabelColor's average ColorChecker spectra (10 nm, 380-730) with BabelColor's published
    L*a*b* (D50, 2 degree). colour-science stores the published values as xyY; converting back
    with the same D50 white returns the published Lab."""
    cc = colour.CCS_COLOURCHECKERS["BabelColor Average"]
    sds = colour.SDS_COLOURCHECKERS["BabelColor Average"]
    patches = {}
    for n, xyY in cc.data.items():
        lab = colour.XYZ_to_Lab(colour.xyY_to_XYZ(xyY), cc.illuminant)
        sd = sds[n]
        patches[n] = {"lab_d50_2deg": rounded(lab, 2),
                      "reflectance": list(map(float, [sd[w] for w in np.arange(380, 731, 10)]))}
    dump(os.path.join(FIXTURES, "babelcolor_average.json"), {
        "version": 1, "start_nm": 380, "step_nm": 10,
        "source": "BabelColor (D. Pascale), ColorChecker RGB and spectra (2012): average of 30 "
                  "ColorChecker Classic charts, spectra 380-730 nm / 10 nm and L*a*b* D50 2-degree "
                  "as published (rounded to 0.01), via colour-science " + COLOUR_VERSION + ".",
        "patches": patches})


def check_sharma():
    """The Sharma pairs fixture is transcribed from the paper; confirm colour-science agrees."""
    with open(os.path.join(FIXTURES, "sharma2005_ciede2000.json")) as f:
        data = json.load(f)
    worst = 0.0
    for p in data["pairs"]:
        de = colour.delta_E(np.array(p["lab1"]), np.array(p["lab2"]), method="CIE 2000")
        worst = max(worst, abs(de - p["delta_e00"]))
    print("Sharma fixture: %d pairs, colour-science max |dE - published| = %.2e"
          % (len(data["pairs"]), worst))
    assert worst < 5e-5


if __name__ == "__main__":
    os.makedirs(FIXTURES, exist_ok=True)
    cmfs()
    illuminants()
    basis(reflectances())
    colorchecker_reference()
    babelcolor()
    check_sharma()

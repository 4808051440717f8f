"""Referee for argus's Tsai camera model: recomputes PETS 2009 world->image projections with numpy.

An independent implementation of the equations of Tsai's model in Reg Willson's formulation, written from the
equations and not from argus's code (R. Y. Tsai, IEEE J. Robotics and Automation 3(4), 1987):

  1. world -> camera:  x_c = R x_w + T, with R = Rz(rz) @ Ry(ry) @ Rx(rx) built from matrix products
  2. perspective:      Xu = f xc / zc,  Yu = f yc / zc                      (sensor plane, mm)
  3. radial distortion: Xu = Xd (1 + kappa1 rd^2); here solved for rd as the smallest positive real root of
                        kappa1 rd^3 + rd - ru = 0 with numpy.roots (companion-matrix eigenvalues, where argus
                        uses Cardan's formula)
  4. frame buffer:     Xf = sx Xd / dpx + Cx,  Yf = Yd / dpy + Cy           (pixels)

It reads the calibration XML files itself (PETS world units are millimetres) and the world points and pixels
that argus's integration test `geometry::tsai_projections_for_the_numpy_referee` wrote to
target/tmp/argus-outputs/tsai-projections.json (world points in metres), and compares every pixel.

Usage: tsai_referee.py [PROJECTIONS.json] [--tolerance-px 1e-6]   |   tsai_referee.py --self-test
Prints one line per view, then `tsai-referee: N passed, M failed` (views); exits non-zero on any failure.
When the JSON file is missing it fails, unless the data folder ($ARGUS_DATA or ../shared/data) is missing too,
in which case the tests skipped and so does the referee (exit 0).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_JSON = ROOT / "target" / "tmp" / "argus-outputs" / "tsai-projections.json"


def data_dir() -> Path:
    env = os.environ.get("ARGUS_DATA")
    return Path(env) if env else ROOT.parent / "shared" / "data"


def read_calibration(path: Path) -> dict[str, float]:
    """All attributes of Geometry, Intrinsic and Extrinsic as floats (world lengths stay in millimetres)."""
    camera = ET.parse(path).getroot()
    values: dict[str, float] = {}
    for part in ("Geometry", "Intrinsic", "Extrinsic"):
        element = camera.find(part)
        if element is None:
            raise ValueError(f"{path}: no <{part}> element")
        for key, text in element.attrib.items():
            values[key] = float(text)
    return values


def rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    """Step 1's rotation, R = Rz @ Ry @ Rx (elementary rotations about the camera axes)."""
    cx, sx_, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    r_x = np.array([[1, 0, 0], [0, cx, -sx_], [0, sx_, cx]])
    r_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    r_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return r_z @ r_y @ r_x


def distorted_radius(kappa1: float, ru: float) -> float | None:
    """Step 3 inverted: the smallest positive real root of kappa1 rd^3 + rd - ru = 0 (None if there is none)."""
    if ru == 0.0 or kappa1 == 0.0:
        return ru
    roots = np.roots([kappa1, 0.0, 1.0, -ru])
    real = sorted(r.real for r in roots if abs(r.imag) <= 1e-9 * max(1.0, abs(r.real)) and r.real > 0)
    return real[0] if real else None


def project(c: dict[str, float], world_mm: np.ndarray) -> np.ndarray | None:
    """Steps 1-4 for one world point in millimetres; None behind the camera or beyond barrel distortion."""
    r = rotation(c["rx"], c["ry"], c["rz"])
    xc, yc, zc = r @ world_mm + np.array([c["tx"], c["ty"], c["tz"]])
    if zc <= 0:
        return None
    xu, yu = c["focal"] * xc / zc, c["focal"] * yc / zc
    ru = float(np.hypot(xu, yu))
    rd = distorted_radius(c["kappa1"], ru)
    if rd is None:
        return None
    scale = rd / ru if ru > 0 else 1.0
    xd, yd = xu * scale, yu * scale
    return np.array([c["sx"] * xd / c["dpx"] + c["cx"], yd / c["dpy"] + c["cy"]])


def check(projections: dict, tolerance_px: float, say=print) -> tuple[int, int]:
    """Compares every view's points; `say` prints each line (the self-test labels its deliberate failures)."""
    passed = failed = 0
    for view in projections["views"]:
        name = view["camera"]
        path = data_dir() / "pets2009" / "calibration" / f"{name}.xml"
        if not path.exists():
            path = Path(view["calibration_file"])
        c = read_calibration(path)
        worst, bad = 0.0, []
        for point in view["points"]:
            world_mm = np.array(point["world_m"], dtype=float) * 1000.0
            ours = project(c, world_mm)
            if ours is None:
                bad.append(f"{point['world_m']}: no pixel here, argus gives {point['pixel']}")
                continue
            diff = float(np.hypot(*(ours - np.array(point["pixel"]))))
            worst = max(worst, diff)
            if not diff <= tolerance_px:
                bad.append(f"{point['world_m']}: numpy {ours.tolist()}, argus {point['pixel']} ({diff:.3e} px)")
        if bad:
            failed += 1
            say(f"FAIL {name}: {len(bad)} of {len(view['points'])} points off by more than {tolerance_px} px")
            for line in bad[:5]:
                say(f"    {line}")
        else:
            passed += 1
            say(f"ok   {name}: {len(view['points'])} points, max difference {worst:.2e} px")
    return passed, failed


def self_test() -> int:
    """The referee catches a wrong pixel, and agrees with the pinhole formula when kappa1 = 0."""
    c = {"rx": 0.0, "ry": 0.0, "rz": 0.0, "tx": 0.0, "ty": 0.0, "tz": 10000.0, "focal": 5.0, "kappa1": 0.0,
         "sx": 1.0, "dpx": 0.005, "dpy": 0.005, "cx": 320.0, "cy": 240.0}
    pixel = project(c, np.array([1000.0, 500.0, 0.0]))
    assert pixel is not None and np.allclose(pixel, [320 + 5 * 1000 / 10000 / 0.005, 240 + 5 * 500 / 10000 / 0.005])
    c["kappa1"] = 5e-3
    ru = 2.0
    rd = distorted_radius(c["kappa1"], ru)
    assert rd is not None and abs(rd * (1 + c["kappa1"] * rd * rd) - ru) < 1e-12
    assert distorted_radius(-5e-3, 10.0) is None  # beyond the edge of barrel distortion
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp, "View_999.xml")
        xml.write_text(
            '<Camera name="View_999"><Geometry width="640" height="480" ncx="1" nfx="1" dx="1" dy="1" dpx="0.005" '
            'dpy="0.005"/><Intrinsic focal="5" kappa1="5e-3" cx="320" cy="240" sx="1"/>'
            '<Extrinsic tx="0" ty="0" tz="10000" rx="0" ry="0" rz="0"/></Camera>'
        )
        good = project(read_calibration(xml), np.array([1000.0, 500.0, 0.0]))
        assert good is not None
        for shift, expected in ((0.0, (1, 0)), (1e-5, (0, 1))):
            doc = {"views": [{"camera": "View_999", "calibration_file": str(xml),
                              "points": [{"world_m": [1.0, 0.5, 0.0], "pixel": (good + shift).tolist()}]}]}
            label = f"expected (a pixel moved {shift} px on purpose): " if shift else ""
            got = check(doc, 1e-6, lambda line: print(label + line))  # noqa: B023 (called within the loop)
            assert got == expected, (shift, got)
    print("tsai-referee: self-test passed")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("projections", nargs="?", type=Path, default=DEFAULT_JSON)
    parser.add_argument("--tolerance-px", type=float, default=1e-6)
    parser.add_argument("--self-test", action="store_true")
    args = parser.parse_args()
    if args.self_test:
        return self_test()
    if not args.projections.exists():
        if not (data_dir() / "pets2009" / "calibration").exists():
            print(f"tsai-referee: skipped: {data_dir() / 'pets2009/calibration'} not found (the tests skipped too)")
            return 0
        print(f"tsai-referee: {args.projections} not found (run `cargo test` first)")
        print("tsai-referee: 0 passed, 1 failed")
        return 1
    projections = json.loads(args.projections.read_text())
    passed, failed = check(projections, args.tolerance_px)
    print(f"tsai-referee: {passed} passed, {failed} failed")
    return 0 if failed == 0 and passed > 0 else 1


if __name__ == "__main__":
    sys.exit(main())

"""Calibrate a pinhole or fisheye camera from checkerboard images and write a genie-camera file.

Give image files and/or folders of images (png, jpg, jpeg, bmp, tif, tiff). The board size counts
INNER corners (a board of 10×7 squares has 9×6). The output file (.yaml/.yml/.json) records the
intrinsics and the RMS reprojection error; add --height-m/--pitch-deg to store the camera mount.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

HELP = "calibrate a pinhole or fisheye camera from checkerboard images"
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def _board(text: str) -> tuple[int, int]:
    parts = text.lower().replace("×", "x").split("x")
    try:
        cols, rows = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"board must be COLSxROWS inner corners, e.g. 9x6, got {text!r}") from None
    if cols < 2 or rows < 2:
        raise argparse.ArgumentTypeError(f"board needs at least 2x2 inner corners, got {text!r}")
    return cols, rows


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def _out_path(text: str) -> Path:
    path = Path(text)
    if path.suffix.lower() not in (".yaml", ".yml", ".json"):
        raise argparse.ArgumentTypeError(f"output must end in .yaml, .yml or .json, got {text!r}")
    return path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", choices=("pinhole", "fisheye"), required=True, help="camera model to fit")
    parser.add_argument("--board", type=_board, required=True, metavar="COLSxROWS", help="inner corners, e.g. 9x6")
    parser.add_argument("--square-mm", type=_positive, required=True, metavar="MM", help="checker square side in mm")
    parser.add_argument("--out", type=_out_path, required=True, metavar="FILE", help="calibration file (.yaml/.json)")
    parser.add_argument("--height-m", type=_positive, default=None, help="store a mount: camera height (m)")
    parser.add_argument("--pitch-deg", type=float, default=0.0, help="mount pitch, > 0 = tilted down (with --height-m)")
    parser.add_argument("--notes", default=None, help="free text stored in the file")
    parser.add_argument("images", nargs="+", metavar="IMAGE_OR_DIR", help="checkerboard images or folders")


def _collect(paths: list[str]) -> tuple[list[Path], list[str]]:
    """Expand folders; return the image files and the problems with the arguments."""
    files: list[Path] = []
    problems: list[str] = []
    for text in paths:
        path = Path(text)
        if path.is_dir():
            found = sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
            if not found:
                problems.append(f"folder '{path}' holds no images ({', '.join(IMAGE_SUFFIXES)})")
            files.extend(found)
        elif path.is_file():
            files.append(path)
        else:
            problems.append(f"'{path}' does not exist")
    return files, problems


def run(args: argparse.Namespace) -> int:
    import cv2

    from genie.geometry.calibration import CheckerboardCalibrationError, calibrate_checkerboard
    from genie.geometry.camera import FisheyeCamera, PinholeCamera
    from genie.geometry.mount import CameraMount

    files, problems = _collect(args.images)
    if args.height_m is None and args.pitch_deg != 0.0:
        problems.append("--pitch-deg describes the mount and needs --height-m")
    if not math.isfinite(args.pitch_deg):
        problems.append(f"--pitch-deg must be finite, got {args.pitch_deg}")
    if problems:
        for p in problems:
            print(f"genie calibrate: error: {p}", file=sys.stderr)
        return 2
    images = []
    names = []
    for f in files:
        img = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        if img is None:
            print(f"genie calibrate: warning: cannot read '{f}' as an image; skipped", file=sys.stderr)
            continue
        images.append(img)
        names.append(f)
    if not images:
        print("genie calibrate: error: none of the given files could be read as images", file=sys.stderr)
        return 2

    try:
        result = calibrate_checkerboard(images, args.board, args.square_mm / 1000.0, args.model)
    except (ValueError, CheckerboardCalibrationError) as exc:
        print(f"genie calibrate: error: {exc}", file=sys.stderr)
        return 1

    cam = result.camera
    if args.height_m is not None:
        cam.mount = CameraMount(height_m=args.height_m, pitch_rad=math.radians(args.pitch_deg))
    if args.notes:
        cam.notes = f"{args.notes} ({cam.notes})" if cam.notes else args.notes
    try:
        cam.save(args.out)
    except OSError as exc:
        print(f"genie calibrate: error: cannot write '{args.out}': {exc}", file=sys.stderr)
        return 1

    print(f"model            {args.model} ({cam.width}x{cam.height})")
    print(f"views used       {result.used_images} of {len(images)}")
    for i in result.rejected:
        print(f"  board not found: {names[i]}")
    print(f"RMS reprojection {result.rms_px:.4f} px")
    print(f"worst view       {max(result.per_image_rms_px):.4f} px")
    assert isinstance(cam, PinholeCamera | FisheyeCamera)
    print(f"fx, fy           {cam.fx:.3f}, {cam.fy:.3f}")
    print(f"cx, cy           {cam.cx:.3f}, {cam.cy:.3f}")
    if isinstance(cam, PinholeCamera):
        label, coeffs = "k1 k2 p1 p2 k3", cam.dist
    else:
        label, coeffs = "k1 k2 k3 k4", cam.k
    print(f"{label:<16} {' '.join(f'{c:.6g}' for c in coeffs)}")
    print(f"wrote            {args.out}")
    return 0

"""Re-create ``examples/images/`` (the gallery pictures of ``examples/README.md``).

Runs every example listed in :data:`GALLERY` headless into a temporary folder, takes the one
PNG named there and writes a downsized copy to ``examples/images/<example>.png`` (at most
:data:`MAX_BYTES`; the picture is scaled to at most :data:`MAX_WIDTH_PX` wide, reduced to a
256-colour palette and shrunk further until it fits).

Usage::

    python scripts/refresh_gallery.py                 # full horizons (minutes; walking is slow)
    python scripts/refresh_gallery.py --quick         # every example with --quick
    python scripts/refresh_gallery.py --only human_walking paper_fall_reproduction
    python scripts/refresh_gallery.py --keep out/gallery   # keep the examples' outputs there

Exit code 0 when every picture was written, 1 when an example failed or did not write its PNG
(the other pictures are still refreshed), 2 on a bad command line.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
IMAGES = EXAMPLES / "images"

#: Largest gallery picture [bytes] (keeps the repository small).
MAX_BYTES = 120_000
#: Widest gallery picture [px] before any further shrinking.
MAX_WIDTH_PX = 900


class GalleryEntry(NamedTuple):
    """How one example makes its gallery picture.

    Attributes:
        picture: File name of the PNG (in the example's ``--out`` folder) shown in the gallery.
        full_args: Extra arguments of the full run (``--quick`` replaces them with ``--quick``).
    """

    picture: str
    full_args: tuple[str, ...] = ()


#: example file stem -> its gallery picture (one representative PNG per example).
GALLERY: dict[str, GalleryEntry] = {
    "slip_walking": GalleryEntry("slip_grf.png"),
    "slip_stability_map": GalleryEntry("slip_stability_map.png"),
    "aslip_walking": GalleryEntry("aslip_fig4B_hip_torques.png"),
    "aslip_hopping": GalleryEntry("aslip_hopping.png"),
    "human_model_table": GalleryEntry("human_model_table.png"),
    "human_standing": GalleryEntry("stand_grf.png"),
    "human_single_stance_tracking": GalleryEntry("tracking.png"),
    "human_double_stance_tracking": GalleryEntry("tracking.png"),
    "swing_collocation": GalleryEntry("swing_stick.png"),
    "human_walking": GalleryEntry("grf.png"),
    "paper_fall_reproduction": GalleryEntry("torso_tracking.png"),
}


class Refreshed(NamedTuple):
    """Outcome of one example's refresh.

    Attributes:
        name: Example file stem.
        ok: The picture was written.
        seconds: Wall time of the example run [s].
        size_bytes: Size of the written picture [bytes] (0 when not written).
        message: Why it failed ("" when ok).
    """

    name: str
    ok: bool
    seconds: float
    size_bytes: int
    message: str


def shrink_png(
    src: Path, dst: Path, max_bytes: int = MAX_BYTES, max_width: int = MAX_WIDTH_PX
) -> int:
    """Write a downsized, palette-reduced copy of a PNG; returns its size [bytes].

    Args:
        src: Picture to copy.
        dst: Destination (written atomically: temporary file + rename).
        max_bytes: Largest allowed size [bytes].
        max_width: Largest width [px] before size-driven shrinking.

    Raises:
        ValueError: The picture does not fit in ``max_bytes`` even at 200 px wide.
    """
    from PIL import Image

    with Image.open(src) as im:
        rgb = im.convert("RGB")  # matplotlib saves RGBA on white; the gallery needs no alpha
    width = min(max_width, rgb.width)
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_suffix(".tmp.png")
    while width >= 200:
        height = round(rgb.height * width / rgb.width)
        small = rgb.resize((width, height), Image.Resampling.LANCZOS)
        small.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(tmp, optimize=True)
        size = tmp.stat().st_size
        if size <= max_bytes:
            tmp.replace(dst)
            return size
        width = int(width * 0.85)
    tmp.unlink(missing_ok=True)
    raise ValueError(f"{src} does not fit in {max_bytes} bytes even at 200 px wide")


def refresh_one(name: str, work: Path, quick: bool) -> Refreshed:
    """Run one example into ``work/<name>`` and copy its picture into the gallery."""
    entry = GALLERY[name]
    out = work / name
    cmd = [sys.executable, str(EXAMPLES / f"{name}.py"), "--out", str(out)]
    cmd += ["--quick"] if quick else list(entry.full_args)
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if r.returncode != 0:
        tail = (r.stderr or r.stdout).strip().splitlines()[-1:] or [""]
        return Refreshed(name, False, seconds, 0, f"exit {r.returncode}: {tail[0]}")
    src = out / entry.picture
    if not src.is_file():
        return Refreshed(name, False, seconds, 0, f"did not write {entry.picture}")
    try:
        size = shrink_png(src, IMAGES / f"{name}.png")
    except ValueError as exc:
        return Refreshed(name, False, seconds, 0, str(exc))
    return Refreshed(name, True, seconds, size, "")


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="run every example with --quick")
    ap.add_argument("--only", nargs="+", metavar="NAME", choices=sorted(GALLERY), default=None,
                    help="refresh only these examples (file stems)")
    ap.add_argument("--keep", metavar="DIR", default=None,
                    help="write the examples' outputs here (default: a temporary folder)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    missing = sorted(p.stem for p in EXAMPLES.glob("*.py") if p.stem not in GALLERY)
    if missing:
        print(f"warning: examples without a gallery entry: {', '.join(missing)}", file=sys.stderr)

    from tqdm import tqdm

    names = args.only or list(GALLERY)
    results = []
    with tempfile.TemporaryDirectory(prefix="slipctl_gallery_") as tmp:
        work = Path(args.keep) if args.keep else Path(tmp)
        bar = tqdm(names, desc="gallery", unit="example",
                   disable=args.quiet or not sys.stderr.isatty())
        for name in bar:
            bar.set_postfix_str(name)
            results.append(refresh_one(name, work, args.quick))
    for r in results:
        status = f"{r.size_bytes / 1e3:6.1f} kB" if r.ok else f"FAILED ({r.message})"
        print(f"{r.name:>30}  {r.seconds:7.1f} s  {status}")
    return 0 if all(r.ok for r in results) else 1


if __name__ == "__main__":
    raise SystemExit(main())

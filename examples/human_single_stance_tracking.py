"""The multibody human's torso tracks a SLIP over one single stance ([Millard2011] Sec. 3.1).

The model starts on the SLIP's periodic 1.2 m/s gait (``millard2011_walk``) at the start of a
single stance (inverse kinematics), the stance controller (feedback linearization on the
Pinocchio control model) drives the torso along the SLIP, the swing leg is held by a joint
PD, and the compliant-contact simulator runs the whole single stance. The paper reports the
torso within 1 mm of the SLIP; this prints and plots our figure.

Usage::

    python examples/human_single_stance_tracking.py [--quick] [--out DIR] [--gains paper]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from slipctl.commands.stance import GAINS, PRESETS, run_tracking, summary_line, write_outputs


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="stored gait, first 30%% of the stance")
    ap.add_argument("--out", default="out/human_single_stance_tracking", help="output folder")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument("--preset", default="millard2011_walk", choices=PRESETS)
    ap.add_argument("--gains", default="critical_20", choices=GAINS)
    ap.add_argument("--foot-model", default="flat", choices=("flat", "pin"))
    args = ap.parse_args(argv)
    res = run_tracking(
        preset=args.preset,
        gains=args.gains,
        foot_model=args.foot_model,
        quick=args.quick,
        progress=not args.quiet,
    )
    files = write_outputs(res, Path(args.out))
    s = res.summary
    print(summary_line(s))
    print(f"wrote {files['plot']}")
    return s


if __name__ == "__main__":
    main()

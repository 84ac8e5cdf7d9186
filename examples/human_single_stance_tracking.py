"""The multibody human's torso tracks a SLIP over one single stance ([Millard2011] Sec. 3.1).

The model starts on the SLIP's periodic 1.2 m/s gait (``millard2011_walk``) at the start of a
single stance (inverse kinematics), the stance controller (feedback linearization on the
Pinocchio control model) drives the torso along the SLIP, the swing leg is held by a joint
PD, and the compliant-contact simulator runs the whole single stance. The paper reports the
torso within 1 mm of the SLIP; this prints and plots our figure.
(``human_double_stance_tracking.py`` runs the same experiment over a double stance.)

Usage::

    python examples/human_single_stance_tracking.py [--quick] [--out DIR] [--gains paper]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from slipctl.commands.stance import GAINS, PRESETS, run_tracking, summary_line, write_outputs


def main(argv: list[str] | None = None, phase: str = "single", doc: str | None = None) -> dict:
    """Parse ``argv``, run the tracking experiment over a ``phase`` (``"single"`` or
    ``"double"``) stance, write its plot and data, print its figures; returns the summary."""
    doc = doc or __doc__
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="stored gait, first 30%% of the phase")
    ap.add_argument("--out", default=f"out/human_{phase}_stance_tracking", help="output folder")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument("--preset", default="millard2011_walk", choices=PRESETS)
    ap.add_argument("--gains", default="critical_20", choices=GAINS)
    ap.add_argument("--foot-model", default="flat", choices=("flat", "pin"))
    ap.add_argument(
        "--sharing",
        default="proportional",
        choices=("proportional", "min_effort"),
        help="double-stance torque sharing",
    )
    args = ap.parse_args(argv)
    res = run_tracking(
        preset=args.preset,
        phase=phase,
        sharing=args.sharing,
        gains=args.gains,
        foot_model=args.foot_model,
        quick=args.quick,
        progress=not args.quiet,
    )
    files = write_outputs(res, Path(args.out))
    print(summary_line(res.summary))
    print(f"wrote {files['plot']}")
    return res.summary


if __name__ == "__main__":
    main()

"""The multibody human's torso tracks a SLIP over one double stance ([Millard2011] Sec. 3.2).

The model starts on the SLIP's periodic 1.2 m/s gait (``millard2011_walk``) in its first
reachable double-stance posture (inverse kinematics: the trailing foot on its metatarsal pad,
the leading foot on its heel, both rolling), the double-stance controller (eqns 47–58 on the
Pinocchio control model, the load shared by the torque-sharing QP, roll tasks for the feet
that stand on one pad) drives the torso along the SLIP, and the compliant-contact simulator
runs until the trailing foot's lift-off. This prints and plots the torso–SLIP distance, the
pitch error, the joint torques and the measured ground reaction forces.

Usage::

    python examples/human_double_stance_tracking.py [--quick] [--out DIR] [--sharing min_effort]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from slipctl.commands.stance import GAINS, PRESETS, run_tracking, summary_line, write_outputs


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="stored gait, first 30%% of the phase")
    ap.add_argument("--out", default="out/human_double_stance_tracking", help="output folder")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument("--preset", default="millard2011_walk", choices=PRESETS)
    ap.add_argument("--gains", default="critical_20", choices=GAINS)
    ap.add_argument("--sharing", default="proportional", choices=("proportional", "min_effort"))
    args = ap.parse_args(argv)
    res = run_tracking(
        preset=args.preset,
        phase="double",
        sharing=args.sharing,
        gains=args.gains,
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

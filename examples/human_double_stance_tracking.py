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

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from human_single_stance_tracking import main as tracking_main  # noqa: E402


def main(argv: list[str] | None = None) -> dict:
    """The double-stance run of :func:`human_single_stance_tracking.main`."""
    return tracking_main(argv, phase="double", doc=__doc__)


if __name__ == "__main__":
    main()

"""``slipctl stand``: the human model held standing by joint PD on the volumetric foot contact.

Starts with both feet flat just above (``--drop-mm``) or in the ground, holds the standing
posture with a joint PD (the ankle's D term on the shank's absolute rate, i.e. the body sway,
see :func:`standing_controller`), and reports the settled vertical GRF against body weight,
both COPs against the feet, and the pad compressions. ``--out DIR`` writes ``stand_grf.png``
(vertical GRF per foot and total / body weight, COP x per foot with the heel and toe),
``stand_log.csv`` and ``stand_report.json`` (the JSON figures).

Ctrl-C during the simulation (issue 9, "nothing is lost"): the figures are computed on what was
simulated, the outputs are written (atomically) for it, the JSON says ``"interrupted": true``
with the simulated time reached (``t_stop_s``), and the command exits 130 like ``slipctl walk``.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

HELP = "settle the multibody human standing on its volumetric feet (GRF = body weight check)"


def standing_controller(
    human: Any,
    q_ref: np.ndarray,
    kp: tuple[float, float, float] = (1500.0, 1500.0, 2000.0),
    kd: tuple[float, float, float] = (60.0, 40.0, 300.0),
):
    """Joint PD about ``q_ref``: gains ``kp`` [N·m/rad], ``kd`` [N·m·s/rad] for hip, knee, ankle.

    Hip and knee: ``τ = kp (q_ref − q) − kd q̇``. Ankle: ``τ = kp (q_ref − q) + kd φ̇_shank`` with
    ``φ̇_shank`` = pitch + hip + knee rates, equal to ``−q̇_ankle`` while the foot is flat. A D
    term on the ankle rate itself would act on the light foot (≈ 0.002 kg·m² about the ankle)
    and needs ``dt < 2 I / kd`` with explicit integration.
    """
    legs = [human.leg_v(s) for s in ("left", "right")]
    ip = human.idx_v("base_pitch")
    nv = human.nv
    q_ref = np.asarray(q_ref, dtype=float).copy()

    def controller(t: float, q: np.ndarray, v: np.ndarray, contacts: Any) -> np.ndarray:
        tau = np.zeros(nv)
        for leg in legs:
            tau[leg.hip] = kp[0] * (q_ref[leg.hip] - q[leg.hip]) - kd[0] * v[leg.hip]
            tau[leg.knee] = kp[1] * (q_ref[leg.knee] - q[leg.knee]) - kd[1] * v[leg.knee]
            shank_rate = v[ip] + v[leg.hip] + v[leg.knee]
            tau[leg.ankle] = kp[2] * (q_ref[leg.ankle] - q[leg.ankle]) + kd[2] * shank_rate
        return tau

    return controller


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--model",
        default="slipctl",
        choices=("slipctl", "erd"),
        help="slipctl = urdf/human_sagittal.urdf; erd = example-robot-data human",
    )
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time [s]")
    parser.add_argument(
        "--drop-mm",
        type=float,
        default=0.0,
        help="initial gap under the feet [mm] (negative = sunk in)",
    )
    parser.add_argument("--knee-deg", type=float, default=10.0, help="knee flexion [deg]")
    parser.add_argument("--dt", type=float, default=None, help="time step [s]")


def _plot(log: Any, human: Any, feet: dict[str, tuple[float, float]]):
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    t = log.time
    bw = human.weight
    for side, colour in (("left", "tab:blue"), ("right", "tab:orange")):
        ls = "-" if side == "left" else "--"
        ax1.plot(t, log[f"normal_force_{side}"] / bw, color=colour, ls=ls, label=f"{side} foot")
        ax2.plot(t, log[f"cop_{side}"][:, 0], color=colour, ls=ls, label=f"COP {side}")
    ax1.plot(t, (log["normal_force_left"] + log["normal_force_right"]) / bw, "k", label="total")
    ax1.axhline(1.0, color="grey", ls=":", lw=1)
    ax1.set_ylabel("vertical GRF [body weights]")
    ax1.legend(loc="best", fontsize=8)
    heel, toe = feet["left"]
    ax2.axhline(heel, color="grey", ls="--", lw=1, label="heel / toe")
    ax2.axhline(toe, color="grey", ls="--", lw=1)
    ax2.set_ylabel("COP x [m]")
    ax2.set_xlabel("time [s]")
    ax2.legend(loc="best", fontsize=8)
    fig.suptitle(f"Standing on volumetric feet ({human.mass:.1f} kg)")
    fig.tight_layout()
    return fig


def run(args: argparse.Namespace) -> dict[str, Any]:
    import math

    from slipctl._validate import require_range
    from slipctl.errors import RunInterrupted
    from slipctl.multibody import Simulator, load_human
    from slipctl.multibody.erd_human import load_erd_human
    from slipctl.multibody.simulator import DEFAULT_DT

    duration = require_range("duration", args.duration, 0.05, 60.0, "s")
    gap = require_range("drop_mm", args.drop_mm, -10.0, 200.0, "mm") / 1e3
    knee = math.radians(require_range("knee_deg", args.knee_deg, 0.0, 60.0, "deg"))
    dt = DEFAULT_DT if args.dt is None else args.dt
    human = load_human() if args.model == "slipctl" else load_erd_human()
    q_ref = human.standing_configuration(
        height_above_ground=-0.0035, knee_flexion=knee, com_over=0.25
    )
    q0 = human.standing_configuration(height_above_ground=gap, knee_flexion=knee, com_over=0.25)
    sim = Simulator(human, dt=dt)
    interrupted = False
    try:
        res = sim.run(
            q0,
            np.zeros(human.nv),
            duration,
            controller=standing_controller(human, q_ref),
            log_every=max(1, int(round(0.005 / sim.dt))),
            progress=not getattr(args, "quiet", False),
        )
        t_stop = float(res.log.time[-1])
    except RunInterrupted as exc:  # Ctrl-C: report and write what was simulated
        interrupted, res, t_stop = True, exc.partial, exc.time
    out: dict[str, Any] = {
        "model": args.model,
        "mass_kg": human.mass,
        "dt_s": sim.dt,
        "duration_s": duration,
        "interrupted": interrupted,
        "t_stop_s": t_stop,
        "fell": res.fell,
        "fall_reason": res.fall_reason,
    }
    log = res.log
    feet: dict[str, tuple[float, float]] = {}
    if len(log):  # empty only if interrupted before the first sample
        out.update(_settled_figures(sim, res, duration, feet))
    if args.out:
        from slipctl.io.atomic import save_figure, write_json
        from slipctl.io.gaitlog import write_gaitlog_csv

        if len(log):
            import matplotlib.pyplot as plt

            fig = _plot(log, human, feet)
            out["figures"] = [str(save_figure(fig, f"{args.out}/stand_grf.png"))]
            plt.close(fig)
            out["log"] = str(write_gaitlog_csv(log, f"{args.out}/stand_log.csv"))
        out["report"] = f"{args.out}/stand_report.json"
        write_json(out["report"], out)
    if interrupted:
        import sys

        sys.stderr.write(f"slipctl stand: interrupted at t = {t_stop:.4f} s\n")
        out["_exit_code"] = 130
    else:
        out["_exit_code"] = 1 if res.fell else 0
    return out


def _settled_figures(
    sim: Any, res: Any, duration: float, feet: dict[str, tuple[float, float]]
) -> dict[str, Any]:
    """GRF / body weight over the last ``min(0.5, duration / 4)`` [s] of the log, the COPs
    against the feet and the pad compressions at the last state; fills ``feet`` with each
    foot's (heel edge, toe) x [m]."""
    import pinocchio as pin

    human, log = sim.human, res.log
    last = log.time >= log.time[-1] - min(0.5, 0.25 * duration)
    total = (log["normal_force_left"] + log["normal_force_right"])[last] / human.weight
    pin.framesForwardKinematics(human.model, human.data, res.last_q)
    cop_inside = True
    for side in ("left", "right"):
        heel_c = human.data.oMf[human.frame_id(f"{side}_heel")].translation[0]
        radius = next(c.radius for c in human.contact_spheres if c.name == f"{side}_heel")
        toe = float(human.data.oMf[human.frame_id(f"{side}_toe")].translation[0])
        feet[side] = (float(heel_c - radius), toe)
        cop = log[f"cop_{side}"][last, 0]
        cop_inside &= bool(np.all((cop > feet[side][0]) & (cop < toe)))
    contacts = sim.contacts(res.last_q, res.last_v)
    depth = {s.name: s.depth for f in (contacts.left, contacts.right) for s in f.spheres}
    return {
        "grf_over_bw_mean": float(np.mean(total)),
        "grf_over_bw_max_error": float(np.max(np.abs(total - 1.0))),
        "cop_left_x_m": float(log["cop_left"][-1, 0]),
        "cop_right_x_m": float(log["cop_right"][-1, 0]),
        "cops_under_feet": cop_inside,
        "heel_compression_mm": 1e3 * 0.5 * (depth["left_heel"] + depth["right_heel"]),
        "metatarsal_compression_mm": 1e3
        * 0.5
        * (depth["left_metatarsal"] + depth["right_metatarsal"]),
    }

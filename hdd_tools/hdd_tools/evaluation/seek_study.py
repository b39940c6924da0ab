"""Seek study on the paper's LuGre VCM plant: seek time against seek length for each follower (docs/seek.md).

`python -m hdd_tools.evaluation.seek_study [out_dir]` prints a markdown table and writes seek_study.png. Each run
holds track 0 with the follower, seeks at sample 20 with the controller's seek defaults and stops once settled (or
at seek.timeout); the loop is the nodes' order (measure, control, advance) on the plant's and the servo's public
APIs, the same objects the node graph steps.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from hdd_controller_pkg import parameters
from hdd_controller_pkg.controllers import make_controller
from hdd_controller_pkg.seek_servo import SeekReport, SeekServo
from hdd_plant_pkg.plant import make_plant

LENGTHS = (1, 10, 100, 1000)
FOLLOWERS = ("rise_nn", "pid", "pd")
START = 20


def seek_once(tracks: int, law: str, n: int = 10000) -> tuple[SeekReport, dict[str, np.ndarray]]:
    """One seek of ``tracks`` tracks with follower ``law``; its report and traces (t, y, u, mode code)."""
    values = {**parameters.defaults(), "controller_type": law, "reference.target": 0.0}
    pitch = float(values["seek.track_pitch"])  # type: ignore[arg-type]
    plant = make_plant({"num_samples": n})
    law_now = make_controller(values)
    servo: SeekServo | None = None
    rows = []
    for k in range(n):
        y = plant.measure(k).y
        if k == START:
            servo = SeekServo(values, tracks * pitch, law_now.state, law_now.last_output)
        out = (servo or law_now).update(k, y)
        rows.append((k * plant.sample_time, y, out.u, servo.mode if servo else 2))
        plant.advance(out.u)
        if servo is not None and (servo.settled or servo.timed_out):
            break
    t, y, u, mode = np.array(rows).T
    return servo.report(), {"t": t, "y": y, "u": u, "mode": mode}  # type: ignore[union-attr]


def main(argv: list[str]) -> int:
    out_dir = Path(argv[0]) if argv else Path("docs/figures")
    out_dir.mkdir(parents=True, exist_ok=True)
    print("| follower | tracks | settled | seek time 10 % [ms] | seek time 15 % [ms] | settle time [ms] | "
          "overshoot [tracks] | peak u [V] | RMS u [V] |")
    print("|---|---|---|---|---|---|---|---|---|")
    times: dict[str, list[float]] = {}
    for law in FOLLOWERS:
        for tracks in LENGTHS:
            r, _ = seek_once(tracks, law)
            times.setdefault(law, []).append(r.seek_time * 1e3 if r.settled else np.nan)
            print(f"| {law} | {tracks} | {r.settled} | {r.seek_time * 1e3:.2f} | {r.seek_time_read * 1e3:.2f} | "
                  f"{r.settle_time * 1e3:.2f} | {r.overshoot_tracks:.3f} | {r.peak_command:.2f} | "
                  f"{r.rms_command:.2f} |")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for law, ts in times.items():
        ax.plot(LENGTHS, ts, "o-", label=law)
    ax.set(xscale="log", xlabel="seek length [tracks]", ylabel="seek time to +-10 % pitch [ms]",
           title="Seek time (unsettled runs omitted)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    report, tr = seek_once(100, "rise_nn")
    pitch = float(parameters.defaults()["seek.track_pitch"])  # type: ignore[arg-type]
    ms = (tr["t"] - tr["t"][0]) * 1e3
    ax2.plot(ms, tr["y"] / pitch, label="position [tracks]")
    ax2.set(xlabel="t [ms]", ylabel="position [tracks]", title="One 100-track seek, RISE-NN follower")
    ax3 = ax2.twinx()
    ax3.plot(ms, tr["u"], "C1", lw=0.8, label="u [V]")
    ax3.plot(ms, tr["mode"], "C2--", lw=0.8, label="mode (0 seek, 1 settle, 2 follow)")
    ax3.set_ylabel("u [V], mode")
    ax2.legend(loc="center right")
    ax3.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(out_dir / "seek_study.png", dpi=110)
    print(f"\nfigure: {out_dir / 'seek_study.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

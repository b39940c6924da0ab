"""Score recorded runs (rosbag2 MCAP bags) with the paper's servo metrics.

Usage: ``python -m hdd_tools.evaluation.scorer BAG [BAG ...] [--json] [--markdown OUT] [--band 0.05]
[--paper]``. Exit status: 0 scored, 1 bad input (one line on stderr), 2 a bag was truncated
(scored up to its last complete chunk, said on stderr).

Run-info contract (what the recorder must store)
-----------------------------------------------
String values in the bag's ``custom_data`` (metadata.yaml, ``--custom-data KEY=VALUE``); the
same keys may also be written early in an MCAP metadata record (e.g. ``run_info``) so a bag whose
recording was cut short still scores. ``custom_data`` wins over metadata records.

======================================  =====================================================
``scenario``                            ``sine``, ``step``, ``disturbance`` or ``inertia``
``controller_type``                     ``pd`` or ``rise_nn`` (else taken from ControllerState)
``seed``                                noise seed (reported only)
``controller.reference.type``           ``step`` or ``sine`` (default ``step``)
``controller.reference.target``         step target r [m]
``controller.reference.step_time``      step time [s] (optional, default 0)
``controller.reference.amplitude``      sine amplitude A [m] (sine)
``controller.reference.frequency``      sine frequency f [Hz] (sine)
``plant.output_disturbance.time``       output-disturbance start t_d [s]
``plant.output_disturbance.amplitude``  its amplitude [m]; a disturbance counts as applied when
                                        this is non-zero
======================================  =====================================================

Signals: time is the ControllerState stamp; the *output* is the noise-free displacement
``PlantState.q + PlantState.w_out`` when the plant state is recorded (else ControllerState.y);
the *error* is ControllerState.e1 (what the controller measured); u is ControllerState.u.
Topics are found by message type, so their names do not matter.

Metrics: step settling (5 % and 2 % of |r - y0|, python-control's definition), overshoot in % of
the step, max |u|, energy E = sum |u_k| over the stated window (default the whole run), RMS and
peak error, PES 3-sigma (3 std of e1 from the 5 % settling time to the end, or to t_d). With a
disturbance: recovery time from t_d until the head position q (the output without the measured impulse) stays within band * |r - y0| again and the
peak deviation after t_d in % of the step. Sine reading (the paper does not define it):
settling = time after which |e1| stays below band * A; overshoot = peak |e1| after the first
period, in % of A.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from hdd_plant_pkg.benchmark.parameter_sets import SECTORS_PER_REVOLUTION, TRACK_PITCH
from hdd_tools.bag import Bag, BagError, open_bag, read_series
from hdd_tools.evaluation.pes import position_error_tracks, score_pes, transient_samples
from hdd_tools.evaluation.run_metrics import RunSetting, run_metrics

CONTROLLER_STATE = "hdd_interfaces/msg/ControllerState"
PLANT_STATE = "hdd_interfaces/msg/PlantState"

# Table 2 of the paper: settling (recovery for disturbance) [ms], overshoot [%], max |u|, E.
PAPER_TABLE2: dict[str, dict[str, dict[str, float]]] = {
    "sine": {
        "pd": {"settling_ms": 2.85, "overshoot_pct": 40.0, "max_abs_u": 3.0, "energy": 311.0},
        "rise_nn": {"settling_ms": 1.62, "overshoot_pct": 25.0, "max_abs_u": 3.0, "energy": 538.0},
    },
    "step": {
        "pd": {"settling_ms": 5.55, "overshoot_pct": 50.0, "max_abs_u": 3.0, "energy": 303.0},
        "rise_nn": {"settling_ms": 2.33, "overshoot_pct": 1.5, "max_abs_u": 1.07, "energy": 43.44},
    },
    "disturbance": {
        "pd": {"recovery_ms": 3.2, "overshoot_pct": 9.5, "max_abs_u": 3.0, "energy": 384.0},
        "rise_nn": {"recovery_ms": 2.7, "overshoot_pct": 15.0, "max_abs_u": 1.5, "energy": 120.0},
    },
    "inertia": {  # 80 % inertia error
        "pd": {"settling_ms": 9.8, "overshoot_pct": 62.0, "max_abs_u": 3.0, "energy": 483.0},
        "rise_nn": {"settling_ms": 5.6, "overshoot_pct": 15.0, "max_abs_u": 1.5, "energy": 77.66},
    },
}

# Markdown rows: (label, score key, paper key or None).
ROWS: list[tuple[str, str, str | None]] = [
    ("scenario", "scenario", None),
    ("controller", "controller", None),
    ("samples", "samples", None),
    ("settling time (band) [ms]", "settling_ms", "settling_ms"),
    ("settling time 5 % [ms]", "settling_5pct_ms", None),
    ("settling time 2 % [ms]", "settling_2pct_ms", None),
    ("overshoot [%]", "overshoot_pct", "overshoot_pct"),
    ("recovery time [ms]", "recovery_ms", "recovery_ms"),
    ("disturbance peak [% of step]", "disturbance_peak_pct", None),
    ("max abs u [V]", "max_abs_u", "max_abs_u"),
    ("energy E = sum abs u", "energy", "energy"),
    ("energy window [ms]", "energy_window_ms", None),
    ("RMS error [um]", "rms_error_um", None),
    ("peak error [um]", "peak_error_um", None),
    ("PES 3 sigma [um]", "pes_3sigma_um", None),
]


class ScoreError(BagError):
    """The bag cannot be scored (e.g. no ControllerState topic)."""


def run_info(bag: Bag) -> dict[str, str]:
    """Run-info keys: metadata records (except ``rosbag2``) overlaid by ``custom_data``."""
    info: dict[str, str] = {}
    for name, record in bag.metadata_records.items():
        if name != "rosbag2":
            info.update(record)
    info.update(bag.custom_data)
    return info


def _float(info: dict[str, str], key: str, default: float = float("nan")) -> float:
    try:
        return float(info[key])
    except (KeyError, ValueError):
        return default


def _topic_of(bag: Bag, type_name: str) -> str | None:
    return next((t.name for t in bag.topics.values() if t.type == type_name), None)


def score_bag(
    bag: Bag | str | os.PathLike[str],
    band: float = 0.05,
    energy_window: tuple[float, float] | None = None,
    pes: bool = False,
    track_pitch: float = TRACK_PITCH,
    sectors_per_revolution: int = SECTORS_PER_REVOLUTION,
) -> dict[str, Any]:
    """Compute the metrics of one run; see the module docstring for definitions and keys.

    ``energy_window`` is ``(start, end)`` in seconds of simulated time (None: whole run). ``pes``: also score
    the position error signal as the HDD benchmark does (key "pes": NRPE 3 sigma, RPE p-p, total 3 sigma in % of
    ``track_pitch`` [m], revolutions of ``sectors_per_revolution`` samples, the first 10 ms skipped)."""
    opened = bag if isinstance(bag, Bag) else open_bag(bag)
    cs_topic = _topic_of(opened, CONTROLLER_STATE)
    if cs_topic is None or opened.topics[cs_topic].count == 0:
        raise ScoreError(f"no {CONTROLLER_STATE} messages in {opened.path}")
    ps_topic = _topic_of(opened, PLANT_STATE)
    series = read_series(opened, [x for x in (cs_topic, ps_topic) if x])
    cs = series[cs_topic]
    t, e1, u = cs["t"], cs["e1"], cs["u"]
    output, qd = cs["y"], cs["qd"]
    head = output  # where the head really is: q when the plant state is recorded
    if ps_topic and series[ps_topic]["t"].shape == t.shape:
        head = series[ps_topic]["q"]
        output = head + series[ps_topic]["w_out"]

    info = run_info(opened)
    controller = info.get("controller_type") or str(cs["controller_type"][0])
    ref_type = info.get("controller.reference.type", "step")
    scenario = info.get("scenario", "sine" if ref_type == "sine" else "step")
    setting = RunSetting(
        ref_type, _float(info, "controller.reference.step_time", 0.0),
        _float(info, "controller.reference.target", float(qd[-1])),
        _float(info, "controller.reference.amplitude", float(np.max(np.abs(qd)))),
        _float(info, "controller.reference.frequency", 0.0), _float(info, "plant.output_disturbance.amplitude", 0.0),
        _float(info, "plant.output_disturbance.time"))
    out: dict[str, Any] = {
        "bag": str(opened.path), "truncated": opened.truncated, "scenario": scenario,
        "controller": controller, "seed": info.get("seed"), "reference": ref_type,
        "samples": int(t.size), "band": band,
    }
    out.update(run_metrics(setting, t, e1, u, output, head, band, energy_window))
    if pes:
        sample_time = _float(info, "plant.sample_time", float(t[1] - t[0]) if t.size > 1 else float("nan"))
        out["pes"] = pes_of_run(cs["y"], qd, sample_time, track_pitch, sectors_per_revolution)
    return out


def pes_of_run(y: np.ndarray, qd: np.ndarray, sample_time: float, track_pitch: float = TRACK_PITCH,
               sectors_per_revolution: int = SECTORS_PER_REVOLUTION) -> dict[str, Any]:
    """PES scores of a run: PES = (y - qd) / track_pitch [track], scored by evaluation.pes (ScoreError when the run
    is too short or not finite)."""
    if not (math.isfinite(track_pitch) and track_pitch > 0.0):
        raise ScoreError(f"track pitch must be finite and > 0, got {track_pitch!r}")
    try:
        score = score_pes(position_error_tracks(y, qd, track_pitch), sectors_per_revolution,
                          transient_samples(sample_time))
    except ValueError as exc:
        raise ScoreError(f"PES scoring: {exc}") from None
    return {"nrpe_3sigma_percent_track": score.nrpe_3sigma, "rpe_pp_percent_track": score.rpe_pp,
            "total_3sigma_percent_track": score.total_3sigma, "tpe_pp_percent_track": score.tpe_pp,
            "revolutions": score.revolutions, "track_pitch_m": track_pitch,
            "sectors_per_revolution": sectors_per_revolution}


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return "n/a" if not math.isfinite(value) else f"{value:.4g}"
    if isinstance(value, list):
        return "-".join(_fmt(v) for v in value)
    return str(value)


def _paper_value(score: dict[str, Any], key: str | None) -> float | None:
    if key is None:
        return None
    paper = PAPER_TABLE2.get(str(score.get("scenario")), {}).get(str(score.get("controller")), {})
    if key == "overshoot_pct" and score.get("scenario") == "disturbance":
        return paper.get(key)  # compared with the disturbance peak row too
    return paper.get(key)


def to_markdown(scores: list[dict[str, Any]], paper: bool = False) -> str:
    """One Markdown table, one column per bag; with ``paper`` Table 2's value in brackets."""
    names = [Path(s["bag"]).name + (" (truncated)" if s.get("truncated") else "") for s in scores]
    lines = ["| metric | " + " | ".join(names) + " |", "|---" * (len(scores) + 1) + "|"]
    for label, key, paper_key in ROWS:
        if all(key not in s for s in scores):
            continue
        cells = []
        for s in scores:
            cell = _fmt(s.get(key))
            ref_key = paper_key
            if key == "disturbance_peak_pct" and s.get("scenario") == "disturbance":
                ref_key = "overshoot_pct"
            ref = _paper_value(s, ref_key) if paper else None
            cells.append(f"{cell} (paper {ref:g})" if ref is not None else cell)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    if any("pes" in s for s in scores):
        for label, key in PES_ROWS:
            lines.append(f"| {label} | " + " | ".join(_fmt(s["pes"][key]) if "pes" in s else "" for s in scores)
                         + " |")
    return "\n".join(lines) + "\n"


PES_ROWS = (("PES NRPE 3 sigma [% track]", "nrpe_3sigma_percent_track"),
            ("PES RPE p-p [% track]", "rpe_pp_percent_track"),
            ("PES total 3 sigma [% track]", "total_3sigma_percent_track"),
            ("PES revolutions scored", "revolutions"))


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    return value


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point; returns the exit status (0 ok, 1 bad input, 2 truncated)."""
    parser = argparse.ArgumentParser(prog="python -m hdd_tools.evaluation.scorer", description=__doc__
                                     and __doc__.splitlines()[0])
    parser.add_argument("bags", nargs="+", metavar="BAG", help="bag directories or .mcap files")
    parser.add_argument("--json", action="store_true", help="print JSON instead of Markdown")
    parser.add_argument("--markdown", metavar="OUT", help="also write the Markdown table to OUT")
    parser.add_argument("--band", type=float, default=0.05,
                        help="relative settling band (default: %(default)s)")
    parser.add_argument("--energy-window", type=float, nargs=2, metavar=("START", "END"),
                        help="energy window in seconds of run time (default: the whole run)")
    parser.add_argument("--paper", action="store_true", help="add the paper's Table 2 values")
    parser.add_argument("--pes", action="store_true",
                        help="also score the PES as the HDD benchmark does (NRPE 3 sigma, RPE p-p, %% of track)")
    parser.add_argument("--track-pitch", type=float, default=TRACK_PITCH, help="track pitch for --pes [m]")
    parser.add_argument("--sectors", type=int, default=SECTORS_PER_REVOLUTION,
                        help="servo sectors per revolution for --pes")
    parser.add_argument("--segments", action="store_true",
                        help="also report metrics per segment between run-time parameter changes")
    args = parser.parse_args(argv)
    if not 0 < args.band < 1:
        parser.error("--band must be in (0, 1)")
    if not (math.isfinite(args.track_pitch) and args.track_pitch > 0) or args.sectors < 1:
        parser.error("--track-pitch must be > 0 and --sectors >= 1")
    scores = []
    for path in args.bags:
        try:
            scores.append(score_bag(path, args.band, tuple(args.energy_window)
                                    if args.energy_window else None, args.pes, args.track_pitch, args.sectors))
            if args.segments:
                from hdd_tools.evaluation.segments import segment_scores

                scores[-1]["segments"] = segment_scores(open_bag(path))
        except BagError as exc:
            print(f"scorer: error: {exc}", file=sys.stderr)
            return 1
        except OSError as exc:
            print(f"scorer: error: cannot read {path}: {exc.strerror}", file=sys.stderr)
            return 1
    markdown = to_markdown(scores, args.paper)
    if args.json:
        print(json.dumps(_json_safe(scores if len(scores) > 1 else scores[0]), indent=2))
    else:
        print(markdown, end="")
        if args.segments:
            from hdd_tools.evaluation.segments import segments_markdown

            for s in scores:
                print(f"\nSegments of {s['bag']}:\n\n" + segments_markdown(s["segments"]), end="")
    if args.markdown:
        Path(args.markdown).write_text(markdown, encoding="utf-8")
    truncated = [s for s in scores if s["truncated"]]
    for s in truncated:
        print(f"scorer: warning: {s['bag']}: bag truncated: scored {s['samples']} samples up to "
              "the last complete chunk", file=sys.stderr)
    return 2 if truncated else 0


if __name__ == "__main__":
    sys.exit(main())

"""Score recorded runs (rosbag2 MCAP bags) with the paper's servo metrics.

Usage: ``python -m hdd_tools.analysis.scorer BAG [BAG ...] [--json] [--markdown OUT] [--band 0.05]
[--paper]``. Exit status: 0 scored, 1 bad input (one line on stderr), 2 a bag was truncated
(scored up to its last complete chunk, said on stderr) or a bad option (argparse's convention, one line).
Columns are named after the runs (the directory holding `bag/`), with parents added until they differ.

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
the step (neither for track following: a step reference that stays where the head starts, as the HDD
benchmark's), max |u| (V for the VCM, A for the benchmark plant: key "command_unit"), energy E = sum |u_k| over the stated window (default the whole run), RMS and
peak error, PES 3-sigma (3 std of e1 from the 5 % settling time to the end, or to t_d). With a
disturbance: recovery time from t_d until the head position q (the output without the measured impulse) stays within band * |r - y0| again and the
peak deviation after t_d in % of the step. Sine reading (the paper does not define it):
settling = time after which |e1| stays below band * A; overshoot = peak |e1| after the first
period, in % of A.

Memory: a run is scored in one pass over its bag keeping t, e1 and u whole (y and qd too with ``pes``), the other
scores from the samples that decide them (analysis.streamed_scores); a run with seeks, stamps that do not
increase or a run-info without the reference's target and amplitude is scored from the records of the columns
the scores use.

Seeks (key "seeks", and a table after the metrics): when the run has Seek action samples (controller_type seek or
settle) or a recorded Seek feedback topic, every seek is scored by evaluation.seek_metrics (seek time to +-10 % and
+-15 % of the pitch, settle time after the mode switch, overshoot in tracks, peak and RMS command, residual
vibration after settling), with its goal id from the feedback (docs/seek.md). Pitch and settle dwell: run-info
``controller.seek.track_pitch`` and ``controller.seek.settle_dwell`` (else the controller's defaults).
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

from hdd_tools.analysis.table2 import PAPER_TABLE2, paper_value_for_key  # noqa: F401 - PAPER_TABLE2 re-exported
from hdd_common.number_format import format_number
from hdd_plant_pkg.benchmark.parameter_sets import SECTORS_PER_REVOLUTION, TRACK_PITCH
from hdd_plant_pkg.parameters import COMMAND_UNITS
from hdd_tools.bag import Bag, BagError, open_bag, read_series
from hdd_tools.bag.errors import read_error_line
from hdd_tools.engine.pes_sums import PesSums
from hdd_tools.analysis.pes import (PERCENT_PER_TRACK, PesScore, position_error_tracks, score_pes, score_pes_sums,
                                       transient_samples)
from hdd_tools.analysis.run_metrics import RunSetting, run_metrics
from hdd_tools.analysis.seek_metrics import SEEK_MODES, run_seeks, seeks_markdown
from hdd_tools.analysis.segments import segment_scores, segments_markdown
from hdd_tools.analysis.streamed_scores import stream_run_metrics

CONTROLLER_STATE = "hdd_interfaces/msg/ControllerState"
PLANT_STATE = "hdd_interfaces/msg/PlantState"

# Markdown rows: (label, score key); the paper's value beside a cell comes from table2 (the one definition of
# which score is compared with which Table 2 cell).
ROWS: list[tuple[str, str]] = [
    ("scenario", "scenario"),
    ("controller", "controller"),
    ("samples", "samples"),
    ("settling time (band) [ms]", "settling_ms"),
    ("settling time 5 % [ms]", "settling_5pct_ms"),
    ("settling time 2 % [ms]", "settling_2pct_ms"),
    ("overshoot [%]", "overshoot_pct"),
    ("recovery time [ms]", "recovery_ms"),
    ("disturbance peak [% of step]", "disturbance_peak_pct"),
    ("max abs u [V]", "max_abs_u"),
    ("energy E = sum abs u", "energy"),
    ("energy window [ms]", "energy_window_ms"),
    ("RMS error [um]", "rms_error_um"),
    ("peak error [um]", "peak_error_um"),
    ("PES 3 sigma [um]", "pes_3sigma_um"),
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


# The columns score_bag reads (ControllerState, PlantState).
SCORED_CONTROLLER_FIELDS = ("t", "e1", "u", "y", "qd", "controller_type", "sample")
SCORED_PLANT_FIELDS = ("t", "q", "w_out")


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
    info = run_info(opened)
    out: dict[str, Any] = {"bag": str(opened.path), "truncated": opened.truncated}
    streamed = _streamed_scores(opened, cs_topic, ps_topic, info, band, energy_window, ("y", "qd") if pes else ())
    if streamed is not None:
        scores, samples, first_mode, kept = streamed
        if not info.get("controller_type"):
            info["controller_type"] = first_mode
        out.update(_score_header(info, samples, band))
        out.update(scores)
        if pes:
            out["pes"] = _pes_of_columns(kept, info, track_pitch, sectors_per_revolution)
        return out
    # The columns scoring uses, decoded chunk by chunk (hdd_tools.bag.series): memory in proportion to them.
    wanted = {cs_topic: SCORED_CONTROLLER_FIELDS, **({ps_topic: SCORED_PLANT_FIELDS} if ps_topic else {})}
    series = read_series(opened, list(wanted), wanted)
    cs = series[cs_topic]
    plant = series[ps_topic] if ps_topic and series[ps_topic]["t"].shape == cs["t"].shape else None
    if not info.get("controller_type"):
        info["controller_type"] = str(cs["controller_type"][0])
    out.update(score_signals(cs["t"], cs["e1"], cs["u"], cs["y"], cs["qd"], info,
                             None if plant is None else plant["q"], None if plant is None else plant["w_out"],
                             band, energy_window))
    seeks = seeks_of_run(opened, cs, info)
    if seeks:
        out["seeks"] = seeks
    if pes:
        out["pes"] = _pes_of_columns(cs, info, track_pitch, sectors_per_revolution)
    return out


def _pes_of_columns(cs: dict[str, np.ndarray], info: dict[str, str], track_pitch: float,
                    sectors_per_revolution: int) -> dict[str, Any]:
    t = cs["t"]
    sample_time = _float(info, "plant.sample_time", float(t[1] - t[0]) if t.size > 1 else float("nan"))
    return pes_of_run(cs["y"], cs["qd"], sample_time, track_pitch, sectors_per_revolution)


# Run-info keys whose defaults come from the reference series (score_signals): with them given, a run can be scored
# without keeping the reference.
_REFERENCE_KEYS = ("controller.reference.target", "controller.reference.amplitude")


def _streamed_scores(bag: Bag, cs_topic: str, ps_topic: str | None, info: dict[str, str], band: float,
                     energy_window: tuple[float, float] | None, keep: tuple[str, ...],
                     ) -> tuple[dict[str, Any], int, str, dict[str, np.ndarray]] | None:
    """score_signals' run metrics in one pass over the bag without keeping the output signals
    (analysis.streamed_scores), or None where that pass does not apply: a run-info without the reference's
    target and amplitude, a run with seeks, or a disturbance before the step."""
    if any(math.isnan(_float(info, key)) for key in _REFERENCE_KEYS):
        return None
    if any(name.endswith("/_action/feedback") and topic.type.endswith(SEEK_FEEDBACK_SUFFIX) and topic.count
           for name, topic in bag.topics.items()):
        return None
    setting = _run_setting(info, math.nan, math.nan)
    if setting.disturbed and not setting.disturbance_time >= setting.step_time:
        return None
    count = bag.topics[cs_topic].count
    plant = ps_topic if ps_topic is not None and bag.topics[ps_topic].count == count else None
    return stream_run_metrics(bag, cs_topic, plant, setting, band, energy_window, keep)


def _run_setting(info: dict[str, str], target: float, amplitude: float) -> RunSetting:
    """The run's reference and disturbance from its run-info (``target``, ``amplitude``: where it has none)."""
    return RunSetting(
        info.get("controller.reference.type", "step"), _float(info, "controller.reference.step_time", 0.0),
        _float(info, "controller.reference.target", target),
        _float(info, "controller.reference.amplitude", amplitude),
        _float(info, "controller.reference.frequency", 0.0), _float(info, "plant.output_disturbance.amplitude", 0.0),
        _float(info, "plant.output_disturbance.time"))


def _score_header(info: dict[str, str], samples: int, band: float) -> dict[str, Any]:
    """The keys of a score before its metrics."""
    ref_type = info.get("controller.reference.type", "step")
    return {
        "scenario": info.get("scenario", "sine" if ref_type == "sine" else "step"),
        "controller": info.get("controller_type", ""), "seed": info.get("seed"), "reference": ref_type,
        "samples": samples, "band": band,
        "command_unit": COMMAND_UNITS.get(info.get("plant.plant_model", "lugre_vcm"), "V"),
    }


def score_signals(
    t: np.ndarray, e1: np.ndarray, u: np.ndarray, y: np.ndarray, qd: np.ndarray, info: dict[str, str],
    q: np.ndarray | None = None, w_out: np.ndarray | None = None, band: float = 0.05,
    energy_window: tuple[float, float] | None = None,
) -> dict[str, Any]:
    """The metrics of one run from its series (what the ControllerState and PlantState topics carry) and its
    run-info keys (module docstring): score_bag's scoring without the bag, e.g. for a row of simulate_batch.

    ``q`` and ``w_out`` (plant state) are optional: without them the output is the measured y."""
    output = y
    head = output  # where the head really is: q when the plant state is known
    if q is not None and w_out is not None:
        head = q
        output = head + w_out
    setting = _run_setting(info, float(qd[-1]), float(np.max(np.abs(qd))))
    out = _score_header(info, int(t.size), band)
    out.update(run_metrics(setting, t, e1, u, output, head, band, energy_window))
    return out


SEEK_FEEDBACK_SUFFIX = "/action/Seek_FeedbackMessage"


def seeks_of_run(bag: Bag, cs: dict[str, np.ndarray], info: dict[str, str]) -> list[dict[str, Any]]:
    """The seeks of a run (evaluation.seek_metrics over the ControllerState series), with the goal id of each
    where the Seek action's feedback topic (/<action>/_action/feedback, recorded with --include-hidden-topics)
    names one for a sample inside it. Pitch and settle dwell come from run-info (else the node's defaults)."""
    t = cs["t"]
    feedback = [name for name, topic in bag.topics.items()
                if name.endswith("/_action/feedback") and topic.type.endswith(SEEK_FEEDBACK_SUFFIX) and topic.count]
    if t.size < 2 or not (feedback or np.isin(cs["controller_type"], SEEK_MODES).any()):
        return []
    sample_time = _float(info, "plant.sample_time", float(t[1] - t[0]))
    pitch = _float(info, "controller.seek.track_pitch")
    dwell_s = _float(info, "controller.seek.settle_dwell")
    if not (math.isfinite(pitch) and math.isfinite(dwell_s)):  # a bag without the run's parameters
        from hdd_controller_pkg.parameters import defaults  # the controller's own; only needed here

        node: dict[str, Any] = defaults()
        pitch = pitch if math.isfinite(pitch) else float(node["seek.track_pitch"])
        dwell_s = dwell_s if math.isfinite(dwell_s) else float(node["seek.settle_dwell"])
    first = int(cs["sample"][0]) if "sample" in cs else 0
    seeks = [m.as_dict() for m in run_seeks(sample_time, cs["y"], cs["u"], cs["controller_type"], cs["qd"], pitch,
                                            max(1, round(dwell_s / sample_time)), first, bool(feedback))]
    if seeks and feedback:
        fb = read_series(bag, feedback[:1])[feedback[0]]
        starts = [s["start_sample"] for s in seeks]
        uuid = np.asarray(fb["goal_id.uuid"], dtype=np.uint8).reshape(-1, 16)
        for row, sample in enumerate(fb["feedback.sample"]):
            index = int(np.searchsorted(starts, int(sample), side="right")) - 1
            if index >= 0:
                seeks[index].setdefault("goal_id", bytes(uuid[row]).hex())
    return seeks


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
    return _pes_dict(score, track_pitch, sectors_per_revolution)


def pes_of_sums(sums: PesSums, i: int, sample_time: float, track_pitch: float = TRACK_PITCH) -> dict[str, Any]:
    """pes_of_run's scores of run i from its online sums (engine.pes_sums, accumulated with pes_sums_arguments'
    skip, pitch and scale): equal to pes_of_run's, NRPE and total 3 sigma to pes.ONLINE_RTOL (ScoreError as
    pes_of_run)."""
    try:
        score = score_pes_sums(sums.sector_sum[i], sums.shift[i], sums.shifted_sum[i], sums.shifted_square[i],
                               sums.tail[i, :sums.tail_samples], float(sums.extremes[i, 0]),
                               float(sums.extremes[i, 1]), bool(sums.finite[i]), sums.revolutions,
                               transient_samples(sample_time))
    except ValueError as exc:
        raise ScoreError(f"PES scoring: {exc}") from None
    return _pes_dict(score, track_pitch, int(sums.sector_sum.shape[1]))


def pes_sums_arguments(sample_time: float, track_pitch: float = TRACK_PITCH,
                       sectors_per_revolution: int = SECTORS_PER_REVOLUTION) -> dict[str, Any]:
    """The skip, sectors, pitch and scale with which the engine's online sums reproduce pes_of_run's PES
    (engine.benchmark_runs.run_benchmark_pes_sums' keyword arguments)."""
    if not (math.isfinite(track_pitch) and track_pitch > 0.0):
        raise ScoreError(f"track pitch must be finite and > 0, got {track_pitch!r}")
    return {"skip": transient_samples(sample_time), "sectors": sectors_per_revolution, "pitch": track_pitch,
            "scale": PERCENT_PER_TRACK}


def _pes_dict(score: PesScore, track_pitch: float, sectors_per_revolution: int) -> dict[str, Any]:
    return {"nrpe_3sigma_percent_track": score.nrpe_3sigma, "rpe_pp_percent_track": score.rpe_pp,
            "total_3sigma_percent_track": score.total_3sigma, "tpe_pp_percent_track": score.tpe_pp,
            "revolutions": score.revolutions, "track_pitch_m": track_pitch,
            "sectors_per_revolution": sectors_per_revolution}


def column_labels(bag_paths: Sequence[str | Path]) -> list[str]:
    """A column name per bag: its run's name (the directory holding a `bag/` directory or the .mcap), with as
    many parent directories as it takes to tell the bags apart."""
    trimmed = []
    for path in bag_paths:
        parts = list(Path(path).parts)
        if len(parts) > 1 and parts[-1].endswith(".mcap"):
            parts.pop()
        if len(parts) > 1 and parts[-1] == "bag":  # the bringups' layout: <run dir>/bag
            parts.pop()
        trimmed.append(parts or [str(path)])
    depth = 1
    longest = max(len(parts) for parts in trimmed)
    while depth < longest and len({tuple(parts[-depth:]) for parts in trimmed}) < len(trimmed):
        depth += 1
    return ["/".join(parts[-depth:]) for parts in trimmed]


def to_markdown(scores: list[dict[str, Any]], paper: bool = False) -> str:
    """One Markdown table, one column per bag; with ``paper`` Table 2's value in brackets."""
    labels = column_labels([s["bag"] for s in scores])
    names = [label + (" (truncated)" if s.get("truncated") else "") for label, s in zip(labels, scores)]
    lines = ["| metric | " + " | ".join(names) + " |", "|---" * (len(scores) + 1) + "|"]
    for label, key in ROWS:
        if all(key not in s for s in scores):
            continue
        if key == "max_abs_u":  # volts for the VCM, amperes for the benchmark plant
            label = label.replace("[V]", "[" + "/".join(sorted({s.get("command_unit", "V") for s in scores})) + "]")
        cells = []
        for s in scores:
            cell = format_number(s.get(key))
            ref = paper_value_for_key(str(s.get("scenario")), str(s.get("controller")), key) if paper else None
            cells.append(f"{cell} (paper {ref:g})" if ref is not None else cell)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    if any("pes" in s for s in scores):
        for label, key in PES_ROWS:
            lines.append(f"| {label} | " + " | ".join(format_number(s["pes"][key]) if "pes" in s else "" for s in scores)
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
    """CLI entry point; returns the exit status (0 ok, 1 bad input, 2 truncated or bad option)."""
    parser = argparse.ArgumentParser(prog="python -m hdd_tools.analysis.scorer", description=__doc__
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
    # Checked before scoring, each as one line and exit 2 (like a bad --band, without the usage line).
    if args.energy_window:
        start, end = args.energy_window
        if not (math.isfinite(start) and math.isfinite(end) and 0 <= start < end):
            print(f"scorer: error: --energy-window START END needs 0 <= START < END [s], got {start:g} {end:g}",
                  file=sys.stderr)
            return 2
    if args.markdown and not Path(args.markdown).parent.is_dir():
        print(f"scorer: error: --markdown {args.markdown}: directory {Path(args.markdown).parent} does not exist",
              file=sys.stderr)
        return 2
    if not (math.isfinite(args.track_pitch) and args.track_pitch > 0) or args.sectors < 1:
        parser.error("--track-pitch must be > 0 and --sectors >= 1")
    scores = []
    for path in args.bags:
        try:
            scores.append(score_bag(path, args.band, tuple(args.energy_window)
                                    if args.energy_window else None, args.pes, args.track_pitch, args.sectors))
            if args.segments:
                scores[-1]["segments"] = segment_scores(open_bag(path))
        except (BagError, OSError) as exc:
            print(read_error_line("scorer", path, exc), file=sys.stderr)
            return 1
    markdown = to_markdown(scores, args.paper)
    if args.json:
        print(json.dumps(_json_safe(scores if len(scores) > 1 else scores[0]), indent=2))
    else:
        print(markdown, end="")
        if args.segments:
            for s in scores:
                print(f"\nSegments of {s['bag']}:\n\n" + segments_markdown(s["segments"]), end="")
        for s in scores:
            if s.get("seeks"):
                print(f"\nSeeks of {s['bag']}:\n\n" + seeks_markdown(s["seeks"]), end="")
    if args.markdown:
        try:
            Path(args.markdown).write_text(markdown, encoding="utf-8")
        except OSError as exc:
            print(f"scorer: error: cannot write --markdown {args.markdown}: {exc.strerror}", file=sys.stderr)
            return 1
    truncated = [s for s in scores if s["truncated"]]
    for s in truncated:
        print(f"scorer: warning: {s['bag']}: bag truncated: scored {s['samples']} samples up to "
              "the last complete chunk", file=sys.stderr)
    return 2 if truncated else 0


if __name__ == "__main__":
    sys.exit(main())

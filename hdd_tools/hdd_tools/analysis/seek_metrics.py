"""Seek metrics from a run's series (no middleware): the scorer reads them from bags, the seek study from its
in-process runs; the one definition of each (docs/seek.md).

A run's samples carry the mode (ControllerState.controller_type: ``seek``, ``settle``, then the follower's law),
the reference qd (the seek's target), the measured y and the command u. A seek starts where the target changes
(a goal, a preemption, a cancel's hold) or where the mode enters seek/settle from following; it lasts until the
next one starts. Inside it:

- **switch**: the first follower sample (the mode switch; a seek inside the settle window starts following at once);
- **settled**: at the first sample k >= switch that has been inside +-10 % of the pitch (write band) for
  ``dwell`` samples since max(last sample outside, switch - 1): the seek window is [start, k];
- **seek time** (write 10 %, read 15 % of the pitch): from the start to the first sample after the last one
  outside the band, within the seek window; **settle time**: the same for the write band, from the switch;
- **overshoot**: the largest travel past the target, in tracks (>= 0);
- **peak / RMS command** over the seek window;
- **residual vibration**: the error after the settled sample to the end of the seek (the follower holding the
  track): RMS, peak |e| and 3 sigma, in tracks, and how many samples that was.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

WRITE_BAND, READ_BAND = 0.10, 0.15  # fractions of the track pitch
SEEK_MODES = ("seek", "settle")


@dataclass
class SeekMetrics:
    start_sample: int
    switch_sample: int  # -1: never switched
    target_position: float  # m
    length_tracks: float  # |target - y at the start| / pitch
    settled: bool
    seek_time: float  # s, write band
    seek_time_read: float  # s
    settle_time: float  # s, after the switch (nan: never switched)
    overshoot_tracks: float
    peak_command: float  # V
    rms_command: float  # V
    residual_rms_tracks: float  # nan when nothing follows the settled sample
    residual_peak_tracks: float
    residual_3sigma_tracks: float
    residual_samples: int

    def as_dict(self) -> dict[str, float | int | bool]:
        return asdict(self)


def seek_starts(mode: np.ndarray, qd: np.ndarray, seeks_known: bool = False) -> list[int]:
    """Sample indices where a seek starts (see the module docstring). A run without a seek mode sample has none
    (a reference step is no seek) unless ``seeks_known`` (the action's feedback was recorded): a seek shorter than
    the settle window is followed from its first sample and shows only as a target change."""
    mode = np.asarray(mode).astype(str)
    qd = np.asarray(qd, dtype=float)
    seeking = np.isin(mode, SEEK_MODES)
    if not seeking.any() and not seeks_known:
        return []
    starts = []
    for i in range(len(mode)):
        if i == 0:
            if seeking[0]:
                starts.append(0)
        elif qd[i] != qd[i - 1] or (seeking[i] and not seeking[i - 1]):
            starts.append(i)
    return starts


def _last_outside(abs_error: np.ndarray, band: float) -> int:
    """Index of the last sample outside ``band`` (-1: none)."""
    outside = np.flatnonzero(abs_error > band)
    return int(outside[-1]) if outside.size else -1


def seek_metrics(sample_time: float, y: np.ndarray, u: np.ndarray, mode: np.ndarray, target: float,
                 pitch: float, dwell: int = 1, start_sample: int = 0) -> SeekMetrics:
    """The metrics of one seek whose samples are ``y``, ``u``, ``mode`` (index 0 = the seek's first sample)."""
    if not (sample_time > 0 and pitch > 0 and dwell >= 1):
        raise ValueError(f"sample_time and pitch must be > 0 and dwell >= 1, got {sample_time!r}, {pitch!r}, "
                         f"{dwell!r}")
    y, u = np.asarray(y, dtype=float), np.asarray(u, dtype=float)
    n = y.size
    if n == 0 or u.size != n or len(mode) != n:
        raise ValueError(f"a seek needs y, u and mode of one non-zero length, got {n}, {u.size}, {len(mode)}")
    error = target - y
    abs_error = np.abs(error)
    following = np.flatnonzero(~np.isin(np.asarray(mode).astype(str), SEEK_MODES))
    switch = int(following[0]) if following.size else -1
    end = n - 1  # last sample of the seek window
    settled = False
    if switch >= 0:
        outside = abs_error > WRITE_BAND * pitch
        last_out = switch - 1
        for k in range(switch, n):
            if outside[k]:
                last_out = k
            elif k - last_out >= dwell:
                end, settled = k, True
                break
    window = slice(0, end + 1)
    write_out = _last_outside(abs_error[window], WRITE_BAND * pitch)
    read_out = _last_outside(abs_error[window], READ_BAND * pitch)
    direction = math.copysign(1.0, target - y[0])
    overshoot = max(0.0, float(np.max(-direction * error[window])))
    settle = math.nan if switch < 0 else max(write_out + 1 - switch, 0) * sample_time
    residual = error[end + 1:] / pitch if settled else np.empty(0)
    nan = math.nan
    return SeekMetrics(
        start_sample=int(start_sample), switch_sample=int(start_sample + switch) if switch >= 0 else -1,
        target_position=float(target), length_tracks=float(abs(target - y[0]) / pitch), settled=settled,
        seek_time=(write_out + 1) * sample_time, seek_time_read=(read_out + 1) * sample_time, settle_time=settle,
        overshoot_tracks=overshoot / pitch, peak_command=float(np.max(np.abs(u[window]))),
        rms_command=float(np.sqrt(np.mean(u[window] ** 2))),
        residual_rms_tracks=float(np.sqrt(np.mean(residual ** 2))) if residual.size else nan,
        residual_peak_tracks=float(np.max(np.abs(residual))) if residual.size else nan,
        residual_3sigma_tracks=3.0 * float(np.std(residual)) if residual.size else nan,
        residual_samples=int(residual.size))


def run_seeks(sample_time: float, y: np.ndarray, u: np.ndarray, mode: np.ndarray, qd: np.ndarray, pitch: float,
              dwell: int = 1, first_sample: int = 0, seeks_known: bool = False) -> list[SeekMetrics]:
    """Every seek of a run (index 0 = sample ``first_sample``), each scored by :func:`seek_metrics`."""
    starts = seek_starts(mode, qd, seeks_known)
    bounds = list(zip(starts, starts[1:] + [len(qd)]))
    return [seek_metrics(sample_time, y[a:b], u[a:b], mode[a:b], float(qd[a]), pitch, dwell, first_sample + a)
            for a, b in bounds]


SEEK_COLUMNS = (("start sample", "start_sample", "d"), ("tracks", "length_tracks", ".0f"),
                ("settled", "settled", ""), ("seek time 10 % [ms]", "seek_time", "ms"),
                ("seek time 15 % [ms]", "seek_time_read", "ms"), ("settle time [ms]", "settle_time", "ms"),
                ("overshoot [tracks]", "overshoot_tracks", ".3f"), ("peak u [V]", "peak_command", ".2f"),
                ("RMS u [V]", "rms_command", ".2f"), ("residual RMS [tracks]", "residual_rms_tracks", ".4f"),
                ("residual 3 sigma [tracks]", "residual_3sigma_tracks", ".4f"))


def seeks_markdown(seeks: list[dict[str, float | int | bool]], first: tuple[str, ...] = ()) -> str:
    """A Markdown table of seeks (dicts of SeekMetrics fields, plus the ``first`` keys as leading columns)."""
    def cell(value: object, fmt: str) -> str:
        if isinstance(value, float) and not math.isfinite(value):
            return "-"
        if fmt == "ms":
            return f"{float(value) * 1e3:.2f}"  # type: ignore[arg-type]
        return format(value, fmt) if fmt else str(value)

    head = [*first, *(label for label, _, _ in SEEK_COLUMNS)]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for s in seeks:
        cells = [str(s[k]) for k in first] + [cell(s[key], fmt) for _, key, fmt in SEEK_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"

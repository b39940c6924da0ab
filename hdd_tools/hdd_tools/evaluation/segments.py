"""Metrics per segment between run-time parameter changes, from the bag's /parameter_events (no ROS needed).

A change set with `ros2 param set` while the loop runs reaches the recorder as a rcl_interfaces/ParameterEvent;
with `--use-sim-time` its log time is the simulated time at which it arrived, and the node applies it at its
next sample, so segment boundaries are exact to within a sample or two. Each segment reports what changed at its
start and the tracking metrics over its samples.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from hdd_tools.evaluation import metrics
from hdd_tools.bag import Bag, read_series

PARAMETER_EVENTS = "/parameter_events"
_VALUE_FIELDS = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value"}


def parameter_changes(bag: Bag) -> list[tuple[int, str, str, object]]:
    """(log time ns, node, parameter, new value) of every recorded parameter change, in log-time order."""
    if PARAMETER_EVENTS not in bag.topics or bag.topics[PARAMETER_EVENTS].count == 0:
        return []
    out = []
    for path in bag.files:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            try:
                for _s, _c, message, event in reader.iter_decoded_messages(topics=[PARAMETER_EVENTS]):
                    for param in event.changed_parameters:
                        field = _VALUE_FIELDS.get(param.value.type)
                        value = getattr(param.value, field) if field else None
                        out.append((message.log_time, event.node, param.name, value))
            except Exception:  # noqa: BLE001 - a truncated file: keep the events read up to the cut
                pass
    return sorted(out, key=lambda item: item[0])


def segment_scores(bag: Bag, controller_state_topic: str = "/hdd/controller_state") -> list[dict[str, Any]]:
    """One dict per segment: start/end [ms], the changes that opened it, RMS and peak error, max |u|, E."""
    cs = read_series(bag, [controller_state_topic])[controller_state_topic]
    t, e1, u = cs["t"], cs["e1"], cs["u"]
    changes = parameter_changes(bag)
    bounds: list[tuple[float, list[str]]] = [(float(t[0]), [])]
    for log_time, node, name, value in changes:
        t_change = log_time * 1e-9
        if t_change <= bounds[-1][0]:
            bounds[-1][1].append(f"{node} {name}={value!r}")
        else:
            bounds.append((t_change, [f"{node} {name}={value!r}"]))
    out = []
    for i, (start, what) in enumerate(bounds):
        end = bounds[i + 1][0] if i + 1 < len(bounds) else float(t[-1]) + 1e-12
        sel = (t >= start) & (t < end)
        if not np.any(sel):
            continue
        out.append({
            "start_ms": start * 1e3, "end_ms": min(end, float(t[-1])) * 1e3, "samples": int(sel.sum()),
            "changes": what, "rms_error_um": metrics.rms(e1[sel]) * 1e6,
            "peak_error_um": metrics.peak_error(e1[sel]) * 1e6, "max_abs_u": metrics.max_abs(u[sel]),
            "energy": float(np.sum(np.abs(u[sel]))),
        })
    return out


def segments_markdown(segments: list[dict[str, Any]]) -> str:
    lines = ["| segment [ms] | samples | changed at start | RMS error [um] | peak error [um] | max abs u [V] | E |",
             "|---|---|---|---|---|---|---|"]
    for s in segments:
        lines.append(f"| {s['start_ms']:.2f}-{s['end_ms']:.2f} | {s['samples']} | {'; '.join(s['changes']) or '-'} "
                     f"| {s['rms_error_um']:.4g} | {s['peak_error_um']:.4g} | {s['max_abs_u']:.4g} "
                     f"| {s['energy']:.4g} |")
    return "\n".join(lines) + "\n"

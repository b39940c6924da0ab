"""Metrics per segment between run-time parameter changes, from the bag's /parameter_events (no ROS needed).

A change set with `ros2 param set` while the loop runs reaches the recorder as a rcl_interfaces/ParameterEvent,
and the node applies it at its next sample. The event's log time (with `--use-sim-time`, the simulated time at
which the recorder took it) can be late: in composed mode the executor serves DDS callbacks, the parameter
service and the recorder's /parameter_events alike, only between slices of in-process deliveries (10 ms,
loop_transport.PUMP_SLICE_S), and that put boundaries 101-127 samples after the sample that applied the change.
So a boundary is taken from the event's own stamp instead (the node's wall clock when it accepted the change):
the first measurement the recorder received at or after that wall time (its publish time in the bag) is the one
whose sample applied it. In composed mode (one executor, one clock; the in-process bus hands a measurement to
the controller and the recorder in one go) that is the applying sample or its neighbour, to within one sample;
a controller state is no such mark, as it can wait in the bus's queue across the change. In a node graph, to
within the DDS latency between the processes. A bag whose messages do not allow that (no simulated log time,
another host's clock: a sample later than the event's own arrival) keeps the log time.
Each segment reports what changed at its start and the tracking metrics over its samples.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from hdd_tools.analysis import metrics
from hdd_tools.bag import Bag, read_series
from hdd_tools.bag.series import topic_series

PARAMETER_EVENTS = "/parameter_events"
_VALUE_FIELDS = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value"}


def parameter_changes(bag: Bag) -> list[tuple[int, str, str, object, int]]:
    """(log time ns, node, parameter, new value, the event's stamp ns) of every recorded parameter change, in
    log-time order."""
    if PARAMETER_EVENTS not in bag.topics or bag.topics[PARAMETER_EVENTS].count == 0:
        return []
    out = []
    for path in bag.files:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            try:
                for _s, _c, message, event in reader.iter_decoded_messages(topics=[PARAMETER_EVENTS]):
                    stamp = event.stamp.sec * 1_000_000_000 + event.stamp.nanosec
                    for param in event.changed_parameters:
                        field = _VALUE_FIELDS.get(param.value.type)
                        value = getattr(param.value, field) if field else None
                        out.append((message.log_time, event.node, param.name, value, stamp))
            except Exception:  # noqa: BLE001 - a truncated file: keep the events read up to the cut
                pass
    return sorted(out, key=lambda item: item[0])


def segment_scores(bag: Bag, controller_state_topic: str = "/hdd/controller_state",
                   measurement_topic: str = "/hdd/measurement") -> list[dict[str, Any]]:
    """One dict per segment: start/end [ms], the changes that opened it, RMS and peak error, max |u|, E."""
    cs = read_series(bag, [controller_state_topic])[controller_state_topic]
    t, e1, u = cs["t"], cs["e1"], cs["u"]
    changes = parameter_changes(bag)
    applied_at = _applying_sample_time(bag, measurement_topic)
    bounds: list[tuple[float, list[str]]] = [(float(t[0]), [])]
    for log_time, node, name, value, stamp in changes:
        t_change = applied_at(stamp, log_time) * 1e-9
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


def _applying_sample_time(bag: Bag, topic: str):
    """The simulated time of the sample that applied a change accepted at wall time ``stamp`` (module docstring)."""
    if bag.custom_data.get("log_time") != "simulated":
        return lambda _stamp, log_time: log_time
    if topic not in bag.topics:
        return lambda _stamp, log_time: log_time
    cols = topic_series(bag, topic)
    order = np.asarray(cols["publish_time"], dtype=np.int64)
    # the sample's own time
    sample_times = cols["stamp.sec"].astype(np.int64) * 1_000_000_000 + cols["stamp.nanosec"].astype(np.int64)
    if order.size == 0 or np.any(np.diff(order) < 0):
        return lambda _stamp, log_time: log_time

    def applied_at(stamp: int, log_time: int) -> int:
        i = int(np.searchsorted(order, stamp, side="left"))
        if i >= order.size or sample_times[i] > log_time:
            return log_time  # no sample after it, or one after the event's own arrival: clocks that disagree
        return int(sample_times[i])

    return applied_at


def segments_markdown(segments: list[dict[str, Any]]) -> str:
    lines = ["| segment [ms] | samples | changed at start | RMS error [um] | peak error [um] | max abs u [V] | E |",
             "|---|---|---|---|---|---|---|"]
    for s in segments:
        lines.append(f"| {s['start_ms']:.2f}-{s['end_ms']:.2f} | {s['samples']} | {'; '.join(s['changes']) or '-'} "
                     f"| {s['rms_error_um']:.4g} | {s['peak_error_um']:.4g} | {s['max_abs_u']:.4g} "
                     f"| {s['energy']:.4g} |")
    return "\n".join(lines) + "\n"

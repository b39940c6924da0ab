"""Fixtures of the bag tests: synthetic recordings of our four message types."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable

import numpy as np
import pytest
from mcap_ros2._dynamic import serialize_dynamic

from hdd_tools.bag import BagWriter, message_definition, qos_profile

REPO = Path(__file__).resolve().parents[2]
MSG_PATHS = [REPO / "hdd_interfaces"]
TYPES = {
    "/hdd/measurement": "hdd_interfaces/msg/Measurement",
    "/hdd/command": "hdd_interfaces/msg/VcmCommand",
    "/hdd/plant_state": "hdd_interfaces/msg/PlantState",
    "/hdd/controller_state": "hdd_interfaces/msg/ControllerState",
}
TE = 1e-4  # sample time of the synthetic runs [s]
T0_NS = 1_700_000_000_000_000_000  # wall-clock epoch of the synthetic recordings


def encoders() -> dict[str, Callable[[dict[str, Any]], bytes]]:
    """mcap_ros2 encoders of our types, built from the same schema text the bag stores."""
    out = {}
    for typ in TYPES.values():
        out[typ] = serialize_dynamic(typ, message_definition(typ, MSG_PATHS))[typ]
    return out


def step_response(t: np.ndarray, wn: float, zeta: float) -> np.ndarray:
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2)."""
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    return 1 - np.exp(-zeta * wn * t) / math.sqrt(1 - zeta**2) * np.sin(wd * t + phi)


def write_run(
    bag_dir: Path,
    n: int = 400,
    controller: str = "rise_nn",
    n_weights: int = 5,
    target: float = 1e-6,
    custom: dict[str, str] | None = None,
    chunk_size: int = 4096,
    wn: float = 3000.0,
    zeta: float = 0.5,
) -> dict[str, np.ndarray]:
    """Record a synthetic step run (y = second-order step response to ``target``) and return
    the ground-truth arrays."""
    enc = encoders()
    k = np.arange(n)
    t = k * TE
    y = target * step_response(t, wn, zeta)
    u = np.clip(np.gradient(y, TE) * 1e3, -3.0, 3.0)
    weights = np.outer(np.tanh(t * 100), np.arange(1, n_weights + 1)) if n_weights else None
    with BagWriter(bag_dir, chunk_size=chunk_size) as bag:
        for topic, typ in TYPES.items():
            bag.add_topic(topic, typ, [qos_profile(depth=100)], "",
                          message_definition(typ, MSG_PATHS))
        for key, value in (custom or {}).items():
            bag.set_custom_data(key, value)
        bag.add_metadata("run_info", dict(custom or {}))
        for i in range(n):
            stamp = {"sec": int(t[i]), "nanosec": int(round((t[i] % 1) * 1e9))}
            ns = T0_NS + i * 100_000
            common = {"stamp": stamp, "sample": i}
            msgs = {
                "/hdd/measurement": {**common, "sample_time": TE, "y": y[i]},
                "/hdd/command": {**common, "sample_time": TE, "u": u[i], "u_raw": u[i] * 1.1,
                                 "saturated": bool(abs(u[i]) >= 3.0)},
                "/hdd/plant_state": {**common, "q": y[i], "q_dot": 0.0, "z": 1e-9 * i,
                                 "friction": -0.01, "w_in": 0.0, "w_out": 0.0, "noise": 0.0,
                                 "u_applied": u[i]},
                "/hdd/controller_state": {
                    **common, "controller_type": controller, "qd": target, "qd_dot": 0.0,
                    "qd_ddot": 0.0, "y": y[i], "e1": target - y[i], "e1_dot": 0.0, "e2": 0.0,
                    "mu": u[i], "nn_output": 0.0,
                    "weight_norm": float(np.linalg.norm(weights[i])) if n_weights else 0.0,
                    "weights": list(weights[i]) if n_weights else [],
                    "u_raw": u[i] * 1.1, "u": u[i],
                },
            }
            for offset, (topic, msg) in enumerate(msgs.items()):
                bag.write(topic, enc[TYPES[topic]](msg), ns + offset * 10, ns + offset * 10 - 5)
    return {"t": t, "y": y, "u": u, "weights": weights if weights is not None else np.zeros((n, 0))}


@pytest.fixture
def synth() -> SimpleNamespace:
    """The helpers of this file, as a fixture so tests never import ``conftest`` by name
    (other test folders have their own conftest.py)."""
    return SimpleNamespace(write_run=write_run, encoders=encoders, step_response=step_response,
                           MSG_PATHS=MSG_PATHS, TYPES=TYPES, TE=TE, T0_NS=T0_NS)


@pytest.fixture
def run_bag(tmp_path: Path) -> tuple[Path, dict[str, np.ndarray]]:
    """A complete synthetic RISE-NN step run in a bag directory."""
    bag_dir = tmp_path / "run"
    truth = write_run(bag_dir, custom={"scenario": "step", "controller_type": "rise_nn"})
    return bag_dir, truth

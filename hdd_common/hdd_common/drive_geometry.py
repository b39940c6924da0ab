"""The benchmark drive's geometry, which plant and controller packages both use (no ROS, no numpy).

The IEEJ/NSS HDD benchmark ver. 3.1's parameter files (hdd_plantparam_v*.m) set these; the plant package's
benchmark.parameter_sets re-exports them with the rest of its data. The benchmark baseline controller works in
tracks, so it needs the track pitch without depending on the plant package.
"""
from __future__ import annotations

TRACK_PITCH = 2.54e-7
"""Track pitch Tp [m], 100 kTPI (hdd_plantparam_v*.m line 16)."""

"""The plant named by ``plant_model``: the paper's VCM plant or the HDD benchmark's, built from parameter values.

Apart from both plant modules, which build on plant.MeasuredPlant and plant.PlantSample, so that neither imports
the other.
"""
from __future__ import annotations

from collections.abc import Mapping

from hdd_common.param_spec import merged_or_raise
from hdd_plant_pkg import parameters
from hdd_plant_pkg.benchmark.plant import BenchmarkPlant
from hdd_plant_pkg.disturbances import InputDisturbance, MeasurementNoise, OutputPulse
from hdd_plant_pkg.lugre import LuGre
from hdd_plant_pkg.plant import FrictionRipple, VcmPlant


def make_plant(values: Mapping[str, object]) -> VcmPlant | BenchmarkPlant:
    """Build the plant named by ``plant_model`` from a flat parameter dict (missing names take their defaults)."""
    p = merged_or_raise(parameters.PARAMETERS, values, parameters.CHECKS)
    if p["plant_model"] == "hdd_benchmark":
        return BenchmarkPlant(p)
    f = lambda name: float(p[name])  # noqa: E731 - ints are accepted for float parameters
    return VcmPlant(
        sample_time=f("sample_time"),
        substeps=int(p["substeps"]),  # type: ignore[call-overload]
        mass=f("inertia") * (1.0 + f("inertia_error")),
        friction=LuGre(f("lugre.sigma0"), f("lugre.sigma1"), f("lugre.sigma2"),
                       f("lugre.fs"), f("lugre.fc"), f("lugre.vs")),
        u_max=f("u_max"),
        input_disturbance=InputDisturbance(str(p["input_disturbance.kind"]),
                                           f("input_disturbance.amplitude"),
                                           f("input_disturbance.start_time"),
                                           f("input_disturbance.frequency")),
        output_disturbance=OutputPulse(f("output_disturbance.amplitude"),
                                       f("output_disturbance.time"),
                                       f("output_disturbance.width")),
        noise=MeasurementNoise(f("noise.std"), int(p["noise.seed"])),  # type: ignore[call-overload]
        friction_ripple=FrictionRipple(f("friction_ripple.amplitude"), f("friction_ripple.wavelength")),
    )


def retuned(old: VcmPlant | BenchmarkPlant, values: Mapping[str, object]) -> VcmPlant | BenchmarkPlant:
    """The plant for `values`, continuing `old`'s state (q, q', z, held command, sample index).

    Called between `advance(u_k)` and `measure(k+1)`, so a change acts from the next sample on.
    """
    new = make_plant(values)
    new.continue_from(old)
    return new

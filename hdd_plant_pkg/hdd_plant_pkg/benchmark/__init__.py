"""The IEEJ/NSS HDD servo benchmark ver. 3.1 (single-stage VCM) as a pure model: plant modes and variations,
exact discretisation with the input delay, and the four disturbances (no rclpy). See docs/hdd-benchmark.md."""

from hdd_plant_pkg.benchmark.model import continuous_plant, discrete_plant, num_variations, variation
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME, SECTORS_PER_REVOLUTION, TRACK_PITCH
from hdd_plant_pkg.benchmark.run import BenchmarkRun, benchmark_disturbances, benchmark_run

__all__ = ["SAMPLE_TIME", "SECTORS_PER_REVOLUTION", "TRACK_PITCH", "BenchmarkRun", "benchmark_disturbances",
           "benchmark_run", "continuous_plant", "discrete_plant", "num_variations", "variation"]

"""VCM plant of the HDD servo loop: LuGre friction, RK4 integration, disturbances, compiled kernels (no ROS)."""

from hdd_plant_pkg.factory import make_plant
from hdd_plant_pkg.plant import PlantSample, VcmPlant

__all__ = ["PlantSample", "VcmPlant", "make_plant"]

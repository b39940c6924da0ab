from glob import glob

from setuptools import find_packages, setup

package_name = "hdd_plant_pkg"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    tests_require=["pytest"],  # `colcon test` runs test/ with pytest (the package's part of tests/)
    zip_safe=True,
    maintainer="HDD servo maintainers",
    maintainer_email="maintainers@hdd-servo.example.org",
    description="HDD voice-coil-motor plant with LuGre friction, disturbances and noise, as a lock-step ROS 2 node.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "plant = hdd_plant_pkg.plant_node:main",
    ]},
)

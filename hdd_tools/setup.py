from glob import glob

from setuptools import find_packages, setup

package_name = "hdd_tools"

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
    description="Tools of the HDD servo loop: in-process simulator, MCAP recorder and player, scorer, plots, ros2 command fallback.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "recorder = hdd_tools.standins.recorder_node:main",
        "player = hdd_tools.standins.player_node:main",
        "score = hdd_tools.analysis.scorer:main",
        "live_view = hdd_tools.rostools.live_view.main:main",
    ]},
)

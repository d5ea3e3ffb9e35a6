# Each ament_python package is built on its own by colcon (and may be installed alone on a car), so its
# setup.py must stand alone: the setup() boilerplate repeats across the five packages by design.
from setuptools import find_packages, setup

package_name = "edtsc_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/launch", ["launch/sil.launch.py"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="EDTSC-SIL maintainers",
    maintainer_email="maintainers@edtsc-sil.org",
    description="EDTSC-SIL bringup package (see package.xml)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "edtsc = edtsc_bringup.cli:main",
            "recorder_node = edtsc_bringup.recorder_node:main",
            "player_node = edtsc_bringup.player_node:main",
            "edtsc_stack = edtsc_bringup.stack_node:main",
            "car_adapter = edtsc_bringup.car_adapter_node:main",
            "foreign_publisher = edtsc_bringup.foreign_publisher:main",
            "fault_relay_node = edtsc_bringup.fault_relay_node:main",
        ],
    },
)

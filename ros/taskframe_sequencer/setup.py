from setuptools import setup

package_name = "taskframe_sequencer"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="Runs a taskframe/sequence/1 file on a ROS 2 controller",
    license="MIT OR Apache-2.0",
    entry_points={"console_scripts": ["sequencer = taskframe_sequencer.node:main"]},
)

# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""ament_python build of mirrorbot_sim (colcon build in ros2_ws/; pip: the root pyproject)."""
from setuptools import setup

package_name = 'mirrorbot_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    package_data={package_name: []},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='MirrorBot developers',
    maintainer_email='mirrorbot@example.com',
    description=('MirrorBot arena (ROS-free): the square arena with the table, the '
                 'perceptual frame, the motion model and docking.'),
    license='Apache-2.0',
)

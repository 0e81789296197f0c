# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""ament_python build of mirrorbot_teacher (colcon build in ros2_ws/; pip: the root pyproject)."""
from setuptools import setup

package_name = 'mirrorbot_teacher'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    package_data={package_name: ['data/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='MirrorBot developers',
    maintainer_email='mirrorbot@example.com',
    description=('MirrorBot teacher (ROS-free): the go, pick (reinforcement-learned docking) '
                 'and lift behaviours, the loop and the instructor.'),
    license='Apache-2.0',
)

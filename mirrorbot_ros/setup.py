# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""ament_python build of mirrorbot_ros (colcon build in ros2_ws/; pip: the root pyproject)."""
from glob import glob

from setuptools import setup

package_name = 'mirrorbot_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='MirrorBot developers',
    maintainer_email='mirrorbot@example.com',
    description='MirrorBot ROS 2 layer: the sim, teacher, language and student nodes, the topic '
                'contract, message conversion, bag record/play and the mirrorbot command.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim = mirrorbot_ros.sim_node:main',
            'teacher = mirrorbot_ros.teacher_node:main',
            'language = mirrorbot_ros.language_node:main',
            'student = mirrorbot_ros.student_node:main',
            'record = mirrorbot_ros.record_node:main',
            'play = mirrorbot_ros.play_node:main',
            'mirrorbot = mirrorbot_ros.cli:main',
        ],
    },
)

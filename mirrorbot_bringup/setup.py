# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""ament_python build of mirrorbot_bringup: the launch files and the nodes' params files."""
from glob import glob

from setuptools import setup

package_name = 'mirrorbot_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch',
         sorted(glob('launch/*.launch.py') + glob('launch/*.launch.xml'))),
        # config/ is the nodes' params files (mirrorbot_ros/config, one copy in the repository)
        ('share/' + package_name + '/config', sorted(glob('config/*.yaml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='MirrorBot developers',
    maintainer_email='mirrorbot@example.com',
    description='MirrorBot bringup: launch files for the system and a classroom of students.',
    license='Apache-2.0',
    tests_require=['pytest'],
)

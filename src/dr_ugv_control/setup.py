from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'dr_ugv_control'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/loops', glob('loops/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    description='Dual-rate wheel-speed control (fast PI, IC, MBDR), lifting, DR frequency response, QFT.',
    license='BSD-3-Clause',
    entry_points={
        'console_scripts': [
            'wheel_controller = dr_ugv_control.nodes.wheel_controller:main',
            'cmd_vel_bridge = dr_ugv_control.nodes.cmd_vel_bridge:main',
            'wheel_odometry = dr_ugv_control.nodes.wheel_odometry:main',
        ],
    },
)

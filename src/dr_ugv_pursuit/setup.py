from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'dr_ugv_pursuit'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/paths', glob('paths/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    description='Pure-pursuit path tracking for a differential-drive robot.',
    license='BSD-3-Clause',
    entry_points={
        'console_scripts': [
            'pure_pursuit = dr_ugv_pursuit.nodes.planner:main',
        ],
    },
)

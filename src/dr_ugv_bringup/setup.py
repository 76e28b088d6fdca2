from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'dr_ugv_bringup'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/scenarios', glob('scenarios/*.yaml')),
        ('share/' + PACKAGE + '/studies', glob('studies/*.yaml')),
        ('share/' + PACKAGE + '/dds', glob('dds/*.xml')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    description='dr-ugv bring-up: scenario runner, MCAP recorder, bag analysis, the dr-ugv CLI.',
    license='BSD-3-Clause',
    entry_points={
        'console_scripts': [
            'dr-ugv = dr_ugv_bringup.cli:main',
            'recorder = dr_ugv_bringup.nodes.recorder:main',
            'graph_host = dr_ugv_bringup.nodes.graph_host:main',
        ],
    },
)

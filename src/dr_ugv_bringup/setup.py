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
    description='dr-ugv bring-up: the node table, the launch file, configuration, scenarios and studies.',
    license='BSD-3-Clause',
)

from setuptools import find_packages, setup

PACKAGE = 'dr_ugv_sim'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    description='Diff-drive servo simulator (dead zone, saturation) and the slow position-sensor gate.',
    license='BSD-3-Clause',
    entry_points={
        'console_scripts': [
            'diff_drive_sim = dr_ugv_sim.nodes.diff_drive_sim:main',
            'sensor_gate = dr_ugv_sim.nodes.sensor_gate:main',
        ],
    },
)

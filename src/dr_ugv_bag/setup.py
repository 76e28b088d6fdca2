from setuptools import find_packages, setup

PACKAGE = 'dr_ugv_bag'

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
    description='dr-ugv bags: MCAP writer, reader, salvage, verification, replay and the recorder.',
    license='BSD-3-Clause',
    entry_points={
        'console_scripts': [
            'recorder = dr_ugv_bag.nodes.recorder:main',
        ],
    },
)

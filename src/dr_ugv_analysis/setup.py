from setuptools import find_packages, setup

PACKAGE = 'dr_ugv_analysis'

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
    description='dr-ugv bag analysis: tracking, energy and wheel figures, reports and plots.',
    license='BSD-3-Clause',
)

from setuptools import find_packages, setup

PACKAGE = 'dr_ugv_experiments'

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
    description='dr-ugv experiments: scenarios, runners, Dask runs, the study, the dr-ugv CLI.',
    license='BSD-3-Clause',
    entry_points={
        'console_scripts': [
            'dr-ugv = dr_ugv_experiments.cli:main',
            'graph_host = dr_ugv_experiments.nodes.graph_host:main',
        ],
    },
)

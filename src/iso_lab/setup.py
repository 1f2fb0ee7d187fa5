"""ament_python package iso_lab."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'iso_lab'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed', 'fastdds_profile.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', package_name + '/fastdds_profile.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='isolab maintainers',
    maintainer_email='maintainers@isolab.invalid',
    description='Lab tools: recorder and player nodes, launch-free harness, the isolab command.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'isolab = iso_lab.cli:main',
            'recorder = iso_lab.recorder:main',
            'player = iso_lab.player:main',
        ],
    },
)

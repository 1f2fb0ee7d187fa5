"""ament_python package iso_plant."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'iso_plant'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='isolab maintainers',
    maintainer_email='maintainers@isolab.invalid',
    description='rclpy node: isolated building plant, clock master of the lock-step loop.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'plant = iso_plant.plant_node:main',
        ],
    },
)

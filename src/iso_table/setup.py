"""ament_python package iso_table."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'iso_table'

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
    description='rclpy node: shake table (drive playback, table dynamics).',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'table = iso_table.table_node:main',
        ],
    },
)

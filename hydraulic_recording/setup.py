from glob import glob

from setuptools import find_packages, setup

package_name = 'hydraulic_recording'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Hydraulic control maintainers',
    maintainer_email='maintainers@users.noreply.hydraulicforce.example',
    description=(
        'Recording topics into rosbag2 bags (MCAP or sqlite3, without rosbag2), and writing, '
        'verifying, reading and salvaging those bags.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bag_recorder = hydraulic_recording.bag_recorder_node:main',
            'salvage_bag = hydraulic_recording.salvage_bag:main',
        ],
    },
)

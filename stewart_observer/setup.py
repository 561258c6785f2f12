from glob import glob

from setuptools import find_packages, setup

package_name = 'stewart_observer'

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
        'Stewart platform kinematics, dynamics and a real-time nonlinear pose observer.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'pose_observer = stewart_observer.pose_observer_node:main',
        ],
    },
)

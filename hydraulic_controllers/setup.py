from glob import glob

from setuptools import find_packages, setup

package_name = 'hydraulic_controllers'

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
        'Hydraulic controller nodes: Conrad & Jensen force control, crane minimal-model '
        'control, PWM force sensor control, Stewart backstepping.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'force_controller = hydraulic_controllers.force_controller_node:main',
            'crane_controller = hydraulic_controllers.crane_controller_node:main',
            'pwm_force_controller = hydraulic_controllers.pwm_force_controller_node:main',
            'stewart_controller = hydraulic_controllers.stewart_controller_node:main',
        ],
    },
)

from glob import glob

from setuptools import find_packages, setup

package_name = 'hydraulic_plant_sim'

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
        'Hydraulic plant simulator node: Conrad & Jensen force actuator, crane joint, PWM '
        'force sensor and Stewart platform, realtime or lockstep at 1 kHz.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant_sim = hydraulic_plant_sim.plant_sim_node:main',
        ],
    },
)

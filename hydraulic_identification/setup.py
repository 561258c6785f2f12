from glob import glob

from setuptools import find_packages, setup

package_name = 'hydraulic_identification'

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
        'Excitation and identification of hydraulic model parameters from bags.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'crane_excitation = hydraulic_identification.crane_excitation_node:main',
            'crane_identify_bag = hydraulic_identification.crane_identify_bag:main',
            'identifier = hydraulic_identification.identifier_node:main',
            'force_excitation = hydraulic_identification.force_excitation_node:main',
            'identify_force_bag = hydraulic_identification.identify_force_bag:main',
            # Old names (moved to hydraulic_recording, or renamed): aliases that warn, for
            # one release.
            'bag_recorder = hydraulic_identification.moved_executables:bag_recorder',
            'salvage_bag = hydraulic_identification.moved_executables:salvage_bag',
            'excitation = hydraulic_identification.moved_executables:excitation',
            'identify_bag = hydraulic_identification.moved_executables:identify_bag',
        ],
    },
)

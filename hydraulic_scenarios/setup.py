from setuptools import find_packages, setup

package_name = 'hydraulic_scenarios'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    # colcon test runs pytest here only with a test dependency on it: the whole suite (setup.cfg)
    extras_require={'test': ['pytest']},
    zip_safe=True,
    maintainer='Hydraulic control maintainers',
    maintainer_email='maintainers@users.noreply.hydraulicforce.example',
    description=(
        'The source documents\' experiments run through the ROS graph in lockstep, the '
        'launch-free process runner, and the analyses and plots of the recorded bags.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'force_scenario = hydraulic_scenarios.force_scenario:main',
            'force_identification = hydraulic_scenarios.force_identification:main',
            'pwm_scenario = hydraulic_scenarios.pwm_scenario:main',
            'stewart_scenario = hydraulic_scenarios.stewart_scenario:main',
            'crane_scenario = hydraulic_scenarios.crane_scenario:main',
            'reproduce = hydraulic_scenarios.reproduce:main',
            'crane_study = hydraulic_scenarios.crane_study:main',
            'compose = hydraulic_scenarios.compose:main',
        ],
    },
)

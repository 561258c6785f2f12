from setuptools import find_packages, setup

package_name = 'hydraulic_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # The DDS transport profile and its shell snippet, for users of a ROS 2 install
        # (the package keeps its own copy, found by hydraulic_common.core.dds_transport).
        ('share/' + package_name + '/dds', ['hydraulic_common/dds/loopback_udp.xml',
                                             'hydraulic_common/dds/loopback.sh']),
    ],
    package_data={package_name: ['dds/loopback_udp.xml', 'dds/loopback.sh']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Hydraulic control maintainers',
    maintainer_email='maintainers@users.noreply.hydraulicforce.example',
    description='Shared plumbing of the hydraulic control packages.',
    license='Apache-2.0',
    entry_points={'console_scripts': []},
)

from setuptools import setup

package_name = 'tf_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    package_data={package_name: ['fastdds.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TrafficFluid developers',
    maintainer_email='dev@trafficfluid.invalid',
    keywords=['ROS'],
    description='TrafficFluid plumbing shared by every node (topics, QoS, parameters, main).',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
)

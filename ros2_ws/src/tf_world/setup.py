from setuptools import setup

package_name = 'tf_world'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', ['launch/ring.launch.py',
                                               'launch/road.launch.py']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TrafficFluid developers',
    maintainer_email='dev@trafficfluid.invalid',
    keywords=['ROS'],
    description='TrafficFluid world node: steps the ring road, publishes BeaconFrame, WorldState.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        # colcon installs them in install/tf_world/lib/tf_world/, where
        # 'ros2 run tf_world world' looks.
        'console_scripts': [
            'world = tf_world.world_node:main',
        ],
    },
)

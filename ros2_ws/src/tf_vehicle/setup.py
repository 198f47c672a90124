from setuptools import setup

package_name = 'tf_vehicle'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TrafficFluid developers',
    maintainer_email='dev@trafficfluid.invalid',
    keywords=['ROS'],
    description='TrafficFluid vehicle nodes: BeaconFrame in, AccelCommand out.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        # colcon installs them in install/tf_vehicle/lib/tf_vehicle/, where
        # 'ros2 run tf_vehicle vehicle' looks.
        'console_scripts': [
            'vehicle = tf_vehicle.vehicle_node:main',
            'vehicle_host = tf_vehicle.vehicle_host:main',
        ],
    },
)

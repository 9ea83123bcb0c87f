from glob import glob

from setuptools import find_packages, setup

package_name = 'soft_quad_analysis'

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
    maintainer='soft_quad maintainers',
    maintainer_email='maintainers@soft-quad.dev',
    description='rosbag2 recorder for the soft_quad graph and offline analysis (summary, compare, plot, export).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = soft_quad_analysis.recorder_node:main',
            'foxglove_bridge = soft_quad_analysis.foxglove_bridge:main',
            'soft_quad_analysis = soft_quad_analysis.cli:main',
        ],
    },
)

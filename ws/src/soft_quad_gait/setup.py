from glob import glob

from setuptools import find_packages, setup

package_name = 'soft_quad_gait'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['data/*.json']},
    include_package_data=True,
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name, ['README.md']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='soft_quad maintainers',
    maintainer_email='maintainers@soft-quad.dev',
    description=('Soft-limb kinematics (eqs. 1-12), trot, turn and crawl gaits (eqs. 13-25) '
                 'and the gait_generator node.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'gait_generator = soft_quad_gait.node:main',
            'gait_teleop_keyboard = soft_quad_gait.teleop:main',
            'gait_figure = soft_quad_gait.figure:main',
            'limb_tf = soft_quad_gait.limb_tf_node:main',
        ],
    },
)

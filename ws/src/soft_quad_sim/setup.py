from glob import glob

from setuptools import find_packages, setup

package_name = 'soft_quad_sim'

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
    description='The soft quadruped (Sec. IV, Table II) in PyBullet and MuJoCo, the trial API and the sim node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim = soft_quad_sim.sim_node:main',
            'soft_quad_sim = soft_quad_sim.cli:main',
        ],
    },
)

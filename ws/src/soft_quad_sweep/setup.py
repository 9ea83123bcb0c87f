from glob import glob

from setuptools import find_packages, setup

package_name = 'soft_quad_sweep'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='soft_quad maintainers',
    maintainer_email='maintainers@soft-quad.dev',
    description='Gait parameter sweeps (Table IV), Table V-style reports and gait optimisation for soft_quad.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'soft_quad_sweep = soft_quad_sweep.cli:main',
        ],
    },
)

from glob import glob

from setuptools import find_packages, setup

package_name = 'soft_quad_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='soft_quad maintainers',
    maintainer_email='maintainers@soft-quad.dev',
    description='Starts the soft_quad graph without ROS launch; main job and paper reproduction.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'main_job = soft_quad_bringup.main_job:main',
            'reproduce = soft_quad_bringup.reproduce:main',
        ],
    },
)

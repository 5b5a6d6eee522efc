"""ament_python package definition for trb_ros."""
from glob import glob

from setuptools import Extension, find_packages, setup

package_name = 'trb_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(include=['trb_ros', 'trb_ros.*']),
    package_data={'trb_ros.ros': ['fast_acks.xml']},     # trb-publish's Fast DDS profile
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/fleets', glob('config/fleets/*.yaml')),
    ],
    # the compiled 'sweep' pad update, loaded with ctypes (plain C11, no Python API); optional:
    # without a C compiler the install still works and the numpy code is used
    ext_modules=[Extension('trb_ros.model._csweep', ['trb_ros/model/_csweep.c'],
                           extra_compile_args=['-O3', '-std=c11',
                                               '-Werror=implicit-function-declaration'],
                           optional=True)],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='trb_ros developers',
    maintainer_email='trb_ros@example.com',
    description='Live CS/FDS train-rail-bridge spectra for ROS 2 Jazzy',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'trb-spectra = trb_ros.cli.spectra:main',
            'trb_spectra_node = trb_ros.cli.node:main',
            'trb_spectra_fleet = trb_ros.cli.fleet:main',
            'trb-demo = trb_ros.cli.demo:main',
            'trb-review = trb_ros.cli.review:main',
            'trb-replay = trb_ros.cli.replay:main',
            'trb-publish = trb_ros.cli.publish:main',
            'trb-foxglove = trb_ros.cli.foxglove:main',
            'trb-sweep = trb_ros.cli.sweep:main',
            'trb-calibrate = trb_ros.cli.calibrate:main',
            'trb-identify = trb_ros.cli.identify:main',
            'trb-paper-figures = trb_ros.cli.paper_figures:main',
        ],
    },
)

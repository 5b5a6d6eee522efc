"""ament_python package definition for trb_ros."""
from glob import glob

from setuptools import Extension, find_packages, setup

package_name = 'trb_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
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
            'trb-spectra = trb_ros.tools.spectra_cli:main',
            'trb-bench = trb_ros.tools.bench:main',
            'trb_spectra_node = trb_ros.node:main',
            'trb_spectra_fleet = trb_ros.fleet:main',
            'trb-fleet-bench = trb_ros.tools.fleet_bench:main',
            'trb-demo = trb_ros.tools.demo:main',
            'trb-latency = trb_ros.tools.latency:main',
            'trb-startup-bench = trb_ros.tools.startup_bench:main',
            'trb-review = trb_ros.tools.review:main',
            'trb-replay = trb_ros.tools.replay:main',
            'trb-sweep = trb_ros.tools.sweep:main',
            'trb-sweep-bench = trb_ros.tools.sweep_bench:main',
            'trb-calibrate = trb_ros.tools.calibrate:main',
            'trb-paper-figures = trb_ros.tools.paper_figures:main',
            'trb-record-rate = trb_ros.tools.record_rate:main',
        ],
    },
)

"""ament_python package ev_controllers; installs with colcon and with pip (scripts/setup.sh)."""
from setuptools import find_packages, setup

package_name = 'ev_controllers'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['data/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='EV drive SIL rig maintainers',
    maintainer_email='rig@example.org',
    description='EV drive SIL rig: electronic differential, speed and DTC controllers',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'differential_node = ev_controllers.differential_node:main',
            'inverter_controller_node = ev_controllers.inverter_controller_node:main',
        ],
        # the rig's controllers, registered as a user's are (ev_common.plugins)
        'ev_rig.torque_controllers': [
            'dtc = ev_controllers.plugins:DTC',
            'dtfc = ev_controllers.plugins:DTFC',
            'dtnc = ev_controllers.plugins:DTNC',
            'fmu_law = ev_controllers.fmu:FMU_LAW',
        ],
        'ev_rig.speed_controllers': [
            'pi = ev_controllers.plugins:PI',
            'fl = ev_controllers.plugins:FL',
            'ann = ev_controllers.plugins:ANN',
            'fmu = ev_controllers.fmu:FMU',
        ],
    },
)

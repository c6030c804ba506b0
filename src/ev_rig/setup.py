"""ament_python package ev_rig; installs with colcon and with pip (scripts/setup.sh)."""
from setuptools import find_packages, setup

package_name = 'ev_rig'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='EV drive SIL rig maintainers',
    maintainer_email='rig@example.org',
    description='EV drive SIL rig: scenarios, composed runner, bag analysis and plots',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder_node = ev_rig.graph.recorder_node:main',
            'replay_node = ev_rig.graph.replay_node:main',
        ],
        # the `sil` fixture of ev_rig.testing, for users' SIL tests
        'pytest11': ['ev_rig = ev_rig.testing'],
    },
)

"""ev_controllers: controllers of the EV drive SIL rig (ROS-free core plus thin nodes).

Planned content (issues 3-5): electronic differential, speed controllers, flux and torque
estimator, DTC / DTFC / DTNC switching laws with variable master-slave control. The switching
laws follow the kernel law contract of :mod:`ev_plant.kernel`.
"""
__version__ = '0.1.0'

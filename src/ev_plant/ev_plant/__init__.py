"""ev_plant: the switching-level plant of the EV drive SIL rig (ROS-free core).

Four induction motors (one per wheel), two two-level inverters (one per side, each feeding its
two motors in parallel), a battery on the shared DC bus, and mechanics in two modes
(``motor_only``, the paper's assumption, and ``vehicle``, the physically coupled car), advanced
one control tick at a time by a compiled kernel with switching-period resolution.
"""
__version__ = '0.1.0'

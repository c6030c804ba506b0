"""An example of a user's controllers for the rig, outside its source tree: a torque
controller (``dtc2``, DTC with a two-level torque comparator) and a speed controller
(``pi2dof``, a PI with setpoint weighting), registered through entry points (pyproject.toml).
"""
